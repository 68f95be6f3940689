// LAS writer: LAS 1.4 point format 6/7 by default (OGC WKT CRS VLR, extra-bytes VLR), any
// version 1.0-1.4 and point format 0-10 on request. Written through AtomicOutput so a failure
// never leaves a half-written file under the target name.
#include <cmath>
#include <cstdio>
#include <ctime>
#include <limits>
#include <memory>

#include "las_format.hpp"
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

class LasWriter {
 public:
  LasWriter(const std::filesystem::path& path, const PointCloud& cloud,
            const LasWriteOptions& options)
      : path_(path), cloud_(cloud), options_(options) {}

  void write() {
    validateOptions();
    validateArrays();
    computeQuantisation();
    validateExtra();
    AtomicOutput out(path_);
    std::unique_ptr<std::FILE, FileCloser> file(std::fopen(out.tempPath().c_str(), "wb"));
    if (!file) fail(concat("cannot create ", out.tempPath().string()));
    const std::string head = headerAndVlrs();
    put(file.get(), head.data(), head.size());
    writePoints(file.get());
    std::FILE* raw = file.release();
    if (std::fflush(raw) != 0 || std::ferror(raw)) {
      std::fclose(raw);
      fail("write failed (disk full?)");
    }
    if (std::fclose(raw) != 0) fail("write failed on close (disk full?)");
    out.commit();
  }

 private:
  [[noreturn]] void fail(const std::string& what) const {
    throw Error(concat(path_.string(), ": ", what));
  }
  void put(std::FILE* f, const void* data, std::size_t bytes) const {
    if (bytes && std::fwrite(data, 1, bytes, f) != bytes) fail("write failed (disk full?)");
  }

  void validateOptions() {
    minor_ = options_.versionMinor;
    if (minor_ < 0 || minor_ > 4)
      fail(concat("cannot write LAS 1.", minor_, ": lisar writes LAS 1.0-1.4"));
    const bool rgb = !cloud_.red.empty() || !cloud_.green.empty() || !cloud_.blue.empty();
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
    recordLength_ = las::kPointFormatSize[pf_];
  }

  void validateArrays() const {
    const std::size_t n = cloud_.size();
    auto check = [&](std::size_t size, const char* name) {
      if (size != 0 && size != n)
        fail(concat("attribute '", name, "' has ", size, " values for ", n, " points"));
    };
    if (cloud_.y.size() != n || cloud_.z.size() != n)
      fail(concat("x, y, z have ", n, ", ", cloud_.y.size(), ", ", cloud_.z.size(), " values"));
    check(cloud_.intensity.size(), "intensity");
    check(cloud_.returnNumber.size(), "returnNumber");
    check(cloud_.numberOfReturns.size(), "numberOfReturns");
    check(cloud_.classification.size(), "classification");
    check(cloud_.gpsTime.size(), "gpsTime");
    check(cloud_.scanAngleDeg.size(), "scanAngleDeg");
    check(cloud_.userData.size(), "userData");
    check(cloud_.pointSourceId.size(), "pointSourceId");
    check(cloud_.red.size(), "red");
    check(cloud_.green.size(), "green");
    check(cloud_.blue.size(), "blue");
    for (const auto& e : cloud_.extra)
      if (e.values.size() != n)
        fail(concat("extra dimension '", e.name, "' has ", e.values.size(), " values for ", n,
                    " points"));
  }

  // Offsets, bounds (of the quantised values, so the header matches the records exactly) and
  // the int32 range check.
  void computeQuantisation() {
    const std::vector<double>* axes[3] = {&cloud_.x, &cloud_.y, &cloud_.z};
    static const char* const names[3] = {"x", "y", "z"};
    const std::size_t n = cloud_.size();
    for (int a = 0; a < 3; ++a) {
      const auto& v = *axes[a];
      double lo = std::numeric_limits<double>::infinity(), hi = -lo;
      for (std::size_t i = 0; i < n; ++i) {
        if (!std::isfinite(v[i])) fail(concat("point ", i, ": ", names[a], " is ", v[i]));
        lo = std::min(lo, v[i]);
        hi = std::max(hi, v[i]);
      }
      scale_[a] = options_.scale[a];
      if (options_.offset) {
        offset_[a] = (*options_.offset)[a];
        if (!std::isfinite(offset_[a])) fail(concat(names[a], " offset is not finite"));
      } else {
        offset_[a] = n ? std::floor(lo) : 0.0;
      }
      if (n == 0) continue;
      const double qlo = std::nearbyint((lo - offset_[a]) / scale_[a]);
      const double qhi = std::nearbyint((hi - offset_[a]) / scale_[a]);
      constexpr double kMin = std::numeric_limits<std::int32_t>::min();
      constexpr double kMax = std::numeric_limits<std::int32_t>::max();
      if (qlo < kMin || qhi > kMax) {
        const double bad = qlo < kMin ? lo : hi;
        std::size_t index = 0;
        while (index < n && v[index] != bad) ++index;
        fail(concat("point ", index, ": ", names[a], " = ", bad, " does not fit a 32-bit LAS ",
                    "integer at scale ", scale_[a], " and offset ", offset_[a]));
      }
      min_[a] = qlo * scale_[a] + offset_[a];
      max_[a] = qhi * scale_[a] + offset_[a];
    }
  }

