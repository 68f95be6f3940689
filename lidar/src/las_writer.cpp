// LAS writer: LAS 1.4 point format 6/7 by default (OGC WKT CRS VLR, extra-bytes VLR), any
// version 1.0-1.4 and point format 0-10 on request. Written through AtomicOutput so a failure
// never leaves a half-written file under the target name.
#include <cmath>
#include <cstdio>
#include <ctime>
#include <limits>
#include <memory>

#include <deque>
#include <future>
#include <thread>

#include "las_format.hpp"
#include "laz/laz.hpp"
#include "lisar/core/atomic_file.hpp"
#include "lisar/core/error.hpp"

namespace lisar {
namespace {

using las::store;

constexpr std::size_t kBlockPoints = 1 << 16;
constexpr int kMaxPointFormatForMinor[5] = {1, 1, 3, 5, 10};

struct FileCloser {
  void operator()(std::FILE* f) const { std::fclose(f); }
};

// Validation, header and record encoding for one output file; writeLas and LasStreamWriter
// both use it (writeLas = one chunk, with the offset computed from the whole cloud first).
class LasEncoder {
 public:
  LasEncoder(const std::filesystem::path& path, const PointCloud& layout,
             const LasWriteOptions& options)
      : path_(path), options_(options) {
    crsWkt_ = layout.crs.empty() ? std::string() : layout.crs.wkt();
    for (const auto& e : layout.extra)
      extra_.push_back({e.name, e.description, e.lasType, {}, e.noData});
    validateOptions(!layout.red.empty() || !layout.green.empty() || !layout.blue.empty());
    validateExtra();
    for (int a = 0; a < 3; ++a) scale_[a] = options_.scale[a];
    if (options_.offset) setOffset(*options_.offset);
    qmin_.fill(std::numeric_limits<std::int64_t>::max());
    qmax_.fill(std::numeric_limits<std::int64_t>::min());
  }

  [[noreturn]] void fail(const std::string& what) const {
    throw Error(concat(path_.string(), ": ", what));
  }

  // The whole-cloud offset of writeLas: the floor of the minimum, after the NaN and int32 range
  // checks (the offending point named).
  void offsetFromCloud(const PointCloud& cloud) {
    const std::vector<double>* axes[3] = {&cloud.x, &cloud.y, &cloud.z};
    const std::size_t n = cloud.size();
    std::array<double, 3> offset{};
    for (int a = 0; a < 3; ++a) {
      const auto& v = *axes[a];
      if (v.size() != n) break;  // validateArrays reports it
      double lo = std::numeric_limits<double>::infinity(), hi = -lo;
      for (std::size_t i = 0; i < n; ++i) {
        if (!std::isfinite(v[i])) fail(concat("point ", i, ": ", kAxis[a], " is ", v[i]));
        lo = std::min(lo, v[i]);
        hi = std::max(hi, v[i]);
      }
      offset[a] = options_.offset ? (*options_.offset)[a] : n ? std::floor(lo) : 0.0;
      if (n == 0) continue;
      const double qlo = std::nearbyint((lo - offset[a]) / scale_[a]);
      const double qhi = std::nearbyint((hi - offset[a]) / scale_[a]);
      if (qlo < kMin32 || qhi > kMax32) {
        const double bad = qlo < kMin32 ? lo : hi;
        std::size_t index = 0;
        while (index < n && v[index] != bad) ++index;
        fail(concat("point ", index, ": ", kAxis[a], " = ", bad, " does not fit a 32-bit LAS ",
                    "integer at scale ", scale_[a], " and offset ", offset[a]));
      }
    }
    setOffset(offset);
  }

  void setOffset(const std::array<double, 3>& offset) {
    for (int a = 0; a < 3; ++a) {
      if (!std::isfinite(offset[a])) fail(concat(kAxis[a], " offset is not finite"));
      offset_[a] = offset[a];
    }
    offsetSet_ = true;
  }

  double offset(int axis) const { return offset_[axis]; }
  int recordLength() const { return recordLength_; }
  // Compressed output: the LASzip VLR goes into the header; returns it.
  laz::LaszipVlr enableLaz() {
    if (pf_ == 4 || pf_ == 5 || pf_ == 9 || pf_ == 10)
      fail(concat("cannot write point format ", pf_,
                  " as LAZ: lisar does not compress waveform packets (write .las)"));
    const laz::LaszipVlr v = laz::LaszipVlr::forPointFormat(pf_, recordLength_);
    laszip_ = v.serialize();
    return v;
  }
  std::uint64_t count() const { return count_; }

