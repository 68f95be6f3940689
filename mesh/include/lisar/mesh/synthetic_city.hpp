#pragma once
// Seeded synthetic city DSM for tests and benchmarks: box buildings with flat roofs on smooth
// terrain (a few long-wavelength hills), float32 heights at 1 m cells in UTM-like coordinates.
// The same seed gives the same raster on every platform (own integer RNG mapping).
#include <cstdint>

#include "lisar/core/raster.hpp"

namespace lisar {

struct SyntheticCityOptions {
  int cols = 1024, rows = 1024;
  int buildings = 40;                          // box buildings placed at random (may overlap)
  double minSide = 10, maxSide = 60;           // building footprint sides (m)
  double minHeight = 5, maxHeight = 40;        // building heights above the terrain (m)
  double terrainBase = 100;                    // mean terrain height (m)
  double terrainRelief = 15;                   // amplitude of the hills (m)
  double cellSize = 1.0;                       // m
  double originX = 500000, originY = 5400000;  // UTM-like upper-left corner (m)
  std::uint64_t seed = 1;
};

// Terrain heights are smooth; roofs are flat at terrain-at-centre + height.
RasterF syntheticCity(const SyntheticCityOptions& options);

}  // namespace lisar
