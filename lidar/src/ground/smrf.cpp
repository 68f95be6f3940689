// SMRF: the simple morphological filter of Pingel, Clarke & McBride (2013), "An improved simple
// morphological filter for the terrain classification of airborne LIDAR data", ISPRS J. 77.
// Steps (parameters in SmrfOptions, ground.hpp):
//   1. minimum surface ZImin: lowest candidate per cell (cell size `cell`);
//   2. empty cells inpainted;
//   3. progressive opening with window radius 1..maxWindow/cell cells (octagons, or squares
//      with squareWindows); a cell whose surface the step of radius r lowers by more than slope * r * cell
//      is an object;
//   4. provisional DEM ZIpro: ZImin without objects (and empty cells), inpainted again;
//   5. a point is ground when |z - ZIpro(x, y)| (bilinear) <= threshold + scalar * slope(ZIpro).
// Everything runs in metres (grid relative to the candidates' minimum corner, z relative to
// their lowest point, as float), so feet-based CRSs use the same defaults.
#include <algorithm>
#include <cmath>
#include <limits>

#include "lisar/core/error.hpp"
#include "lisar/lidar/ground.hpp"
#include "lisar/lidar/ground_grid.hpp"

namespace lisar {
namespace {

void checkOption(bool ok, const char* name, double value, const char* rule) {
  if (!ok) throw Error(concat("smrf: ", name, " must be ", rule, " (got ", value, ")"));
}

}  // namespace

std::vector<std::uint8_t> smrfGround(const PointCloud& cloud,
                                     const std::vector<std::uint8_t>& candidates,
                                     const SmrfOptions& o) {
  checkOption(o.cell > 0 && std::isfinite(o.cell), "cell", o.cell, "> 0");
  checkOption(o.slope >= 0 && std::isfinite(o.slope), "slope", o.slope, ">= 0");
  checkOption(o.maxWindow >= 0 && std::isfinite(o.maxWindow), "window", o.maxWindow, ">= 0");
  checkOption(o.threshold >= 0 && std::isfinite(o.threshold), "threshold", o.threshold, ">= 0");
  checkOption(o.scalar >= 0 && std::isfinite(o.scalar), "scalar", o.scalar, ">= 0");
  const std::size_t n = cloud.size();
  LISAR_CHECK(candidates.size() == n);
  std::vector<std::uint8_t> ground(n, 0);

  const double h2m = cloud.crs.horizontalToMetre(), v2m = cloud.crs.verticalToMetre();
  const double cellNative = o.cell / h2m;
  double minX = INFINITY, minY = INFINITY, maxX = -INFINITY, maxY = -INFINITY, minZ = INFINITY;
  std::size_t used = 0;
  auto usable = [&](std::size_t i) {
    return candidates[i] && std::isfinite(cloud.x[i]) && std::isfinite(cloud.y[i]) &&
           std::isfinite(cloud.z[i]);
  };
  for (std::size_t i = 0; i < n; ++i) {
    if (!usable(i)) continue;
    ++used;
    minX = std::min(minX, cloud.x[i]);
    maxX = std::max(maxX, cloud.x[i]);
    minY = std::min(minY, cloud.y[i]);
    maxY = std::max(maxY, cloud.y[i]);
    minZ = std::min(minZ, cloud.z[i]);
  }
  if (used == 0) return ground;
  const double colsD = std::floor((maxX - minX) / cellNative) + 1;
  const double rowsD = std::floor((maxY - minY) / cellNative) + 1;
  if (colsD * rowsD > 4e8)
    throw Error(concat("smrf: a raster of ", colsD, " x ", rowsD, " cells at cell ", o.cell,
                       " m is too large; use a larger cell or tile the input"));
  const int cols = int(colsD), rows = int(rowsD);
  const std::size_t cells = std::size_t(cols) * rows;

  auto cellOf = [&](std::size_t i) {
    const int c = std::min(int((cloud.x[i] - minX) / cellNative), cols - 1);
    const int r = std::min(int((cloud.y[i] - minY) / cellNative), rows - 1);
    return std::size_t(r) * cols + c;
  };
  // 1. Minimum surface (metres above the lowest candidate).
  std::vector<float> zMin(cells, NAN);
  for (std::size_t i = 0; i < n; ++i) {
    if (!usable(i)) continue;
    const float z = float((cloud.z[i] - minZ) * v2m);
    float& cell = zMin[cellOf(i)];
    if (!(cell <= z)) cell = z;  // NaN compares false: the first point fills the cell
  }
  // 2. Inpainting.
  std::vector<float> surface = zMin;
  grid::inpaint(surface, cols, rows);
  const std::vector<float> surface0 = surface;
  // 3. Progressive opening.
  const int maxRadius = int(std::ceil(o.maxWindow / o.cell - 1e-9));
  std::vector<std::uint8_t> object(cells, 0);
  if (o.squareWindows) {
    // Square windows by van Herk / Gil-Werman: O(cells) per radius whatever its size.
    std::vector<float> erosion, opening;
    std::vector<float>& previous = surface;  // surface of the previous step (reused in place)
    for (int radius = 1; radius <= maxRadius; ++radius) {
      grid::erodeSquare(surface0, erosion, cols, rows, radius);
      grid::dilateSquare(erosion, opening, cols, rows, radius);
      const float threshold = float(o.slope * o.cell * radius);
      for (std::size_t c = 0; c < cells; ++c)
        if (previous[c] - opening[c] > threshold) object[c] = 1;
      previous.swap(opening);
    }
  } else {
    // Octagons (near-disks, as Pingel's disk): erosion grows by one step per radius; the
    // dilation back costs `radius` steps, so the whole filter is O(maxRadius^2 / 2) passes.
    std::vector<float> erosion = surface, nextErosion, opening, tmp;
    std::vector<float>& previous = surface;
    for (int radius = 1; radius <= maxRadius; ++radius) {
      grid::erodeStep(erosion, nextErosion, cols, rows, radius);
      erosion.swap(nextErosion);
      opening = erosion;
      for (int k = 1; k <= radius; ++k) {
        grid::dilateStep(opening, tmp, cols, rows, k);
        opening.swap(tmp);
      }
      const float threshold = float(o.slope * o.cell * radius);
      for (std::size_t c = 0; c < cells; ++c)
        if (previous[c] - opening[c] > threshold) object[c] = 1;
      previous.swap(opening);
    }
  }
  // 4. Provisional ground surface.
  std::vector<float> provisional = zMin;
  for (std::size_t c = 0; c < cells; ++c)
    if (object[c]) provisional[c] = NAN;
  if (!grid::inpaint(provisional, cols, rows)) {
    provisional = zMin;  // every cell an object cannot happen (the lowest cell never is)
    grid::inpaint(provisional, cols, rows);
  }
  // 5. Classification by the distance to the provisional surface.
  auto classify = [&](const std::vector<float>& reference) {
    const std::vector<float> slope = grid::slope(reference, cols, rows, o.cell);
    for (std::size_t i = 0; i < n; ++i) {
      if (!usable(i)) continue;
      const double fc = std::clamp((cloud.x[i] - minX) / cellNative - 0.5, 0.0, double(cols - 1));
      const double fr = std::clamp((cloud.y[i] - minY) / cellNative - 0.5, 0.0, double(rows - 1));
      const int c0 = int(fc), r0 = int(fr);
      const int c1 = std::min(c0 + 1, cols - 1), r1 = std::min(r0 + 1, rows - 1);
      const double wc = fc - c0, wr = fr - r0;
      auto at = [&](int c, int r) { return double(reference[std::size_t(r) * cols + c]); };
      const double surfaceZ = (1 - wr) * ((1 - wc) * at(c0, r0) + wc * at(c1, r0)) +
                              wr * ((1 - wc) * at(c0, r1) + wc * at(c1, r1));
      const double z = (cloud.z[i] - minZ) * v2m;
      const double allowed = o.threshold + o.scalar * slope[cellOf(i)];
      ground[i] = std::fabs(z - surfaceZ) <= allowed;
    }
  };
  classify(provisional);
  for (int pass = 0; pass < o.meanPasses; ++pass) {
    // Refinement (a lisar extension, not in Pingel et al.): the minimum surface sits about
    // 1.5 sigma below rough ground (lawns), so its upper tail fails the threshold; the mean of
    // the accepted ground points per cell is an unbiased surface to classify against again.
    std::vector<double> sum(cells, 0.0);
    std::vector<std::uint32_t> count(cells, 0);
    for (std::size_t i = 0; i < n; ++i)
      if (ground[i]) {
        const std::size_t c = cellOf(i);
        sum[c] += (cloud.z[i] - minZ) * v2m;
        ++count[c];
      }
    std::vector<float> mean(cells, NAN);
    for (std::size_t c = 0; c < cells; ++c)
      if (count[c]) mean[c] = float(sum[c] / count[c]);
    if (!grid::inpaint(mean, cols, rows)) break;
    classify(mean);
  }
  return ground;
}

}  // namespace lisar