  // Checks and encodes points [start, start + n) of a chunk into `buffer` (record bytes);
  // updates counts and bounds. The arrays are checked when start is 0.
  void encodeChunk(const PointCloud& c, std::size_t start, std::size_t n,
                   std::vector<unsigned char>& buffer) {
    if (start == 0) validateArrays(c);
    if (!offsetSet_) {
      std::array<double, 3> offset{};
      const std::vector<double>* axes[3] = {&c.x, &c.y, &c.z};
      for (int a = 0; a < 3; ++a) {
        double lo = std::numeric_limits<double>::infinity();
        for (double v : *axes[a])
          if (std::isfinite(v)) lo = std::min(lo, v);
        offset[a] = std::isfinite(lo) ? std::floor(lo) : 0.0;
      }
      setOffset(offset);
    }
    validateExtraValues(c, start, n);
    buffer.assign(n * std::size_t(recordLength_), 0);
    encode(c, start, n, buffer.data());
    if (!c.returnNumber.empty()) {
      for (std::size_t i = start; i < start + n; ++i)
        if (const std::uint8_t r = c.returnNumber[i]; r >= 1 && r <= 15) ++byReturn_[r - 1];
    } else {
      byReturn_[0] += n;  // written as single returns
    }
    count_ += n;
  }

  std::string headerAndVlrs() const {
    std::string vlrs;
    std::uint32_t vlrCount = 0;
    if (!crsWkt_.empty()) {
      std::string wkt = crsWkt_;
      wkt.push_back('\0');  // the spec asks for a null-terminated string
      if (wkt.size() > 65535) fail("CRS WKT longer than one VLR can hold");
      vlrs += vlr("LASF_Projection", las::kRecordWkt, "OGC WKT coordinate system", wkt);
      ++vlrCount;
    }
    if (!extra_.empty()) {
      vlrs += vlr("LASF_Spec", las::kRecordExtraBytes, "extra bytes", extraBytesPayload());
      ++vlrCount;
    }
    if (!laszip_.empty()) {
      vlrs += vlr(laz::kLaszipUserId, laz::kLaszipRecordId, "lisar LAZ", laszip_);
      ++vlrCount;
    }
    const int headerSize = las::minimumHeaderSize(minor_);
    std::string out(headerSize, '\0');
    auto* h = reinterpret_cast<unsigned char*>(out.data());
    std::memcpy(h, "LASF", 4);
    std::uint16_t encoding = minor_ == 4 ? las::kGlobalEncodingWkt : 0;
    if (options_.adjustedGpsTime) encoding |= 1u;
    store<std::uint16_t>(h + las::hdr::kGlobalEncoding, encoding);
    h[las::hdr::kVersionMajor] = 1;
    h[las::hdr::kVersionMinor] = static_cast<unsigned char>(minor_);
    las::putFixedString(h + las::hdr::kSystemId, 32, options_.systemId);
    las::putFixedString(h + las::hdr::kGeneratingSoftware, 32, options_.generatingSoftware);
    std::uint16_t day = options_.creationDay, year = options_.creationYear;
    if (day == 0 && year == 0) {
      const std::time_t now = std::time(nullptr);
      std::tm utc{};
      gmtime_r(&now, &utc);
      day = static_cast<std::uint16_t>(utc.tm_yday + 1);
      year = static_cast<std::uint16_t>(utc.tm_year + 1900);
    }
    store<std::uint16_t>(h + las::hdr::kCreationDay, day);
    store<std::uint16_t>(h + las::hdr::kCreationYear, year);
    store<std::uint16_t>(h + las::hdr::kHeaderSize, static_cast<std::uint16_t>(headerSize));
    const std::uint64_t offsetToPoints = headerSize + vlrs.size();
    store<std::uint32_t>(h + las::hdr::kOffsetToPoints, static_cast<std::uint32_t>(offsetToPoints));
    store<std::uint32_t>(h + las::hdr::kNumberOfVlrs, vlrCount);
    // Bit 7 of the point format marks LASzip compression.
    h[las::hdr::kPointFormat] = static_cast<unsigned char>(pf_ | (laszip_.empty() ? 0 : 0x80));
    store<std::uint16_t>(h + las::hdr::kRecordLength, static_cast<std::uint16_t>(recordLength_));

    const std::uint64_t n = count_;
    // LAS 1.4 point formats 6-10 must leave the legacy counts at zero.
    const bool legacy = pf_ < 6 && n <= std::numeric_limits<std::uint32_t>::max();
    if (!legacy && minor_ < 4) fail(concat(n, " points do not fit a LAS 1.", minor_, " file"));
    if (legacy) {
      store<std::uint32_t>(h + las::hdr::kLegacyPointCount, static_cast<std::uint32_t>(n));
      for (int r = 0; r < 5; ++r)
        store<std::uint32_t>(h + las::hdr::kLegacyPointsByReturn + 4 * r,
                             static_cast<std::uint32_t>(byReturn_[r]));
    }
    for (int a = 0; a < 3; ++a) {
      const double lo = n ? double(qmin_[a]) * scale_[a] + offset_[a] : 0.0;
      const double hi = n ? double(qmax_[a]) * scale_[a] + offset_[a] : 0.0;
      store<double>(h + las::hdr::kScale + 8 * a, scale_[a]);
      store<double>(h + las::hdr::kOffset + 8 * a, offsetSet_ ? offset_[a] : 0.0);
      store<double>(h + las::hdr::kMaxX + 16 * a, hi);
      store<double>(h + las::hdr::kMinX + 16 * a, lo);
    }
    if (minor_ == 4) {
      store<std::uint64_t>(h + las::hdr::kPointCount, n);
      for (int r = 0; r < 15; ++r)
        store<std::uint64_t>(h + las::hdr::kPointsByReturn + 8 * r, byReturn_[r]);
    }
    return out + vlrs;
  }

