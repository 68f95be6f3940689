// lisar info FILE [--json] [--crs EPSG:n] [--force-crs]: a summary of a point-cloud file, like
// `pdal info --summary` and lasinfo. LAS is streamed (bounded memory); PCD/PLY read through PCL.
//
// --json prints one JSON object with these stable keys:
//   file                  the path as given
//   format                "LAS", "LAZ", "PCD" or "PLY"
//   laz                   LAZ only: {"compressor" 1-3, "chunk_size" (points or "variable"),
//                         "chunk_count", "chunk_table" (false: chunks found by decoding)}
//   version               "1.x" (LAS only, else null)
//   point_format          LAS point data format 0-10 (LAS only, else null)
//   point_record_length   bytes per LAS record (LAS only, else null)
//   point_count           number of points (integer)
//   bounds                {"min": [x, y, z], "max": [x, y, z]} of the points, native CRS units
//                         (null for an empty cloud)
//   bounds_metres         the same in metres (x, y times horizontal_to_metre, z times
//                         vertical_to_metre); null when empty or the CRS is geographic
//   header_bounds         {"min", "max"} as the LAS header states them (LAS only, else null)
//   crs                   {"name", "epsg" (only when the CRS has an EPSG code),
//                          "horizontal_units", "vertical_units", "horizontal_to_metre",
//                          "vertical_to_metre", "source" ("OGC WKT VLR", "GeoKeys", "--crs",
//                          "none"), "wkt"}; without a CRS: name "none", units "unknown",
//                          factors 1, wkt ""
//   return_numbers        {"1": count, ...} histogram of return numbers ({} when absent)
//   number_of_returns     {"1": count, ...} histogram of numbers of returns
//   classes               {"2": count, ...} histogram of classifications
//   header_points_by_return  [n1, ..., n15] from the LAS header (LAS only, else null)
//   gps_time              {"min", "max"} or null when the points carry no GPS time
//   area_m2               x-y bounding-box area in m^2 (null when degenerate or geographic)
//   density_per_m2        point_count / area_m2 (null likewise)
//   extra_dimensions      names of the LAS extra-bytes (or other PCD/PLY) dimensions
//   points_outside_header_bounds  LAS points beyond the header bounds (+- half a scale step)
//   bad_return_numbers    points with return number 0 or above their number of returns
//   system_id, generating_software, creation_day, creation_year   (LAS only, else null)
// Every reading error exits 1 with "lisar: <path>: <problem>" on stderr.
#include <nlohmann/json.hpp>

#include <cstdio>
#include <iostream>
#include <memory>

#include "command_registry.hpp"
#include "lisar/core/error.hpp"
#include "lisar/lidar/cloud_summary.hpp"

