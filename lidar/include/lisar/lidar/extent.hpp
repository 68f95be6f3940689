#pragma once
// The horizontal extent of the points that matter, for the grids of the DTM and the DSM: noise
// (classes 7 and 18) and far outliers do not stretch them. One noise point 15 km from a 150 m tile
// made a 15 km x 15 km DTM (6 GB) before.
//
// Rule: from every point not noise (a deterministic subsample of every k-th point beyond 2^21),
// the 0.1 % and 99.9 % quantiles lo and hi of x and of y; a point is kept when it lies within
// max(0.5 (hi - lo), pad) of [lo, hi] on both axes (pad: 100 m in the cloud's units). The extent is
// the bounding box of the kept points. Clouds of at most 1001 points keep every point that is not
// noise (the quantiles are the extremes). The header's bounds take no part.
#include <cstddef>
#include <cstdint>
#include <vector>

#include "lisar/lidar/point_cloud.hpp"

namespace lisar {

struct RobustExtent {
  double minX = 0, minY = 0, maxX = 0, maxY = 0;  // bounding box of the kept points
  std::size_t noise = 0, outliers = 0;  // finite points left out: noise classes, far outliers
  // The acceptance window (native units): a point is kept when it is no noise and inside it.
  double loX = 0, hiX = 0, loY = 0, hiY = 0;
  bool accepts(double x, double y) const { return x >= loX && x <= hiX && y >= loY && y <= hiY; }
};

// Builds the extent from a cloud read in chunks (the streaming DTM): add() every chunk in file
// order, then window(); when needsBoundsPass(), feed every chunk again to addBounds().
class RobustExtentBuilder {
 public:
  // expectedPoints: the cloud's point count (sets the subsample stride; any value works, the same
  // one gives the same extent); padNative: the least margin, in the cloud's units.
  RobustExtentBuilder(std::uint64_t expectedPoints, double padNative);
  void add(const PointCloud& chunk);
  void window();  // the acceptance window from the sample
  bool needsBoundsPass() const { return needsBounds_; }
  void addBounds(const PointCloud& chunk);
  const RobustExtent& extent() const { return e_; }

 private:
  std::uint64_t stride_ = 1, index_ = 0;
  double pad_ = 0;
  std::vector<double> xs_, ys_;
  double allMinX_, allMinY_, allMaxX_, allMaxY_;
  bool needsBounds_ = false;
  RobustExtent e_;
};

// The whole cloud at once. padMetres is converted with the cloud's horizontal unit.
RobustExtent robustXyExtent(const PointCloud& cloud, double padMetres = 100.0);

// Noise classes of ASPRS: 7 low point, 18 high noise.
inline bool isNoiseClass(std::uint8_t c) { return c == 7 || c == 18; }

}  // namespace lisar