 private:
  static constexpr const char* kAxis[3] = {"x", "y", "z"};
  static constexpr double kMin32 = std::numeric_limits<std::int32_t>::min();
  static constexpr double kMax32 = std::numeric_limits<std::int32_t>::max();

  void validateOptions(bool rgb) {
    minor_ = options_.versionMinor;
    if (minor_ < 0 || minor_ > 4)
      fail(concat("cannot write LAS 1.", minor_, ": lisar writes LAS 1.0-1.4"));
    pf_ = options_.pointFormat;
    if (pf_ < 0) pf_ = minor_ == 4 ? (rgb ? 7 : 6) : (rgb && minor_ >= 2 ? 3 : 1);
    if (pf_ > kMaxPointFormatForMinor[minor_])
      fail(concat("point format ", pf_, " cannot be written as LAS 1.", minor_,
                  " (at most point format ", kMaxPointFormatForMinor[minor_], ")"));
    for (int a = 0; a < 3; ++a)
      if (!std::isfinite(options_.scale[a]) || options_.scale[a] <= 0)
        fail(concat("LAS scale factor ", options_.scale[a], " must be positive and finite"));
    if (options_.generatingSoftware.size() > 32)
      fail("generating software name is longer than the 32 bytes LAS allows");
    if (options_.systemId.size() > 32) fail("system id is longer than the 32 bytes LAS allows");
    recordLength_ = las::kPointFormatSize[pf_];
  }

  void validateArrays(const PointCloud& c) const {
    const std::size_t n = c.size();
    auto check = [&](std::size_t size, const char* name) {
      if (size != 0 && size != n)
        fail(concat("attribute '", name, "' has ", size, " values for ", n, " points"));
    };
    if (c.y.size() != n || c.z.size() != n)
      fail(concat("x, y, z have ", n, ", ", c.y.size(), ", ", c.z.size(), " values"));
    check(c.intensity.size(), "intensity");
    check(c.returnNumber.size(), "returnNumber");
    check(c.numberOfReturns.size(), "numberOfReturns");
    check(c.classification.size(), "classification");
    check(c.gpsTime.size(), "gpsTime");
    check(c.scanAngleDeg.size(), "scanAngleDeg");
    check(c.userData.size(), "userData");
    check(c.pointSourceId.size(), "pointSourceId");
    check(c.red.size(), "red");
    check(c.green.size(), "green");
    check(c.blue.size(), "blue");
    if (c.extra.size() != extra_.size())
      fail(concat("a chunk has ", c.extra.size(), " extra dimensions, the file was opened with ",
                  extra_.size()));
    for (std::size_t d = 0; d < extra_.size(); ++d) {
      const auto& e = c.extra[d];
      if (e.name != extra_[d].name || e.lasType != extra_[d].lasType)
        fail(concat("extra dimension ", d, " of a chunk is '", e.name,
                    "', the file was opened with '", extra_[d].name, "'"));
      if (e.values.size() != n)
        fail(concat("extra dimension '", e.name, "' has ", e.values.size(), " values for ", n,
                    " points"));
    }
  }

