#include "lisar/simulate/geocode.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include "lisar/core/error.hpp"

namespace lisar {

namespace {
constexpr double kDeg = M_PI / 180.0;
double dot(const Vec3d& a, const Vec3d& b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }
}  // namespace

Vec3d PlaneWaveGrid::azimuthDirection() const {
  return {std::sin(headingDeg * kDeg), std::cos(headingDeg * kDeg), 0.0};
}

Vec3d PlaneWaveGrid::lookDirection() const {
  const double s = std::sin(headingDeg * kDeg), c = std::cos(headingDeg * kDeg);
  return rightLooking ? Vec3d{c, -s, 0.0} : Vec3d{-c, s, 0.0};
}

Vec3d PlaneWaveGrid::toSensor() const {
  const Vec3d l = lookDirection();
  const double st = std::sin(incidenceDeg * kDeg), ct = std::cos(incidenceDeg * kDeg);
  return {-st * l[0], -st * l[1], ct};
}

std::array<double, 2> PlaneWaveGrid::radarFromMap(const Vec3d& p) const {
  const double a = dot(azimuthDirection(), p);
  const double r = -dot(toSensor(), p) / (groundRange ? std::sin(incidenceDeg * kDeg) : 1.0);
  return {(a - azimuth0) / azimuthSpacing, (r - range0) / rangeSpacing};
}

std::array<double, 2> PlaneWaveGrid::mapFromRadar(double row, double col, double z) const {
  const double a = azimuth0 + row * azimuthSpacing;
  const double r =
      (range0 + col * rangeSpacing) * (groundRange ? std::sin(incidenceDeg * kDeg) : 1.0);
  // -u.P = sin(theta) (l.P) - cos(theta) z  =>  l.P = (r + cos(theta) z) / sin(theta)
  const double along = (r + std::cos(incidenceDeg * kDeg) * z) / std::sin(incidenceDeg * kDeg);
  const Vec3d f = azimuthDirection(), l = lookDirection();
  return {a * f[0] + along * l[0], a * f[1] + along * l[1]};
}

std::optional<std::array<double, 2>> mapFromRadarOnDtm(const PlaneWaveGrid& grid, double row,
                                                       double col, const RasterF& dtm,
                                                       double zToMetre) {
  // Start from the DTM's mean height (a coarse subsample), then iterate on the local height.
  double sum = 0.0;
  std::size_t count = 0;
  const std::size_t stride = std::max<std::size_t>(1, dtm.values.size() / 4096);
  for (std::size_t i = 0; i < dtm.values.size(); i += stride)
    if (!dtm.isNodata(dtm.values[i])) sum += dtm.values[i], ++count;
  if (count == 0) return std::nullopt;
  double z = sum / count * zToMetre;
  auto xy = grid.mapFromRadar(row, col, z);
  for (int iteration = 0; iteration < 100; ++iteration) {
    const auto h = sampleBilinear(dtm, xy[0], xy[1]);
    if (!h) return std::nullopt;
    const double zNew = *h * zToMetre;
    const auto next = grid.mapFromRadar(row, col, zNew);
    const double moved = std::hypot(next[0] - xy[0], next[1] - xy[1]);
    xy = next;
    z = zNew;
    if (moved < 1e-6 * std::max(grid.rangeSpacing, grid.azimuthSpacing)) return xy;
  }
  return std::nullopt;
}

std::vector<RasterF> geocodeLayers(const PlaneWaveGrid& grid, const std::vector<RadarLayer>& layers,
                                   const RasterF& dtm, double zToMetre, double xyToMetre) {
  const float nan = std::numeric_limits<float>::quiet_NaN();
  std::vector<RasterF> out;
  for (const auto& layer : layers) {
    if (layer.values->size() != std::size_t(grid.rows) * grid.cols)
      throw Error(concat("geocode: layer '", layer.name, "' has ", layer.values->size(),
                         " values for a ", grid.rows, " x ", grid.cols, " grid"));
    RasterF r(dtm.cols, dtm.rows, nan);
    r.transform = dtm.transform;
    r.crsWkt = dtm.crsWkt;
    r.nodata = nan;
    out.push_back(std::move(r));
  }
  for (int row = 0; row < dtm.rows; ++row) {
    for (int col = 0; col < dtm.cols; ++col) {
      const float h = dtm.at(col, row);
      if (dtm.isNodata(h)) continue;
      const double x = dtm.transform.worldX(col + 0.5, row + 0.5);
      const double y = dtm.transform.worldY(col + 0.5, row + 0.5);
      const auto rc = grid.radarFromMap({x * xyToMetre, y * xyToMetre, h * zToMetre});
      const double fr = rc[0], fc = rc[1];
      if (!(fr >= -0.5 && fc >= -0.5 && fr <= grid.rows - 0.5 && fc <= grid.cols - 0.5)) continue;
      for (std::size_t k = 0; k < layers.size(); ++k) {
        const auto& v = *layers[k].values;
        float value;
        if (layers[k].bilinear) {
          const double cr = std::clamp(fr, 0.0, double(grid.rows - 1));
          const double cc = std::clamp(fc, 0.0, double(grid.cols - 1));
          const int r0 = std::min(int(cr), grid.rows - 1), c0 = std::min(int(cc), grid.cols - 1);
          const int r1 = std::min(r0 + 1, grid.rows - 1), c1 = std::min(c0 + 1, grid.cols - 1);
          const double wr = cr - r0, wc = cc - c0;
          auto at = [&](int rr, int c) { return double(v[std::size_t(rr) * grid.cols + c]); };
          value = float((1 - wr) * ((1 - wc) * at(r0, c0) + wc * at(r0, c1)) +
                        wr * ((1 - wc) * at(r1, c0) + wc * at(r1, c1)));
        } else {
          const int rr = std::clamp(int(std::lround(fr)), 0, grid.rows - 1);
          const int c = std::clamp(int(std::lround(fc)), 0, grid.cols - 1);
          value = v[std::size_t(rr) * grid.cols + c];
        }
        out[k].at(col, row) = value;
      }
    }
  }
  return out;
}

}  // namespace lisar
