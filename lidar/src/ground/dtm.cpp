// DTM rasters from ground points (see dtm.hpp).
#include "lisar/lidar/dtm.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <optional>
#include <string>

#include "../parallel_rows.hpp"
#include "lisar/core/error.hpp"
#include "lisar/core/memory.hpp"
#include "lisar/lidar/extent.hpp"

namespace lisar {

namespace {

void checkResolution(const DtmOptions& options) {
  if (!(options.resolution > 0) || !std::isfinite(options.resolution))
    throw Error(concat("dtm: resolution must be > 0 (got ", options.resolution, ")"));
  // The adaptive rule's numbers are checked in every mode: a bad value is an error even where
  // the mode does not use it.
  if (!(options.roughCover > 0) || !std::isfinite(options.roughCover))
    throw Error(concat("dtm: rough-cover threshold must be > 0 m (got ", options.roughCover, ")"));
  if (!(options.coverShare > 0 && options.coverShare <= 1))
    throw Error(concat("dtm: cover share must be in (0, 1] (got ", options.coverShare, ")"));
  if (options.roughRadius < 0 || options.roughRadius > 50)
    throw Error(
        concat("dtm: rough-cover radius must be 0..50 cells (got ", options.roughRadius, ")"));
  if (options.smoothRadius < 0 || options.smoothRadius > 50)
    throw Error(
        concat("dtm: smoothing radius must be 0..50 cells (got ", options.smoothRadius, ")"));
}

bool finitePoint(const PointCloud& c, std::size_t i) {
  return std::isfinite(c.x[i]) && std::isfinite(c.y[i]) && std::isfinite(c.z[i]);
}

// The grid of a DTM: aligned to multiples of the cell, covering [minX, maxX] x [minY, maxY].
struct DtmGrid {
  double originX = 0, top = 0, cell = 1;
  int cols = 0, rows = 0;
  bool operator==(const DtmGrid&) const = default;
};

// Bytes per cell while a DTM is built: sums, lowest values and counts (28), the adaptive rule's
// moments and cover counts (80), its box sums and the output raster (about 20 more).
double dtmBytesPerCell(const DtmOptions& options) {
  return options.cellValue == DtmCellValue::Adaptive ? 128.0 : 40.0;
}

DtmGrid gridFor(double minX, double minY, double maxX, double maxY, double cell,
                const DtmOptions& options) {
  if (!(std::isfinite(minX) && std::isfinite(minY) && std::isfinite(maxX) && std::isfinite(maxY) &&
        minX <= maxX && minY <= maxY))
    throw Error(concat("dtm: no extent (bounds ", minX, ", ", minY, " .. ", maxX, ", ", maxY, ")"));
  DtmGrid g;
  g.cell = cell;
  g.originX = std::floor(minX / cell) * cell;
  g.top = (std::floor(maxY / cell) + 1) * cell;
  const double colsD = std::floor((maxX - g.originX) / cell) + 1;
  const double rowsD = std::floor((g.top - minY) / cell) + 1;
  if (colsD * rowsD > 4e8)
    throw Error(concat("dtm: a raster of ", colsD, " x ", rowsD, " cells at ", options.resolution,
                       " m is too large; use a coarser --resolution"));
  g.cols = int(colsD), g.rows = int(rowsD);
  return g;
}

void requireDtmMemory(const DtmGrid& g, const DtmOptions& options) {
  requireMemory(
      double(g.cols) * g.rows * dtmBytesPerCell(options),
      concat("dtm: a raster of ", g.cols, " x ", g.rows, " cells at ", options.resolution, " m"),
      "use a coarser resolution (--resolution, dtm.resolution) or tile the input");
}

// Per-cell sum, lowest and count of the ground points, chunk by chunk; for the adaptive cell
// value also the moments of (X, Y, z), X and Y the point's position in cell units from the grid
// origin (X = col + 0.5 at a cell centre, Y grows southward like the row): a box sum of these
// over a neighbourhood gives the least-squares plane of all its points and their residual.
class DtmAccumulator {
 public:
  // Moments per cell: x, y, z, xx, xy, yy, xz, yz, zz.
  static constexpr int kMoments = 9;

  DtmAccumulator(const DtmGrid& grid, DtmCellValue value)
      : g_(grid),
        value_(value),
        sum_(std::size_t(grid.cols) * grid.rows, 0.0),
        low_(sum_.size(), 0.0),
        lowOther_(sum_.size(), INFINITY),
        count_(sum_.size(), 0) {
    if (value_ == DtmCellValue::Adaptive) cover_.assign(sum_.size(), CoverCell{});
  }

