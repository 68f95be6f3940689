// DTM rasters from ground points (see dtm.hpp).
#include "lisar/lidar/dtm.hpp"

#include <algorithm>
#include <cmath>

#include "lisar/core/error.hpp"

namespace lisar {

RasterF buildDtm(const PointCloud& cloud, const DtmOptions& options,
                 const std::vector<std::uint8_t>* isGround, DtmStats* stats) {
  if (!(options.resolution > 0) || !std::isfinite(options.resolution))
    throw Error(concat("dtm: resolution must be > 0 (got ", options.resolution, ")"));
  const std::size_t n = cloud.size();
  if (isGround) LISAR_CHECK(isGround->size() == n);
  auto ground = [&](std::size_t i) {
    if (isGround) return (*isGround)[i] != 0;
    return cloud.hasClassification() && cloud.classification[i] == 2;
  };
  auto finite = [&](std::size_t i) {
    return std::isfinite(cloud.x[i]) && std::isfinite(cloud.y[i]) && std::isfinite(cloud.z[i]);
  };
  double minX = INFINITY, minY = INFINITY, maxX = -INFINITY, maxY = -INFINITY;
  std::size_t groundPoints = 0;
  for (std::size_t i = 0; i < n; ++i) {
    if (!finite(i)) continue;
    minX = std::min(minX, cloud.x[i]);
    maxX = std::max(maxX, cloud.x[i]);
    minY = std::min(minY, cloud.y[i]);
    maxY = std::max(maxY, cloud.y[i]);
    groundPoints += ground(i);
  }
  if (groundPoints == 0)
    throw Error(
        "dtm: the cloud has no ground points (class 2); classify it first with `lisar ground`");
  const double cell = options.resolution / cloud.crs.horizontalToMetre();
  const double originX = std::floor(minX / cell) * cell;
  const double top = (std::floor(maxY / cell) + 1) * cell;
  const double colsD = std::floor((maxX - originX) / cell) + 1;
  const double rowsD = std::floor((top - minY) / cell) + 1;
  if (colsD * rowsD > 4e8)
    throw Error(concat("dtm: a raster of ", colsD, " x ", rowsD, " cells at ",
                       options.resolution, " m is too large; use a coarser --resolution"));
  RasterF dtm(int(colsD), int(rowsD), kDtmNodata);
  dtm.transform = GeoTransform::northUp(originX, top, cell);
  dtm.crsWkt = cloud.crs.wkt();
  dtm.nodata = kDtmNodata;

  const bool mean = options.cellValue == DtmCellValue::Mean;
  std::vector<double> sum(dtm.values.size(), 0.0);
  std::vector<std::uint32_t> count(dtm.values.size(), 0);
  for (std::size_t i = 0; i < n; ++i) {
    if (!finite(i) || !ground(i)) continue;
    const int c = std::clamp(int((cloud.x[i] - originX) / cell), 0, dtm.cols - 1);
    const int r = std::clamp(int((top - cloud.y[i]) / cell), 0, dtm.rows - 1);
    const std::size_t k = std::size_t(r) * dtm.cols + c;
    if (mean)
      sum[k] += cloud.z[i];
    else
      sum[k] = count[k] ? std::min(sum[k], cloud.z[i]) : cloud.z[i];
    ++count[k];
  }
  DtmStats s;
  s.groundPoints = groundPoints;
  for (std::size_t k = 0; k < dtm.values.size(); ++k)
    if (count[k]) {
      dtm.values[k] = float(mean ? sum[k] / count[k] : sum[k]);
      ++s.cellsWithGround;
    }
  if (options.fillHoles) s.cellsFilled = fillHolesTin(dtm);
  s.cellsNodata = dtm.values.size() - s.cellsWithGround - s.cellsFilled;
  if (stats) *stats = s;
  return dtm;
}

void writeDtm(const std::filesystem::path& path, const RasterF& dtm,
              const std::string& verticalUnits) {
  std::string ext = path.extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return std::tolower(c); });
  if (ext == ".exr") {
    std::vector<float> data = dtm.values;
    for (float& v : data)
      if (dtm.isNodata(v)) v = NAN;
    writeExr(path, dtm.cols, dtm.rows, {{"Z", data.data()}});
    return;
  }
  if (ext != ".tif" && ext != ".tiff")
    throw Error(concat(path.string(), ": unknown DTM format '", ext, "' (use .tif or .exr)"));
  writeGeoTiff<float>(path, {&dtm}, {concat("elevation (", verticalUnits, ")")});
}

}  // namespace lisar
