#pragma once
// Per-region roughness statistics of a point cloud normalized against a DTM.
//
// Heights: height above ground (HAG) in metres, z - DTM(x, y) (bilinear) when a DTM is given,
// else the cloud's "HeightAboveGround" extra dimension (written by `lisar normalize`). Points
// without a HAG (outside the DTM or over its nodata) are counted and left out of the height
// statistics.
//
// Which points count for sigma_h (EstimateOptions::surface, default First): the surface a radar
// sees is the first surface a pulse meets, so sigma_h is computed from first returns (return 1:
// single returns and the first of several) -- road and lawn surfaces, roofs, and the canopy in
// forests. `Last` uses last returns (the ground under vegetation); `All` every point. A cloud
// without return numbers uses every point whatever the option.
//
// sigma_h: the local trend is removed and sigma_h is the standard deviation of the residuals
// (degrees of freedom: points - parameters); sigma_h_robust is 1.4826 x the median absolute
// deviation of the same residuals. The trend (maxPlanes > 1, the default 4: automatic):
//   - a least-squares plane h = a + b x + c y per region (the terrain slope, a tilted roof), or
//   - an envelope of 2..maxPlanes planes, the lower one min_k plane_k (a gable or hip roof is the
//     minimum of its planes: ridges) or the upper one max_k plane_k (valleys), fitted by
//     assigning each point to the plane forming the envelope there and refitting (Magnani &
//     Boyd), started from ~2 m cell planes whose gradients are clustered into k groups.
//   The envelopes are tried only when the plane leaves structure local planes do not (plane
//   residual variance > 2 x the median variance of ~2 m cell planes; a rough flat surface stays
//   near 1), and one wins over the plane by the Bayesian information criterion
//   m ln(loss / n) + 3k ln m, with m the occupied ~2 m cells (the independent samples of a
//   surface whose roughness is correlated over its correlation length: counting points would
//   reward fitting the roughness) and the loss the squared residuals, a clipped point counting
//   at the clipping limit. No class lookup: lawns and roads keep one plane, pitched roofs get
//   their facets. detrendPlanes / envelope in RegionStats say what was chosen. maxPlanes = 1:
//   always one plane (the literal definition); detrendTileM > 0: one plane per tile of
//   that size instead (degrees of freedom n - 3 x tiles; tiles with < 4 points left out).
// Outliers (a wall point, a bird, a point of the neighbouring region) would dominate a standard
// deviation: residuals farther than clipSigmas (default 5) x the robust sigma from the median
// are dropped and the trend refitted (up to 5 rounds). 5, not 4: the roughness of a real or
// synthetic surface is not Gaussian (the synth's bilinear value noise is a scale mixture with
// heavier tails), and at 4 a tiled roof loses up to 9% of its sigma_h to clipping.
// Vegetated regions: the visible surface is the canopy, and first returns reach into and through
// the crowns; sigma_h there is that of the canopy surface (sigma source "canopy_surface"; only
// with surface = First): the highest first return per canopy cell (canopyCellM, 0: the size that
// holds about 5 first returns at the density of the region's interior 1 m cells, 0.7 m at 10
// pulses/m^2). Low cells (below canopyMinHeightM): a gap in the canopy is at least
// canopyMinGapM (default 1.4 m) and two cells across -- low cells in or next to a block of
// low cells that wide (a morphological opening of the low mask with one reconstruction step)
// count, as do low cells with no canopy beside them; any other low cell next to a canopy cell
// is a crown edge (slanted pulses reaching the ground under a crown's rim, pulses through its
// thin edge, outline cells overlapping it) and is left out. A canopy cell bordering a counted gap counts as the mixture of its top and its low
// returns, by its share of low returns beyond the crowns' pass-through share (that of the
// interior canopy cells). sigma: the standard deviation of these cell heights about their mean
// (no plane: heights are above the ground already) less, in quadrature, the variogram nugget
// 2 g(1) - g(2) (g: semivariance of the cell tops at 1 and 2 cells; the cell-to-cell noise of
// how deep the first return lies in a porous crown), averaged over 16 grids shifted by quarter
// cells. The canopy height is the canopyPercentile-th percentile of the cell tops. This
// matches the synth's truth: the RMS of the top surface (crowns solid) above the terrain over
// the region's cells, gaps included.
// With rangeNoiseM > 0 the known LiDAR noise is removed in quadrature from the point-based
// sigma_h: sigma_h = sqrt(max(0, raw^2 - noise^2)) (raw values are kept too).
//
// Pulses: a pulse is identified by its GPS time; its first return has return number 1 and its
// last return == number of returns. A pulse belongs to the region of its first return. The
// multi-return share is the share of first returns whose pulse has several returns (needs return
// numbers only); first-minus-last is the HAG of the first return minus that of the matched last
// return of the same pulse (needs GPS times too). A region is "vegetated" when its multi-return
// share is at least vegetationShare; its canopy height is then the canopyPercentile-th percentile
// of its canopy-surface cells (of its first returns when it has no canopy cell).
#include <cstdint>
#include <limits>
#include <string>
#include <vector>

#include "lisar/core/raster.hpp"
#include "lisar/lidar/point_cloud.hpp"
#include "lisar/roughness/regions.hpp"

