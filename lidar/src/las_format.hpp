#pragma once
// Private: the byte layout of LAS 1.0-1.4 (ASPRS LAS specification 1.4 R15) shared by the reader
// and the writer. All multi-byte fields are little-endian; values are moved with memcpy so
// unaligned records are fine and the compiler turns each access into one load.
#include <algorithm>
#include <bit>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

#include "lisar/lidar/io.hpp"

namespace lisar::las {

static_assert(std::endian::native == std::endian::little,
              "the LAS codec assumes a little-endian host (as LAS files are)");

template <class T>
inline T load(const unsigned char* p) {
  T v;
  std::memcpy(&v, p, sizeof v);
  return v;
}
template <class T>
inline void store(unsigned char* p, T v) {
  std::memcpy(p, &v, sizeof v);
}

// Header sizes by minor version (1.0-1.2: 227, 1.3: 235, 1.4: 375).
inline constexpr int kHeaderSize12 = 227;
inline constexpr int kHeaderSize13 = 235;
inline constexpr int kHeaderSize14 = 375;
inline int minimumHeaderSize(int versionMinor) {
  return versionMinor >= 4 ? kHeaderSize14 : versionMinor == 3 ? kHeaderSize13 : kHeaderSize12;
}

inline constexpr int kVlrHeaderSize = 54;
inline constexpr int kEvlrHeaderSize = 60;
inline constexpr int kExtraBytesDescriptorSize = 192;
inline constexpr int kMaxPointFormat = 10;

// Bytes a record of each point format needs before any extra bytes.
inline constexpr int kPointFormatSize[kMaxPointFormat + 1] = {20, 28, 26, 34, 57, 63,
                                                              30, 36, 38, 59, 67};

// Byte offsets inside the public header block.
namespace hdr {
inline constexpr int kSignature = 0, kFileSourceId = 4, kGlobalEncoding = 6, kGuid = 8,
                     kVersionMajor = 24, kVersionMinor = 25, kSystemId = 26,
                     kGeneratingSoftware = 58, kCreationDay = 90, kCreationYear = 92,
                     kHeaderSize = 94, kOffsetToPoints = 96, kNumberOfVlrs = 100,
                     kPointFormat = 104, kRecordLength = 105, kLegacyPointCount = 107,
                     kLegacyPointsByReturn = 111, kScale = 131, kOffset = 155, kMaxX = 179,
                     kMinX = 187, kMaxY = 195, kMinY = 203, kMaxZ = 211, kMinZ = 219,
                     kWaveformStart = 227, kEvlrStart = 235, kNumberOfEvlrs = 243,
                     kPointCount = 247, kPointsByReturn = 255;
}  // namespace hdr

inline constexpr std::uint16_t kGlobalEncodingWkt = 1u << 4;  // CRS is WKT (required for PF 6+)

// Point formats 6-10 (LAS 1.4 "extended" records).
inline bool isExtended(int pointFormat) { return pointFormat >= 6; }
inline bool hasGpsTime(int pf) { return pf != 0 && pf != 2; }
inline bool hasRgb(int pf) { return pf == 2 || pf == 3 || pf == 5 || pf == 7 || pf == 8 || pf == 10; }
inline bool hasNir(int pf) { return pf == 8 || pf == 10; }
// Byte offset of the RGB triple inside a record.
inline int rgbOffset(int pf) {
  switch (pf) {
    case 2: return 20;
    case 3: case 5: return 28;
    default: return 30;  // 7, 8, 10
  }
}
// Scan angle of formats 6-10 is an int16 in steps of 0.006 degree.
inline constexpr double kExtendedScanAngleStep = 0.006;

// One variable-length record (VLR or EVLR), payload copied out of the file.
struct Vlr {
  std::string userId;
  std::uint16_t recordId = 0;
  std::string description;
  std::string data;
  std::uint64_t fileOffset = 0;  // byte offset of the record header
  bool extended = false;
};

// Fixed-size char field to string (stops at the first NUL).
inline std::string fixedString(const unsigned char* p, std::size_t n) {
  std::size_t len = 0;
  while (len < n && p[len] != 0) ++len;
  return std::string(reinterpret_cast<const char*>(p), len);
}
inline void putFixedString(unsigned char* p, std::size_t n, std::string_view s) {
  std::memset(p, 0, n);
  std::memcpy(p, s.data(), std::min(n, s.size()));
}

// Extra-bytes descriptor (LASF_Spec record 4), byte offsets inside its 192 bytes.
namespace eb {
inline constexpr int kDataType = 2, kOptions = 3, kName = 4, kNoData = 40, kMin = 64, kMax = 88,
                     kScale = 112, kOffset = 136, kDescription = 160;
inline constexpr std::uint8_t kOptNoData = 1, kOptMin = 2, kOptMax = 4, kOptScale = 8,
                              kOptOffset = 16;
// Size in bytes of one value of data_type 1-10 (0 for others).
inline int typeSize(int type) {
  static constexpr int sizes[11] = {0, 1, 1, 2, 2, 4, 4, 8, 8, 4, 8};
  return type >= 1 && type <= 10 ? sizes[type] : 0;
}
inline bool isSigned(int type) { return type == 2 || type == 4 || type == 6 || type == 8; }
inline bool isFloat(int type) { return type == 9 || type == 10; }
}  // namespace eb

// LASF_Projection record ids.
inline constexpr std::uint16_t kRecordWkt = 2112, kRecordGeoKeys = 34735,
                               kRecordGeoDoubles = 34736, kRecordGeoAscii = 34737;
inline constexpr std::uint16_t kRecordExtraBytes = 4;
// laszip's VLR marks a compressed file even when the point-format bit is missing.
inline constexpr std::uint16_t kRecordLaszip = 22204;

}  // namespace lisar::las

// ---- Internal entry points shared by io.cpp, the reader, the writer and `info`. ----
namespace lisar::las {

// The whole file in memory (arrays sized once; the count was checked against the file size).
PointCloud readLasFile(const std::filesystem::path& path, const ReadOptions& options,
                       LasHeaderInfo* header = nullptr);

// CRS of a LAS file from its VLRs/EVLRs (see io.hpp for the order of precedence); `source`
// receives where it came from ("OGC WKT VLR", "GeoKeys", "--crs", "none").
Crs crsFromLasRecords(const std::filesystem::path& path, const std::vector<Vlr>& records,
                      int versionMinor, const ReadOptions& options, std::string* source);

}  // namespace lisar::las
