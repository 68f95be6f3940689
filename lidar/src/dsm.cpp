#include "lisar/lidar/dsm.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include "lisar/core/error.hpp"
#include "lisar/core/memory.hpp"
#include "lisar/lidar/dtm.hpp"
#include "lisar/lidar/extent.hpp"

namespace lisar {

RasterF buildDsm(const PointCloud& cloud, const DsmOptions& options) {
  if (cloud.empty()) throw Error("dsm: the cloud has no points");
  if (!(options.resolution > 0) || !std::isfinite(options.resolution))
    throw Error(concat("dsm: resolution ", options.resolution, " must be a positive number"));
  const double cell = options.resolution / cloud.crs.horizontalToMetre();
  // Noise and far outliers do not stretch the grid (extent.hpp); they are left out below.
  const RobustExtent extent = robustXyExtent(cloud);
  if (!(extent.minX <= extent.maxX && extent.minY <= extent.maxY))
    throw Error("dsm: the cloud has no point that is not noise");
  const double minX = extent.minX, minY = extent.minY, maxX = extent.maxX, maxY = extent.maxY;
  const double x0 = std::floor(minX / cell) * cell, y1 = (std::floor(maxY / cell) + 1) * cell;
  const double colsD = std::floor((maxX - x0) / cell) + 1, rowsD = std::floor((y1 - minY) / cell) + 1;
  if (colsD * rowsD > 4e8)
    throw Error(concat("dsm: a ", colsD, " x ", rowsD, " raster at ", options.resolution,
                       " m is too large; use a coarser resolution"));
  // The raster, the TIN fill's triangulation of the hole borders and its copies: ~32 bytes a cell.
  requireMemory(colsD * rowsD * 32.0,
                concat("dsm: a ", colsD, " x ", rowsD, " raster at ", options.resolution, " m"),
                "use a coarser resolution (mesh.resolution, --resolution)");
  RasterF dsm(int(colsD), int(rowsD), kDtmNodata);
  dsm.transform = GeoTransform::northUp(x0, y1, cell);
  dsm.crsWkt = cloud.crs.wkt();
  dsm.nodata = kDtmNodata;
  const bool useReturns = options.firstReturnsOnly && cloud.hasReturns();
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    if (useReturns && cloud.returnNumber[i] > 1) continue;
    if (cloud.hasClassification() && (cloud.classification[i] == 7 || cloud.classification[i] == 18))
      continue;  // noise
    if (!extent.accepts(cloud.x[i], cloud.y[i]) || !std::isfinite(cloud.z[i])) continue;
    const int col = std::clamp(int(std::floor((cloud.x[i] - x0) / cell)), 0, dsm.cols - 1);
    const int row = std::clamp(int(std::floor((y1 - cloud.y[i]) / cell)), 0, dsm.rows - 1);
    float& v = dsm.at(col, row);
    const float z = float(cloud.z[i]);
    if (v == kDtmNodata || z > v) v = z;
  }
  fillHolesTin(dsm);
  return dsm;
}

}  // namespace lisar
