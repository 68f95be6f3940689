#pragma once
// Height above ground: z - DTM(x, y) for every point, in METRES (native z difference times
// Crs::verticalToMetre(); the DTM must carry the cloud's native z units, as `lisar dtm` writes).
// DTM(x, y) is bilinear between cell centres (core sampleBilinear); where one of the four cells
// is nodata but the point's own cell has a value, that cell's value is used (the DTM's own value
// there, not an extrapolation). Points outside the DTM or over nodata get no value: the
// HeightAboveGround dimension holds its noData (-9999) and the count is reported.
#include <cstddef>
#include <optional>

#include "lisar/core/raster.hpp"
#include "lisar/lidar/point_cloud.hpp"

namespace lisar {

constexpr double kHeightAboveGroundNodata = -9999.0;

struct NormalizeOptions {
  // Also replace z by the height above ground (in native z units, so the file stays coherent).
  // LAS has no nodata for z, so points without a ground height are then REMOVED (and counted).
  bool replaceZ = false;
};

struct NormalizeResult {
  std::size_t points = 0;
  std::size_t withoutGround = 0;  // outside the DTM or over nodata
  std::size_t removed = 0;        // only with replaceZ
};

// Adds (or overwrites) the float32 extra dimension "HeightAboveGround" (metres, noData -9999).
NormalizeResult normalizeHeights(PointCloud& cloud, const RasterF& dtm,
                                 const NormalizeOptions& options = {});

// The DTM height at (x, y) per the rule above; nullopt where there is none.
std::optional<double> groundHeightAt(const RasterF& dtm, double x, double y);

}  // namespace lisar
