#pragma once
// Raster building blocks of the ground filter (row-major float grids, NaN = empty), public so
// they are tested on their own: morphology with a near-disk structuring element and inpainting.
#include <vector>

namespace lisar::grid {

// One step of a growing structuring element: step k (1-based) is a 3x3 cross for odd k and a
// 3x3 square for even k, so r steps make an octagon of radius r (within 6% of a disk). Cells
// outside the grid are ignored (not padded). NaN cells must not be present.
// `threads` (0: all cores) split the rows; the result does not depend on it.
void erodeStep(const std::vector<float>& in, std::vector<float>& out, int cols, int rows, int k,
               int threads = 1);
void dilateStep(const std::vector<float>& in, std::vector<float>& out, int cols, int rows, int k,
                int threads = 1);

// Dilation by the whole octagon of `radius` cells: exactly what dilateStep k = 1..radius gives,
// computed faster (see grid.cpp).
void dilateOctagon(const std::vector<float>& in, std::vector<float>& out, int cols, int rows,
                   int radius, int threads = 1);

// Erosion / dilation with a (2 radius + 1)-cell SQUARE, separable, by the van Herk / Gil-Werman
// algorithm: about 3 comparisons per cell and pass whatever the radius (the octagon steps above
// cost `radius` passes). Cells outside the grid are ignored.
void erodeSquare(const std::vector<float>& in, std::vector<float>& out, int cols, int rows,
                 int radius);
void dilateSquare(const std::vector<float>& in, std::vector<float>& out, int cols, int rows,
                  int radius);

// Morphological opening with the octagon of `radius` cells (erosion then dilation).
std::vector<float> open(const std::vector<float>& in, int cols, int rows, int radius);

// Fills NaN cells smoothly from the data cells (pyramid push-pull: averages down to 1x1, then
// fills each empty cell by bilinear interpolation of the next coarser level, then relaxes the
// filled cells toward harmonic (Laplace) with `relaxIterations` Gauss-Seidel sweeps). Data cells
// are never changed. Returns false (grid untouched) when there is no data cell at all.
bool inpaint(std::vector<float>& values, int cols, int rows, int relaxIterations = 8);

// Slope magnitude (rise over run) per cell by central differences (one-sided at the edges),
// for a grid of spacing `cell` in the same units as the values.
std::vector<float> slope(const std::vector<float>& values, int cols, int rows, double cell);

}  // namespace lisar::grid
