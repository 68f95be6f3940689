#pragma once
// A summary of a point-cloud file, in the spirit of `pdal info --summary` and lasinfo: what
// `lisar info` prints. LAS files are streamed in chunks, so memory stays bounded.
#include <array>
#include <cstdint>
#include <filesystem>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "lisar/lidar/io.hpp"

namespace lisar {

struct CloudSummary {
  std::filesystem::path path;
  std::string format;                     // "LAS", "PCD" or "PLY"
  std::optional<LasHeaderInfo> lasHeader;  // LAS only
  std::uint64_t pointCount = 0;
  // Bounds of the points themselves (not the header's), native CRS units; empty cloud: none.
  std::optional<std::array<double, 3>> min, max;
  Crs crs;
  std::string crsSource;  // "OGC WKT VLR", "GeoKeys", "--crs", "none"
  std::map<int, std::uint64_t> returnNumbers, numberOfReturns, classes;  // value -> count
  std::optional<std::array<double, 2>> gpsTimeRange;
  std::vector<std::string> extraDimensions;
  // Bounds in metres (x, y by horizontalToMetre, z by verticalToMetre); not for geographic CRS.
  std::optional<std::array<double, 3>> minMetres, maxMetres;
  // Area of the x-y bounding box in m^2 and points per m^2 over it (absent when degenerate or
  // geographic).
  std::optional<double> areaM2, densityPerM2;
  // Sanity counts: points outside the LAS header's bounds (beyond half a scale step), and
  // points whose return number is 0 or larger than their number of returns.
  std::uint64_t outsideHeaderBounds = 0, badReturnNumbers = 0;
};

CloudSummary summarizePointCloud(const std::filesystem::path& path,
                                 const ReadOptions& options = {});

}  // namespace lisar
