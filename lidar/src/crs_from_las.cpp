// CRS of a LAS file from its OGC WKT VLR or its GeoTIFF GeoKeys (order documented in io.hpp).
#include <optional>

#include "las_format.hpp"
#include "lisar/core/error.hpp"

namespace lisar::las {
namespace {

constexpr std::uint16_t kGTModelType = 1024, kGeographicType = 2048, kProjectedCSType = 3072,
                        kVerticalCSType = 4096;
constexpr int kUserDefined = 32767;
constexpr int kModelGeographic = 2;

struct GeoKeys {
  std::optional<int> modelType, geographic, projected, vertical;
};

GeoKeys parseGeoKeys(const std::filesystem::path& path, const Vlr& vlr) {
  const auto* p = reinterpret_cast<const unsigned char*>(vlr.data.data());
  const std::size_t words = vlr.data.size() / 2;
  if (words < 4)
    throw Error(concat(path.string(), ": GeoKeyDirectory VLR at byte offset ", vlr.fileOffset,
                       " has ", vlr.data.size(), " bytes, less than its 8-byte header"));
  const std::size_t keys = load<std::uint16_t>(p + 6);
  if (4 + 4 * keys > words)
    throw Error(concat(path.string(), ": GeoKeyDirectory VLR at byte offset ", vlr.fileOffset,
                       " declares ", keys, " keys but holds only ", (words - 4) / 4));
  GeoKeys out;
  for (std::size_t k = 0; k < keys; ++k) {
    const unsigned char* e = p + 8 + 8 * k;
    const std::uint16_t id = load<std::uint16_t>(e);
    const std::uint16_t location = load<std::uint16_t>(e + 2);
    const int value = load<std::uint16_t>(e + 6);
    if (location != 0) continue;  // the keys lisar uses are all short values held inline
    switch (id) {
      case kGTModelType: out.modelType = value; break;
      case kGeographicType: out.geographic = value; break;
      case kProjectedCSType: out.projected = value; break;
      case kVerticalCSType: out.vertical = value; break;
      default: break;
    }
  }
  return out;
}

bool isEpsgCode(const std::optional<int>& code) {
  return code && *code > 0 && *code < kUserDefined;
}

Crs crsFromWkt(const std::filesystem::path& path, const Vlr& vlr) {
  std::string wkt = vlr.data;
  while (!wkt.empty() && (wkt.back() == '\0' || wkt.back() == ' ')) wkt.pop_back();
  try {
    return Crs::fromWkt(wkt);
  } catch (const Error& e) {
    throw Error(concat(path.string(), ": OGC WKT VLR at byte offset ", vlr.fileOffset, ": ",
                       e.what()));
  }
}

// EPSG code, with the vertical CRS when the GeoKeys name one (as EPSG:h+v).
Crs crsFromEpsg(const std::filesystem::path& path, int code, const std::optional<int>& vertical) {
  if (isEpsgCode(vertical)) {
    try {
      return Crs::fromUserString(concat("EPSG:", code, "+", *vertical));
    } catch (const Error&) {
      // An unusable vertical code is not worth failing for: keep the horizontal CRS.
    }
  }
  try {
    return Crs::fromEpsg(code);
  } catch (const Error& e) {
    throw Error(concat(path.string(), ": GeoKeys: ", e.what()));
  }
}

}  // namespace

Crs crsFromLasRecords(const std::filesystem::path& path, const std::vector<Vlr>& records,
                      int versionMinor, const ReadOptions& options, std::string* source) {
  auto said = [&](const char* where) {
    if (source) *source = where;
  };
  if (options.forceCrs && options.crsOverride) {
    said("--crs");
    return *options.crsOverride;
  }
  const Vlr* wkt = nullptr;
  const Vlr* geoKeys = nullptr;
  for (const auto& r : records) {
    // liblas wrote the WKT under its own user id; LASF_Projection wins when both exist.
    if (r.recordId == kRecordWkt && (r.userId == "LASF_Projection" || r.userId == "liblas") &&
        (!wkt || (wkt->userId != "LASF_Projection" && r.userId == "LASF_Projection")))
      wkt = &r;
    if (r.recordId == kRecordGeoKeys && r.userId == "LASF_Projection" && !geoKeys) geoKeys = &r;
  }
  if (wkt && versionMinor >= 4) {
    said("OGC WKT VLR");
    return crsFromWkt(path, *wkt);
  }
  if (geoKeys) {
    const GeoKeys keys = parseGeoKeys(path, *geoKeys);
    const bool geographicModel = keys.modelType && *keys.modelType == kModelGeographic;
    if (!geographicModel && isEpsgCode(keys.projected)) {
      said("GeoKeys");
      return crsFromEpsg(path, *keys.projected, keys.vertical);
    }
    if (geographicModel && isEpsgCode(keys.geographic)) {
      said("GeoKeys");
      return crsFromEpsg(path, *keys.geographic, keys.vertical);
    }
    // User-defined (or missing) code: the WKT, when the file has one, says what it is.
  }
  if (wkt) {
    said("OGC WKT VLR");
    return crsFromWkt(path, *wkt);
  }
  if (options.crsOverride) {
    said("--crs");
    return *options.crsOverride;
  }
  said("none");
  return Crs();
}

}  // namespace lisar::las
