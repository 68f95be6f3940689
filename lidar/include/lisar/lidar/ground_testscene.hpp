#pragma once
// A small synthetic terrain with flat-roofed boxes and exact ground truth, for the tests and the
// benchmark of ground filtering, DTM and normalization (the full synthetic city is synth.hpp).
// Terrain: z = z0 + slopeX * x + slopeY * y (x, y relative to the origin); points on a grid of
// `spacing` (jittered by `jitter` x spacing), Gaussian noise `noise` on z; a point inside a box
// is a roof point at terrain(box centre) + height, class 6, else ground, class 2.
#include <cstdint>
#include <random>
#include <vector>

#include "lisar/lidar/point_cloud.hpp"

namespace lisar {

struct GroundTestBox {
  double x0, y0, x1, y1, height;
};

struct GroundTestScene {
  double width = 100, depth = 100, spacing = 0.5, jitter = 0.4;
  double z0 = 100, slopeX = 0, slopeY = 0, noise = 0.03;
  double originX = 0, originY = 0;
  std::vector<GroundTestBox> boxes;
  std::uint32_t seed = 1;

  double terrain(double x, double y) const { return z0 + slopeX * x + slopeY * y; }
};

inline PointCloud makeGroundTestScene(const GroundTestScene& s) {
  PointCloud cloud;
  std::mt19937 rng(s.seed);
  std::uniform_real_distribution<double> jit(-0.5 * s.jitter * s.spacing, 0.5 * s.jitter * s.spacing);
  std::normal_distribution<double> noise(0.0, s.noise > 0 ? s.noise : 1.0);
  const int nx = int(s.width / s.spacing), ny = int(s.depth / s.spacing);
  cloud.x.reserve(std::size_t(nx) * ny);
  for (int j = 0; j < ny; ++j)
    for (int i = 0; i < nx; ++i) {
      const double x = (i + 0.5) * s.spacing + jit(rng), y = (j + 0.5) * s.spacing + jit(rng);
      double z = s.terrain(x, y);
      std::uint8_t cls = 2;
      for (const GroundTestBox& b : s.boxes)
        if (x >= b.x0 && x <= b.x1 && y >= b.y0 && y <= b.y1) {
          z = s.terrain(0.5 * (b.x0 + b.x1), 0.5 * (b.y0 + b.y1)) + b.height;
          cls = 6;
        }
      if (s.noise > 0) z += noise(rng);
      cloud.x.push_back(s.originX + x);
      cloud.y.push_back(s.originY + y);
      cloud.z.push_back(z);
      cloud.classification.push_back(cls);
    }
  cloud.returnNumber.assign(cloud.size(), 1);
  cloud.numberOfReturns.assign(cloud.size(), 1);
  return cloud;
}

// Ground truth of a scene cloud (class 2), before any reclassification.
inline std::vector<std::uint8_t> groundTruthOf(const PointCloud& cloud) {
  std::vector<std::uint8_t> truth(cloud.size());
  for (std::size_t i = 0; i < cloud.size(); ++i) truth[i] = cloud.classification[i] == 2;
  return truth;
}

}  // namespace lisar
