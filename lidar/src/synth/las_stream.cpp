// Streaming LAS 1.4 writer for the synthetic city (point format 6, OGC WKT VLR, extra-bytes
// VLR): chunks are encoded as they arrive and the header (counts, bounds) is rewritten at the
// end, so memory stays bounded by one chunk. The creation date is fixed (the scan's date), so
// the same options give the same bytes. Same record layout as lisar's writeLas (LAS 1.4 PF 6).
#include <cmath>
#include <cstdio>
#include <cstring>
#include <limits>

#include "../las_format.hpp"
#include "lisar/core/atomic_file.hpp"
#include "lisar/core/error.hpp"
#include "synth_internal.hpp"

namespace lisar::synth {

namespace {
constexpr int kPointFormat = 6;
constexpr std::uint16_t kCreationYear = 2019, kCreationDay = 190;  // GPS time 3e8 s: 2019-07-09

std::string vlr(const char* userId, std::uint16_t recordId, const char* description,
                const std::string& payload) {
  std::string out(las::kVlrHeaderSize, '\0');
  auto* p = reinterpret_cast<unsigned char*>(out.data());
  las::putFixedString(p + 2, 16, userId);
  las::store<std::uint16_t>(p + 18, recordId);
  las::store<std::uint16_t>(p + 20, static_cast<std::uint16_t>(payload.size()));
  las::putFixedString(p + 22, 32, description);
  return out + payload;
}
}  // namespace

struct LasStream::Impl {
  std::filesystem::path path;
  AtomicOutput out;
  std::FILE* file = nullptr;
  Crs crs;
  std::array<double, 3> offset{}, scale{};
  std::vector<ExtraDimension> extraLayout;  // names, types (values unused)
  int recordLength = las::kPointFormatSize[kPointFormat];
  std::uint64_t count = 0;
  std::array<std::uint64_t, 15> byReturn{};
  std::array<std::int64_t, 3> qmin{}, qmax{};
  std::string head;
  std::vector<unsigned char> buffer;

  Impl(const std::filesystem::path& p) : path(p), out(p) {}
  [[noreturn]] void fail(const std::string& what) const {
    throw Error(concat(path.string(), ": ", what));
  }
  void put(const void* data, std::size_t bytes) {
    if (bytes && std::fwrite(data, 1, bytes, file) != bytes) fail("write failed (disk full?)");
  }