  void validateExtra() {
    for (const auto& e : extra_) {
      if (e.name.empty() || e.name.size() > 32)
        fail(concat("extra dimension name '", e.name, "' must have 1-32 characters"));
      if (e.description.size() > 32)
        fail(concat("extra dimension '", e.name, "': description is longer than 32 bytes"));
      if (las::eb::typeSize(e.lasType) == 0)
        fail(concat("extra dimension '", e.name, "': LAS data type ", int(e.lasType),
                    " is not one of 1-10"));
      recordLength_ += las::eb::typeSize(e.lasType);
    }
    if (extra_.size() * las::kExtraBytesDescriptorSize > 65535)
      fail(concat(extra_.size(), " extra dimensions do not fit one extra-bytes VLR"));
    if (recordLength_ > 65535) fail("point record longer than 65535 bytes");
  }

  void validateExtraValues(const PointCloud& c, std::size_t start, std::size_t n) const {
    for (const auto& e : c.extra) {
      if (las::eb::isFloat(e.lasType)) continue;
      const auto [lo, hi] = integerRange(e.lasType);
      for (std::size_t i = start; i < start + n; ++i) {
        const double v = e.values[i];
        if (!(v >= lo && v <= hi))  // NaN fails too
          fail(concat("point ", count_ + (i - start), ": extra dimension '", e.name, "' = ", v,
                      " does not fit LAS data type ", int(e.lasType)));
      }
    }
  }

  static std::pair<double, double> integerRange(int type) {
    switch (type) {
      case 1: return {0, 255};
      case 2: return {-128, 127};
      case 3: return {0, 65535};
      case 4: return {-32768, 32767};
      case 5: return {0, 4294967295.0};
      case 6: return {-2147483648.0, 2147483647.0};
      case 7: return {0, 18446744073709549568.0};  // largest double below 2^64
      default: return {-9223372036854775808.0, 9223372036854774784.0};
    }
  }

  static std::string vlr(const char* userId, std::uint16_t recordId, const char* description,
                         const std::string& payload) {
    std::string out(las::kVlrHeaderSize, '\0');
    auto* p = reinterpret_cast<unsigned char*>(out.data());
    las::putFixedString(p + 2, 16, userId);
    store<std::uint16_t>(p + 18, recordId);
    store<std::uint16_t>(p + 20, static_cast<std::uint16_t>(payload.size()));
    las::putFixedString(p + 22, 32, description);
    return out + payload;
  }

  std::string extraBytesPayload() const {
    std::string out(extra_.size() * las::kExtraBytesDescriptorSize, '\0');
    for (std::size_t d = 0; d < extra_.size(); ++d) {
      const auto& e = extra_[d];
      auto* p = reinterpret_cast<unsigned char*>(out.data()) + d * las::kExtraBytesDescriptorSize;
      p[las::eb::kDataType] = e.lasType;
      std::uint8_t opts = 0;
      if (e.noData) {
        opts |= las::eb::kOptNoData;
        unsigned char* nd = p + las::eb::kNoData;
        if (las::eb::isFloat(e.lasType))
          store<double>(nd, *e.noData);
        else if (las::eb::isSigned(e.lasType))
          store<std::int64_t>(nd, static_cast<std::int64_t>(*e.noData));
        else
          store<std::uint64_t>(nd, static_cast<std::uint64_t>(*e.noData));
      }
      p[las::eb::kOptions] = opts;
      las::putFixedString(p + las::eb::kName, 32, e.name);
      las::putFixedString(p + las::eb::kDescription, 32, e.description);
    }
    return out;
  }

  template <class V>
  static auto at(const std::vector<V>& v, std::size_t i, V fallback) {
    return v.empty() ? fallback : v[i];
  }