  // ground(i): whether point i is ground. Points outside the grid (outliers of the robust
  // extent, extent.hpp) are left out; those on its edge within rounding are clamped onto it.
  template <class Ground>
  void add(const PointCloud& c, Ground&& ground) {
    const bool adaptive = value_ == DtmCellValue::Adaptive;
    for (std::size_t i = 0; i < c.size(); ++i) {
      if (!finitePoint(c, i) || !inGrid(c, i)) continue;
      const bool isGround = ground(i);
      if (!isGround) {
        if (lastOrOnly(c, i) && !noise(c, i)) {
          const std::size_t k = cellOf(c, i);
          lowOther_[k] = std::min(lowOther_[k], c.z[i]);
          if (adaptive && coverCandidate(c, i)) ++cover_[k].last, ++cover_[k].rejected;
        }
        continue;
      }
      ++added_;
      const double fx = (c.x[i] - g_.originX) / g_.cell, fy = (g_.top - c.y[i]) / g_.cell;
      const int col = std::clamp(int(fx), 0, g_.cols - 1);
      const int row = std::clamp(int(fy), 0, g_.rows - 1);
      const std::size_t k = std::size_t(row) * g_.cols + col;
      const double z = c.z[i];
      sum_[k] += z;
      low_[k] = count_[k] ? std::min(low_[k], z) : z;
      ++count_[k];
      if (adaptive) {
        CoverCell& e = cover_[k];
        e.last += coverCandidate(c, i);
        const double X = std::clamp(fx, double(col), double(col) + 1);
        const double Y = std::clamp(fy, double(row), double(row) + 1);
        double* m = e.m.data();
        m[0] += X, m[1] += Y, m[2] += z, m[3] += X * X, m[4] += X * Y, m[5] += Y * Y;
        m[6] += X * z, m[7] += Y * z, m[8] += z * z;
      }
    }
  }

  std::size_t added() const { return added_; }  // ground points inside the grid

  RasterF finish(const DtmOptions& options, const Crs& crs, std::size_t groundPoints,
                 DtmStats* stats) const {
    RasterF dtm(g_.cols, g_.rows, kDtmNodata);
    dtm.transform = GeoTransform::northUp(g_.originX, g_.top, g_.cell);
    dtm.crsWkt = crs.wkt();
    dtm.nodata = kDtmNodata;
    DtmStats s;
    s.groundPoints = groundPoints;
    s.verticalUnits = crs.verticalUnits();
    std::vector<std::uint8_t> rough;
    std::vector<double> plane;
    if (value_ == DtmCellValue::Adaptive) {
      rough = roughCells(options.roughCover / crs.verticalToMetre(), options.coverShare,
                         options.roughRadius, options.threads);
      if (options.smoothRadius > 0) plane = planeCells(options.smoothRadius, options.threads);
    }
    for (std::size_t k = 0; k < dtm.values.size(); ++k)
      if (count_[k]) {
        const bool lowest =
            value_ == DtmCellValue::Lowest || (value_ == DtmCellValue::Adaptive && rough[k]);
        const double mean =
            plane.empty() || !std::isfinite(plane[k]) ? sum_[k] / count_[k] : plane[k];
        dtm.values[k] = float(lowest ? low_[k] : mean);
        s.cellsLowest += value_ == DtmCellValue::Adaptive && lowest;
        ++s.cellsWithGround;
      }
    if (options.fillHoles) {
      s.cellsFilled = fillHolesTin(dtm);
      // The ground cannot lie above a last or only return: a filled cell (no ground point)
      // is at most its lowest such return of another class (noise 7 and 18 aside). A TIN chord
      // across a trough under a field, a car park or a low cover otherwise lies above the
      // returns there, and their heights above ground come out negative.
      if (options.clampFilled)
        for (std::size_t k = 0; k < dtm.values.size(); ++k)
          if (!count_[k] && !dtm.isNodata(dtm.values[k]) && lowOther_[k] < dtm.values[k]) {
            dtm.values[k] = float(lowOther_[k]);
            ++s.cellsClamped;
          }
    }
    s.cellsNodata = dtm.values.size() - s.cellsWithGround - s.cellsFilled;
    if (stats) *stats = s;
    return dtm;
  }

