#include "lisar/roughness/estimate.hpp"


#include <algorithm>
#include <array>
#include <cmath>
#include <numbers>
#include <numeric>

#include "lisar/core/crs.hpp"
#include "lisar/core/error.hpp"
#include "lisar/lidar/extent.hpp"
#include "parallel.hpp"

namespace lisar::roughness {

namespace {

constexpr const char* kStage = "roughness";
constexpr std::uint64_t kPrefetch = 12;  // points fetched ahead in the per-region gather

// Median of v (reordered); v must not be empty.
double medianInPlace(std::vector<double>& v) {
  const std::size_t mid = v.size() / 2;
  std::nth_element(v.begin(), v.begin() + mid, v.end());
  const double upper = v[mid];
  if (v.size() % 2 == 1) return upper;
  const double lower = *std::max_element(v.begin(), v.begin() + mid);
  return 0.5 * (lower + upper);
}

// The median of v[0, n) -- the same value as medianInPlace, exactly -- when it is expected near
// `guess`: one pass keeps the values within guess +- halfWidth and counts those below; when the
// middle ranks fall among the kept ones only they are selected (a few percent of v in the
// envelope refits, where the median moves little between iterations), otherwise all of v is.
// v is not modified; `kept` is scratch space.
// Half-width of medianNear's first window, in MADs of the previous iteration (measured on the
// 300 m city: 0.25 -> 0.05 saved 8 % of the CPU time; a miss retries 8 times wider).
constexpr double kNearWidth = 0.05;
double medianNear(const std::vector<double>& v, double guess, double halfWidth,
                  std::vector<double>& kept) {
  const std::size_t n = v.size(), mid = n / 2, first = n % 2 == 0 ? mid - 1 : mid;
  // A miss retries once with a window 8 times wider before selecting among all of v.
  for (int attempt = 0; attempt < 2 && n >= 64; ++attempt, halfWidth *= 8) {
    const double lo = guess - halfWidth, hi = guess + halfWidth;
    if (!(lo < hi)) break;
    kept.resize(n);
    std::size_t below = 0, count = 0;
    for (std::size_t i = 0; i < n; ++i) {
      const double a = v[i];
      kept[count] = a;
      count += (a >= lo) & (a <= hi);
      below += a < lo;
    }
    if (below <= first && mid < below + count) {
      kept.resize(count);
      const auto at = kept.begin() + std::ptrdiff_t(mid - below);
      std::nth_element(kept.begin(), at, kept.end());
      const double upper = *at;
      if (n % 2 == 1) return upper;
      return 0.5 * (*std::max_element(kept.begin(), at) + upper);
    }
  }
  kept.assign(v.begin(), v.end());
  return medianInPlace(kept);
}

// Linear-interpolated percentile (0..100) of v (reordered); v must not be empty.
double percentileInPlace(std::vector<double>& v, double percentile) {
  const double pos = percentile / 100.0 * double(v.size() - 1);
  const std::size_t lo = std::size_t(std::floor(pos));
  std::nth_element(v.begin(), v.begin() + lo, v.end());
  const double a = v[lo];
  if (lo + 1 >= v.size()) return a;
  const double b = *std::min_element(v.begin() + lo + 1, v.end());
  return a + (pos - double(lo)) * (b - a);
}

void validate(const EstimateOptions& o) {
  if (o.minPoints < 4)
    throw Error(concat(kStage, ": --min-points ", o.minPoints,
                       " is too small (a plane has 3 parameters: at least 4 points)"));
  if (!(o.rangeNoiseM >= 0 && std::isfinite(o.rangeNoiseM)))
    throw Error(concat(kStage, ": --range-noise ", o.rangeNoiseM, " must be >= 0"));
  if (!(o.vegetationShare >= 0 && o.vegetationShare <= 1))
    throw Error(concat(kStage, ": --vegetation-share ", o.vegetationShare, " must be in [0, 1]"));
  if (!(o.canopyPercentile >= 0 && o.canopyPercentile <= 100))
    throw Error(concat(kStage, ": --canopy-percentile ", o.canopyPercentile,
                       " must be in [0, 100]"));
  if (!(o.detrendTileM >= 0 && std::isfinite(o.detrendTileM)))
    throw Error(concat(kStage, ": --detrend-tile ", o.detrendTileM, " must be >= 0"));
  if (o.maxPlanes < 1 || o.maxPlanes > 4)
    throw Error(concat(kStage, ": --max-planes ", o.maxPlanes, " must be 1..4"));
  if (!(o.clipSigmas >= 0 && std::isfinite(o.clipSigmas)))
    throw Error(concat(kStage, ": --clip ", o.clipSigmas, " must be >= 0"));
  if (!(o.canopyMinHeightM >= 0 && std::isfinite(o.canopyMinHeightM)))
    throw Error(concat(kStage, ": --canopy-min-height ", o.canopyMinHeightM, " must be >= 0"));
  if (!(o.canopyMinGapM >= 0 && o.canopyMinGapM <= 100))
    throw Error(concat(kStage, ": --canopy-min-gap ", o.canopyMinGapM, " must be in 0..100 m"));
  if (!(o.canopyCellM >= 0 && std::isfinite(o.canopyCellM)))
    throw Error(concat(kStage, ": --canopy-cell ", o.canopyCellM,
                       " must be >= 0 (0: about 5 first returns a cell)"));
  if (!(o.rasterCellM > 0 && std::isfinite(o.rasterCellM)))
    throw Error(concat(kStage, ": --cell ", o.rasterCellM, " must be a positive size in metres"));
  if (o.regions.kind == RegionKind::Grid && !(o.regions.gridSizeM > 0))
    throw Error(concat(kStage, ": the grid size must be positive"));
  if (o.regions.kind == RegionKind::Polygons && o.polygons.empty())
    throw Error(concat(kStage, ": no polygon regions given"));
  if (o.regions.kind == RegionKind::Labels && o.labels.values.empty())
    throw Error(concat(kStage, ": no label raster given"));
}

struct Extent {
  double minX = INFINITY, minY = INFINITY, maxX = -INFINITY, maxY = -INFINITY;
};

// A north-up grid over the extent with cells aligned to multiples of the cell size.
Raster<std::int32_t> makeGrid(const Extent& e, double cell, const std::string& what,
                              double cellMetres, std::uint64_t maxCells) {
  // A point exactly on the far edge joins the last cell (no extra row or column for it).
  const double originX = std::floor(e.minX / cell) * cell;
  const double originY = std::ceil(e.maxY / cell) * cell;
  const double colsD = std::max(1.0, std::ceil((e.maxX - originX) / cell));
  const double rowsD = std::max(1.0, std::ceil((originY - e.minY) / cell));
  if (!(colsD * rowsD <= double(maxCells)) || colsD > 2e9 || rowsD > 2e9)
    throw Error(concat(kStage, ": ", what, " of ", cellMetres, " m over the cloud's extent needs ",
                       colsD, " x ", rowsD, " = ", colsD * rowsD,
                       " cells, more than the limit of ", maxCells,
                       " (--max-cells); use larger cells or a smaller cloud"));
  Raster<std::int32_t> grid(int(colsD), int(rowsD), -1);
  grid.transform = GeoTransform::northUp(originX, originY, cell);
  grid.nodata = -1;
  return grid;
}

inline int cellIndex(double v, double origin, double invCell, int count) {
  const double f = std::floor((v - origin) * invCell);
  return int(std::clamp(f, 0.0, double(count - 1)));
}

// Uniform bins over the extent listing the polygons whose bounding box overlaps each bin.
struct PolygonIndex {
  struct Item {
    std::uint32_t region;
    const Polygon* polygon;
    double minX, minY, maxX, maxY;
  };
  std::vector<Item> items;
  std::vector<std::vector<std::uint32_t>> bins;  // item indices
  int nx = 1, ny = 1;
  double x0 = 0, y0 = 0, bw = 1, bh = 1;