  std::string header() const {
    std::string vlrs;
    std::uint32_t vlrCount = 0;
    if (!crs.empty()) {
      std::string wkt = crs.wkt();
      wkt.push_back('\0');
      vlrs += vlr("LASF_Projection", las::kRecordWkt, "OGC WKT coordinate system", wkt);
      ++vlrCount;
    }
    if (!extraLayout.empty()) {
      std::string payload(extraLayout.size() * las::kExtraBytesDescriptorSize, '\0');
      for (std::size_t d = 0; d < extraLayout.size(); ++d) {
        auto* p =
            reinterpret_cast<unsigned char*>(payload.data()) + d * las::kExtraBytesDescriptorSize;
        p[las::eb::kDataType] = extraLayout[d].lasType;
        las::putFixedString(p + las::eb::kName, 32, extraLayout[d].name);
        las::putFixedString(p + las::eb::kDescription, 32, extraLayout[d].description);
      }
      vlrs += vlr("LASF_Spec", las::kRecordExtraBytes, "extra bytes", payload);
      ++vlrCount;
    }
    std::string h(las::kHeaderSize14, '\0');
    auto* p = reinterpret_cast<unsigned char*>(h.data());
    std::memcpy(p, "LASF", 4);
    las::store<std::uint16_t>(p + las::hdr::kGlobalEncoding,
                              std::uint16_t(las::kGlobalEncodingWkt | 1u));  // adjusted GPS time
    p[las::hdr::kVersionMajor] = 1;
    p[las::hdr::kVersionMinor] = 4;
    las::putFixedString(p + las::hdr::kSystemId, 32, "SIMULATION");
    las::putFixedString(p + las::hdr::kGeneratingSoftware, 32, "lisar synth");
    las::store<std::uint16_t>(p + las::hdr::kCreationDay, kCreationDay);
    las::store<std::uint16_t>(p + las::hdr::kCreationYear, kCreationYear);
    las::store<std::uint16_t>(p + las::hdr::kHeaderSize, std::uint16_t(las::kHeaderSize14));
    las::store<std::uint32_t>(p + las::hdr::kOffsetToPoints,
                              std::uint32_t(las::kHeaderSize14 + vlrs.size()));
    las::store<std::uint32_t>(p + las::hdr::kNumberOfVlrs, vlrCount);
    p[las::hdr::kPointFormat] = kPointFormat;
    las::store<std::uint16_t>(p + las::hdr::kRecordLength, std::uint16_t(recordLength));
    for (int a = 0; a < 3; ++a) {
      const double lo = count ? qmin[a] * scale[a] + offset[a] : 0.0;
      const double hi = count ? qmax[a] * scale[a] + offset[a] : 0.0;
      las::store<double>(p + las::hdr::kScale + 8 * a, scale[a]);
      las::store<double>(p + las::hdr::kOffset + 8 * a, offset[a]);
      las::store<double>(p + las::hdr::kMaxX + 16 * a, hi);
      las::store<double>(p + las::hdr::kMinX + 16 * a, lo);
    }
    las::store<std::uint64_t>(p + las::hdr::kPointCount, count);
    for (int r = 0; r < 15; ++r)
      las::store<std::uint64_t>(p + las::hdr::kPointsByReturn + 8 * r, byReturn[r]);
    return h + vlrs;
  }
};

LasStream::LasStream(const std::filesystem::path& path, const Crs& crs,
                     const std::array<double, 3>& offset, const std::array<double, 3>& scale,
                     const std::vector<ExtraDimension>& extraLayout)
    : impl_(std::make_unique<Impl>(path)) {
  Impl& m = *impl_;
  m.crs = crs;
  m.offset = offset;
  m.scale = scale;
  for (const ExtraDimension& e : extraLayout) {
    m.extraLayout.push_back({e.name, e.description, e.lasType, {}, std::nullopt});
    m.recordLength += las::eb::typeSize(e.lasType);
  }
  m.qmin.fill(std::numeric_limits<std::int64_t>::max());
  m.qmax.fill(std::numeric_limits<std::int64_t>::min());
  m.file = std::fopen(m.out.tempPath().c_str(), "wb");
  if (!m.file) m.fail(concat("cannot create ", m.out.tempPath().string()));
  m.head = m.header();
  m.put(m.head.data(), m.head.size());  // placeholder, rewritten by finish()
}

LasStream::~LasStream() {
  if (impl_ && impl_->file) std::fclose(impl_->file);  // the AtomicOutput removes the temp file
}

void LasStream::append(const PointCloud& c) {
  Impl& m = *impl_;
  const std::size_t n = c.size();
  LISAR_CHECK(c.extra.size() == m.extraLayout.size());
  m.buffer.assign(n * std::size_t(m.recordLength), 0);
  const std::vector<double>* axes[3] = {&c.x, &c.y, &c.z};
  for (std::size_t i = 0; i < n; ++i) {
    unsigned char* p = m.buffer.data() + i * m.recordLength;
    for (int a = 0; a < 3; ++a) {
      const double q = std::nearbyint(((*axes[a])[i] - m.offset[a]) / m.scale[a]);
      if (!(q >= std::numeric_limits<std::int32_t>::min() &&
            q <= std::numeric_limits<std::int32_t>::max()))
        m.fail(concat("point ", m.count + i, ": coordinate ", (*axes[a])[i],
                      " does not fit a 32-bit LAS integer"));
      const auto qi = static_cast<std::int32_t>(q);
      las::store<std::int32_t>(p + 4 * a, qi);
      m.qmin[a] = std::min<std::int64_t>(m.qmin[a], qi);
      m.qmax[a] = std::max<std::int64_t>(m.qmax[a], qi);
    }
    las::store<std::uint16_t>(p + 12, c.intensity[i]);
    p[14] = static_cast<unsigned char>(c.returnNumber[i] | (c.numberOfReturns[i] << 4));
    p[16] = c.classification[i];
    p[17] = c.userData[i];
    las::store<std::int16_t>(
        p + 18,
        static_cast<std::int16_t>(std::nearbyint(c.scanAngleDeg[i] / las::kExtendedScanAngleStep)));
    las::store<std::uint16_t>(p + 20, c.pointSourceId[i]);
    las::store<double>(p + 22, c.gpsTime[i]);
    int offset = las::kPointFormatSize[kPointFormat];
    for (const ExtraDimension& e : c.extra) {
      LISAR_CHECK(e.lasType == 6);  // int32: all the synthetic city writes
      las::store<std::int32_t>(p + offset, static_cast<std::int32_t>(e.values[i]));
      offset += 4;
    }
    const int rn = c.returnNumber[i];
    if (rn >= 1 && rn <= 15) ++m.byReturn[rn - 1];
  }
  m.put(m.buffer.data(), m.buffer.size());
  m.count += n;
}

void LasStream::finish() {
  Impl& m = *impl_;
  const std::string head = m.header();
  LISAR_CHECK(head.size() == m.head.size());
  if (std::fseek(m.file, 0, SEEK_SET) != 0) m.fail("seek failed");
  m.put(head.data(), head.size());
  std::FILE* f = m.file;
  m.file = nullptr;
  if (std::fflush(f) != 0 || std::ferror(f)) {
    std::fclose(f);
    m.fail("write failed (disk full?)");
  }
  if (std::fclose(f) != 0) m.fail("write failed on close (disk full?)");
  m.out.commit();
}

std::uint64_t LasStream::pointCount() const { return impl_->count; }

}  // namespace lisar::synth
