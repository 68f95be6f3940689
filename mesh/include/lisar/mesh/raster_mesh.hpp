#pragma once
// Stage "mesh.raster": a height raster (DTM or DSM) to a TriangleMesh in the raster's CRS.
// Vertices sit at pixel centres, x/y from the geotransform (double, not shifted), z the sample.
// Faces are counter-clockwise seen from above (+z).
//
// Nodata: nodata samples put no constraint on the surface and never become vertices (a corner
// that is nodata takes the nearest valid sample's height). Holes::Bridge (default) keeps the
// triangles that span a hole (a linear fill, as a DTM's TIN fill would); Holes::Cut leaves out
// every triangle of which more than half the covered samples are nodata.
//
// Walls (optional): a facet whose height range exceeds wallMinHeight and whose slope exceeds
// wallMinSlopeDeg is made vertical: its upper vertices are duplicated at the facet's lowest
// height (the facet becomes a ground facet), and vertical wall quads close the gaps toward the
// neighbouring facets that keep the upper vertices (the roof). The wall stands at the roof's
// outermost pixel centres. The result stays watertight wherever the input TIN was.
#include <cstdint>
#include <optional>

#include "lisar/core/raster.hpp"
#include "lisar/mesh/greedy_tin.hpp"
#include "lisar/mesh/triangle_mesh.hpp"

namespace lisar {

enum class Holes { Bridge, Cut };

struct WallOptions {
  double minHeight = 2.0;     // m: height range of a facet above which it may become a wall
  double minSlopeDeg = 60.0;  // facets steeper than this (and higher than minHeight) become walls
};

struct RasterMeshOptions {
  GreedyTinOptions tin;  // maxError 1 m, no budget, vertex removal on
  Holes holes = Holes::Bridge;
  bool walls = false;
  WallOptions wall;
  std::int32_t material = 0;               // constant material id when no class raster is given
  const Raster<float>* classes = nullptr;  // material id = class at the face centroid (nearest)
  int tileSize = 0;  // > 0: mesh tiles of tileSize samples (sharing border samples) separately
};

struct RasterMeshReport {
  std::size_t triangles = 0, vertices = 0;
  std::size_t wallTriangles = 0;
  std::size_t cutTriangles = 0;
  std::size_t tiles = 1;
  double maxError = 0, rmsError = 0;  // true vertical error over every valid sample (the TIN)
  std::size_t samples = 0;
  bool budgetReached = false;
  double errorReached = 0;  // the greedy's error when the budget stopped it
  double seconds = 0;       // triangulation time (all tiles)
};

TriangleMesh meshFromRaster(const RasterF& raster, const RasterMeshOptions& options,
                            RasterMeshReport* report = nullptr);

// Makes steep facets of a 2.5-D mesh vertical (see above); returns the wall triangles added.
std::size_t makeWalls(TriangleMesh& mesh, const WallOptions& options);

}  // namespace lisar
