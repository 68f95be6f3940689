#include "lisar/lidar/point_cloud.hpp"

#include <algorithm>
#include <cmath>

namespace lisar {

void PointCloud::resize(std::size_t n) {
  x.resize(n);
  y.resize(n);
  z.resize(n);
  auto fit = [n](auto& v) {
    if (!v.empty()) v.resize(n);
  };
  fit(intensity);
  fit(returnNumber);
  fit(numberOfReturns);
  fit(classification);
  fit(gpsTime);
  fit(scanAngleDeg);
  fit(userData);
  fit(pointSourceId);
  fit(red);
  fit(green);
  fit(blue);
  for (auto& e : extra) e.values.resize(n);
}

void PointCloud::enableAllAttributes() {
  const std::size_t n = size();
  intensity.resize(n);
  returnNumber.resize(n, 1);
  numberOfReturns.resize(n, 1);
  classification.resize(n);
  gpsTime.resize(n);
  scanAngleDeg.resize(n);
  userData.resize(n);
  pointSourceId.resize(n);
}

ExtraDimension* PointCloud::findExtra(const std::string& name) {
  for (auto& e : extra)
    if (e.name == name) return &e;
  return nullptr;
}

const ExtraDimension* PointCloud::findExtra(const std::string& name) const {
  for (const auto& e : extra)
    if (e.name == name) return &e;
  return nullptr;
}

XyBounds xyBounds(const PointCloud& cloud) {
  XyBounds b{INFINITY, INFINITY, -INFINITY, -INFINITY};
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    b.minX = std::min(b.minX, cloud.x[i]);
    b.maxX = std::max(b.maxX, cloud.x[i]);
    b.minY = std::min(b.minY, cloud.y[i]);
    b.maxY = std::max(b.maxY, cloud.y[i]);
  }
  return b;
}

}  // namespace lisar
