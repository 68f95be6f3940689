#include "lisar/lidar/extent.hpp"

#include <algorithm>
#include <cmath>

namespace lisar {

namespace {
constexpr std::uint64_t kSample = std::uint64_t(1) << 21;

// The q-quantile, rounded outwards (down below the median, up above it): a cloud of at most
// 1001 points has its extremes as the 0.1 % and 99.9 % quantiles.
double quantile(std::vector<double>& v, double q) {
  const double at = q * double(v.size() - 1);
  const std::size_t k = static_cast<std::size_t>(q < 0.5 ? std::floor(at) : std::ceil(at));
  std::nth_element(v.begin(), v.begin() + std::ptrdiff_t(k), v.end());
  return v[k];
}

bool finiteXyz(const PointCloud& c, std::size_t i) {
  return std::isfinite(c.x[i]) && std::isfinite(c.y[i]) && std::isfinite(c.z[i]);
}
}  // namespace

RobustExtentBuilder::RobustExtentBuilder(std::uint64_t expectedPoints, double padNative)
    : stride_(std::max<std::uint64_t>(1, expectedPoints / kSample)),
      pad_(padNative),
      allMinX_(INFINITY),
      allMinY_(INFINITY),
      allMaxX_(-INFINITY),
      allMaxY_(-INFINITY) {}

void RobustExtentBuilder::add(const PointCloud& c) {
  const bool classes = c.hasClassification();
  for (std::size_t i = 0; i < c.size(); ++i, ++index_) {
    if (!finiteXyz(c, i)) continue;
    if (classes && isNoiseClass(c.classification[i])) {
      ++e_.noise;
      continue;
    }
    const double x = c.x[i], y = c.y[i];
    allMinX_ = std::min(allMinX_, x), allMaxX_ = std::max(allMaxX_, x);
    allMinY_ = std::min(allMinY_, y), allMaxY_ = std::max(allMaxY_, y);
    if (index_ % stride_ == 0) xs_.push_back(x), ys_.push_back(y);
  }
}

void RobustExtentBuilder::window() {
  if (xs_.empty()) {  // nothing but noise (or nothing): an empty extent
    e_.loX = e_.loY = INFINITY, e_.hiX = e_.hiY = -INFINITY;
    e_.minX = e_.minY = INFINITY, e_.maxX = e_.maxY = -INFINITY;
    return;
  }
  auto axis = [&](std::vector<double>& v, double& lo, double& hi) {
    const double a = quantile(v, 0.001), b = quantile(v, 0.999);
    const double margin = std::max(0.5 * (b - a), pad_);
    lo = a - margin, hi = b + margin;
  };
  axis(xs_, e_.loX, e_.hiX);
  axis(ys_, e_.loY, e_.hiY);
  xs_ = {}, ys_ = {};
  needsBounds_ = !(e_.accepts(allMinX_, allMinY_) && e_.accepts(allMaxX_, allMaxY_));
  if (!needsBounds_) {
    e_.minX = allMinX_, e_.minY = allMinY_, e_.maxX = allMaxX_, e_.maxY = allMaxY_;
    e_.loX = std::min(e_.loX, allMinX_), e_.hiX = std::max(e_.hiX, allMaxX_);
    e_.loY = std::min(e_.loY, allMinY_), e_.hiY = std::max(e_.hiY, allMaxY_);
  } else {
    e_.minX = e_.minY = INFINITY, e_.maxX = e_.maxY = -INFINITY;
  }
}

void RobustExtentBuilder::addBounds(const PointCloud& c) {
  const bool classes = c.hasClassification();
  for (std::size_t i = 0; i < c.size(); ++i) {
    if (!finiteXyz(c, i) || (classes && isNoiseClass(c.classification[i]))) continue;
    const double x = c.x[i], y = c.y[i];
    if (!e_.accepts(x, y)) {
      ++e_.outliers;
      continue;
    }
    e_.minX = std::min(e_.minX, x), e_.maxX = std::max(e_.maxX, x);
    e_.minY = std::min(e_.minY, y), e_.maxY = std::max(e_.maxY, y);
  }
}

RobustExtent robustXyExtent(const PointCloud& cloud, double padMetres) {
  RobustExtentBuilder b(cloud.size(), padMetres / cloud.crs.horizontalToMetre());
  b.add(cloud);
  b.window();
  if (b.needsBoundsPass()) b.addBounds(cloud);
  RobustExtent e = b.extent();
  return e;
}

}  // namespace lisar
