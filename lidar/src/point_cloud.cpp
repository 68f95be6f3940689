#include "lisar/lidar/point_cloud.hpp"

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

}  // namespace lisar
