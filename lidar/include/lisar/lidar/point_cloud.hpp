#pragma once
// The one in-memory point cloud of lisar: a structure of arrays. Coordinates are double and in
// the file's native CRS units as stored (x, y, z after scale and offset); `crs` says how to turn
// them into metres (Crs::horizontalToMetre / verticalToMetre). Optional fields are empty vectors
// when the source has none (e.g. PCD with x y z only).
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "lisar/core/crs.hpp"

namespace lisar {

// One LAS 1.4 extra-bytes dimension (data_type per the LAS spec; only float32/float64 and the
// integer types are used by lisar itself; values stored as double here).
struct ExtraDimension {
  std::string name;
  std::string description;
  std::uint8_t lasType = 9;  // LAS extra-bytes data_type: 9 = float32, 10 = float64
  std::vector<double> values;
  std::optional<double> noData;
};

struct PointCloud {
  std::vector<double> x, y, z;
  std::vector<std::uint16_t> intensity;
  std::vector<std::uint8_t> returnNumber;   // 1-based; 0 in malformed files
  std::vector<std::uint8_t> numberOfReturns;
  std::vector<std::uint8_t> classification;
  std::vector<double> gpsTime;
  std::vector<float> scanAngleDeg;
  std::vector<std::uint8_t> userData;
  std::vector<std::uint16_t> pointSourceId;
  std::vector<std::uint16_t> red, green, blue;  // empty unless the source has colour
  std::vector<ExtraDimension> extra;

  Crs crs;
  // Provenance, for `lisar info`: "LAS 1.4", "PCD", "PLY"...
  std::string sourceFormat;
  int lasPointFormat = -1;

  std::size_t size() const { return x.size(); }
  bool empty() const { return x.empty(); }
  bool hasReturns() const { return !returnNumber.empty() && !numberOfReturns.empty(); }
  bool hasGpsTime() const { return !gpsTime.empty(); }
  bool hasClassification() const { return !classification.empty(); }
  // Resizes every present attribute (and x, y, z) to n.
  void resize(std::size_t n);
  // Adds all standard attribute arrays (zero-filled) so every field can be set.
  void enableAllAttributes();
  ExtraDimension* findExtra(const std::string& name);
  const ExtraDimension* findExtra(const std::string& name) const;
};

// Horizontal extent of the points (native units); infinities for an empty cloud.
struct XyBounds {
  double minX, minY, maxX, maxY;
};
XyBounds xyBounds(const PointCloud& cloud);

}  // namespace lisar
