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
// sigma_h: a least-squares plane h = a + b x + c y is fitted per region (the local trend: the
// terrain slope, a tilted roof) and sigma_h is the standard deviation of the residuals with
// n - 3 degrees of freedom; sigma_h_robust is 1.4826 x the median absolute deviation of the same
// residuals. Outliers (a wall point, a bird, a point of the neighbouring region) would dominate a
// standard deviation: residuals farther than clipSigmas x the robust sigma from the median are
// dropped and the plane refitted (up to 5 rounds; Gaussian noise loses 0.006% of its points and
// < 0.1% of its sigma at 4). detrendTileM > 0 fits one plane per tile of that size instead of
// one per region (the trend of a gable roof or of hilly terrain is not one plane); the degrees
// of freedom are n - 3 x tiles, tiles with fewer than 4 points are left out.
// Vegetated regions: the visible surface is the canopy, and first returns reach into and through
// the crowns; sigma_h there is that of the canopy surface: the highest first return per
// canopyCellM cell (first returns below canopyMinHeightM, hits through gaps, left out),
// plane-detrended (sigma source "canopy_surface"; range noise not removed, it is
// small against the canopy's metres; only with surface = First). With rangeNoiseM > 0 the known LiDAR noise is removed in quadrature:
// sigma_h = sqrt(max(0, raw^2 - noise^2)) (raw values are kept too).
//
// Pulses: a pulse is identified by its GPS time; its first return has return number 1 and its
// last return == number of returns. A pulse belongs to the region of its first return. The
// multi-return share is the share of first returns whose pulse has several returns (needs return
// numbers only); first-minus-last is the HAG of the first return minus that of the matched last
// return of the same pulse (needs GPS times too). A region is "vegetated" when its multi-return
// share is at least vegetationShare; its canopy height is then the canopyPercentile-th percentile
// of the HAG of its first returns.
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
  double clipSigmas = 4.0;                    // drop residuals beyond this x robust sigma; 0: keep all
  double canopyCellM = 1.0;                   // vegetated regions: cell of the canopy surface (m)
  double canopyMinHeightM = 2.0;              // first returns lower than this are not canopy (m)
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
};
SurfaceFit fitRegionSurface(const std::vector<double>& x, const std::vector<double>& y,
                            const std::vector<double>& h, double tileM, double clipSigmas);

}  // namespace lisar::roughness