 private:
  // A last or only return that is not noise (7, 18) nor a bare surface of its own class (9 water,
  // 11 road surface): the returns whose share the filter rejected measures a cover. Without
  // return information (PCD) every point is one.
  static bool coverCandidate(const PointCloud& c, std::size_t i) {
    if (!lastOrOnly(c, i)) return false;
    if (!c.hasClassification()) return true;
    const int k = c.classification[i];
    return k != 7 && k != 18 && k != 9 && k != 11;
  }
  static bool lastOrOnly(const PointCloud& c, std::size_t i) {
    return !(c.hasReturns() && c.returnNumber[i] != 0 && c.returnNumber[i] < c.numberOfReturns[i]);
  }
  static bool noise(const PointCloud& c, std::size_t i) {
    return c.hasClassification() && (c.classification[i] == 7 || c.classification[i] == 18);
  }
  bool inGrid(const PointCloud& c, std::size_t i) const {
    const double fx = (c.x[i] - g_.originX) / g_.cell, fy = (g_.top - c.y[i]) / g_.cell;
    return fx > -1e-6 && fx < g_.cols + 1e-6 && fy > -1e-6 && fy < g_.rows + 1e-6;
  }
  std::size_t cellOf(const PointCloud& c, std::size_t i) const {
    const int col = std::clamp(int((c.x[i] - g_.originX) / g_.cell), 0, g_.cols - 1);
    const int row = std::clamp(int((g_.top - c.y[i]) / g_.cell), 0, g_.rows - 1);
    return std::size_t(row) * g_.cols + col;
  }

  // Per cell: the 9 moments of its ground points, their count, and (cells with ground only: a
  // roof without ground beside a lawn is no cover over it) the cover candidates and the
  // rejected ones.
  static constexpr int kSums = kMoments + 3;
  using Sums = std::array<double, kSums>;

  // f(k, sums) for every cell k with ground, the sums over its (2 radius + 1)^2 neighbourhood.
  // Box sums along rows, then along columns, in bands of rows: each sum adds the same cells in
  // the same order whatever the band, the thread count or the grid's extent beyond them.
  template <class F>
  void forEachNeighbourhood(int radius, int threads, F&& f) const {
    const int cols = g_.cols, rows = g_.rows;
    auto cellSums = [&](std::size_t k) {
      Sums v{};
      if (!count_[k]) return v;
      const CoverCell& e = cover_[k];
      for (int q = 0; q < kMoments; ++q) v[q] = e.m[q];
      v[kMoments] = count_[k], v[kMoments + 1] = e.last, v[kMoments + 2] = e.rejected;
      return v;
    };
    constexpr int kBand = 32;
    const int bands = (rows + kBand - 1) / kBand;
    synth::parallelRows(bands, threads, [&](int band) {
      const int r0 = band * kBand, r1 = std::min(rows, r0 + kBand);
      const int h0 = std::max(0, r0 - radius), h1 = std::min(rows, r1 + radius);
      std::vector<Sums> along(std::size_t(h1 - h0) * cols);
      for (int r = h0; r < h1; ++r)
        for (int c = 0; c < cols; ++c) {
          Sums t{};
          for (int j = std::max(0, c - radius); j <= std::min(cols - 1, c + radius); ++j) {
            const Sums v = cellSums(std::size_t(r) * cols + j);
            for (int q = 0; q < kSums; ++q) t[q] += v[q];
          }
          along[std::size_t(r - h0) * cols + c] = t;
        }
      for (int row = r0; row < r1; ++row)
        for (int c = 0; c < cols; ++c) {
          const std::size_t k = std::size_t(row) * cols + c;
          if (!count_[k]) continue;
          Sums t{};
          for (int j = std::max(0, row - radius); j <= std::min(rows - 1, row + radius); ++j) {
            const Sums& v = along[std::size_t(j - h0) * cols + c];
            for (int q = 0; q < kSums; ++q) t[q] += v[q];
          }
          f(k, t);
        }
    });
  }