  PolygonIndex(const std::vector<Region>& regions, const Extent& e) {
    for (std::uint32_t r = 0; r < regions.size(); ++r)
      for (const Polygon& p : regions[r].polygons) {
        Item item{r, &p, INFINITY, INFINITY, -INFINITY, -INFINITY};
        for (const auto& v : p.rings.front()) {
          item.minX = std::min(item.minX, v[0]);
          item.maxX = std::max(item.maxX, v[0]);
          item.minY = std::min(item.minY, v[1]);
          item.maxY = std::max(item.maxY, v[1]);
        }
        items.push_back(item);
      }
    nx = ny = int(std::clamp(std::sqrt(double(items.size())) * 4.0, 1.0, 512.0));
    x0 = e.minX;
    y0 = e.minY;
    bw = std::max((e.maxX - e.minX) / nx, 1e-9);
    bh = std::max((e.maxY - e.minY) / ny, 1e-9);
    bins.resize(std::size_t(nx) * ny);
    for (std::uint32_t i = 0; i < items.size(); ++i) {
      const Item& it = items[i];
      if (it.maxX < e.minX || it.minX > e.maxX || it.maxY < e.minY || it.minY > e.maxY) continue;
      const int c0 = bin(it.minX, x0, bw, nx), c1 = bin(it.maxX, x0, bw, nx);
      const int r0 = bin(it.minY, y0, bh, ny), r1 = bin(it.maxY, y0, bh, ny);
      for (int r = r0; r <= r1; ++r)
        for (int c = c0; c <= c1; ++c) bins[std::size_t(r) * nx + c].push_back(i);
    }
  }
  static int bin(double v, double origin, double size, int n) {
    return int(std::clamp(std::floor((v - origin) / size), 0.0, double(n - 1)));
  }
  // Calls f(region) for every polygon containing (x, y), in file order.
  template <class F>
  void forEachContaining(double x, double y, F&& f) const {
    const auto& list = bins[std::size_t(bin(y, y0, bh, ny)) * nx + bin(x, x0, bw, nx)];
    for (std::uint32_t i : list) {
      const Item& it = items[i];
      if (x < it.minX || x > it.maxX || y < it.minY || y > it.maxY) continue;
      if (polygonContains(*it.polygon, x, y)) f(it.region);
    }
  }
};

// Region membership in compressed form: members[offsets[r] .. offsets[r+1]) are point indices.
struct Membership {
  std::vector<std::uint64_t> offsets;
  detail::BigVector<std::uint32_t> members;
};

// Counting sort of (region, point) pairs given per point as a single region id (or -1), in
// parallel over static chunks of points: each chunk counts its points per region, then writes
// them at its own offsets, so members are in increasing point order within each region whatever
// the thread count.
template <class RegionOf>
Membership membershipFrom(std::size_t n, RegionOf&& regionOf, std::size_t regionCount,
                          int threads) {
  std::size_t chunks = detail::chunkCount(n, threads);
  while (chunks > 1 && chunks * regionCount > 2 * n + (std::size_t(1) << 20)) chunks /= 2;
  std::vector<std::uint32_t> counts(chunks * regionCount, 0);  // chunk-major
  detail::forChunks(n, chunks, threads, [&](std::size_t c, std::size_t b, std::size_t e) {
    std::uint32_t* count = counts.data() + c * regionCount;
    for (std::size_t i = b; i < e; ++i) {
      const std::int64_t r = regionOf(i);
      if (r >= 0) ++count[r];
    }
  });
  Membership m;
  m.offsets.assign(regionCount + 1, 0);
  std::uint64_t pos = 0;
  for (std::size_t r = 0; r < regionCount; ++r) {
    m.offsets[r] = pos;
    for (std::size_t c = 0; c < chunks; ++c) {
      const std::uint32_t k = counts[c * regionCount + r];
      counts[c * regionCount + r] = std::uint32_t(pos);  // the chunk's first slot in region r
      pos += k;
    }
  }
  m.offsets[regionCount] = pos;
  m.members.resize(pos);
  detail::forChunks(n, chunks, threads, [&](std::size_t c, std::size_t b, std::size_t e) {
    std::uint32_t* cursor = counts.data() + c * regionCount;
    for (std::size_t i = b; i < e; ++i) {
      const std::int64_t r = regionOf(i);
      if (r >= 0) m.members[cursor[r]++] = std::uint32_t(i);
    }
  });
  return m;
}
Membership membershipFromIds(const std::vector<std::int32_t>& regionOf, std::size_t regionCount,
                             int threads) {
  return membershipFrom(
      regionOf.size(), [&](std::size_t i) { return std::int64_t(regionOf[i]); }, regionCount,
      threads);
}

// Per point: first-minus-last HAG at the index of a first return whose pulse's last return was
// found (NaN elsewhere). Pulses are grouped by equal GPS time. A file in GPS-time order (as
// scanners write them) is processed in parallel chunks that start where the GPS time changes;
// otherwise the points are sorted by time first (stable: ties keep file order).
using FloatBuffer = detail::BigVector<float>;

FloatBuffer firstMinusLast(const PointCloud& cloud, const FloatBuffer& hag, bool timeSorted,
                           int threads, RoughnessResult& result) {
  const std::size_t n = cloud.size();
  FloatBuffer diff(n);
  detail::forChunks(n, detail::chunkCount(n, threads), threads,
                    [&](std::size_t, std::size_t b, std::size_t e) {
                      std::fill(diff.begin() + std::ptrdiff_t(b), diff.begin() + std::ptrdiff_t(e),
                                std::numeric_limits<float>::quiet_NaN());
                    });
  const auto& rn = cloud.returnNumber;
  const auto& nr = cloud.numberOfReturns;
  const auto& gps = cloud.gpsTime;
  // The pulse of points at[a .. b): returns the unmatched first returns.
  auto pulse = [&](auto&& at, std::size_t a, std::size_t b) -> std::uint64_t {
    int firsts = 0, lasts = 0;
    std::uint32_t first = 0, last = 0;
    for (std::size_t k = a; k < b; ++k) {
      const std::uint32_t i = at(k);
      if (rn[i] == 0 || nr[i] == 0 || rn[i] > nr[i]) continue;
      if (rn[i] == 1 && nr[i] > 1) ++firsts, first = i;
      if (rn[i] == nr[i] && nr[i] > 1) ++lasts, last = i;
    }
    if (firsts == 1) {
      if (lasts == 1 && nr[last] == nr[first]) {
        diff[first] = hag[first] - hag[last];  // NaN when either has no height
        return 0;
      }
      return 1;
    }
    return firsts > 1 ? std::uint64_t(firsts) : 0;  // ambiguous: several pulses, one time
  };
  if (!timeSorted) {
    std::vector<std::uint32_t> order(n);
    std::iota(order.begin(), order.end(), 0u);
    std::stable_sort(order.begin(), order.end(),
                     [&](std::uint32_t a, std::uint32_t b) { return gps[a] < gps[b]; });
    auto at = [&](std::size_t k) { return order[k]; };
    for (std::size_t a = 0; a < n;) {
      std::size_t b = a + 1;
      while (b < n && gps[order[b]] == gps[order[a]]) ++b;
      result.unmatchedPulses += pulse(at, a, b);
      a = b;
    }
    return diff;
  }
  const std::size_t chunks = detail::chunkCount(n, threads);
  std::vector<std::uint64_t> unmatched(chunks, 0);
  auto pulseStart = [&](std::size_t i) {
    while (i > 0 && i < n && gps[i] == gps[i - 1]) ++i;
    return i;
  };
  detail::forChunks(n, chunks, threads, [&](std::size_t c, std::size_t b, std::size_t e) {
    auto at = [](std::size_t k) { return std::uint32_t(k); };
    const std::size_t stop = pulseStart(e);
    for (std::size_t a = pulseStart(b); a < stop;) {
      std::size_t next = a + 1;
      while (next < n && gps[next] == gps[a]) ++next;
      unmatched[c] += pulse(at, a, next);
      a = next;
    }
  });
  for (std::uint64_t u : unmatched) result.unmatchedPulses += u;
  return diff;
}

// Points per m^2 of a region: the points per 1 m cell over the region's interior 1 m cells
// (those whose four neighbours hold points too, so that the outline's partial cells do not
// dilute it), or over every occupied 1 m cell when fewer than 4 are interior. `keyed` is
// scratch space.
double pointDensity(const std::vector<double>& xs, const std::vector<double>& ys,
                    std::vector<std::pair<std::uint64_t, std::size_t>>& keyed) {
  constexpr std::uint64_t kRow = std::uint64_t(1) << 32;
  keyed.clear();
  for (std::size_t k = 0; k < xs.size(); ++k) {
    const auto cx = std::int64_t(std::floor(xs[k] - xs[0])) + (1 << 20);
    const auto cy = std::int64_t(std::floor(ys[k] - ys[0])) + (1 << 20);
    keyed.emplace_back(std::uint64_t(cx) << 32 | std::uint64_t(cy), k);
  }
  std::sort(keyed.begin(), keyed.end());
  std::vector<std::uint64_t> metre;  // occupied 1 m cells and their point counts
  std::vector<double> count;
  for (std::size_t a = 0; a < keyed.size(); ++a) {
    if (a == 0 || keyed[a].first != keyed[a - 1].first)
      metre.push_back(keyed[a].first), count.push_back(0);
    count.back() += 1;
  }
  auto occupied = [&](std::uint64_t key) {
    return std::binary_search(metre.begin(), metre.end(), key);
  };
  double interiorPoints = 0, interiorCells = 0;
  for (std::size_t a = 0; a < metre.size(); ++a)
    if (occupied(metre[a] + 1) && occupied(metre[a] - 1) && occupied(metre[a] + kRow) &&
        occupied(metre[a] - kRow))
      interiorPoints += count[a], interiorCells += 1;
  return interiorCells >= 4 ? interiorPoints / interiorCells
                            : double(xs.size()) / double(std::max<std::size_t>(metre.size(), 1));
}

// The canopy surface of a vegetated region: the highest first return per cell, the cell
// canopyCellM or, with 0, the size that holds about 5 first returns at the region's density
// (first returns per 1 m cell over the region's interior 1 m cells -- those whose four
// neighbours hold returns too, so that the outline's partial cells do not dilute it -- or over
// every occupied 1 m cell when fewer than 4 are interior; 0.7 m at 10 pulses/m^2): fewer
// returns per cell leave the top of a porous crown undersampled, more blur the crown's shape.
// Low cells (top below canopyMinHeightM): a gap in the canopy is at least canopyMinGapM and
// two cells across; the low cells of a block of low cells that wide (gap cores) and the low
// cells next to a core (the rest of the gap, one reconstruction step of the morphological
// opening) count, and so do low cells with no canopy cell beside them (open ground); any
// other low cell next to a canopy cell is a pit or a crown edge -- slanted pulses that reached
// the ground under a crown's rim (up to about the crown base height x tan(scan angle), 1-2 m
// at 20 degrees), pulses through its thin edge, or the outline's cells overlapping its rim --
// and is left out. A canopy cell bordering a counted gap cell straddles the gap's edge: it
// counts as the mixture of its top (share 1 - g) and the mean of its low returns (share g),
// g = (q - p) / (1 - p) clamped to [0, 1], q its share of low first returns, p the share of low first returns in the interior canopy cells (all eight
// neighbours canopy: the crowns' pass-through share). sigma is the standard deviation of these
// cell heights about their mean (the heights are above the ground already: no plane), less the
// variogram's nugget -- the cell-to-cell noise of the top-return depth, 2 g(1) - g(2) with g(k)
// the semivariance of the cell tops at a lag of k cells along the axes -- in quadrature. The
// canopy height is the canopyPercentile-th percentile of the cell tops (unshifted grid).
// Variance and nugget are averaged over 16 grids shifted by quarter cells along each axis (the
// statistic depends on where cell edges fall: crowns are a few cells wide). This is the synth's
// truth: the RMS of the top surface (crowns solid) above the terrain over the region's area,
// gaps included.
struct CanopySurface {
  double sigma = kNaN, sigmaRaw = kNaN, robustSigma = kNaN, height = kNaN;
  std::size_t cells = 0;
};
CanopySurface canopySurface(const std::vector<double>& fx, const std::vector<double>& fy,
                            const std::vector<double>& firstH, const EstimateOptions& options,
                            std::vector<std::pair<std::uint64_t, std::size_t>>& keyed) {
  CanopySurface out;
  constexpr std::uint64_t kRow = std::uint64_t(1) << 32;  // key step of one cell in x
  auto cellKey = [&](std::size_t k, double inv, double sx, double sy) {
    const auto cx = std::int64_t(std::floor((fx[k] - fx[0]) * inv + sx)) + (1 << 20);
    const auto cy = std::int64_t(std::floor((fy[k] - fy[0]) * inv + sy)) + (1 << 20);
    return std::uint64_t(cx) << 32 | std::uint64_t(cy);
  };
  double cell = options.canopyCellM;
  if (!(cell > 0)) {
    const double density = pointDensity(fx, fy, keyed);
    cell = std::clamp(std::sqrt(5.0 / density), 0.25, 5.0);
  }
  const double inv = 1.0 / cell;
  std::vector<std::uint64_t> keys;
  std::vector<double> top, allN, lowN, lowMean, gapShare;
  std::vector<char> canopyCell, core, drop;
  double sumVariance = 0, sumNoise = 0;
  constexpr int kShifts = 4;  // grids shifted by quarter cells along each axis
  for (int shift = 0; shift < kShifts * kShifts; ++shift) {
    const double sx = double(shift % kShifts) / kShifts, sy = double(shift / kShifts) / kShifts;
    keyed.clear();
    for (std::size_t k = 0; k < firstH.size(); ++k) keyed.emplace_back(cellKey(k, inv, sx, sy), k);
    std::sort(keyed.begin(), keyed.end());
    keys.clear(), top.clear(), allN.clear(), lowN.clear(), lowMean.clear();
    for (std::size_t a = 0; a < keyed.size();) {
      std::size_t next = a;
      double best = -INFINITY, low = 0, lowSum = 0;
      for (; next < keyed.size() && keyed[next].first == keyed[a].first; ++next) {
        const double h = firstH[keyed[next].second];
        best = std::max(best, h);
        if (h < options.canopyMinHeightM) low += 1, lowSum += h;
      }
      keys.push_back(keyed[a].first), top.push_back(best);
      allN.push_back(double(next - a)), lowN.push_back(low);
      lowMean.push_back(low > 0 ? lowSum / low : 0.0);
      a = next;
    }
    const std::size_t n = top.size();
    canopyCell.assign(n, 0), core.assign(n, 0), drop.assign(n, 0), gapShare.assign(n, 0.0);
    for (std::size_t a = 0; a < n; ++a) canopyCell[a] = top[a] >= options.canopyMinHeightM;
    // The index of the cell (dx, dy) cells away from cell a, or n when there is none.
    auto neighbour = [&](std::size_t a, int dx, int dy) {
      const std::uint64_t key = keys[a] + std::uint64_t(std::int64_t(dx)) * kRow +
                                std::uint64_t(std::int64_t(dy));
      const auto it = std::lower_bound(keys.begin(), keys.end(), key);
      return it != keys.end() && *it == key ? std::size_t(it - keys.begin()) : n;
    };
    auto lowAt = [&](std::size_t a, int dx, int dy) {
      const std::size_t b = neighbour(a, dx, dy);
      return b < n && !canopyCell[b];
    };
    auto anyNeighbour = [&](std::size_t a, auto&& test) {
      for (int dx = -1; dx <= 1; ++dx)
        for (int dy = -1; dy <= 1; ++dy) {
          const std::size_t b = neighbour(a, dx, dy);
          if ((dx || dy) && b < n && test(b)) return true;
        }
      return false;
    };
    // Gap cores: low cells in a block x block square of low cells (at most 32 cells: the
    // search costs up to block^4 look-ups a low cell; a wider minimum gap is then only as
    // strict as 32 cells).
    const int block =
        int(std::clamp(std::lround(options.canopyMinGapM / cell), long(2), long(32)));
    for (std::size_t a = 0; a < n; ++a)
      for (int cx = 1 - block; cx <= 0 && !canopyCell[a] && !core[a]; ++cx)
        for (int cy = 1 - block; cy <= 0 && !core[a]; ++cy) {
          bool all = true;
          for (int dx = 0; dx < block && all; ++dx)
            for (int dy = 0; dy < block && all; ++dy) all = lowAt(a, cx + dx, cy + dy);
          core[a] = all;
        }
    for (std::size_t a = 0; a < n; ++a)
      drop[a] = !canopyCell[a] && !core[a] &&
                anyNeighbour(a, [&](std::size_t b) { return bool(canopyCell[b]); }) &&
                !anyNeighbour(a, [&](std::size_t b) { return bool(core[b]); });
    // Canopy cells bordering a counted gap: the share of the gap in them.
    double interiorLow = 0, interiorAll = 0;
    for (std::size_t a = 0; a < n; ++a) {
      int canopyNeighbours = 0;
      for (int dx = -1; dx <= 1; ++dx)
        for (int dy = -1; dy <= 1; ++dy) {
          const std::size_t b = neighbour(a, dx, dy);
          canopyNeighbours += (dx || dy) && b < n && canopyCell[b];
        }
      if (canopyCell[a] && canopyNeighbours == 8) interiorLow += lowN[a], interiorAll += allN[a];
    }
    const double pass = interiorAll > 0 ? interiorLow / interiorAll : 0.0;
    if (pass < 1)
      for (std::size_t a = 0; a < n; ++a)
        if (canopyCell[a] && lowN[a] > 0 &&
            anyNeighbour(a, [&](std::size_t b) { return !canopyCell[b] && !drop[b]; }))
          gapShare[a] = std::clamp((lowN[a] / allN[a] - pass) / (1 - pass), 0.0, 1.0);
    // Compaction after every flag is set (the neighbour look-ups need every key).
    std::size_t keep = 0;
    for (std::size_t a = 0; a < n; ++a)
      if (!drop[a]) {
        keys[keep] = keys[a], top[keep] = top[a], gapShare[keep] = gapShare[a];
        lowMean[keep++] = lowMean[a];
      }
    keys.resize(keep), top.resize(keep), gapShare.resize(keep), lowMean.resize(keep);
    if (top.empty()) return out;
    double mean = 0, ss = 0;
    for (std::size_t a = 0; a < keep; ++a)
      mean += (1 - gapShare[a]) * top[a] + gapShare[a] * lowMean[a];
    mean /= double(keep);
    for (std::size_t a = 0; a < keep; ++a)
      ss += (1 - gapShare[a]) * (top[a] - mean) * (top[a] - mean) +
            gapShare[a] * (lowMean[a] - mean) * (lowMean[a] - mean);
    const double variance = ss / double(keep);
    auto semivariance = [&](std::uint64_t lag) {
      double sum = 0, count = 0;
      for (std::size_t a = 0; a < keys.size(); ++a)
        for (const std::uint64_t step : {lag, lag << 32}) {
          const auto it =
              std::lower_bound(keys.begin() + std::ptrdiff_t(a), keys.end(), keys[a] + step);
          if (it == keys.end() || *it != keys[a] + step) continue;
          const double d = top[a] - top[std::size_t(it - keys.begin())];
          sum += 0.5 * d * d, count += 1;
        }
      return count > 0 ? sum / count : kNaN;
    };
    const double g1 = semivariance(1), g2 = semivariance(2);
    const double nugget =
        std::isfinite(g1) && std::isfinite(g2) ? std::max(0.0, 2 * g1 - g2) : 0.0;
    sumVariance += variance, sumNoise += std::min(nugget, variance);
    if (shift == 0) {
      out.cells = top.size();
      std::vector<double> work = top;
      const double median = medianInPlace(work);
      for (double& v : work) v = std::abs(v - median);
      out.robustSigma = 1.4826 * medianInPlace(work);
      out.height = percentileInPlace(top, options.canopyPercentile);
    }
  }
  out.sigmaRaw = std::sqrt(sumVariance / (kShifts * kShifts));
  out.sigma = std::sqrt(std::max(0.0, (sumVariance - sumNoise) / (kShifts * kShifts)));
  return out;
}

}  // namespace

SurfacePoints parseSurfacePoints(const std::string& text) {
  if (text == "first") return SurfacePoints::First;
  if (text == "last") return SurfacePoints::Last;
  if (text == "all") return SurfacePoints::All;
  throw Error(concat("--surface: unknown value '", text, "' (allowed: first, last, all)"));
}

const char* surfacePointsName(SurfacePoints s) {
  switch (s) {
    case SurfacePoints::First: return "first";
    case SurfacePoints::Last: return "last";
    case SurfacePoints::All: break;
  }
  return "all";
}

namespace {
// The plane fit; the robust sigma (two selections over the residuals) only when asked for.
PlaneFit fitPlane(const std::vector<double>& x, const std::vector<double>& y,
                  const std::vector<double>& h, std::vector<double>* residualsOut, bool robust);
}  // namespace

PlaneFit fitPlaneResiduals(const std::vector<double>& x, const std::vector<double>& y,
                           const std::vector<double>& h, std::vector<double>* residualsOut) {
  return fitPlane(x, y, h, residualsOut, true);
}

namespace {
PlaneFit fitPlane(const std::vector<double>& x, const std::vector<double>& y,
                  const std::vector<double>& h, std::vector<double>* residualsOut, bool robust) {
  PlaneFit fit;
  const std::size_t n = h.size();
  if (n == 0) return fit;
  // Shift by the first point so that identical values give exactly zero residuals.
  const double x0 = x[0], y0 = y[0], h0 = h[0];
  double mx = 0, my = 0, mh = 0;
  for (std::size_t i = 0; i < n; ++i) mx += x[i] - x0, my += y[i] - y0, mh += h[i] - h0;
  mx /= double(n), my /= double(n), mh /= double(n);
  double sxx = 0, sxy = 0, syy = 0, sxh = 0, syh = 0;
  for (std::size_t i = 0; i < n; ++i) {
    const double dx = x[i] - x0 - mx, dy = y[i] - y0 - my, dh = h[i] - h0 - mh;
    sxx += dx * dx, sxy += dx * dy, syy += dy * dy, sxh += dx * dh, syh += dy * dh;
  }
  double bx = 0, by = 0;
  const double spread = sxx + syy;
  const double det = sxx * syy - sxy * sxy;
  if (spread <= 1e-20 * double(n)) {
    fit.parameters = 1;  // every point at one location: only the mean is defined
  } else if (det <= 1e-9 * spread * spread) {
    // Collinear points: a line along the direction of largest spread.
    const double angle = 0.5 * std::atan2(2 * sxy, sxx - syy);
    const double ux = std::cos(angle), uy = std::sin(angle);
    const double stt = ux * ux * sxx + 2 * ux * uy * sxy + uy * uy * syy;
    const double sth = ux * sxh + uy * syh;
    const double slope = stt > 0 ? sth / stt : 0.0;
    bx = slope * ux, by = slope * uy;
    fit.parameters = 2;
  } else {
    bx = (syy * sxh - sxy * syh) / det;
    by = (sxx * syh - sxy * sxh) / det;
    fit.parameters = 3;
  }
  std::vector<double> local;
  std::vector<double>& residuals = residualsOut ? *residualsOut : local;
  residuals.resize(n);
  double ssr = 0;
  for (std::size_t i = 0; i < n; ++i) {
    const double r = (h[i] - h0 - mh) - bx * (x[i] - x0 - mx) - by * (y[i] - y0 - my);
    residuals[i] = r;
    ssr += r * r;
  }
  fit.mean = h0 + mh;
  fit.slopeDeg = std::atan(std::hypot(bx, by)) * 180.0 / std::numbers::pi;
  fit.sigma = n > std::size_t(fit.parameters) ? std::sqrt(ssr / double(n - fit.parameters)) : 0.0;
  if (robust) {
    std::vector<double> work = residuals;
    const double med = medianInPlace(work);
    for (double& r : work) r = std::abs(r - med);
    fit.robustSigma = 1.4826 * medianInPlace(work);
  }
  return fit;
}
}  // namespace

namespace {

// Normal-equation sums of a least-squares plane h = c0 + c1 x + c2 y.
struct PlaneSums {
  double n = 0, x = 0, y = 0, h = 0, xx = 0, xy = 0, yy = 0, xh = 0, yh = 0, hh = 0;
  void add(double px, double py, double ph) {
    n += 1, x += px, y += py, h += ph;
    xx += px * px, xy += px * py, yy += py * py, xh += px * ph, yh += py * ph, hh += ph * ph;
  }
  void merge(const PlaneSums& o) {
    n += o.n, x += o.x, y += o.y, h += o.h, xx += o.xx, xy += o.xy, yy += o.yy, xh += o.xh,
        yh += o.yh, hh += o.hh;
  }
};
using Plane3 = std::array<double, 3>;  // c0 + c1 x + c2 y

// The plane of the sums; false when it is not determined (fewer than 3 non-collinear points).
bool solvePlane(const PlaneSums& s, Plane3& c, double* ssr = nullptr) {
  if (s.n < 3) return false;
  const double mx = s.x / s.n, my = s.y / s.n, mh = s.h / s.n;
  const double sxx = s.xx - s.n * mx * mx, syy = s.yy - s.n * my * my, sxy = s.xy - s.n * mx * my;
  const double sxh = s.xh - s.n * mx * mh, syh = s.yh - s.n * my * mh;
  const double spread = sxx + syy, det = sxx * syy - sxy * sxy;
  if (!(spread > 0) || det <= 1e-9 * spread * spread) return false;
  c[1] = (syy * sxh - sxy * syh) / det;
  c[2] = (sxx * syh - sxy * sxh) / det;
  c[0] = mh - c[1] * mx - c[2] * my;
  if (ssr) *ssr = std::max(0.0, (s.hh - s.n * mh * mh) - c[1] * sxh - c[2] * syh);
  return true;
}

// A piecewise-planar envelope: sign +1 the lower envelope min_k plane_k (ridges: a gable or hip
// roof is the minimum of its planes), sign -1 the upper one max_k plane_k (valleys).
inline double envelopeAt(const std::vector<Plane3>& planes, int sign, double x, double y,
                         std::size_t* which) {
  double best = INFINITY;
  std::size_t arg = 0;
  for (std::size_t k = 0; k < planes.size(); ++k) {
    const double v = sign * (planes[k][0] + planes[k][1] * x + planes[k][2] * y);
    if (v < best) best = v, arg = k;
  }
  if (which) *which = arg;
  return sign * best;
}

// Refines the planes of an envelope on the points `active` (coordinates relative to the region):
// each point belongs to the plane that forms the envelope at its (x, y), each plane is refitted
// to its points (Magnani & Boyd's convex piecewise-linear fitting); planes left without points
// are dropped. With clipSigmas > 0 each refit leaves out the points whose residual lies farther
// than clipSigmas robust sigmas from the median residual of the current envelope (a wall or
// ground point inside a roof's outline would pull the plane that owns it far down, and the
// lower envelope then follows it). Writes the residuals h - envelope aligned with `active`.
void refineEnvelope(const std::vector<double>& x, const std::vector<double>& y,
                    const std::vector<double>& h, const std::vector<std::uint32_t>& active,
                    int sign, int iterations, double clipSigmas, std::vector<Plane3>& planes,
                    std::vector<double>& residuals, std::array<double, 2>& medianGuess) {
  // Speed (issue 18: this loop was 85 % of a city's roughness time): the active points are
  // copied once into contiguous arrays, and one pass per iteration computes both the residual
  // and the owning plane (the same planes give both). Same arithmetic, same order of the sums:
  // the results are bitwise those of the two-pass form.
  const std::size_t m = active.size();
  thread_local std::vector<double> ax, ay, ah, res, work, kept;
  // The median and MAD of the residuals where the previous iteration (or call) left them.
  double& prevMed = medianGuess[0];
  double& prevMad = medianGuess[1];
  thread_local std::vector<std::uint8_t> owner, next;
  ax.resize(m), ay.resize(m), ah.resize(m), res.assign(m, 0.0), next.resize(m);
  owner.assign(m, 255);
  for (std::size_t k = 0; k < m; ++k) {
    const std::uint32_t i = active[k];
    ax[k] = x[i], ay[k] = y[i], ah[k] = h[i];
  }
  std::vector<PlaneSums> sums;
  const bool trim = clipSigmas > 0;
  double lastLimit = INFINITY;
  // Residual h - envelope and owner (the first plane forming the envelope) of each point.
  auto evaluateFixed = [&]<std::size_t kCount>(const std::vector<Plane3>& pl) {
    const std::size_t count = kCount > 0 ? kCount : pl.size();
    const double sg = sign;
    for (std::size_t k = 0; k < m; ++k) {
      double best = INFINITY;
      std::uint8_t arg = 0;
      for (std::size_t j = 0; j < count; ++j) {
        const double v = sg * (pl[j][0] + pl[j][1] * ax[k] + pl[j][2] * ay[k]);
        arg = v < best ? std::uint8_t(j) : arg;
        best = v < best ? v : best;
      }
      res[k] = ah[k] - sg * best;
      next[k] = arg;
    }
  };
  auto evaluate = [&](const std::vector<Plane3>& pl) {
    switch (pl.size()) {
      case 2:
        return evaluateFixed.operator()<2>(pl);
      case 3:
        return evaluateFixed.operator()<3>(pl);
      case 4:
        return evaluateFixed.operator()<4>(pl);
      default:
        return evaluateFixed.operator()<0>(pl);
    }
  };
  // Cycles: an iteration is a function of the planes alone (the owners and the limit it
  // compares with are those of the previous planes), and most refits that do not converge
  // alternate between a few plane sets bitwise. When the planes equal those of an earlier
  // iteration s, the rest repeats with period p: after one more iteration (whose convergence
  // test compares with the planes before the cycle) no test can pass that has not failed
  // already, and the planes after the last iteration are those at s + (iterations - s) mod p.
  std::vector<std::vector<Plane3>> history{planes};
  int cycleStart = -1;
  for (int it = 0; it < iterations && !planes.empty(); ++it) {
    if (cycleStart >= 0) {
      const int period = it - 1 - cycleStart;
      planes = history[std::size_t(cycleStart + (iterations - cycleStart) % period)];
      break;
    }
    for (int s = 0; s < it && cycleStart < 0; ++s)
      if (history[std::size_t(s)] == planes) cycleStart = s;
    sums.assign(planes.size(), PlaneSums{});
    bool changed = false;
    double med = 0, limit = INFINITY;
    evaluate(planes);
    if (trim) {
      // Median and MAD near those of the previous iteration (the planes move little).
      const bool near = prevMad > 0;
      med = near ? medianNear(res, prevMed, kNearWidth * prevMad, kept)
                 : (work.assign(res.begin(), res.end()), medianInPlace(work));
      work.resize(m);
      for (std::size_t k = 0; k < m; ++k) work[k] = std::abs(res[k] - med);
      const double mad =
          near ? medianNear(work, prevMad, kNearWidth * prevMad, kept) : medianInPlace(work);
      prevMed = med, prevMad = mad;
      limit = clipSigmas * 1.4826 * mad;
      if (!(limit > 0)) limit = INFINITY;
    }
    for (std::size_t k = 0; k < m; ++k) {
      const std::uint8_t w = next[k];
      if (owner[k] != w) changed = true, owner[k] = w;
      if (!trim || std::abs(res[k] - med) <= limit) sums[w].add(ax[k], ay[k], ah[k]);
    }
    if (!changed && limit == lastLimit) break;
    lastLimit = limit;
    std::vector<Plane3> refit;
    for (std::size_t k = 0; k < planes.size(); ++k) {
      Plane3 c = planes[k];
      if (sums[k].n == 0) continue;  // no point where this plane is the envelope: dropped
      solvePlane(sums[k], c);        // undetermined (< 3 points): kept as it was
      refit.push_back(c);
    }
    if (refit.size() != planes.size()) std::fill(owner.begin(), owner.end(), 255);
    planes.swap(refit);
    history.push_back(planes);
  }
  if (planes.empty()) {
    residuals.resize(m);
    for (std::size_t k = 0; k < m; ++k) residuals[k] = ah[k] - sign * INFINITY;
    return;
  }
  evaluate(planes);
  residuals.assign(res.begin(), res.end());
}

// Planes of the facets of a region's surface, for the envelope's start: a plane per cell (of
// about 2 m for the model gate and the BIC's sample count; finer ones for the starts), the
// cells' gradients clustered into k groups (weighted k-means, farthest-point start:
// deterministic), one plane per group fitted to its cells' points.
struct FacetCells {
  std::vector<PlaneSums> cells;  // valid cells only
  std::vector<std::array<double, 2>> gradient;
  double cellVariance = kNaN;  // median residual variance of the cell planes
  std::size_t occupied = 0;     // cells with points: about the independent samples of the surface
  double cellSize = 0;          // metres
};
// Coordinates relative to (x0, y0); cells of minCell metres or more (at most 4096 cells).
FacetCells facetCells(const std::vector<double>& xa, const std::vector<double>& ya,
                      const std::vector<double>& h, double x0, double y0, double minCell) {
  FacetCells out;
  double minX = INFINITY, minY = INFINITY, maxX = -INFINITY, maxY = -INFINITY;
  out.cellSize = 0;
  for (std::size_t i = 0; i < h.size(); ++i) {
    const double x = xa[i] - x0, y = ya[i] - y0;
    minX = std::min(minX, x), maxX = std::max(maxX, x);
    minY = std::min(minY, y), maxY = std::max(maxY, y);
  }
  const double area = (maxX - minX) * (maxY - minY);
  const double cell = std::max(minCell, std::sqrt(area / 4096.0));
  out.cellSize = cell;
  const int cols = std::max(1, int((maxX - minX) / cell) + 1);
  const int rows = std::max(1, int((maxY - minY) / cell) + 1);
  thread_local std::vector<PlaneSums> grid;
  grid.assign(std::size_t(cols) * rows, PlaneSums{});
  for (std::size_t i = 0; i < h.size(); ++i) {
    const double x = xa[i] - x0, y = ya[i] - y0;
    const int c = std::min(cols - 1, int((x - minX) / cell));
    const int r = std::min(rows - 1, int((y - minY) / cell));
    grid[std::size_t(r) * cols + c].add(x, y, h[i]);
  }
  std::vector<double> variance;
  for (const PlaneSums& s : grid) {
    out.occupied += s.n > 0;
    Plane3 c;
    double ssr = 0;
    if (s.n < 6 || !solvePlane(s, c, &ssr)) continue;
    out.cells.push_back(s);
    out.gradient.push_back({c[1], c[2]});
    variance.push_back(ssr / (s.n - 3));
  }
  // Cells far below the others (the ground or a wall seen beside a roof, inside the region's
  // outline): below Tukey's lower fence Q1 - 1.5 IQR of the cells' mean heights, no facet (a
  // flat plane at the ground would be the lower envelope everywhere).
  if (out.cells.size() >= 4) {
    std::vector<double> means;
    for (const PlaneSums& c : out.cells) means.push_back(c.h / c.n);
    std::vector<double> q = means;
    const double q1 = percentileInPlace(q, 25.0), q3 = percentileInPlace(q, 75.0);
    const double fence = q1 - 1.5 * (q3 - q1);
    std::size_t keep = 0;
    for (std::size_t k = 0; k < out.cells.size(); ++k)
      if (means[k] >= fence)
        out.cells[keep] = out.cells[k], out.gradient[keep] = out.gradient[k], variance[keep++] = variance[k];
    out.cells.resize(keep), out.gradient.resize(keep), variance.resize(keep);
  }
  // Cells across a wall, a ridge or an edge (much rougher than the typical cell) give no facet.
  if (!variance.empty()) {
    std::vector<double> v = variance;
    out.cellVariance = medianInPlace(v);
    const double limit = 4.0 * out.cellVariance;
    std::size_t keep = 0;
    for (std::size_t k = 0; k < variance.size(); ++k)
      if (variance[k] <= limit) out.cells[keep] = out.cells[k], out.gradient[keep++] = out.gradient[k];
    out.cells.resize(keep), out.gradient.resize(keep);
  }
  return out;
}

std::vector<Plane3> facetPlanes(const FacetCells& f, int k) {
  const std::size_t m = f.cells.size();
  std::vector<Plane3> planes;
  if (m < std::size_t(k)) return planes;
  auto dist2 = [](const std::array<double, 2>& a, const std::array<double, 2>& b) {
    return (a[0] - b[0]) * (a[0] - b[0]) + (a[1] - b[1]) * (a[1] - b[1]);
  };
  std::array<double, 2> mean{0, 0};
  double weight = 0;
  for (std::size_t c = 0; c < m; ++c)
    mean[0] += f.cells[c].n * f.gradient[c][0], mean[1] += f.cells[c].n * f.gradient[c][1],
        weight += f.cells[c].n;
  mean[0] /= weight, mean[1] /= weight;
  // Farthest-point starts (deterministic): the first centre is the gradient farthest from the
  // mean, or that of one of a few evenly spaced cells; each next one the gradient farthest from
  // the centres so far. The clustering with the smallest within-group spread wins.
  std::vector<int> bestGroup;
  double bestSpread = INFINITY;
  for (int startIndex = 0; startIndex < 4; ++startIndex) {
  std::vector<std::array<double, 2>> centres;
  std::vector<double> nearest(m, INFINITY);
  for (int j = 0; j < k; ++j) {
    std::size_t far = 0;
    double farD = -1;
    if (j == 0 && startIndex > 0) {
      far = std::size_t(startIndex - 1) * m / 3;
    } else {
      for (std::size_t c = 0; c < m; ++c) {
        const double d = j == 0 ? dist2(f.gradient[c], mean) : nearest[c];
        if (d > farD) farD = d, far = c;
      }
    }
    centres.push_back(f.gradient[far]);
    for (std::size_t c = 0; c < m; ++c)
      nearest[c] = std::min(nearest[c], dist2(f.gradient[c], centres.back()));
  }
  std::vector<int> group(m, -1);
  for (int it = 0; it < 20; ++it) {
    bool changed = false;
    for (std::size_t c = 0; c < m; ++c) {
      int best = 0;
      for (int j = 1; j < k; ++j)
        if (dist2(f.gradient[c], centres[j]) < dist2(f.gradient[c], centres[best])) best = j;
      if (group[c] != best) changed = true, group[c] = best;
    }
    if (!changed) break;
    std::vector<std::array<double, 3>> acc(k, {0, 0, 0});
    for (std::size_t c = 0; c < m; ++c) {
      auto& a = acc[group[c]];
      a[0] += f.cells[c].n * f.gradient[c][0], a[1] += f.cells[c].n * f.gradient[c][1];
      a[2] += f.cells[c].n;
    }
    for (int j = 0; j < k; ++j)
      if (acc[j][2] > 0) centres[j] = {acc[j][0] / acc[j][2], acc[j][1] / acc[j][2]};
  }
  double spread = 0;
  for (std::size_t c = 0; c < m; ++c) spread += f.cells[c].n * dist2(f.gradient[c], centres[group[c]]);
  if (spread < bestSpread) bestSpread = spread, bestGroup = group;
  }
  std::vector<PlaneSums> sums(k);
  for (std::size_t c = 0; c < m; ++c) sums[bestGroup[c]].merge(f.cells[c]);
  for (int j = 0; j < k; ++j) {
    Plane3 c;
    if (solvePlane(sums[j], c)) planes.push_back(c);
  }
  return planes;
}

// One detrending model run with outlier clipping: fit on the active points, drop residuals
// beyond clipSigmas x the robust sigma from the median, refit (up to 5 rounds). fit(active,
// used, residuals) fills the points it used and their residuals and returns the parameters.
struct ClippedFit {
  double ssr = 0, dof = 0, robustSigma = kNaN;
  double limit = INFINITY;  // the last clipping limit (distance from the median residual)
  std::uint64_t used = 0;
  int parameters = 0;
  bool any = false;
  bool abandoned = false;  // stopped by the caller's `abandon` after a round
};
struct NeverAbandon {
  bool operator()(int) const { return false; }
};
template <class Fit, class Abandon = NeverAbandon>
ClippedFit fitWithClipping(std::size_t n, double clipSigmas, Fit&& fit, Abandon&& abandon = {},
                           std::array<double, 2>* medianGuess = nullptr) {
  ClippedFit out;
  std::vector<std::uint32_t> active(n), used, keep;
  std::iota(active.begin(), active.end(), 0u);
  std::vector<double> residuals, work, kept;
  for (int round = 0; round < 6; ++round) {
    used.clear();
    residuals.clear();
    out.parameters = fit(round, active, used, residuals);
    if (abandon(round)) {
      out.abandoned = true;
      return out;
    }
    out.ssr = 0;
    for (double r : residuals) out.ssr += r * r;
    out.dof = double(residuals.size()) - std::min<double>(double(residuals.size()), out.parameters);
    out.used = used.size();
    out.any = !residuals.empty();
    if (residuals.empty()) break;
    // Exact medians either way; near the guess (where the envelope refit left them) they cost
    // a pass and a small selection.
    const bool near = medianGuess && (*medianGuess)[1] > 0;
    const double med =
        near ? medianNear(residuals, (*medianGuess)[0], kNearWidth * (*medianGuess)[1], kept)
             : (work = residuals, medianInPlace(work));
    work.resize(residuals.size());
    for (std::size_t k = 0; k < residuals.size(); ++k) work[k] = std::abs(residuals[k] - med);
    const double mad =
        near ? medianNear(work, (*medianGuess)[1], kNearWidth * (*medianGuess)[1], kept)
             : medianInPlace(work);
    if (medianGuess) *medianGuess = {med, mad};
    const double robust = 1.4826 * mad;
    if (round == 0) out.robustSigma = robust;
    if (clipSigmas <= 0 || !(robust > 0) || round == 5) break;
    const double limit = clipSigmas * robust;
    out.limit = limit;
    keep.clear();
    for (std::size_t k = 0; k < used.size(); ++k)
      if (std::abs(residuals[k] - med) <= limit) keep.push_back(used[k]);
    if (keep.size() == used.size()) break;
    active.swap(keep);
  }
  return out;
}

}  // namespace

SurfaceFit fitRegionSurface(const std::vector<double>& x, const std::vector<double>& y,
                            const std::vector<double>& h, double tileM, double clipSigmas,
                            int maxPlanes) {
  SurfaceFit out;
  const std::size_t n = h.size();
  if (n == 0) return out;
  std::vector<double> gx, gy, gh, gr;
  // The whole region's plane: mean height and slope (its residuals are the plane's first round).
  const PlaneFit whole = fitPlane(x, y, h, tileM > 0 ? nullptr : &gr, false);
  out.mean = whole.mean;
  out.slopeDeg = whole.slopeDeg;
  auto finish = [&](const ClippedFit& f, int planes, int envelope) {
    out.used = f.used;
    out.clipped = n - f.used;
    out.robustSigma = f.robustSigma;
    out.planes = planes;
    out.envelope = envelope;
    out.sigma = f.dof > 0 ? std::sqrt(f.ssr / f.dof) : (f.any ? 0.0 : kNaN);
  };
  if (tileM > 0) {
    // One plane per tile at multiples of the tile size (coordinates in metres: tiles line up);
    // tiles with fewer than 4 points are left out.
    std::vector<std::pair<std::uint64_t, std::uint32_t>> keyed;
    std::size_t tiles = 0;
    const ClippedFit f = fitWithClipping(
        n, clipSigmas,
        [&](int, const std::vector<std::uint32_t>& active, std::vector<std::uint32_t>& used,
            std::vector<double>& residuals) {
          keyed.clear();
          for (std::uint32_t i : active) {
            const auto tx = std::uint32_t(std::int64_t(std::floor(x[i] / tileM)));
            const auto ty = std::uint32_t(std::int64_t(std::floor(y[i] / tileM)));
            keyed.emplace_back(std::uint64_t(tx) << 32 | std::uint64_t(ty), i);
          }
          std::sort(keyed.begin(), keyed.end());
          int parameters = 0;
          tiles = 0;
          for (std::size_t a = 0; a < keyed.size();) {
            std::size_t b = a;
            while (b < keyed.size() && keyed[b].first == keyed[a].first) ++b;
            if (b - a >= 4) {
              gx.clear(), gy.clear(), gh.clear();
              for (std::size_t k = a; k < b; ++k) {
                const std::uint32_t i = keyed[k].second;
                gx.push_back(x[i]), gy.push_back(y[i]), gh.push_back(h[i]);
                used.push_back(i);
              }
              const PlaneFit fit = fitPlane(gx, gy, gh, &gr, false);
              residuals.insert(residuals.end(), gr.begin(), gr.end());
              parameters += fit.parameters;
              ++tiles;
            }
            a = b;
          }
          return parameters;
        });
    finish(f, int(tiles), 0);
    return out;
  }
  // One plane per region.
  auto planeFit = [&](int round, const std::vector<std::uint32_t>& active,
                      std::vector<std::uint32_t>& used, std::vector<double>& residuals) {
    used = active;
    if (round == 0) {  // the whole region's fit above (no copy)
      residuals.swap(gr);
      return whole.parameters;
    }
    gx.clear(), gy.clear(), gh.clear();
    for (std::uint32_t i : active) gx.push_back(x[i]), gy.push_back(y[i]), gh.push_back(h[i]);
    return fitPlane(gx, gy, gh, &residuals, false).parameters;
  };
  const ClippedFit plane = fitWithClipping(n, clipSigmas, planeFit);
  finish(plane, 1, 0);
  if (maxPlanes <= 1 || n < 24) return out;

  // Piecewise-planar envelopes of 2..maxPlanes planes compete with the plane by the Bayesian
  // information criterion m ln(SSR / used) + parameters ln m, with m the effective number of
  // samples: the occupied ~2 m cells, not the points (a rough surface's residuals are
  // correlated over its correlation length; counting every point would reward fitting the
  // roughness itself). Tried only when the plane leaves structure that local planes do not: its
  // residual variance is more than twice the median variance of ~2 m cell planes (a rough but
  // flat surface stays near 1; a pitched roof is hundreds).
  const FacetCells cells = facetCells(x, y, h, x[0], y[0], 2.0);
  const double planeVariance = plane.dof > 0 ? plane.ssr / plane.dof : 0.0;
  if (!(cells.cellVariance >= 0) || !(planeVariance > 2.0 * cells.cellVariance)) return out;
  std::vector<double> lx(n), ly(n);
  for (std::size_t i = 0; i < n; ++i) lx[i] = x[i] - x[0], ly[i] = y[i] - y[0];
  const double samples = double(std::min<std::size_t>(n, cells.occupied));
  // Starts for the envelopes (the fit is not convex: it needs good starts): the facet planes
  // from cells holding about 10 and about 20 points (at least 6 make a plane; the facets of a
  // small roof, a hip's end triangles, need cells smaller than 2 m) and from the ~2 m cells;
  // each start is refined and the best score wins.
  std::vector<std::pair<std::uint64_t, std::size_t>> keyed;
  const double density = pointDensity(x, y, keyed);
  std::vector<FacetCells> startCells;
  startCells.push_back(facetCells(x, y, h, x[0], y[0], std::sqrt(10.0 / density)));
  startCells.push_back(facetCells(x, y, h, x[0], y[0], std::sqrt(20.0 / density)));
  startCells.push_back(cells);
  // The loss over every point: a clipped point counts as a residual at the clipping limit (a
  // model must not win by calling the surface it misfits outliers).
  auto score = [&](const ClippedFit& f) {
    const double loss = f.ssr + double(n - f.used) * (std::isfinite(f.limit) ? f.limit * f.limit : 0.0);
    return loss > 0 ? samples * std::log(loss / double(n)) + f.parameters * std::log(samples)
                    : -INFINITY;
  };
  double best = score(plane);
  // Envelope runs whose planes after the first clipping round are bitwise those of an earlier
  // run of the same sign (another start or k converging to the same fixed point) would repeat
  // that run exactly (round 0 uses every point; the rest follows from the planes): they are
  // stopped there, and their score, equal to the earlier one, could not have won (strict <).
  std::vector<std::pair<int, std::vector<Plane3>>> firstRounds;
  for (int k = 2; k <= std::min(maxPlanes, 4); ++k) {
    std::vector<std::vector<Plane3>> starts;
    for (const FacetCells& fc : startCells) {
      std::vector<Plane3> start = facetPlanes(fc, k);
      if (int(start.size()) == k && std::find(starts.begin(), starts.end(), start) == starts.end())
        starts.push_back(std::move(start));
    }
    if (starts.empty()) break;
    for (const std::vector<Plane3>& start : starts)
      for (int sign : {1, -1}) {
        std::vector<Plane3> planes = start;
        std::array<double, 2> medianGuess{0.0, 0.0};
        const ClippedFit f = fitWithClipping(
            n, clipSigmas,
            [&](int round, const std::vector<std::uint32_t>& active,
                std::vector<std::uint32_t>& used, std::vector<double>& residuals) {
              used = active;
              refineEnvelope(lx, ly, h, active, sign, round == 0 ? 30 : 8, clipSigmas, planes,
                             residuals, medianGuess);
              return 3 * int(planes.size());
            },
            [&](int round) {
              if (round != 0) return false;
              for (const auto& [s, p] : firstRounds)
                if (s == sign && p == planes) return true;
              firstRounds.emplace_back(sign, planes);
              return false;
            },
            &medianGuess);
        if (f.abandoned) continue;
        if (planes.size() < 2) continue;  // collapsed to one plane: the plane model's job
        const double s = score(f);
        if (s < best) best = s, finish(f, int(planes.size()), sign);
      }
  }
  return out;
}

RoughnessResult estimateRoughness(const PointCloud& cloud, const RasterF* dtm,
                                  const EstimateOptions& options) {
  validate(options);
  RoughnessResult result;
  result.kind = options.regions.kind;
  result.crsWkt = cloud.crs.wkt();
  const std::size_t n = cloud.size();
  result.totalPoints = n;
  if (n == 0) throw Error(concat(kStage, ": the point cloud is empty"));
  if (n >= std::size_t(std::numeric_limits<std::uint32_t>::max()))
    throw Error(concat(kStage, ": more than 2^32 points in one cloud: process it in tiles"));
  const int threads = detail::threadCount(options.threads);
  const double hToM = cloud.crs.horizontalToMetre(), vToM = cloud.crs.verticalToMetre();
  result.hToMetre = hToM;

  // One parallel scan: finite coordinates, the extent, malformed return numbers, GPS-time
  // order and range; per static chunk, combined in chunk order (thread-count independent).
  const bool returns = cloud.hasReturns(), hasGps = cloud.hasGpsTime();
  struct Scan {
    Extent extent;
    std::size_t firstBad = std::numeric_limits<std::size_t>::max();
    std::uint64_t badReturns = 0;
    double tMin = INFINITY, tMax = -INFINITY;
    bool sorted = true;
  };
  const std::size_t chunks = detail::chunkCount(n, threads);
  std::vector<Scan> scans(chunks);
  detail::forChunks(n, chunks, threads, [&](std::size_t c, std::size_t b, std::size_t e) {
    Scan& sc = scans[c];
    for (std::size_t i = b; i < e; ++i) {
      const double x = cloud.x[i], y = cloud.y[i];
      if (!std::isfinite(x) || !std::isfinite(y) || !std::isfinite(cloud.z[i])) {
        sc.firstBad = std::min(sc.firstBad, i);
        break;
      }
      sc.extent.minX = std::min(sc.extent.minX, x), sc.extent.maxX = std::max(sc.extent.maxX, x);
      sc.extent.minY = std::min(sc.extent.minY, y), sc.extent.maxY = std::max(sc.extent.maxY, y);
    }
    if (returns)
      for (std::size_t i = b; i < e; ++i) {
        const auto rn = cloud.returnNumber[i], nr = cloud.numberOfReturns[i];
        sc.badReturns += rn == 0 || nr == 0 || rn > nr;
      }
    if (hasGps)
      for (std::size_t i = b; i < e; ++i) {
        const double t = cloud.gpsTime[i];
        sc.tMin = std::min(sc.tMin, t), sc.tMax = std::max(sc.tMax, t);
        if (i > 0 && t < cloud.gpsTime[i - 1]) sc.sorted = false;
      }
  });
  Extent extent;
  double tMin = INFINITY, tMax = -INFINITY;
  bool timeSorted = true;
  for (const Scan& sc : scans) {
    if (sc.firstBad < n) {
      const std::size_t i = sc.firstBad;
      throw Error(concat(kStage, ": point ", i, ": non-finite coordinate (", cloud.x[i], ", ",
                         cloud.y[i], ", ", cloud.z[i], ")"));
    }
    extent.minX = std::min(extent.minX, sc.extent.minX);
    extent.maxX = std::max(extent.maxX, sc.extent.maxX);
    extent.minY = std::min(extent.minY, sc.extent.minY);
    extent.maxY = std::max(extent.maxY, sc.extent.maxY);
    result.badReturnNumbers += sc.badReturns;
    tMin = std::min(tMin, sc.tMin), tMax = std::max(tMax, sc.tMax);
    timeSorted = timeSorted && sc.sorted;
  }
  // The grids span the points that matter: noise classes and far outliers (one noise point 15 km
  // away made a 15 km grid) neither stretch them nor join a region.
  const RobustExtent robust = robustXyExtent(cloud);
  const bool screened = robust.noise + robust.outliers > 0 && robust.noise + robust.outliers < n;
  if (screened) {
    extent = {robust.minX, robust.minY, robust.maxX, robust.maxY};
    result.noisePoints = robust.noise;
    result.outlierPoints = robust.outliers;
  }
  auto leftOut = [&](std::size_t i) {
    return screened && (!robust.accepts(cloud.x[i], cloud.y[i]) ||
                        (cloud.hasClassification() && isNoiseClass(cloud.classification[i])));
  };

  // Height above ground, metres.
  FloatBuffer hag(n);  // every element written below
  std::vector<std::uint64_t> noHeight(chunks, 0);
  if (dtm) {
    if (!dtm->crsWkt.empty() && !cloud.crs.empty() && !sameHorizontalCrs(dtm->crsWkt, cloud.crs.wkt()))
      throw Error(concat(kStage, ": the DTM's CRS differs from the point cloud's (",
                         cloud.crs.name(), "); resample the DTM into the cloud's CRS"));
    result.heightSource = "dtm";
    detail::forChunks(n, chunks, threads, [&](std::size_t c, std::size_t b, std::size_t e) {
      for (std::size_t i = b; i < e; ++i) {
        const auto ground = sampleBilinear(*dtm, cloud.x[i], cloud.y[i]);
        hag[i] = ground ? float((cloud.z[i] - *ground) * vToM)
                        : std::numeric_limits<float>::quiet_NaN();
        noHeight[c] += !ground;
      }
    });
  } else if (const ExtraDimension* extra = cloud.findExtra("HeightAboveGround")) {
    result.heightSource = "HeightAboveGround";
    detail::forChunks(n, chunks, threads, [&](std::size_t c, std::size_t b, std::size_t e) {
      for (std::size_t i = b; i < e; ++i) {
        const double v = extra->values[i];
        const bool none = (extra->noData && v == *extra->noData) || !std::isfinite(v);
        hag[i] = none ? std::numeric_limits<float>::quiet_NaN() : float(v);
        noHeight[c] += none;
      }
    });
  } else {
    throw Error(concat(kStage, ": no height above ground: give a DTM (--dtm) or a cloud"
                               " normalized by `lisar normalize` (HeightAboveGround)"));
  }
  for (std::uint64_t k : noHeight) result.pointsWithoutHeight += k;

  // Returns and pulses.
  result.returnsAvailable = returns;
  FloatBuffer flDiff;
  if (!result.returnsAvailable) {
    result.firstLastNote = "the cloud has no return numbers";
  } else if (!hasGps) {
    result.firstLastNote = "the cloud has no GPS times";
  } else if (n > 1 && tMin == tMax) {
    result.firstLastNote = "every GPS time is the same: pulses cannot be told apart";
  } else {
    flDiff = firstMinusLast(cloud, hag, timeSorted, threads, result);
    result.firstLastAvailable = true;
  }

  // Regions and membership.
  Membership membership;
  if (options.regions.kind == RegionKind::Grid) {
    const double cell = options.regions.gridSizeM / hToM;
    Raster<std::int32_t> grid = makeGrid(extent, cell, concat("grid:", options.regions.gridSizeM),
                                         options.regions.gridSizeM, options.maxRasterCells);
    const double ox = grid.transform.t[0], oy = grid.transform.t[3], inv = 1.0 / cell;
    // Membership per cell (the cell computed in both passes of the counting sort: cheaper than
    // storing it); the non-empty cells become the regions, row-major.
    membership = membershipFrom(
        n,
        [&](std::size_t i) {
          if (leftOut(i)) return std::int64_t(-1);
          const int c = cellIndex(cloud.x[i], ox, inv, grid.cols);
          const int r = cellIndex(oy - cloud.y[i], 0.0, inv, grid.rows);
          return std::int64_t(r) * grid.cols + c;
        },
        grid.values.size(), threads);
    std::vector<std::uint64_t> offsets{0};
    std::int32_t next = 0;
    for (std::size_t c = 0; c < grid.values.size(); ++c) {
      if (membership.offsets[c + 1] == membership.offsets[c]) continue;
      grid.values[c] = next++;
      offsets.push_back(membership.offsets[c + 1]);
      Region region;
      region.gridCol = int(c % std::size_t(grid.cols));
      region.gridRow = int(c / std::size_t(grid.cols));
      region.id = concat(region.gridCol, "_", region.gridRow);
      result.regions.push_back(std::move(region));
    }
    membership.offsets.swap(offsets);
    result.regionRaster = std::move(grid);
  } else if (options.regions.kind == RegionKind::Classes) {
    if (!cloud.hasClassification())
      throw Error(concat(kStage, ": --regions classes: the point cloud has no classification"));
    std::array<std::int32_t, 256> regionOfClass;
    regionOfClass.fill(-1);
    for (std::uint8_t c : cloud.classification) regionOfClass[c] = 0;
    for (int c = 0; c < 256; ++c) {
      if (regionOfClass[c] < 0) continue;
      regionOfClass[c] = std::int32_t(result.regions.size());
      Region region;
      region.id = std::to_string(c);
      region.name = lasClassName(c);
      region.lasClass = c;
      result.regions.push_back(std::move(region));
    }
    std::vector<std::int32_t> regionOf(n);
    for (std::size_t i = 0; i < n; ++i) regionOf[i] = regionOfClass[cloud.classification[i]];
    membership = membershipFromIds(regionOf, result.regions.size(), threads);
    // Raster: the most frequent class among each cell's surface points (first returns).
    const double cell = options.rasterCellM / hToM;
    Raster<std::int32_t> grid = makeGrid(extent, cell, concat("--cell ", options.rasterCellM),
                                         options.rasterCellM, options.maxRasterCells);
    const double ox = grid.transform.t[0], oy = grid.transform.t[3], inv = 1.0 / cell;
    std::vector<std::uint64_t> keys;
    keys.reserve(n);
    for (std::size_t i = 0; i < n; ++i) {
      if (cloud.hasReturns() && cloud.returnNumber[i] != 1) continue;
      if (leftOut(i)) continue;
      const std::uint64_t c = std::uint64_t(cellIndex(cloud.x[i], ox, inv, grid.cols)) +
                              std::uint64_t(cellIndex(oy - cloud.y[i], 0.0, inv, grid.rows)) *
                                  std::uint64_t(grid.cols);
      keys.push_back(c << 8 | cloud.classification[i]);
    }
    std::sort(keys.begin(), keys.end());
    std::vector<std::uint32_t> best(grid.values.size(), 0);
    for (std::size_t a = 0; a < keys.size();) {
      std::size_t b = a;
      while (b < keys.size() && keys[b] == keys[a]) ++b;
      const std::size_t c = std::size_t(keys[a] >> 8);
      if (b - a > best[c]) best[c] = std::uint32_t(b - a), grid.values[c] = regionOfClass[keys[a] & 255];
      a = b;
    }
    result.regionRaster = std::move(grid);
  } else if (options.regions.kind == RegionKind::Labels) {
    const Raster<std::int32_t>& labels = options.labels;
    if (std::uint64_t(labels.cols) * std::uint64_t(labels.rows) > options.maxRasterCells)
      throw Error(concat(kStage, ": the label raster has ", labels.cols, " x ", labels.rows,
                         " cells, more than the limit of ", options.maxRasterCells,
                         " (--max-cells)"));
    std::vector<std::int32_t> sorted;
    for (std::int32_t v : labels.values)
      if (v >= 0) sorted.push_back(v);
    std::sort(sorted.begin(), sorted.end());
    sorted.erase(std::unique(sorted.begin(), sorted.end()), sorted.end());
    for (std::int32_t v : sorted) {
      Region region;
      region.id = std::to_string(v);
      result.regions.push_back(std::move(region));
    }
    Raster<std::int32_t> grid = labels;
    for (auto& v : grid.values)
      if (v >= 0)
        v = std::int32_t(std::lower_bound(sorted.begin(), sorted.end(), v) - sorted.begin());
    std::vector<std::int32_t> regionOf(n, -1);
    detail::parallelFor(n, threads, 1 << 16, [&](std::size_t b, std::size_t e, int) {
      for (std::size_t i = b; i < e; ++i) {
        const double fc = grid.transform.colOf(cloud.x[i]), fr = grid.transform.rowOf(cloud.y[i]);
        if (!(fc >= 0 && fr >= 0 && fc < grid.cols && fr < grid.rows)) continue;
        regionOf[i] = grid.at(int(fc), int(fr));
      }
    });
    membership = membershipFromIds(regionOf, result.regions.size(), threads);
    result.regionRaster = std::move(grid);
  } else {
    result.regions = options.polygons;
    const PolygonIndex index(result.regions, extent);
    std::vector<std::vector<std::pair<std::uint32_t, std::uint32_t>>> pairs(threads);
    detail::parallelFor(n, threads, 1 << 15, [&](std::size_t b, std::size_t e, int worker) {
      auto& out = pairs[worker];
      for (std::size_t i = b; i < e; ++i)
        index.forEachContaining(cloud.x[i], cloud.y[i],
                                [&](std::uint32_t r) { out.emplace_back(r, std::uint32_t(i)); });
    });
    membership.offsets.assign(result.regions.size() + 1, 0);
    for (const auto& list : pairs)
      for (const auto& [r, i] : list) ++membership.offsets[r + 1];
    for (std::size_t r = 0; r < result.regions.size(); ++r)
      membership.offsets[r + 1] += membership.offsets[r];
    membership.members.resize(membership.offsets.back());
    std::vector<std::uint64_t> cursor(membership.offsets.begin(), membership.offsets.end() - 1);
    for (const auto& list : pairs)
      for (const auto& [r, i] : list) membership.members[cursor[r]++] = i;
    for (std::size_t r = 0; r < result.regions.size(); ++r)
      std::sort(membership.members.begin() + std::ptrdiff_t(membership.offsets[r]),
                membership.members.begin() + std::ptrdiff_t(membership.offsets[r + 1]));
    // Raster: the first polygon (file order) containing each cell centre.
    const double cell = options.rasterCellM / hToM;
    Raster<std::int32_t> grid = makeGrid(extent, cell, concat("--cell ", options.rasterCellM),
                                         options.rasterCellM, options.maxRasterCells);
    detail::parallelFor(std::size_t(grid.rows), threads, 16, [&](std::size_t b, std::size_t e, int) {
      for (std::size_t row = b; row < e; ++row)
        for (int col = 0; col < grid.cols; ++col) {
          const double x = grid.transform.worldX(col + 0.5, double(row) + 0.5);
          const double y = grid.transform.worldY(col + 0.5, double(row) + 0.5);
          std::int32_t found = -1;
          index.forEachContaining(x, y, [&](std::uint32_t r) {
            if (found < 0) found = std::int32_t(r);
          });
          grid.at(col, int(row)) = found;
        }
    });
    result.regionRaster = std::move(grid);
  }
  result.regionRaster.crsWkt = result.crsWkt;

  // Per-region statistics.
  result.stats.resize(result.regions.size());
  struct Scratch {
    std::vector<double> x, y, h, firstH, fx, fy;
    std::vector<std::pair<std::uint64_t, std::size_t>> cells;
  };
  std::vector<Scratch> scratch(threads);
  const double noise2 = options.rangeNoiseM * options.rangeNoiseM;
  const bool firstAreSurface = returns && options.surface == SurfacePoints::First;
  detail::parallelFor(result.regions.size(), threads, 64, [&](std::size_t b, std::size_t e,
                                                               int worker) {
    Scratch& s = scratch[worker];
    for (std::size_t r = b; r < e; ++r) {
      RegionStats& st = result.stats[r];
      s.x.clear(), s.y.clear(), s.h.clear(), s.firstH.clear(), s.fx.clear(), s.fy.clear();
      double flSum = 0, flMax = -INFINITY;
      const std::uint64_t kEnd = membership.offsets[r + 1];
      for (std::uint64_t k = membership.offsets[r]; k < kEnd; ++k) {
        const std::uint32_t i = membership.members[k];
        // The members are scattered over the cloud: fetch a few points ahead (memory latency,
        // not arithmetic, bounds this loop).
        if (k + kPrefetch < kEnd) {
          const std::uint32_t j = membership.members[k + kPrefetch];
          __builtin_prefetch(&cloud.x[j]), __builtin_prefetch(&cloud.y[j]);
          __builtin_prefetch(&hag[j]);
          if (returns)
            __builtin_prefetch(&cloud.returnNumber[j]), __builtin_prefetch(&cloud.numberOfReturns[j]);
        }
        ++st.points;
        const bool hasHeight = !std::isnan(hag[i]);
        if (hasHeight) ++st.heightPoints;
        bool first = true, last = true, valid = true;
        if (returns) {
          const auto rn = cloud.returnNumber[i], nr = cloud.numberOfReturns[i];
          valid = rn != 0 && nr != 0 && rn <= nr;
          first = valid && rn == 1;
          last = valid && rn == nr;
        }
        const bool surface = !returns || options.surface == SurfacePoints::All ||
                             (options.surface == SurfacePoints::First ? first : last);
        if (surface && hasHeight) {
          s.x.push_back(cloud.x[i] * hToM);
          s.y.push_back(cloud.y[i] * hToM);
          s.h.push_back(hag[i]);
        }
        if (returns && first) {
          ++st.pulses;
          if (cloud.numberOfReturns[i] > 1) {
            ++st.multiPulses;
            if (!flDiff.empty() && !std::isnan(flDiff[i])) {
              ++st.matchedPulses;
              flSum += flDiff[i];
              flMax = std::max(flMax, double(flDiff[i]));
            }
          }
          if (hasHeight && !firstAreSurface) {
            s.firstH.push_back(hag[i]);
            s.fx.push_back(cloud.x[i] * hToM);
            s.fy.push_back(cloud.y[i] * hToM);
          }
        }
      }
      st.surfacePoints = s.h.size();
      st.estimated = st.surfacePoints >= options.minPoints;
      if (st.estimated) {
        const SurfaceFit fit = fitRegionSurface(s.x, s.y, s.h, options.detrendTileM,
                                                options.clipSigmas, options.maxPlanes);
        st.detrendPlanes = fit.planes;
        st.envelope = fit.envelope;
        st.meanHeight = fit.mean;
        st.sigmaHRaw = fit.sigma;
        st.sigmaHRobust = fit.robustSigma;
        st.slopeDeg = fit.slopeDeg;
        st.clippedPoints = fit.clipped;
        auto denoise = [&](double v) {
          return noise2 > 0 && std::isfinite(v) ? std::sqrt(std::max(0.0, v * v - noise2)) : v;
        };
        st.sigmaH = denoise(fit.sigma);
        st.sigmaHRobust = denoise(fit.robustSigma);
      }
      if (returns && st.pulses >= options.minPoints) {
        st.multiReturnShare = double(st.multiPulses) / double(st.pulses);
        st.vegetated = st.multiReturnShare >= options.vegetationShare;
        // With surface = First the first returns with a height are the surface points.
        std::vector<double>& firstH = firstAreSurface ? s.h : s.firstH;
        if (st.vegetated && !firstH.empty()) {
          const CanopySurface canopy = canopySurface(firstAreSurface ? s.x : s.fx,
                                                     firstAreSurface ? s.y : s.fy, firstH,
                                                     options, s.cells);
          if (canopy.cells >= options.minPoints && options.surface == SurfacePoints::First) {
            st.canopySurface = true;
            st.sigmaH = canopy.sigma;
            st.sigmaHRaw = canopy.sigmaRaw;
            st.sigmaHRobust = canopy.robustSigma;
          }
          st.canopyHeight = canopy.cells > 0
                                ? canopy.height
                                : percentileInPlace(firstH, options.canopyPercentile);
        }
      }
      if (result.firstLastAvailable && st.matchedPulses > 0) {
        st.firstLastMean = flSum / double(st.matchedPulses);
        st.firstLastMax = flMax;
      }
    }
  });
  return result;
}

}  // namespace lisar::roughness