  void encode(const PointCloud& c, std::size_t start, std::size_t count, unsigned char* buf) {
    const bool extended = las::isExtended(pf_);
    const int maxReturn = extended ? 15 : 7;
    const int base = las::kPointFormatSize[pf_];
    const std::vector<double>* axes[3] = {&c.x, &c.y, &c.z};
    for (std::size_t k = 0; k < count; ++k) {
      const std::size_t i = start + k;
      const std::uint64_t index = count_ + k;
      unsigned char* p = buf + k * recordLength_;
      for (int a = 0; a < 3; ++a) {
        const double v = (*axes[a])[i];
        if (!std::isfinite(v)) fail(concat("point ", index, ": ", kAxis[a], " is ", v));
        const double q = std::nearbyint((v - offset_[a]) / scale_[a]);
        if (!(q >= kMin32 && q <= kMax32))
          fail(concat("point ", index, ": ", kAxis[a], " = ", v, " does not fit a 32-bit LAS ",
                      "integer at scale ", scale_[a], " and offset ", offset_[a]));
        const auto qi = static_cast<std::int32_t>(q);
        store<std::int32_t>(p + 4 * a, qi);
        qmin_[a] = std::min<std::int64_t>(qmin_[a], qi);
        qmax_[a] = std::max<std::int64_t>(qmax_[a], qi);
      }
      store<std::uint16_t>(p + 12, at(c.intensity, i, std::uint16_t{0}));
      const int rn = at(c.returnNumber, i, std::uint8_t{1});
      const int nr = at(c.numberOfReturns, i, std::uint8_t{1});
      if (rn > maxReturn || nr > maxReturn)
        fail(concat("point ", index, ": return number ", rn, " / number of returns ", nr,
                    " does not fit point format ", pf_, " (at most ", maxReturn, ")"));
      const int cls = at(c.classification, i, std::uint8_t{0});
      const double scanDeg = at(c.scanAngleDeg, i, 0.0f);
      if (!std::isfinite(scanDeg)) fail(concat("point ", index, ": scan angle is ", scanDeg));
      if (extended) {
        p[14] = static_cast<unsigned char>(rn | (nr << 4));
        p[16] = static_cast<unsigned char>(cls);
        p[17] = at(c.userData, i, std::uint8_t{0});
        const double steps = std::nearbyint(scanDeg / las::kExtendedScanAngleStep);
        if (steps < -32768 || steps > 32767)
          fail(concat("point ", index, ": scan angle ", scanDeg, " degrees does not fit LAS 1.4"));
        store<std::int16_t>(p + 18, static_cast<std::int16_t>(steps));
        store<std::uint16_t>(p + 20, at(c.pointSourceId, i, std::uint16_t{0}));
        store<double>(p + 22, at(c.gpsTime, i, 0.0));
      } else {
        if (cls > 31)
          fail(concat("point ", index, ": classification ", cls, " does not fit point format ", pf_,
                      " (at most 31)"));
        p[14] = static_cast<unsigned char>(rn | (nr << 3));
        p[15] = static_cast<unsigned char>(cls);
        const double rank = std::nearbyint(scanDeg);
        if (rank < -128 || rank > 127)
          fail(concat("point ", index, ": scan angle ", scanDeg, " degrees does not fit point format ",
                      pf_));
        p[16] = static_cast<unsigned char>(static_cast<std::int8_t>(rank));
        p[17] = at(c.userData, i, std::uint8_t{0});
        store<std::uint16_t>(p + 18, at(c.pointSourceId, i, std::uint16_t{0}));
        if (las::hasGpsTime(pf_)) store<double>(p + 20, at(c.gpsTime, i, 0.0));
      }
      if (las::hasRgb(pf_)) {
        const int o = las::rgbOffset(pf_);
        store<std::uint16_t>(p + o, at(c.red, i, std::uint16_t{0}));
        store<std::uint16_t>(p + o + 2, at(c.green, i, std::uint16_t{0}));
        store<std::uint16_t>(p + o + 4, at(c.blue, i, std::uint16_t{0}));
      }
      // NIR (formats 8, 10) and waveform packets stay zero: PointCloud holds neither.
      int offset = base;
      for (const auto& e : c.extra) {
        encodeExtra(p + offset, e.lasType, e.values[i]);
        offset += las::eb::typeSize(e.lasType);
      }
    }
  }

