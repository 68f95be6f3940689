// Height above ground (see normalize.hpp).
#include "lisar/lidar/normalize.hpp"

#include <cmath>

#include "lisar/core/error.hpp"

namespace lisar {

std::optional<double> groundHeightAt(const RasterF& dtm, double x, double y) {
  if (auto v = sampleBilinear(dtm, x, y)) return v;
  const double fc = dtm.transform.colOf(x), fr = dtm.transform.rowOf(y);
  if (!(fc >= 0 && fr >= 0 && fc < dtm.cols && fr < dtm.rows)) return std::nullopt;
  const float v = dtm.at(int(fc), int(fr));
  if (dtm.isNodata(v)) return std::nullopt;
  return double(v);
}

NormalizeResult normalizeHeights(PointCloud& cloud, const RasterF& dtm,
                                 const NormalizeOptions& options) {
  if (dtm.cols <= 0 || dtm.rows <= 0) throw Error("normalize: the DTM is empty");
  if (!(dtm.transform.t[2] == 0 && dtm.transform.t[4] == 0))
    throw Error("normalize: the DTM is rotated (only north-up rasters are supported)");
  const double v2m = cloud.crs.verticalToMetre();
  const std::size_t n = cloud.size();
  NormalizeResult result;
  result.points = n;
  ExtraDimension* hag = cloud.findExtra("HeightAboveGround");
  if (!hag) {
    cloud.extra.push_back({});
    hag = &cloud.extra.back();
  }
  hag->name = "HeightAboveGround";
  hag->description = "height above ground (m)";
  hag->lasType = 9;
  hag->noData = kHeightAboveGroundNodata;
  hag->values.assign(n, kHeightAboveGroundNodata);
  std::vector<std::uint8_t> keep;
  if (options.replaceZ) keep.assign(n, 1);
  for (std::size_t i = 0; i < n; ++i) {
    const std::optional<double> g = groundHeightAt(dtm, cloud.x[i], cloud.y[i]);
    if (!g || !std::isfinite(cloud.z[i])) {
      ++result.withoutGround;
      if (options.replaceZ) keep[i] = 0;
      continue;
    }
    const double dz = cloud.z[i] - *g;
    hag->values[i] = dz * v2m;
    if (options.replaceZ) cloud.z[i] = dz;
  }
  if (options.replaceZ && result.withoutGround) {
    // Compact every attribute array in place, keeping order.
    auto compact = [&](auto& v) {
      if (v.size() != n) return;
      std::size_t j = 0;
      for (std::size_t i = 0; i < n; ++i)
        if (keep[i]) v[j++] = v[i];
      v.resize(j);
    };
    compact(cloud.x), compact(cloud.y), compact(cloud.z), compact(cloud.intensity);
    compact(cloud.returnNumber), compact(cloud.numberOfReturns), compact(cloud.classification);
    compact(cloud.gpsTime), compact(cloud.scanAngleDeg), compact(cloud.userData);
    compact(cloud.pointSourceId), compact(cloud.red), compact(cloud.green), compact(cloud.blue);
    for (auto& e : cloud.extra) compact(e.values);
    result.removed = result.withoutGround;
  }
  return result;
}

}  // namespace lisar