  // The least-squares plane z = mz + a (X - mx) + b (Y - my) of the points summed in t; false
  // when their positions are degenerate (all on a line or a point), then a = b = 0 unless they
  // lie along a line (the slope along it). residual: the mean squared residual.
  static bool fitPlane(const Sums& t, double& mx, double& my, double& mz, double& a, double& b,
                       double& residual) {
    const double w = 1.0 / t[kMoments];
    mx = t[0] * w, my = t[1] * w, mz = t[2] * w;
    const double cxx = t[3] * w - mx * mx, cxy = t[4] * w - mx * my;
    const double cyy = t[5] * w - my * my, cxz = t[6] * w - mx * mz;
    const double cyz = t[7] * w - my * mz, czz = t[8] * w - mz * mz;
    a = b = 0;
    residual = czz;
    const double det = cxx * cyy - cxy * cxy;
    if (det > 1e-9 * std::max(1e-12, cxx * cyy)) {
      a = (cxz * cyy - cyz * cxy) / det, b = (cyz * cxx - cxz * cxy) / det;
      residual = czz - a * cxz - b * cyz;
      return true;
    }
    if (cxx + cyy > 1e-12) {
      const double cx = cxx > cyy ? cxx : cyy, cz = cxx > cyy ? cxz : cyz;
      residual = czz - cz * cz / cx;
    }
    return false;
  }

  // 1 where, over the neighbourhood, the ground points' residual RMS about their least-squares
  // plane exceeds `threshold` (native z units), or the share of the cover candidates that are
  // not ground exceeds `share`.
  std::vector<std::uint8_t> roughCells(double threshold, double share, int radius,
                                       int threads) const {
    std::vector<std::uint8_t> rough(sum_.size(), 0);
    forEachNeighbourhood(radius, threads, [&](std::size_t k, const Sums& t) {
      const double n = t[kMoments], nLast = t[kMoments + 1], nRejected = t[kMoments + 2];
      if (nLast >= double(kDtmRoughMinPoints) && nRejected > share * nLast) {
        rough[k] = 1;
        return;
      }
      if (n < double(kDtmRoughMinPoints)) return;
      double mx, my, mz, a, b, residual;
      fitPlane(t, mx, my, mz, a, b, residual);
      // Unbiased for the three plane parameters.
      const double variance = std::max(0.0, residual) * n / (n - 3);
      rough[k] = variance > threshold * threshold;
    });
    return rough;
  }

  // The least-squares plane of the ground points over the neighbourhood, at the cell's centre
  // (NaN where there are fewer than kDtmRoughMinPoints or their positions are degenerate).
  std::vector<double> planeCells(int radius, int threads) const {
    std::vector<double> plane(sum_.size(), NAN);
    forEachNeighbourhood(radius, threads, [&](std::size_t k, const Sums& t) {
      if (t[kMoments] < double(kDtmRoughMinPoints)) return;
      double mx, my, mz, a, b, residual;
      if (!fitPlane(t, mx, my, mz, a, b, residual)) return;
      const double X = double(k % std::size_t(g_.cols)) + 0.5;
      const double Y = double(k / std::size_t(g_.cols)) + 0.5;
      plane[k] = mz + a * (X - mx) + b * (Y - my);
    });
    return plane;
  }

