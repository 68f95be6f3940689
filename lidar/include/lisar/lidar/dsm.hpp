#pragma once
// Digital surface model from first returns: the highest first (or only) return per cell, empty
// cells inside the data's hull filled by the TIN (fillHolesTin), nodata (-9999) outside. Same
// grid convention as buildDtm (north-up, aligned to multiples of the cell, native z units).
#include "lisar/core/raster.hpp"
#include "lisar/lidar/point_cloud.hpp"

namespace lisar {

struct DsmOptions {
  double resolution = 1.0;  // cell size, metres (converted with Crs::horizontalToMetre)
  bool firstReturnsOnly = true;
};

// Throws lisar::Error ("dsm: ...") on an empty cloud or a raster too large for memory.
RasterF buildDsm(const PointCloud& cloud, const DsmOptions& options);

}  // namespace lisar