  void validateExtra() {
    for (const auto& e : cloud_.extra) {
      if (e.name.empty() || e.name.size() > 32)
        fail(concat("extra dimension name '", e.name, "' must have 1-32 characters"));
      if (e.description.size() > 32)
        fail(concat("extra dimension '", e.name, "': description is longer than 32 bytes"));
      if (las::eb::typeSize(e.lasType) == 0)
        fail(concat("extra dimension '", e.name, "': LAS data type ", int(e.lasType),
                    " is not one of 1-10"));
      if (!las::eb::isFloat(e.lasType)) {
        const auto [lo, hi] = integerRange(e.lasType);
        for (std::size_t i = 0; i < e.values.size(); ++i) {
          const double v = e.values[i];
          if (!(v >= lo && v <= hi))  // NaN fails too
            fail(concat("point ", i, ": extra dimension '", e.name, "' = ", v,
                        " does not fit LAS data type ", int(e.lasType)));
        }
      }
      recordLength_ += las::eb::typeSize(e.lasType);
    }
    if (cloud_.extra.size() * las::kExtraBytesDescriptorSize > 65535)
      fail(concat(cloud_.extra.size(), " extra dimensions do not fit one extra-bytes VLR"));
    if (recordLength_ > 65535) fail("point record longer than 65535 bytes");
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
    std::string out(cloud_.extra.size() * las::kExtraBytesDescriptorSize, '\0');
    for (std::size_t d = 0; d < cloud_.extra.size(); ++d) {
      const auto& e = cloud_.extra[d];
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

  std::string headerAndVlrs() {
    std::string vlrs;
    std::uint32_t vlrCount = 0;
    if (!cloud_.crs.empty()) {
      std::string wkt = cloud_.crs.wkt();
      wkt.push_back('\0');  // the spec asks for a null-terminated string
      if (wkt.size() > 65535) fail("CRS WKT longer than one VLR can hold");
      vlrs += vlr("LASF_Projection", las::kRecordWkt, "OGC WKT coordinate system", wkt);
      ++vlrCount;
    }
    if (!cloud_.extra.empty()) {
      vlrs += vlr("LASF_Spec", las::kRecordExtraBytes, "extra bytes", extraBytesPayload());
      ++vlrCount;
    }
    const int headerSize = las::minimumHeaderSize(minor_);
    std::string out(headerSize, '\0');
    auto* h = reinterpret_cast<unsigned char*>(out.data());
    std::memcpy(h, "LASF", 4);
    store<std::uint16_t>(h + las::hdr::kGlobalEncoding, minor_ == 4 ? las::kGlobalEncodingWkt : 0);
    h[las::hdr::kVersionMajor] = 1;
    h[las::hdr::kVersionMinor] = static_cast<unsigned char>(minor_);
    las::putFixedString(h + las::hdr::kSystemId, 32, "lisar");
    las::putFixedString(h + las::hdr::kGeneratingSoftware, 32, options_.generatingSoftware);
    const std::time_t now = std::time(nullptr);
    std::tm utc{};
    gmtime_r(&now, &utc);
    store<std::uint16_t>(h + las::hdr::kCreationDay, static_cast<std::uint16_t>(utc.tm_yday + 1));
    store<std::uint16_t>(h + las::hdr::kCreationYear,
                         static_cast<std::uint16_t>(utc.tm_year + 1900));
    store<std::uint16_t>(h + las::hdr::kHeaderSize, static_cast<std::uint16_t>(headerSize));
    const std::uint64_t offsetToPoints = headerSize + vlrs.size();
    store<std::uint32_t>(h + las::hdr::kOffsetToPoints, static_cast<std::uint32_t>(offsetToPoints));
    store<std::uint32_t>(h + las::hdr::kNumberOfVlrs, vlrCount);
    h[las::hdr::kPointFormat] = static_cast<unsigned char>(pf_);
    store<std::uint16_t>(h + las::hdr::kRecordLength, static_cast<std::uint16_t>(recordLength_));

    const std::uint64_t n = cloud_.size();
    std::array<std::uint64_t, 15> byReturn{};
    if (!cloud_.returnNumber.empty()) {
      for (std::uint8_t r : cloud_.returnNumber)
        if (r >= 1 && r <= 15) ++byReturn[r - 1];
    } else {
      byReturn[0] = n;  // written as single returns
    }
    // LAS 1.4 point formats 6-10 must leave the legacy counts at zero.
    const bool legacy = pf_ < 6 && n <= std::numeric_limits<std::uint32_t>::max();
    if (!legacy && minor_ < 4) fail(concat(n, " points do not fit a LAS 1.", minor_, " file"));
    if (legacy) {
      store<std::uint32_t>(h + las::hdr::kLegacyPointCount, static_cast<std::uint32_t>(n));
      for (int r = 0; r < 5; ++r)
        store<std::uint32_t>(h + las::hdr::kLegacyPointsByReturn + 4 * r,
                             static_cast<std::uint32_t>(byReturn[r]));
    }
    for (int a = 0; a < 3; ++a) {
      store<double>(h + las::hdr::kScale + 8 * a, scale_[a]);
      store<double>(h + las::hdr::kOffset + 8 * a, offset_[a]);
      store<double>(h + las::hdr::kMaxX + 16 * a, max_[a]);
      store<double>(h + las::hdr::kMinX + 16 * a, min_[a]);
    }
    if (minor_ == 4) {
      store<std::uint64_t>(h + las::hdr::kPointCount, n);
      for (int r = 0; r < 15; ++r)
        store<std::uint64_t>(h + las::hdr::kPointsByReturn + 8 * r, byReturn[r]);
    }
    return out + vlrs;
  }

  void writePoints(std::FILE* f) const {
    const std::size_t n = cloud_.size();
    std::vector<unsigned char> buffer;
    for (std::size_t start = 0; start < n; start += kBlockPoints) {
      const std::size_t count = std::min(kBlockPoints, n - start);
      buffer.assign(count * recordLength_, 0);
      encode(buffer.data(), start, count);
      put(f, buffer.data(), buffer.size());
    }
  }

  template <class V>
  static auto at(const std::vector<V>& v, std::size_t i, V fallback) {
    return v.empty() ? fallback : v[i];
  }

  void encode(unsigned char* buf, std::size_t start, std::size_t count) const {
    const auto& c = cloud_;
    const bool extended = las::isExtended(pf_);
    const int maxReturn = extended ? 15 : 7;
    const int base = las::kPointFormatSize[pf_];
    for (std::size_t k = 0; k < count; ++k) {
      const std::size_t i = start + k;
      unsigned char* p = buf + k * recordLength_;
      store<std::int32_t>(p, quantise(c.x[i], 0));
      store<std::int32_t>(p + 4, quantise(c.y[i], 1));
      store<std::int32_t>(p + 8, quantise(c.z[i], 2));
      store<std::uint16_t>(p + 12, at(c.intensity, i, std::uint16_t{0}));
      const int rn = at(c.returnNumber, i, std::uint8_t{1});
      const int nr = at(c.numberOfReturns, i, std::uint8_t{1});
      if (rn > maxReturn || nr > maxReturn)
        fail(concat("point ", i, ": return number ", rn, " / number of returns ", nr,
                    " does not fit point format ", pf_, " (at most ", maxReturn, ")"));
      const int cls = at(c.classification, i, std::uint8_t{0});
      const double scanDeg = at(c.scanAngleDeg, i, 0.0f);
      if (!std::isfinite(scanDeg)) fail(concat("point ", i, ": scan angle is ", scanDeg));
      if (extended) {
        p[14] = static_cast<unsigned char>(rn | (nr << 4));
        p[16] = static_cast<unsigned char>(cls);
        p[17] = at(c.userData, i, std::uint8_t{0});
        const double steps = std::nearbyint(scanDeg / las::kExtendedScanAngleStep);
        if (steps < -32768 || steps > 32767)
          fail(concat("point ", i, ": scan angle ", scanDeg, " degrees does not fit LAS 1.4"));
        store<std::int16_t>(p + 18, static_cast<std::int16_t>(steps));
        store<std::uint16_t>(p + 20, at(c.pointSourceId, i, std::uint16_t{0}));
        store<double>(p + 22, at(c.gpsTime, i, 0.0));
      } else {
        if (cls > 31)
          fail(concat("point ", i, ": classification ", cls, " does not fit point format ", pf_,
                      " (at most 31)"));
        p[14] = static_cast<unsigned char>(rn | (nr << 3));
        p[15] = static_cast<unsigned char>(cls);
        const double rank = std::nearbyint(scanDeg);
        if (rank < -128 || rank > 127)
          fail(concat("point ", i, ": scan angle ", scanDeg, " degrees does not fit point format ",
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

  std::int32_t quantise(double v, int axis) const {
    return static_cast<std::int32_t>(std::nearbyint((v - offset_[axis]) / scale_[axis]));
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
  const PointCloud& cloud_;
  const LasWriteOptions& options_;
  int minor_ = 4, pf_ = 6, recordLength_ = 0;
  double scale_[3]{}, offset_[3]{}, min_[3]{}, max_[3]{};
};

}  // namespace

void writeLas(const std::filesystem::path& path, const PointCloud& cloud,
              const LasWriteOptions& options) {
  LasWriter(path, cloud, options).write();
}

}  // namespace lisar
