#pragma once
// Iterative height-threshold triangulation of a height raster by greedy insertion
// (Garland & Heckbert 1995): start from two triangles over the extent, keep for every triangle
// its worst-fitting sample (found by rasterizing the triangle over the pixel centres), insert
// the worst sample of the worst triangle, restore the Delaunay property by edge flips, rescan
// only the changed triangles, until every sample lies within maxError of the surface
// vertically or the triangle budget is reached. A second pass removes vertices that the bound
// no longer needs (interior vertices whose star can be re-triangulated within maxError).
//
// Sample convention (the one of fogleman/hmm): sample (col, row) sits at integer coordinates;
// the TIN spans the pixel centres from (0, 0) to (cols-1, rows-1).
// Nodata (NaN) samples put no constraint on the surface: holes are bridged by the TIN.
#include <array>
#include <cstddef>
#include <cstdint>
#include <vector>

namespace lisar {

struct GreedyTinOptions {
  double maxError = 1.0;         // vertical tolerance M (height units, m); must be >= 0
  std::size_t maxTriangles = 0;  // triangle budget; 0: none
  bool removeRedundant = true;   // vertex-removal pass after insertion (fewer triangles)
  // Samples on the raster border are fixed first by a 1-D greedy pass along each edge, so that
  // adjacent tiles that share a border row/column get identical border vertices (no cracks).
  bool seedBorders = false;
};

// A TIN over the pixel grid. Triangles are positively oriented in (col, row) coordinates.
struct PixelTin {
  int cols = 0, rows = 0;
  std::vector<std::array<std::int32_t, 2>> points;  // (col, row)
  std::vector<float> heights;                       // per point
  std::vector<std::array<std::uint32_t, 3>> triangles;
};

struct GreedyTinStats {
  std::size_t insertedVertices = 0;
  std::size_t removedVertices = 0;
  bool budgetReached = false;
  double errorReached = 0;  // the greedy's own max error at stop (<= maxError unless budget)
  double seconds = 0;
};

// heights: rows*cols values, row-major, NaN for nodata. Throws lisar::Error for a raster under
// 2 x 2 samples, a negative maxError, or a raster whose corners have no valid sample anywhere.
PixelTin greedyTin(const float* heights, int cols, int rows, const GreedyTinOptions& options,
                   GreedyTinStats* stats = nullptr);

// The true vertical error of a TIN against the samples, every valid sample counted once
// (pixels on shared edges are assigned by a top-left style rule).
struct TinErrorReport {
  double maxError = 0;
  double rmsError = 0;
  std::size_t samples = 0;     // valid samples measured
  std::size_t covered = 0;     // samples (valid or not) covered by exactly one triangle
  std::size_t worstIndex = 0;  // row*cols + col of the worst sample
};
TinErrorReport measureTinError(const PixelTin& tin, const float* heights);

// Per triangle: the samples it owns (same rule as measureTinError) and how many are valid.
struct TriangleSamples {
  std::uint32_t total = 0, valid = 0;
};
std::vector<TriangleSamples> triangleSamples(const PixelTin& tin, const float* heights);

// Samples a TIN at a pixel position by locating its triangle (slow, for tests and checks).
double interpolateTin(const PixelTin& tin, double col, double row);

}  // namespace lisar