  static void encodeExtra(unsigned char* p, int type, double v) {
    switch (type) {
      case 1: store<std::uint8_t>(p, static_cast<std::uint8_t>(std::nearbyint(v))); break;
      case 2: store<std::int8_t>(p, static_cast<std::int8_t>(std::nearbyint(v))); break;
      case 3: store<std::uint16_t>(p, static_cast<std::uint16_t>(std::nearbyint(v))); break;
      case 4: store<std::int16_t>(p, static_cast<std::int16_t>(std::nearbyint(v))); break;
      case 5: store<std::uint32_t>(p, static_cast<std::uint32_t>(std::nearbyint(v))); break;
      case 6: store<std::int32_t>(p, static_cast<std::int32_t>(std::nearbyint(v))); break;
      case 7: store<std::uint64_t>(p, static_cast<std::uint64_t>(std::nearbyint(v))); break;
      case 8: store<std::int64_t>(p, static_cast<std::int64_t>(std::nearbyint(v))); break;
      case 9: store<float>(p, static_cast<float>(v)); break;
      default: store<double>(p, v); break;
    }
  }

  std::filesystem::path path_;
  LasWriteOptions options_;
  std::string crsWkt_;
  std::string laszip_;                 // LASzip VLR payload when writing LAZ
  std::vector<ExtraDimension> extra_;  // layout only (no values)
  int minor_ = 4, pf_ = 6, recordLength_ = 0;
  double scale_[3]{}, offset_[3]{};
  bool offsetSet_ = false;
  std::uint64_t count_ = 0;
  std::array<std::uint64_t, 15> byReturn_{};
  std::array<std::int64_t, 3> qmin_{}, qmax_{};
};

}  // namespace

struct LasStreamWriter::Impl {
  Impl(const std::filesystem::path& path, const PointCloud& layout,
       const LasWriteOptions& options)
      : encoder(path, layout, options), out(path) {}
  LasEncoder encoder;
  AtomicOutput out;
  std::FILE* file = nullptr;
  std::size_t headSize = 0;
  std::vector<unsigned char> buffer;

  // LAZ: records gather into chunks that are compressed on worker threads, written in order.
  bool laz = false;
  laz::LaszipVlr laszip;
  int threads = 1;
  std::vector<std::uint8_t> chunk;  // records of the chunk being filled
  std::size_t chunkPoints = 0;
  std::deque<std::future<std::vector<std::uint8_t>>> compressing;
  std::vector<laz::ChunkEntry> chunks;
  std::uint64_t written = 0;  // bytes after the chunk table offset
  std::size_t chunksWritten = 0;

  void put(const void* data, std::size_t bytes) {
    if (bytes && std::fwrite(data, 1, bytes, file) != bytes)
      encoder.fail("write failed (disk full?)");
  }

  void writeOldest() {
    std::vector<std::uint8_t> bytes = compressing.front().get();
    compressing.pop_front();
    put(bytes.data(), bytes.size());
    written += bytes.size();
    chunks[chunksWritten++].bytes = bytes.size();
  }

  void flushChunk() {
    if (chunkPoints == 0) return;
    chunks.push_back({chunkPoints, 0});
    const int recordLength = encoder.recordLength();
    auto task = [records = std::move(chunk), n = chunkPoints, v = laszip, recordLength] {
      std::vector<std::uint8_t> out;
      laz::ChunkCodec codec(v, recordLength);
      codec.encode(records.data(), n, out);
      return out;
    };
    chunk.clear();
    chunkPoints = 0;
    compressing.push_back(std::async(threads > 1 ? std::launch::async : std::launch::deferred,
                                     std::move(task)));
    while (compressing.size() > std::size_t(threads > 1 ? 2 * threads : 0)) writeOldest();
  }

