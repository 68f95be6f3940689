// DTM rasters from ground points (see dtm.hpp).
#include "lisar/lidar/dtm.hpp"

#include <algorithm>
#include <cmath>
#include <optional>

#include "lisar/core/error.hpp"

namespace lisar {

namespace {

void checkResolution(const DtmOptions& options) {
  if (!(options.resolution > 0) || !std::isfinite(options.resolution))
    throw Error(concat("dtm: resolution must be > 0 (got ", options.resolution, ")"));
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

DtmGrid gridFor(double minX, double minY, double maxX, double maxY, double cell,
                const DtmOptions& options) {
  DtmGrid g;
  g.cell = cell;
  g.originX = std::floor(minX / cell) * cell;
  g.top = (std::floor(maxY / cell) + 1) * cell;
  const double colsD = std::floor((maxX - g.originX) / cell) + 1;
  const double rowsD = std::floor((g.top - minY) / cell) + 1;
  if (colsD * rowsD > 4e8)
    throw Error(concat("dtm: a raster of ", colsD, " x ", rowsD, " cells at ",
                       options.resolution, " m is too large; use a coarser --resolution"));
  g.cols = int(colsD), g.rows = int(rowsD);
  return g;
}

// Per-cell sum (or lowest) and count of the ground points, chunk by chunk.
class DtmAccumulator {
 public:
  DtmAccumulator(const DtmGrid& grid, bool mean)
      : g_(grid), mean_(mean), sum_(std::size_t(grid.cols) * grid.rows, 0.0),
        count_(sum_.size(), 0) {}

  // ground(i): whether point i is ground. Points outside the grid are clamped onto its edge
  // (they cannot be, when the grid comes from the points' bounds).
  template <class Ground>
  void add(const PointCloud& c, Ground&& ground) {
    for (std::size_t i = 0; i < c.size(); ++i) {
      if (!finitePoint(c, i) || !ground(i)) continue;
      const int col = std::clamp(int((c.x[i] - g_.originX) / g_.cell), 0, g_.cols - 1);
      const int row = std::clamp(int((g_.top - c.y[i]) / g_.cell), 0, g_.rows - 1);
      const std::size_t k = std::size_t(row) * g_.cols + col;
      if (mean_)
        sum_[k] += c.z[i];
      else
        sum_[k] = count_[k] ? std::min(sum_[k], c.z[i]) : c.z[i];
      ++count_[k];
    }
  }

  RasterF finish(const DtmOptions& options, const Crs& crs, std::size_t groundPoints,
                 DtmStats* stats) const {
    RasterF dtm(g_.cols, g_.rows, kDtmNodata);
    dtm.transform = GeoTransform::northUp(g_.originX, g_.top, g_.cell);
    dtm.crsWkt = crs.wkt();
    dtm.nodata = kDtmNodata;
    DtmStats s;
    s.groundPoints = groundPoints;
    s.verticalUnits = crs.verticalUnits();
    for (std::size_t k = 0; k < dtm.values.size(); ++k)
      if (count_[k]) {
        dtm.values[k] = float(mean_ ? sum_[k] / count_[k] : sum_[k]);
        ++s.cellsWithGround;
      }
    if (options.fillHoles) s.cellsFilled = fillHolesTin(dtm);
    s.cellsNodata = dtm.values.size() - s.cellsWithGround - s.cellsFilled;
    if (stats) *stats = s;
    return dtm;
  }

 private:
  DtmGrid g_;
  bool mean_;
  std::vector<double> sum_;
  std::vector<std::uint32_t> count_;
};

[[noreturn]] void noGround() {
  throw Error(
      "dtm: the cloud has no ground points (class 2); classify it first with `lisar ground`");
}

}  // namespace

RasterF buildDtm(const PointCloud& cloud, const DtmOptions& options,
                 const std::vector<std::uint8_t>* isGround, DtmStats* stats) {
  checkResolution(options);
  const std::size_t n = cloud.size();
  if (isGround) LISAR_CHECK(isGround->size() == n);
  auto ground = [&](std::size_t i) {
    if (isGround) return (*isGround)[i] != 0;
    return cloud.hasClassification() && cloud.classification[i] == 2;
  };
  double minX = INFINITY, minY = INFINITY, maxX = -INFINITY, maxY = -INFINITY;
  std::size_t groundPoints = 0;
  for (std::size_t i = 0; i < n; ++i) {
    if (!finitePoint(cloud, i)) continue;
    minX = std::min(minX, cloud.x[i]);
    maxX = std::max(maxX, cloud.x[i]);
    minY = std::min(minY, cloud.y[i]);
    maxY = std::max(maxY, cloud.y[i]);
    groundPoints += ground(i);
  }
  if (groundPoints == 0) noGround();
  const double cell = options.resolution / cloud.crs.horizontalToMetre();
  DtmAccumulator acc(gridFor(minX, minY, maxX, maxY, cell, options),
                     options.cellValue == DtmCellValue::Mean);
  acc.add(cloud, ground);
  return acc.finish(options, cloud.crs, groundPoints, stats);
}

RasterF buildDtmFromLas(const std::filesystem::path& path, const DtmOptions& options,
                        const ReadOptions& read, DtmStats* stats, std::size_t chunkPoints) {
  checkResolution(options);
  const bool mean = options.cellValue == DtmCellValue::Mean;
  LasHeaderInfo header;
  Crs crs;
  double cell = 0;
  std::optional<DtmGrid> guess;
  std::optional<DtmAccumulator> acc;
  double minX = INFINITY, minY = INFINITY, maxX = -INFINITY, maxY = -INFINITY;
  std::size_t groundPoints = 0;
  auto isClass2 = [](const PointCloud& c) {
    return [&c](std::size_t i) { return c.hasClassification() && c.classification[i] == 2; };
  };
  readLasChunked(
      path, chunkPoints,
      [&](const PointCloud& chunk) {
        if (!acc) {
          crs = chunk.crs;
          cell = options.resolution / crs.horizontalToMetre();
          // The header's bounds as the guess (checked against the true bounds at the end).
          try {
            guess = gridFor(header.min[0], header.min[1], header.max[0], header.max[1], cell,
                            options);
          } catch (const Error&) {
            guess = DtmGrid{0, 1, cell, 1, 1};  // a bogus header: the second pass decides
          }
          acc.emplace(*guess, mean);
        }
        for (std::size_t i = 0; i < chunk.size(); ++i) {
          if (!finitePoint(chunk, i)) continue;
          minX = std::min(minX, chunk.x[i]);
          maxX = std::max(maxX, chunk.x[i]);
          minY = std::min(minY, chunk.y[i]);
          maxY = std::max(maxY, chunk.y[i]);
          groundPoints += chunk.hasClassification() && chunk.classification[i] == 2;
        }
        acc->add(chunk, isClass2(chunk));
      },
      read, &header);
  if (groundPoints == 0) noGround();
  const DtmGrid truth = gridFor(minX, minY, maxX, maxY, cell, options);
  if (!(truth == *guess)) {
    acc.emplace(truth, mean);
    readLasChunked(
        path, chunkPoints, [&](const PointCloud& chunk) { acc->add(chunk, isClass2(chunk)); },
        read);
  }
  return acc->finish(options, crs, groundPoints, stats);
}

void writeDtm(const std::filesystem::path& path, const RasterF& dtm,
              const std::string& verticalUnits) {
  std::string ext = path.extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return std::tolower(c); });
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