namespace {

using nlohmann::json;

struct Opts {
  std::string in, crs;
  bool json = false, forceCrs = false;
};

json vec3(const std::optional<std::array<double, 3>>& v) {
  return v ? json::array({(*v)[0], (*v)[1], (*v)[2]}) : json(nullptr);
}
json histogram(const std::map<int, std::uint64_t>& h) {
  json out = json::object();
  for (const auto& [value, count] : h) out[std::to_string(value)] = count;
  return out;
}
json boundsJson(const std::optional<std::array<double, 3>>& lo,
                const std::optional<std::array<double, 3>>& hi) {
  if (!lo || !hi) return nullptr;
  return {{"min", vec3(lo)}, {"max", vec3(hi)}};
}

json toJson(const lisar::CloudSummary& s) {
  json j;
  j["file"] = s.path.string();
  j["format"] = s.format.substr(0, 3);
  const auto& h = s.lasHeader;
  j["version"] = h ? json(std::to_string(h->versionMajor) + "." + std::to_string(h->versionMinor))
                   : json(nullptr);
  j["point_format"] = h ? json(h->pointFormat) : json(nullptr);
  j["point_record_length"] = h ? json(h->pointRecordLength) : json(nullptr);
  if (h && h->compressor) {  // LAZ: how the points are compressed
    json c;
    c["compressor"] = h->compressor;
    c["chunk_size"] = h->lazChunkSize == 0xFFFFFFFFu ? json("variable") : json(h->lazChunkSize);
    c["chunk_count"] = h->lazChunkCount;
    c["chunk_table"] = h->lazChunkTable;
    j["laz"] = c;
  }
  j["point_count"] = s.pointCount;
  j["bounds"] = boundsJson(s.min, s.max);
  j["bounds_metres"] = boundsJson(s.minMetres, s.maxMetres);
  if (h) {
    j["header_bounds"] = {{"min", {h->min[0], h->min[1], h->min[2]}},
                          {"max", {h->max[0], h->max[1], h->max[2]}}};
    j["header_points_by_return"] = h->pointsByReturn;
    j["system_id"] = h->systemId;
    j["generating_software"] = h->generatingSoftware;
    j["creation_day"] = h->creationDay;
    j["creation_year"] = h->creationYear;
  } else {
    for (const char* key : {"header_bounds", "header_points_by_return", "system_id",
                            "generating_software", "creation_day", "creation_year"})
      j[key] = nullptr;
  }
  json crs;
  const bool has = !s.crs.empty();
  crs["name"] = has ? s.crs.name() : "none";
  if (auto code = s.crs.epsg()) crs["epsg"] = *code;
  crs["horizontal_units"] = has ? s.crs.horizontalUnits() : "unknown";
  crs["vertical_units"] = has ? s.crs.verticalUnits() : "unknown";
  crs["horizontal_to_metre"] = s.crs.horizontalToMetre();
  crs["vertical_to_metre"] = s.crs.verticalToMetre();
  crs["source"] = s.crsSource;
  crs["wkt"] = s.crs.wkt();
  j["crs"] = crs;
  j["return_numbers"] = histogram(s.returnNumbers);
  j["number_of_returns"] = histogram(s.numberOfReturns);
  j["classes"] = histogram(s.classes);
  j["gps_time"] = s.gpsTimeRange
                      ? json{{"min", (*s.gpsTimeRange)[0]}, {"max", (*s.gpsTimeRange)[1]}}
                      : json(nullptr);
  j["area_m2"] = s.areaM2 ? json(*s.areaM2) : json(nullptr);
  j["density_per_m2"] = s.densityPerM2 ? json(*s.densityPerM2) : json(nullptr);
  j["extra_dimensions"] = s.extraDimensions;
  j["points_outside_header_bounds"] = s.outsideHeaderBounds;
  j["bad_return_numbers"] = s.badReturnNumbers;
  return j;
}

void printText(const lisar::CloudSummary& s) {
  std::printf("file:            %s\n", s.path.c_str());
  if (const auto& h = s.lasHeader) {
    std::printf("format:          LAS %d.%d, point format %d (%d-byte records, %d extra bytes)\n",
                h->versionMajor, h->versionMinor, h->pointFormat, h->pointRecordLength,
                h->extraBytesPerPoint);
    if (h->compressor) {
      static const char* const kNames[4] = {"", "point-wise", "point-wise chunked",
                                            "layered chunked"};
      const std::string size = h->lazChunkSize == 0xFFFFFFFFu
                                   ? std::string("variable-sized chunks")
                                   : "chunks of " + std::to_string(h->lazChunkSize) + " points";
      if (h->compressor == 1)
        std::printf("compression:     LAZ, compressor 1 (point-wise, one stream)\n");
      else
        std::printf("compression:     LAZ, compressor %d (%s), %s, %llu chunks%s\n",
                    h->compressor, kNames[h->compressor & 3], size.c_str(),
                    static_cast<unsigned long long>(h->lazChunkCount),
                    h->lazChunkTable ? "" : " (no chunk table)");
    }
    std::printf("software:        %s / %s, created day %u of %u\n", h->systemId.c_str(),
                h->generatingSoftware.c_str(), h->creationDay, h->creationYear);
  } else {
    std::printf("format:          %s\n", s.format.c_str());
  }
  std::printf("points:          %llu\n", static_cast<unsigned long long>(s.pointCount));
  const bool has = !s.crs.empty();
  if (has) {
    const auto code = s.crs.epsg();
    std::printf("crs:             %s%s (from %s)\n", s.crs.name().c_str(),
                code ? (" [EPSG:" + std::to_string(*code) + "]").c_str() : "",
                s.crsSource.c_str());
    std::printf("units:           horizontal %s (x %.12g m), vertical %s (x %.12g m)\n",
                s.crs.horizontalUnits().c_str(), s.crs.horizontalToMetre(),
                s.crs.verticalUnits().c_str(), s.crs.verticalToMetre());
  } else {
    std::printf("crs:             none (use --crs EPSG:n for georeferenced outputs)\n");
  }
  if (s.min && s.max) {
    std::printf("bounds (native): x %.3f .. %.3f, y %.3f .. %.3f, z %.3f .. %.3f\n", (*s.min)[0],
                (*s.max)[0], (*s.min)[1], (*s.max)[1], (*s.min)[2], (*s.max)[2]);
    if (s.minMetres && s.maxMetres)
      std::printf("bounds (metres): x %.3f .. %.3f, y %.3f .. %.3f, z %.3f .. %.3f\n",
                  (*s.minMetres)[0], (*s.maxMetres)[0], (*s.minMetres)[1], (*s.maxMetres)[1],
                  (*s.minMetres)[2], (*s.maxMetres)[2]);
  }
  if (s.densityPerM2)
    std::printf("density:         %.4g points/m^2 over %.6g m^2 (x-y bounding box)\n",
                *s.densityPerM2, *s.areaM2);
  if (s.gpsTimeRange)
    std::printf("gps time:        %.6f .. %.6f\n", (*s.gpsTimeRange)[0], (*s.gpsTimeRange)[1]);
  auto printHistogram = [](const char* label, const std::map<int, std::uint64_t>& h) {
    if (h.empty()) return;
    std::printf("%-17s", label);
    for (const auto& [value, count] : h)
      std::printf(" %d: %llu", value, static_cast<unsigned long long>(count));
    std::printf("\n");
  };
  printHistogram("return numbers:", s.returnNumbers);
  printHistogram("num. of returns:", s.numberOfReturns);
  printHistogram("classes:", s.classes);
  if (s.outsideHeaderBounds)
    std::printf("warning:         %llu points lie outside the header bounds\n",
                static_cast<unsigned long long>(s.outsideHeaderBounds));
  if (s.badReturnNumbers)
    std::printf("warning:         %llu points have return number 0 or above their number of "
                "returns\n",
                static_cast<unsigned long long>(s.badReturnNumbers));
  if (!s.extraDimensions.empty()) {
    std::printf("extra dims:     ");
    for (const auto& name : s.extraDimensions) std::printf(" %s", name.c_str());
    std::printf("\n");
  }
}

lisar::tools::Action setup(CLI::App& sub) {
  auto o = std::make_shared<Opts>();
  sub.add_option("input", o->in, "Point cloud: LAS 1.0-1.4, PCD or PLY")->required();
  sub.add_flag("--json", o->json, "Print JSON (keys documented in tools/cmd_info.cpp)");
  sub.add_option("--crs", o->crs, "CRS when the file has none (EPSG:n or WKT)");
  sub.add_flag("--force-crs", o->forceCrs, "Use --crs even when the file has a CRS");
  return [o] {
    lisar::ReadOptions read;
    if (!o->crs.empty()) {
      try {
        read.crsOverride = lisar::Crs::fromUserString(o->crs);
      } catch (const lisar::Error& e) {
        throw lisar::Error(std::string("info: --crs: ") + e.what());
      }
    }
    read.forceCrs = o->forceCrs;
    if (o->forceCrs && o->crs.empty()) throw lisar::Error("info: --force-crs needs --crs");
    const lisar::CloudSummary summary = lisar::summarizePointCloud(o->in, read);
    if (o->json)
      std::cout << toJson(summary).dump(2) << "\n";
    else
      printText(summary);
    return 0;
  };
}

lisar::tools::Command reg{"info", "Summarise a point-cloud file (format, CRS, bounds, histograms)",
                          setup};

}  // namespace