namespace lisar::roughness {

enum class SurfacePoints { First, Last, All };
SurfacePoints parseSurfacePoints(const std::string& text);  // "first", "last", "all"
const char* surfacePointsName(SurfacePoints s);

struct EstimateOptions {
  RegionSpec regions;                         // default: grid of 10 m cells
  std::vector<Region> polygons;               // the polygon regions (RegionKind::Polygons)
  Raster<std::int32_t> labels;                // region ids per cell (RegionKind::Labels)
  std::size_t minPoints = 10;                 // fewer surface points: "insufficient points" (>= 4)
  SurfacePoints surface = SurfacePoints::First;
  double rangeNoiseM = 0.0;                   // known LiDAR noise removed in quadrature; 0: none
  double vegetationShare = 0.25;              // multi-return share from which a region is vegetated
  double canopyPercentile = 95.0;             // percentile of first-return HAG for canopy height
  double detrendTileM = 0.0;                  // > 0: a plane per tile of this size (m), not per region
  int maxPlanes = 4;                          // envelopes of up to this many planes (1: a plane)
  double clipSigmas = 5.0;                    // drop residuals beyond this x robust sigma; 0: keep all
  double canopyCellM = 0.0;                   // canopy surface cell (m); 0: ~5 first returns a cell
  double canopyMinHeightM = 2.0;              // first returns lower than this are not canopy (m)
  double canopyMinGapM = 1.4;                 // narrower low patches beside canopy: crown edges (m)
  double rasterCellM = 1.0;                   // raster cell for polygon and class regions
  std::uint64_t maxRasterCells = 25'000'000;  // a larger grid is refused (memory)
  int threads = 0;                            // 0: std::thread::hardware_concurrency()
};

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

struct RegionStats {
  std::uint64_t points = 0;         // every point in the region
  std::uint64_t heightPoints = 0;   // points with a height above ground
  std::uint64_t surfacePoints = 0;  // the points sigma_h is computed from
  bool estimated = false;           // surfacePoints >= minPoints
  double meanHeight = kNaN;         // mean HAG of the surface points (m)
  double sigmaH = kNaN;             // noise-corrected when rangeNoiseM > 0 (m)
  double sigmaHRaw = kNaN;          // plane-residual standard deviation (m)
  double sigmaHRobust = kNaN;       // 1.4826 x MAD of the plane residuals (m)
  double slopeDeg = kNaN;           // slope of the fitted plane
  std::uint64_t clippedPoints = 0;  // surface points dropped as outliers
  int detrendPlanes = 0;            // planes of the removed trend (tiles: tiles fitted)
  int envelope = 0;                 // +1 lower / -1 upper envelope of the planes, 0 none
  bool canopySurface = false;       // sigma_h from the canopy surface (vegetated region)
  // Pulse statistics (available only when the cloud has return numbers / GPS times).
  std::uint64_t pulses = 0;         // first returns in the region
  std::uint64_t multiPulses = 0;    // ... of pulses with several returns
  std::uint64_t matchedPulses = 0;  // multi-return pulses whose last return was found
  double multiReturnShare = kNaN;
  double firstLastMean = kNaN;      // mean first-minus-last HAG over matched pulses (m)
  double firstLastMax = kNaN;
  bool vegetated = false;
  double canopyHeight = kNaN;       // vegetated regions only (m)
};

struct RoughnessResult {
  RegionKind kind = RegionKind::Grid;
  std::vector<Region> regions;    // grid: the cells with at least one point, row-major
  std::vector<RegionStats> stats;  // one per region
  // Map cells -> region index (-1: none). For grid regions each cell is one region; for label
  // regions the label raster's grid.
  Raster<std::int32_t> regionRaster;
  std::string crsWkt;
  double hToMetre = 1.0;  // the cloud's horizontal unit in metres
  // Whole-cloud facts for the report.
  std::uint64_t totalPoints = 0, pointsWithoutHeight = 0, badReturnNumbers = 0;
  // Left out of every region and of the grids' extent (lisar/lidar/extent.hpp): points of the
  // noise classes 7 and 18, and far outliers.
  std::uint64_t noisePoints = 0, outlierPoints = 0;
  bool returnsAvailable = false;    // multi-return share computed
  bool firstLastAvailable = false;  // first-minus-last computed
  std::string firstLastNote;        // why first/last statistics are unavailable
  std::uint64_t unmatchedPulses = 0;  // multi-return first returns without a last return
  std::string heightSource;           // "dtm" or "HeightAboveGround"
};

// Estimates the statistics. dtm may be null when the cloud has "HeightAboveGround". Errors
// (lisar::Error): empty cloud, a non-finite coordinate (naming the point index), no height
// source, a DTM in another CRS, a grid larger than maxRasterCells, bad options.
RoughnessResult estimateRoughness(const PointCloud& cloud, const RasterF* dtm,
                                  const EstimateOptions& options);

// Plane-residual statistics of one region's points (exposed for tests): coordinates in metres.
struct PlaneFit {
  double sigma = kNaN, robustSigma = kNaN, mean = kNaN, slopeDeg = kNaN;
  int parameters = 0;  // 3 (plane), 2 (line: collinear points), 1 (mean only: one location)
};
// residuals (optional) receives h - plane per point.
PlaneFit fitPlaneResiduals(const std::vector<double>& x, const std::vector<double>& y,
                           const std::vector<double>& h, std::vector<double>* residuals = nullptr);

// A region's surface statistics with tile detrending and outlier clipping (see above).
struct SurfaceFit {
  double sigma = kNaN, robustSigma = kNaN, mean = kNaN, slopeDeg = kNaN;
  std::uint64_t used = 0, clipped = 0;
  int planes = 0;    // planes of the chosen trend (tiles: the tiles fitted)
  int envelope = 0;  // +1: lower envelope (min) of the planes, -1: upper (max), 0: none
};
// maxPlanes > 1: envelopes of 2..maxPlanes (<= 4) planes compete with the one plane (see above).
SurfaceFit fitRegionSurface(const std::vector<double>& x, const std::vector<double>& y,
                            const std::vector<double>& h, double tileM, double clipSigmas,
                            int maxPlanes = 1);

}  // namespace lisar::roughness
