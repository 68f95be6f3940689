// PMF: PCL's pcl::ProgressiveMorphologicalFilter (Zhang et al. 2003), kept for comparison with
// SMRF. The only file that includes PCL's segmentation headers. PCL works in float, so the
// candidates are shifted to their minimum corner and scaled to metres first (UTM northings in
// float32 would lose half a metre).
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>
#include <pcl/segmentation/progressive_morphological_filter.h>

#include <cmath>

#include "lisar/core/error.hpp"
#include "lisar/lidar/ground.hpp"

namespace lisar {

std::vector<std::uint8_t> pmfGround(const PointCloud& cloud,
                                    const std::vector<std::uint8_t>& candidates,
                                    const PmfOptions& o) {
  auto positive = [](double v, const char* name) {
    if (!(v > 0) || !std::isfinite(v))
      throw Error(concat("pmf: ", name, " must be > 0 (got ", v, ")"));
  };
  positive(o.cell, "cell");
  positive(o.maxWindow, "window");
  positive(o.base, "base");
  if (!(o.slope >= 0) || !(o.initialDistance >= 0) || !(o.maxDistance >= 0))
    throw Error("pmf: slope, initial distance and max distance must be >= 0");
  const std::size_t n = cloud.size();
  LISAR_CHECK(candidates.size() == n);
  std::vector<std::uint8_t> ground(n, 0);
  const double h2m = cloud.crs.horizontalToMetre(), v2m = cloud.crs.verticalToMetre();

  std::vector<std::size_t> index;  // PCL point -> cloud point
  double minX = INFINITY, minY = INFINITY, minZ = INFINITY;
  for (std::size_t i = 0; i < n; ++i) {
    if (!candidates[i] || !std::isfinite(cloud.x[i]) || !std::isfinite(cloud.y[i]) ||
        !std::isfinite(cloud.z[i]))
      continue;
    index.push_back(i);
    minX = std::min(minX, cloud.x[i]);
    minY = std::min(minY, cloud.y[i]);
    minZ = std::min(minZ, cloud.z[i]);
  }
  if (index.empty()) return ground;
  pcl::PointCloud<pcl::PointXYZ>::Ptr points(new pcl::PointCloud<pcl::PointXYZ>);
  points->resize(index.size());
  for (std::size_t k = 0; k < index.size(); ++k) {
    const std::size_t i = index[k];
    (*points)[k] = pcl::PointXYZ(float((cloud.x[i] - minX) * h2m), float((cloud.y[i] - minY) * h2m),
                                 float((cloud.z[i] - minZ) * v2m));
  }
  pcl::ProgressiveMorphologicalFilter<pcl::PointXYZ> filter;
  filter.setInputCloud(points);
  filter.setCellSize(float(o.cell));
  filter.setMaxWindowSize(int(std::lround(o.maxWindow)));
  filter.setSlope(float(o.slope));
  filter.setInitialDistance(float(o.initialDistance));
  filter.setMaxDistance(float(o.maxDistance));
  filter.setBase(float(o.base));
  filter.setExponential(true);
  pcl::Indices groundIndices;
  filter.extract(groundIndices);
  for (int k : groundIndices) ground[index[std::size_t(k)]] = 1;
  return ground;
}

}  // namespace lisar