  void addRecords(const std::vector<unsigned char>& records) {
    const std::size_t rl = std::size_t(encoder.recordLength());
    std::size_t at = 0;
    const std::size_t n = records.size() / rl;
    while (at < n) {
      const std::size_t take = std::min<std::size_t>(n - at, laszip.chunkSize - chunkPoints);
      chunk.insert(chunk.end(), records.begin() + std::ptrdiff_t(at * rl),
                   records.begin() + std::ptrdiff_t((at + take) * rl));
      chunkPoints += take;
      at += take;
      if (chunkPoints == laszip.chunkSize) flushChunk();
    }
  }
};

namespace {
bool hasLazExtension(const std::filesystem::path& path) {
  std::string ext = path.extension().string();
  for (char& c : ext) c = char(std::tolower(static_cast<unsigned char>(c)));
  return ext == ".laz";
}
}  // namespace

LasStreamWriter::LasStreamWriter(const std::filesystem::path& path, const PointCloud& layout,
                                 const LasWriteOptions& options)
    : impl_(std::make_unique<Impl>(path, layout, options)) {
  Impl& m = *impl_;
  if (hasLazExtension(path)) {
    m.laz = true;
    m.laszip = m.encoder.enableLaz();
    m.threads = options.threads > 0 ? options.threads
                                    : int(std::max(1u, std::thread::hardware_concurrency()));
  }
  m.file = std::fopen(m.out.tempPath().c_str(), "wb");
  if (!m.file) m.encoder.fail(concat("cannot create ", m.out.tempPath().string()));
  const std::string head = m.encoder.headerAndVlrs();  // placeholder, rewritten by finish()
  m.headSize = head.size();
  m.put(head.data(), head.size());
  if (m.laz) {
    const std::int64_t placeholder = -1;  // offset of the chunk table, written by finish()
    m.put(&placeholder, 8);
  }
}

LasStreamWriter::~LasStreamWriter() {
  if (!impl_) return;
  for (auto& f : impl_->compressing)  // finish running compressions before the buffers go
    if (f.valid()) f.wait();
  if (impl_->file) std::fclose(impl_->file);  // the AtomicOutput removes the temp file
}

void LasStreamWriter::append(const PointCloud& chunk) {
  Impl& m = *impl_;
  if (!m.file) m.encoder.fail("append after finish");
  // Encoded in blocks so the record buffer stays small whatever the chunk size.
  std::size_t start = 0;
  do {
    const std::size_t n = std::min(kBlockPoints, chunk.size() - start);
    m.encoder.encodeChunk(chunk, start, n, m.buffer);
    if (m.laz)
      m.addRecords(m.buffer);
    else
      m.put(m.buffer.data(), m.buffer.size());
    start += n;
  } while (start < chunk.size());
}

void LasStreamWriter::finish() {
  Impl& m = *impl_;
  if (!m.file) m.encoder.fail("finish called twice");
  if (m.laz) {
    m.flushChunk();
    while (!m.compressing.empty()) m.writeOldest();
    // The chunk table follows the last chunk; its offset goes into the 8 bytes before chunk 0.
    const std::int64_t tableOffset = std::int64_t(m.headSize + 8 + m.written);
    const std::vector<std::uint8_t> table = laz::encodeChunkTable(m.chunks, false);
    m.put(table.data(), table.size());
    if (std::fseek(m.file, long(m.headSize), SEEK_SET) != 0) m.encoder.fail("seek failed");
    m.put(&tableOffset, 8);
  }
  const std::string head = m.encoder.headerAndVlrs();
  LISAR_CHECK(head.size() == m.headSize);
  if (std::fseek(m.file, 0, SEEK_SET) != 0) m.encoder.fail("seek failed");
  m.put(head.data(), head.size());
  std::FILE* f = m.file;
  m.file = nullptr;
  if (std::fflush(f) != 0 || std::ferror(f)) {
    std::fclose(f);
    m.encoder.fail("write failed (disk full?)");
  }
  if (std::fclose(f) != 0) m.encoder.fail("write failed on close (disk full?)");
  m.out.commit();
}

std::uint64_t LasStreamWriter::pointCount() const { return impl_->encoder.count(); }

void writeLas(const std::filesystem::path& path, const PointCloud& cloud,
              const LasWriteOptions& options) {
  LasWriteOptions o = options;
  {
    // The offset (and the NaN / range errors) from the whole cloud before anything is created.
    LasEncoder probe(path, cloud, options);
    probe.offsetFromCloud(cloud);
    std::array<double, 3> offset{};
    for (int a = 0; a < 3; ++a) offset[a] = probe.offset(a);
    o.offset = offset;
  }
  LasStreamWriter writer(path, cloud, o);
  writer.append(cloud);
  writer.finish();
}

}  // namespace lisar
