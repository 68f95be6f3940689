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
// Everything runs in metres (z relative to a 256 m multiple below the lowest candidate, as
// float), so feet-based CRSs
// use the same defaults. The grid is aligned to multiples of the cell in native coordinates
// (smrf_raster.hpp), so a crop or a tile of a cloud sees the same cells as the whole cloud.
// Threads (SmrfOptions::threads) split raster rows and point blocks; every cell and every point
// is computed the same way whatever the thread count.
#include <algorithm>
#include <cmath>
#include <limits>

#include "../parallel_rows.hpp"
#include "lisar/core/error.hpp"
#include "lisar/lidar/ground.hpp"
#include "lisar/lidar/ground_grid.hpp"
#include "smrf_raster.hpp"

namespace lisar {
namespace {

void checkOption(bool ok, const char* name, double value, const char* rule) {
  if (!ok) throw Error(concat("smrf: ", name, " must be ", rule, " (got ", value, ")"));
}

constexpr double kMaxCells = 4e8;
constexpr std::size_t kPointBlock = 1 << 15;

// grid::inpaint on a raster whose first cell is the absolute cell (c0, r0), with the push-pull
// pyramid aligned to multiples of kAlign absolute cells: the raster is padded with empty cells
// before its first row and column up to such a multiple, so a tile and the whole cloud group
// the same cells into the same pyramid blocks (the fill of a hole smaller than kAlign cells
// away from the raster's border is then the same whatever the extent). Returns inpaint's result.
constexpr std::int64_t kAlign = 256;
bool inpaintAligned(std::vector<float>& values, int cols, int rows, std::int64_t c0,
                    std::int64_t r0) {
  const int padC = int(((c0 % kAlign) + kAlign) % kAlign);
  const int padR = int(((r0 % kAlign) + kAlign) % kAlign);
  if (padC == 0 && padR == 0) return grid::inpaint(values, cols, rows);
  const int pc = cols + padC, pr = rows + padR;
  std::vector<float> padded(std::size_t(pc) * pr, NAN);
  for (int r = 0; r < rows; ++r)
    std::copy_n(values.data() + std::size_t(r) * cols, cols,
                padded.data() + std::size_t(r + padR) * pc + padC);
  if (!grid::inpaint(padded, pc, pr)) return false;
  for (int r = 0; r < rows; ++r)
    std::copy_n(padded.data() + std::size_t(r + padR) * pc + padC, cols,
                values.data() + std::size_t(r) * cols);
  return true;
}

// Index reflected into [0, n) about the border cells (-1 when n is too small to reflect).
int mirror(int i, int n) {
  if (i < 0) i = -i;
  if (i >= n) i = 2 * n - 2 - i;
  return i >= 0 && i < n ? i : -1;
}

// Low outliers (SmrfOptions::lowOutlierDepth): NaN for every cell lower by more than `depth`
// than the third-lowest filled cell on the ring of `ring` cells around it (4 filled ring cells at
// least; the ring is mirrored at the border). Decided on the input grid only, so the result
// does not depend on the order or threads.
void removeLowOutliers(std::vector<float>& z, int cols, int rows, int ring, float depth,
                              int threads) {
  std::vector<std::pair<int, int>> offsets;
  for (int dy = -ring; dy <= ring; ++dy)
    for (int dx = -ring; dx <= ring; ++dx)
      if (int(std::lround(std::hypot(double(dx), double(dy)))) == ring) offsets.push_back({dx, dy});
  std::vector<std::uint8_t> outlier(z.size(), 0);
  synth::parallelRows(rows, threads, [&](int r) {
    for (int c = 0; c < cols; ++c) {
      const float v = z[std::size_t(r) * cols + c];
      if (std::isnan(v)) continue;
      float low[3] = {INFINITY, INFINITY, INFINITY};
      int filled = 0;
      for (const auto& [dx, dy] : offsets) {
        // Mirrored at the raster's border, so a ditch that runs off the edge still crosses the
        // ring twice (measured: 112 ditch points lost at the edges without it).
        const int cc = mirror(c + dx, cols), rr = mirror(r + dy, rows);
        if (cc < 0 || rr < 0) continue;
        const float w = z[std::size_t(rr) * cols + cc];
        if (std::isnan(w)) continue;
        ++filled;
        if (w < low[2]) {
          low[2] = w;
          if (low[2] < low[1]) std::swap(low[1], low[2]);
          if (low[1] < low[0]) std::swap(low[0], low[1]);
        }
      }
      if (filled >= 4 && v < low[2] - depth) outlier[std::size_t(r) * cols + c] = 1;
    }
  });
  for (std::size_t k = 0; k < z.size(); ++k)
    if (outlier[k]) z[k] = NAN;
}

// Region growing (SmrfOptions::growStep) on the minimum surface: an object cell joins the
// terrain when, in at least two of the 8 directions, the first filled cell (within kReach) is
// terrain and, extrapolated along its own slope (from the next filled cell beyond it in the same
// direction, when that one is terrain; else level), meets the cell within `step`. Only filled
// cells (a candidate in the cell) grow and are grown into: the inpainted values of empty cells
// join a roof to the ground across a gap in coverage (or between sparse points) as a smooth
// ramp the growth would climb (measured: coverage-gaps Type II 3.3 -> 9.2 %, terraces at 2 m
// spacing 1.0 -> 44 %). Rounds: every object
// cell beside the terrain of the previous round is tested against it (decisions of a round do not
// see each other), so the result does not depend on order or threads.
void growTerrain(const std::vector<float>& minimum, const std::vector<std::uint8_t>& deepCut,
                 std::vector<std::uint8_t>& object, int cols, int rows, float step) {
  constexpr int kReach = 3;
  auto terrain = [&](int c, int r) {
    if (c < 0 || r < 0 || c >= cols || r >= rows) return false;
    const std::size_t k = std::size_t(r) * cols + c;
    return !object[k] && !std::isnan(minimum[k]);
  };
  // Along each of the 8 directions: the first filled cell within kReach cells, and when it is
  // terrain, the next filled cell beyond it (again within kReach) for its slope. Sparse points
  // leave empty cells between filled ones; walking over them keeps the growth going where the
  // point spacing exceeds the cell.
  auto filled = [&](int c, int r) {
    return c >= 0 && r >= 0 && c < cols && r < rows &&
           !std::isnan(minimum[std::size_t(r) * cols + c]);
  };
  auto firstFilled = [&](int c, int r, int dx, int dy) {
    for (int j = 1; j <= kReach; ++j)
      if (filled(c + j * dx, r + j * dy)) return j;
    return 0;
  };
  auto accepts = [&](int c, int r) {
    const float v = minimum[std::size_t(r) * cols + c];
    int agree = 0;
    for (int dy = -1; dy <= 1; ++dy)
      for (int dx = -1; dx <= 1; ++dx) {
        if (dx == 0 && dy == 0) continue;
        const int j = firstFilled(c, r, dx, dy);
        if (j == 0 || !terrain(c + j * dx, r + j * dy)) continue;
        const int nc = c + j * dx, nr = r + j * dy;
        const float n = minimum[std::size_t(nr) * cols + nc];
        float predicted = n;
        const int j2 = firstFilled(nc, nr, dx, dy);
        if (j2 > 0 && terrain(nc + j2 * dx, nr + j2 * dy))
          predicted = n + (n - minimum[std::size_t(nr + j2 * dy) * cols + nc + j2 * dx]) *
                              float(j) / float(j2);
        agree += std::fabs(v - predicted) <= step;
      }
    return agree >= 2;
  };
  std::vector<std::size_t> front, next, accepted;
  std::vector<std::uint32_t> queued(object.size(), 0);
  std::uint32_t round = 1;
  for (std::size_t k = 0; k < object.size(); ++k)
    if (object[k] && deepCut[k] && !std::isnan(minimum[k])) front.push_back(k);
  while (!front.empty()) {
    accepted.clear();
    for (const std::size_t k : front)
      if (accepts(int(k % cols), int(k / cols))) accepted.push_back(k);
    for (const std::size_t k : accepted) object[k] = 0;
    ++round;
    next.clear();
    for (const std::size_t k : accepted) {
      const int r = int(k / cols), c = int(k % cols);
      for (int rr = std::max(0, r - kReach); rr <= std::min(rows - 1, r + kReach); ++rr)
        for (int cc = std::max(0, c - kReach); cc <= std::min(cols - 1, c + kReach); ++cc) {
          const std::size_t n = std::size_t(rr) * cols + cc;
          if (object[n] && deepCut[n] && !std::isnan(minimum[n]) && queued[n] != round)
            queued[n] = round, next.push_back(n);
        }
    }
    std::sort(next.begin(), next.end());
    front.swap(next);
  }
}

}  // namespace

namespace detail {

SmrfRaster::SmrfRaster(const SmrfOptions& o, double h2m, double v2m)
    : o_(o), h2m_(h2m), v2m_(v2m) {
  checkOption(o.cell > 0 && std::isfinite(o.cell), "cell", o.cell, "> 0");
  checkOption(o.slope >= 0 && std::isfinite(o.slope), "slope", o.slope, ">= 0");
  checkOption(o.maxWindow >= 0 && std::isfinite(o.maxWindow), "window", o.maxWindow, ">= 0");
  checkOption(o.threshold >= 0 && std::isfinite(o.threshold), "threshold", o.threshold, ">= 0");
  checkOption(o.scalar >= 0 && std::isfinite(o.scalar), "scalar", o.scalar, ">= 0");
  checkOption(o.threads >= 0, "threads", o.threads, ">= 0");
  checkOption(o.lowOutlierDepth >= 0 && std::isfinite(o.lowOutlierDepth), "low outlier depth",
              o.lowOutlierDepth, ">= 0");
  checkOption(o.lowOutlierRing > 0 && std::isfinite(o.lowOutlierRing), "low outlier ring",
              o.lowOutlierRing, "> 0");
  checkOption(o.growStep >= 0 && std::isfinite(o.growStep), "grow step", o.growStep, ">= 0");
  cellNative_ = o.cell / h2m;
  threads_ = o.threads;
}

bool SmrfRaster::usable(const PointCloud& c, const std::vector<std::uint8_t>& cand,
                        std::size_t i) const {
  return cand[i] && std::isfinite(c.x[i]) && std::isfinite(c.y[i]) && std::isfinite(c.z[i]);
}

void SmrfRaster::grow(std::int64_t c0, std::int64_t r0, std::int64_t c1, std::int64_t r1) {
  if (!zmin_.empty()) {
    c0 = std::min(c0, c0_), r0 = std::min(r0, r0_);
    c1 = std::max(c1, c0_ + cols_ - 1), r1 = std::max(r1, r0_ + rows_ - 1);
  }
  const double colsD = double(c1 - c0 + 1), rowsD = double(r1 - r0 + 1);
  if (colsD * rowsD > kMaxCells)
    throw Error(concat("smrf: a raster of ", colsD, " x ", rowsD, " cells at cell ", o_.cell,
                       " m is too large; use a larger cell or tile the input"));
  std::vector<double> next(std::size_t(colsD) * std::size_t(rowsD), NAN);
  for (int r = 0; r < rows_; ++r)
    for (int c = 0; c < cols_; ++c)
      next[std::size_t(r0_ + r - r0) * std::size_t(colsD) + std::size_t(c0_ + c - c0)] =
          zmin_[std::size_t(r) * cols_ + c];
  zmin_.swap(next);
  c0_ = c0, r0_ = r0, cols_ = int(colsD), rows_ = int(rowsD);
}

void SmrfRaster::expect(double minX, double minY, double maxX, double maxY) {
  if (!(std::isfinite(minX) && std::isfinite(minY) && std::isfinite(maxX) &&
        std::isfinite(maxY) && minX <= maxX && minY <= maxY))
    return;
  const auto c0 = std::int64_t(std::floor(minX / cellNative_));
  const auto c1 = std::int64_t(std::floor(maxX / cellNative_));
  const auto r0 = std::int64_t(std::floor(minY / cellNative_));
  const auto r1 = std::int64_t(std::floor(maxY / cellNative_));
  if (double(c1 - c0 + 1) * double(r1 - r0 + 1) <= kMaxCells) grow(c0, r0, c1, r1);
}

void SmrfRaster::addMinimum(const PointCloud& c, const std::vector<std::uint8_t>& cand) {
  LISAR_CHECK(cand.size() == c.size());
  const std::size_t n = c.size();
  std::int64_t c0 = std::numeric_limits<std::int64_t>::max(), r0 = c0;
  std::int64_t c1 = std::numeric_limits<std::int64_t>::min(), r1 = c1;
  bool any = false;
  for (std::size_t i = 0; i < n; ++i) {
    if (!usable(c, cand, i)) continue;
    const double fc = std::floor(c.x[i] / cellNative_), fr = std::floor(c.y[i] / cellNative_);
    if (!(std::fabs(fc) < 1e15 && std::fabs(fr) < 1e15))  // int64 cells, exact in double
      throw Error(concat("smrf: a point at (", c.x[i], ", ", c.y[i],
                         ") is too far from the origin for a ", o_.cell, " m cell"));
    const auto ci = std::int64_t(fc), ri = std::int64_t(fr);
    c0 = std::min(c0, ci), c1 = std::max(c1, ci), r0 = std::min(r0, ri), r1 = std::max(r1, ri);
    any = true;
  }
  if (!any) return;
  if (zmin_.empty() || c0 < c0_ || r0 < r0_ || c1 >= c0_ + cols_ || r1 >= r0_ + rows_)
    grow(c0, r0, c1, r1);
  if (used_ == 0) {
    minC_ = c0, maxC_ = c1, minR_ = r0, maxR_ = r1;
    minZ_ = INFINITY;
  } else {
    minC_ = std::min(minC_, c0), maxC_ = std::max(maxC_, c1);
    minR_ = std::min(minR_, r0), maxR_ = std::max(maxR_, r1);
  }
  for (std::size_t i = 0; i < n; ++i) {
    if (!usable(c, cand, i)) continue;
    ++used_;
    const auto ci = std::int64_t(std::floor(c.x[i] / cellNative_)) - c0_;
    const auto ri = std::int64_t(std::floor(c.y[i] / cellNative_)) - r0_;
    double& cell = zmin_[std::size_t(ri) * cols_ + std::size_t(ci)];
    if (!(cell <= c.z[i])) cell = c.z[i];  // NaN compares false: the first point fills the cell
    minZ_ = std::min(minZ_, c.z[i]);
  }
}

std::size_t SmrfRaster::cellOf(double x, double y) const {
  const auto c = std::clamp<std::int64_t>(std::int64_t(std::floor(x / cellNative_)) - gc0_, 0,
                                          gcols_ - 1);
  const auto r = std::clamp<std::int64_t>(std::int64_t(std::floor(y / cellNative_)) - gr0_, 0,
                                          grows_ - 1);
  return std::size_t(r) * gcols_ + std::size_t(c);
}

void SmrfRaster::build() {
  LISAR_CHECK(used_ > 0);
  gc0_ = minC_, gr0_ = minR_;
  gcols_ = int(maxC_ - minC_ + 1), grows_ = int(maxR_ - minR_ + 1);
  const int cols = gcols_, rows = grows_;
  const std::size_t cells = std::size_t(cols) * rows;
  // Heights in float metres above zRef_: the lowest candidate rounded down to a multiple of
  // 256 m, so a tile and the whole cloud (nearly always) round every z the same way.
  zRef_ = std::floor(minZ_ * v2m_ / 256.0) * 256.0;
  // 1. Minimum surface (metres above zRef_).
  zMinGrid_.assign(cells, NAN);
  for (int r = 0; r < rows; ++r)
    for (int c = 0; c < cols; ++c) {
      const double z = zmin_[std::size_t(gr0_ - r0_ + r) * cols_ + std::size_t(gc0_ - c0_ + c)];
      if (!std::isnan(z)) zMinGrid_[std::size_t(r) * cols + c] = float(z * v2m_ - zRef_);
    }
  std::vector<double>().swap(zmin_);
  // 1b. Low outliers (a lisar extension) leave the minimum surface.
  if (o_.lowOutlierDepth > 0) {
    const int ring = std::max(2, int(std::lround(o_.lowOutlierRing / o_.cell)));
    removeLowOutliers(zMinGrid_, cols, rows, ring, float(o_.lowOutlierDepth), threads_);
  }
  // 2. Inpainting.
  std::vector<float> surface = zMinGrid_;
  inpaintAligned(surface, cols, rows, gc0_, gr0_);
  const std::vector<float> inpainted = o_.growStep > 0 ? surface : std::vector<float>();
  // 3. Progressive opening.
  const int maxRadius = int(std::ceil(o_.maxWindow / o_.cell - 1e-9));
  std::vector<std::uint8_t> object(cells, 0);
  auto flag = [&](const std::vector<float>& previous, const std::vector<float>& opening,
                  int radius) {
    const float threshold = float(o_.slope * o_.cell * radius);
    for (std::size_t c = 0; c < cells; ++c)
      if (previous[c] - opening[c] > threshold) object[c] = 1;
  };
  if (o_.squareWindows) {
    // Square windows by van Herk / Gil-Werman: O(cells) per radius whatever its size.
    const std::vector<float> surface0 = surface;
    std::vector<float> erosion, opening;
    std::vector<float>& previous = surface;  // surface of the previous step (reused in place)
    for (int radius = 1; radius <= maxRadius; ++radius) {
      grid::erodeSquare(surface0, erosion, cols, rows, radius);
      grid::dilateSquare(erosion, opening, cols, rows, radius);
      flag(previous, opening, radius);
      previous.swap(opening);
    }
  } else {
    // Octagons (near-disks, as Pingel's disk): the erosion grows by one step per radius; the
    // dilation back by the whole octagon is decomposed (grid::dilateOctagon: a square by van
    // Herk and a diamond from two diagonal lines), a few passes per radius whatever its size.
    std::vector<float> erosion = surface, nextErosion, opening;
    std::vector<float>& previous = surface;
    for (int radius = 1; radius <= maxRadius; ++radius) {
      grid::erodeStep(erosion, nextErosion, cols, rows, radius, threads_);
      erosion.swap(nextErosion);
      grid::dilateOctagon(erosion, opening, cols, rows, radius, threads_);
      flag(previous, opening, radius);
      previous.swap(opening);
    }
  }
  // 3b. Convex terrain the opening cut joins the terrain again (a lisar extension).
  // Only cells the opening lowered by more than kGrowMinCut and at most kGrowMaxCut grow back:
  // terrain it cut (terrace lobes behind 2-5 m walls, crests, ramps) stands metres above the
  // opening, while a meadow or a crop it flagged is lower than that and stays with SMRF's own
  // threshold (measured on the 300 m city: growing every object cell took Type II from 8.7 to
  // 22 %, low vegetation accepted); taller cuts are buildings and bridge decks far more often
  // than terrain (measured: without the upper bound autzen's objects >= 0.5 m, Type II 15.3 ->
  // 21.2 %, 906 roof points 6-13 m up accepted; the 6 m bridge deck accepted).
  if (o_.growStep > 0) {
    constexpr float kGrowMinCut = 1.0f, kGrowMaxCut = 5.0f;
    const std::vector<float>& opened = surface;  // after the loop: the last (widest) opening
    std::vector<std::uint8_t> deepCut(cells, 0);
    for (std::size_t c = 0; c < cells; ++c) {
      const float cut = inpainted[c] - opened[c];
      deepCut[c] = cut > kGrowMinCut && cut <= kGrowMaxCut;
    }
    growTerrain(zMinGrid_, deepCut, object, cols, rows, float(o_.growStep));
  }
  // 4. Provisional ground surface.
  reference_ = zMinGrid_;
  for (std::size_t c = 0; c < cells; ++c)
    if (object[c]) reference_[c] = NAN;
  if (!inpaintAligned(reference_, cols, rows, gc0_, gr0_)) {
    reference_ = zMinGrid_;  // every cell an object cannot happen (the lowest cell never is)
    inpaintAligned(reference_, cols, rows, gc0_, gr0_);
  }
  slope_ = grid::slope(reference_, cols, rows, o_.cell);
}

void SmrfRaster::classify(const PointCloud& c, const std::vector<std::uint8_t>& cand,
                          std::vector<std::uint8_t>& ground) const {
  LISAR_CHECK(cand.size() == c.size());
  ground.assign(c.size(), 0);
  if (reference_.empty()) return;
  const int cols = gcols_, rows = grows_;
  detail::parallelBlocks(c.size(), threads_, kPointBlock, [&](std::size_t b, std::size_t e) {
    for (std::size_t i = b; i < e; ++i) {
      if (!usable(c, cand, i)) continue;
      const double fc = std::clamp(c.x[i] / cellNative_ - double(gc0_) - 0.5, 0.0,
                                   double(cols - 1));
      const double fr = std::clamp(c.y[i] / cellNative_ - double(gr0_) - 0.5, 0.0,
                                   double(rows - 1));
      const int c0 = int(fc), r0 = int(fr);
      const int c1 = std::min(c0 + 1, cols - 1), r1 = std::min(r0 + 1, rows - 1);
      const double wc = fc - c0, wr = fr - r0;
      auto at = [&](int cc, int rr) { return double(reference_[std::size_t(rr) * cols + cc]); };
      const double surfaceZ = (1 - wr) * ((1 - wc) * at(c0, r0) + wc * at(c1, r0)) +
                              wr * ((1 - wc) * at(c0, r1) + wc * at(c1, r1));
      const double z = c.z[i] * v2m_ - zRef_;
      const double allowed = o_.threshold + o_.scalar * slope_[cellOf(c.x[i], c.y[i])];
      ground[i] = std::fabs(z - surfaceZ) <= allowed;
    }
  });
}

void SmrfRaster::beginMean() {
  meanSum_.assign(reference_.size(), 0.0);
  meanCount_.assign(reference_.size(), 0);
}

void SmrfRaster::addMean(const PointCloud& c, const std::vector<std::uint8_t>& ground) {
  for (std::size_t i = 0; i < c.size(); ++i)
    if (ground[i]) {
      const std::size_t k = cellOf(c.x[i], c.y[i]);
      meanSum_[k] += c.z[i] * v2m_ - zRef_;
      ++meanCount_[k];
    }
}

bool SmrfRaster::endMean() {
  // Refinement (a lisar extension, not in Pingel et al.): the minimum surface sits about
  // 1.5 sigma below rough ground (lawns), so its upper tail fails the threshold; the mean of
  // the accepted ground points per cell is an unbiased surface to classify against again.
  std::vector<float> mean(reference_.size(), NAN);
  for (std::size_t k = 0; k < mean.size(); ++k)
    if (meanCount_[k]) mean[k] = float(meanSum_[k] / meanCount_[k]);
  if (!inpaintAligned(mean, gcols_, grows_, gc0_, gr0_)) return false;
  reference_.swap(mean);
  slope_ = grid::slope(reference_, gcols_, grows_, o_.cell);
  return true;
}

}  // namespace detail

std::vector<std::uint8_t> smrfGround(const PointCloud& cloud,
                                     const std::vector<std::uint8_t>& candidates,
                                     const SmrfOptions& o) {
  detail::SmrfRaster raster(o, cloud.crs.horizontalToMetre(), cloud.crs.verticalToMetre());
  LISAR_CHECK(candidates.size() == cloud.size());
  std::vector<std::uint8_t> ground(cloud.size(), 0);
  raster.addMinimum(cloud, candidates);
  if (raster.empty()) return ground;
  raster.build();
  raster.classify(cloud, candidates, ground);
  for (int pass = 0; pass < o.meanPasses; ++pass) {
    raster.beginMean();
    raster.addMean(cloud, ground);
    if (!raster.endMean()) break;
    raster.classify(cloud, candidates, ground);
  }
  return ground;
}

}  // namespace lisar