  DtmGrid g_;
  DtmCellValue value_;
  std::vector<double> sum_, low_;
  std::vector<double> lowOther_;  // lowest last/only return that is not ground (nor noise)
  std::vector<std::uint32_t> count_;
  std::size_t added_ = 0;  // ground points inside the grid
  // Adaptive only: per cell the moments of its ground points and the counts of its cover
  // candidates (last/only returns) and of those not ground.
  struct CoverCell {
    std::array<double, kMoments> m{};
    std::uint32_t last = 0, rejected = 0;
  };
  std::vector<CoverCell> cover_;
};

std::string classList(const std::vector<int>& classes) {
  std::string out;
  for (std::size_t k = 0; k < classes.size(); ++k)
    out += (k ? (k + 1 == classes.size() ? " or " : ", ") : "") + std::to_string(classes[k]);
  return out;
}

[[noreturn]] void noGround(const DtmOptions& options) {
  throw Error(concat("dtm: the cloud has no ground points (class ",
                     classList(options.groundClasses), "); classify it first with `lisar ground`"));
}

// The classes that are ground for the DTM, as a lookup table.
std::array<bool, 256> groundClassTable(const DtmOptions& options) {
  std::array<bool, 256> t{};
  for (int k : options.groundClasses) {
    if (k < 0 || k > 255) throw Error(concat("dtm: ground class ", k, " is not 0..255"));
    t[std::size_t(k)] = true;
  }
  return t;
}

}  // namespace

RasterF buildDtm(const PointCloud& cloud, const DtmOptions& options,
                 const std::vector<std::uint8_t>* isGround, DtmStats* stats) {
  checkResolution(options);
  const std::size_t n = cloud.size();
  if (isGround) LISAR_CHECK(isGround->size() == n);
  const std::array<bool, 256> groundClass = groundClassTable(options);
  auto ground = [&](std::size_t i) {
    if (isGround) return (*isGround)[i] != 0;
    return cloud.hasClassification() && groundClass[cloud.classification[i]];
  };
  const RobustExtent extent = robustXyExtent(cloud);
  std::size_t groundPoints = 0;
  for (std::size_t i = 0; i < n; ++i)
    groundPoints += finitePoint(cloud, i) && extent.accepts(cloud.x[i], cloud.y[i]) && ground(i);
  if (groundPoints == 0) noGround(options);
  const double cell = options.resolution / cloud.crs.horizontalToMetre();
  const DtmGrid grid = gridFor(extent.minX, extent.minY, extent.maxX, extent.maxY, cell, options);
  requireDtmMemory(grid, options);
  DtmAccumulator acc(grid, options.cellValue);
  acc.add(cloud, ground);
  RasterF dtm = acc.finish(options, cloud.crs, acc.added(), stats);
  if (stats) stats->outliers = extent.outliers, stats->noisePoints = extent.noise;
  return dtm;
}

RasterF buildDtmFromLas(const std::filesystem::path& path, const DtmOptions& options,
                        const ReadOptions& read, DtmStats* stats, std::size_t chunkPoints) {
  checkResolution(options);
  const DtmCellValue value = options.cellValue;
  LasHeaderInfo header;
  Crs crs;
  double cell = 0;
  std::optional<DtmGrid> guess;
  std::optional<DtmAccumulator> acc;
  std::optional<RobustExtentBuilder> extent;
  const std::array<bool, 256> groundClass = groundClassTable(options);
  auto isClass2 = [&groundClass](const PointCloud& c) {
    return [&c, &groundClass](std::size_t i) {
      return c.hasClassification() && groundClass[c.classification[i]];
    };
  };
  readLasChunked(
      path, chunkPoints,
      [&](const PointCloud& chunk) {
        if (!extent) {
          crs = chunk.crs;
          cell = options.resolution / crs.horizontalToMetre();
          extent.emplace(header.pointCount, 100.0 / crs.horizontalToMetre());
          // The header's bounds as a guess, for one pass (checked against the robust extent at
          // the end): only finite ones whose grid is no larger than the points justify, so a
          // lying header never decides an allocation.
          try {
            const DtmGrid g =
                gridFor(header.min[0], header.min[1], header.max[0], header.max[1], cell, options);
            if (double(g.cols) * g.rows <= 16.0 * double(header.pointCount) + 1e6) guess = g;
          } catch (const Error&) {
          }
          if (guess) {
            requireDtmMemory(*guess, options);
            acc.emplace(*guess, value);
          }
        }
        extent->add(chunk);
        if (acc) acc->add(chunk, isClass2(chunk));
      },
      read, &header);
  if (!extent) noGround(options);
  extent->window();
  if (extent->needsBoundsPass())
    readLasChunked(
        path, chunkPoints, [&](const PointCloud& chunk) { extent->addBounds(chunk); }, read);
  const RobustExtent& e = extent->extent();
  if (!(e.minX <= e.maxX && e.minY <= e.maxY)) noGround(options);
  const DtmGrid truth = gridFor(e.minX, e.minY, e.maxX, e.maxY, cell, options);
  if (!guess || !(truth == *guess)) {
    requireDtmMemory(truth, options);
    acc.emplace(truth, value);  // emplace frees the guess's memory first
    readLasChunked(
        path, chunkPoints, [&](const PointCloud& chunk) { acc->add(chunk, isClass2(chunk)); },
        read);
  }
  if (acc->added() == 0) noGround(options);
  RasterF dtm = acc->finish(options, crs, acc->added(), stats);
  if (stats) stats->outliers = e.outliers, stats->noisePoints = e.noise;
  return dtm;
}

void writeDtm(const std::filesystem::path& path, const RasterF& dtm,
              const std::string& verticalUnits) {
  std::string ext = path.extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(),
                 [](unsigned char c) { return std::tolower(c); });
  if (ext == ".exr") {
    std::vector<float> data = dtm.values;
    for (float& v : data)
      if (dtm.isNodata(v)) v = NAN;
    writeExr(path, dtm.cols, dtm.rows, {{"Z", data.data()}});
    return;
  }
  if (ext != ".tif" && ext != ".tiff")
    throw Error(concat(path.string(), ": unknown DTM format '", ext, "' (use .tif or .exr)"));
  writeGeoTiff<float>(path, {&dtm}, {concat("elevation (", verticalUnits, ")")});
}

}  // namespace lisar
