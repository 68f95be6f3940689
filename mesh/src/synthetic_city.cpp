#include "lisar/mesh/synthetic_city.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>

namespace lisar {
namespace {

// splitmix64: a tiny portable generator (std distributions differ between libraries).
struct SplitMix {
  std::uint64_t state;
  std::uint64_t next() {
    std::uint64_t z = (state += 0x9e3779b97f4a7c15ULL);
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
    return z ^ (z >> 31);
  }
  double uniform(double lo, double hi) {
    return lo + (hi - lo) * double(next() >> 11) * (1.0 / 9007199254740992.0);
  }
};

}  // namespace

RasterF syntheticCity(const SyntheticCityOptions& o) {
  RasterF raster(o.cols, o.rows);
  raster.transform = GeoTransform::northUp(o.originX, o.originY, o.cellSize);
  SplitMix rng{o.seed};
  // Hills: a handful of plane waves with wavelengths of 0.3-1.5 extents.
  struct Wave {
    double kx, ky, phase, amplitude;
  };
  std::vector<Wave> waves;
  const double extent = std::max(o.cols, o.rows) * o.cellSize;
  for (int i = 0; i < 4; ++i) {
    const double wavelength = rng.uniform(0.3, 1.5) * extent;
    const double angle = rng.uniform(0, 2 * std::numbers::pi);
    const double k = 2 * std::numbers::pi / wavelength;
    waves.push_back({k * std::cos(angle), k * std::sin(angle), rng.uniform(0, 2 * std::numbers::pi),
                     o.terrainRelief * rng.uniform(0.3, 1.0) / 2});
  }
  auto terrain = [&](double x, double y) {
    double z = o.terrainBase;
    for (const Wave& w : waves) z += w.amplitude * std::sin(w.kx * x + w.ky * y + w.phase);
    return z;
  };
  for (int r = 0; r < o.rows; ++r)
    for (int c = 0; c < o.cols; ++c)
      raster.at(c, r) = float(terrain(c * o.cellSize, r * o.cellSize));
  for (int b = 0; b < o.buildings; ++b) {
    const double w = rng.uniform(o.minSide, o.maxSide) / o.cellSize;
    const double h = rng.uniform(o.minSide, o.maxSide) / o.cellSize;
    const double cx = rng.uniform(0, o.cols), cy = rng.uniform(0, o.rows);
    const double height = rng.uniform(o.minHeight, o.maxHeight);
    const float roof = float(terrain(cx * o.cellSize, cy * o.cellSize) + height);
    const int c0 = std::max(0, int(cx - w / 2)), c1 = std::min(o.cols - 1, int(cx + w / 2));
    const int r0 = std::max(0, int(cy - h / 2)), r1 = std::min(o.rows - 1, int(cy + h / 2));
    for (int r = r0; r <= r1; ++r)
      for (int c = c0; c <= c1; ++c) raster.at(c, r) = std::max(raster.at(c, r), roof);
  }
  return raster;
}

}  // namespace lisar
