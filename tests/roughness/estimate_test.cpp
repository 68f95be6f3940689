// Per-region statistics on in-memory clouds with known statistics.
#include <algorithm>
#include <map>
#include <cmath>
#include <numbers>
#include <numeric>
#include <random>

#include "lisar/core/error.hpp"
#include "lisar/roughness/estimate.hpp"
#include "test_support.hpp"

namespace lisar::roughness {
namespace {

// A flat DTM at height `ground` covering [x0, x0+size] x [y0, y0+size].
RasterF flatDtm(double x0, double y0, double size, float ground, double cell = 1.0) {
  const int n = int(std::ceil(size / cell)) + 2;
  RasterF dtm(n, n, ground);
  dtm.transform = GeoTransform::northUp(x0 - cell, y0 + size + cell, cell);
  return dtm;
}

// Points on the plane z = ground + a + bx*(x-x0) + by*(y-y0) plus Gaussian noise of sigma over a
// square [x0, x0+size)^2, one return each, GPS times increasing.
void addNoisyPlane(PointCloud& cloud, double x0, double y0, double size, std::size_t count,
                   double sigma, double a, double bx, double by, std::uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(0.0, size);
  std::normal_distribution<double> noise(0.0, sigma);
  for (std::size_t i = 0; i < count; ++i) {
    const double dx = u(rng), dy = u(rng);
    cloud.x.push_back(x0 + dx);
    cloud.y.push_back(y0 + dy);
    cloud.z.push_back(100.0 + a + bx * dx + by * dy + noise(rng));
  }
}

EstimateOptions gridOptions(double size, std::size_t minPoints = 10) {
  EstimateOptions o;
  o.regions.kind = RegionKind::Grid;
  o.regions.gridSizeM = size;
  o.minPoints = minPoints;
  return o;
}

TEST(RoughnessPlaneFit, CheckerboardResidualsOnATiltedPlaneAreExact) {
  // Residuals +d / -d on a checkerboard are orthogonal to the plane: sigma = d sqrt(n/(n-3)).
  std::vector<double> x, y, h;
  const double d = 0.07;
  for (int i = 0; i < 20; ++i)
    for (int j = 0; j < 20; ++j) {
      x.push_back(513000.0 + i * 0.5);
      y.push_back(5403000.0 + j * 0.5);
      h.push_back(3.0 + 0.2 * i * 0.5 - 0.4 * j * 0.5 + ((i + j) % 2 ? d : -d));
    }
  const PlaneFit fit = fitPlaneResiduals(x, y, h);
  EXPECT_EQ(fit.parameters, 3);
  EXPECT_NEAR(fit.sigma, d * std::sqrt(400.0 / 397.0), 1e-9);
  EXPECT_NEAR(fit.robustSigma, 1.4826 * d, 1e-9);  // |r - median| = d everywhere
  EXPECT_NEAR(fit.slopeDeg, std::atan(std::hypot(0.2, 0.4)) * 180 / M_PI, 1e-7);
}

TEST(RoughnessPlaneFit, IdenticalHeightsGiveExactlyZero) {
  std::vector<double> x, y, h;
  for (int i = 0; i < 50; ++i) {
    x.push_back(513000.1 + (i % 7) * 0.31);
    y.push_back(5403000.7 + (i / 7) * 0.29);
    h.push_back(0.1);
  }
  const PlaneFit fit = fitPlaneResiduals(x, y, h);
  EXPECT_EQ(fit.sigma, 0.0);
  EXPECT_EQ(fit.robustSigma, 0.0);
  EXPECT_EQ(fit.mean, 0.1);
}

TEST(RoughnessPlaneFit, CollinearAndCoincidentPointsDoNotBreakTheFit) {
  // Collinear points on a sloped line: a line is fitted (2 parameters), residual 0.
  std::vector<double> x, y, h;
  for (int i = 0; i < 10; ++i) {
    x.push_back(i * 1.0);
    y.push_back(i * 2.0);
    h.push_back(0.5 * i);
  }
  PlaneFit fit = fitPlaneResiduals(x, y, h);
  EXPECT_EQ(fit.parameters, 2);
  EXPECT_NEAR(fit.sigma, 0.0, 1e-12);
  // All at one location: the mean only; heights 0, 1, 2, 3 -> sample sd sqrt(5/3).
  fit = fitPlaneResiduals({5, 5, 5, 5}, {7, 7, 7, 7}, {0, 1, 2, 3});
  EXPECT_EQ(fit.parameters, 1);
  EXPECT_NEAR(fit.sigma, std::sqrt(5.0 / 3.0), 1e-12);
  EXPECT_NEAR(fit.robustSigma, 1.4826 * 1.0, 1e-12);  // median 1.5, |dev| {1.5,.5,.5,1.5}
  // One point: zero, not NaN.
  fit = fitPlaneResiduals({1}, {2}, {3});
  EXPECT_EQ(fit.sigma, 0.0);
  EXPECT_FALSE(std::isnan(fit.robustSigma));
}

TEST(RoughnessPlaneFit, OutliersAreClippedAndTilesRemoveAGableRoof) {
  // Checkerboard +-d on a plane plus 5 wall points 4 m up: clipped, sigma as without them.
  std::vector<double> x, y, h;
  const double d = 0.03;
  for (int i = 0; i < 20; ++i)
    for (int j = 0; j < 20; ++j) {
      x.push_back(513000.25 + i * 0.5);
      y.push_back(5403000.25 + j * 0.5);
      h.push_back(0.1 * i + ((i + j) % 2 ? d : -d));
    }
  std::vector<double> xo = x, yo = y, ho = h;
  for (int k = 0; k < 5; ++k) xo.push_back(513000.3 + k), yo.push_back(5403000.3), ho.push_back(4.0);
  const SurfaceFit clipped = fitRegionSurface(xo, yo, ho, 0.0, 4.0);
  EXPECT_EQ(clipped.clipped, 5u);
  EXPECT_NEAR(clipped.sigma, d * std::sqrt(400.0 / 397.0), 1e-9);
  const SurfaceFit kept = fitRegionSurface(xo, yo, ho, 0.0, 0.0);
  EXPECT_EQ(kept.clipped, 0u);
  EXPECT_GT(kept.sigma, 0.3);

  // A gable roof: ridge along x = 513005 (slopes +-0.8); one plane per region leaves the fold,
  // 5 m tiles aligned to multiples of 5 m fit each face exactly.
  std::vector<double> gh;
  for (std::size_t k = 0; k < x.size(); ++k)
    gh.push_back(0.8 * (5.0 - std::abs(x[k] - 513005.0)) + (h[k] - 0.1 * (x[k] - 513000.25) / 0.5));
  const SurfaceFit onePlane = fitRegionSurface(x, y, gh, 0.0, 0.0);
  EXPECT_GT(onePlane.sigma, 0.5);
  const SurfaceFit tiles = fitRegionSurface(x, y, gh, 5.0, 4.0);
  EXPECT_EQ(tiles.used, 400u);
  // 4 tiles of 100 points, each a plane plus the +-d checkerboard: dof = 400 - 12.
  EXPECT_NEAR(tiles.sigma, d * std::sqrt(400.0 / 388.0), 1e-9);
}

// Automatic detrending: a rotated hip roof (the minimum of 4 planes), a gable roof (2), a valley
// (the maximum of 2) and a flat rough surface, each with Gaussian noise of 3 cm on a jittered
// 0.3 m grid at UTM coordinates: the envelope of the right kind and size is chosen and sigma_h
// is the noise's; a flat surface keeps one plane.
TEST(RoughnessEstimate, EnvelopeOfPlanesChosenByBic) {
  std::mt19937_64 rng(7);
  std::normal_distribution<double> noise(0.0, 0.03);
  std::uniform_real_distribution<double> jitter(-0.1, 0.1);
  const double angle = 0.5, ca = std::cos(angle), sa = std::sin(angle);
  auto surface = [&](auto&& height, double sigma) {
    std::vector<double> x, y, h;
    for (int i = 0; i < 40; ++i)
      for (int j = 0; j < 30; ++j) {
        const double u = -6.0 + i * 0.3 + jitter(rng), v = -4.5 + j * 0.3 + jitter(rng);
        x.push_back(513000.0 + ca * u - sa * v);
        y.push_back(5403000.0 + sa * u + ca * v);
        h.push_back(height(u, v) + sigma * noise(rng) / 0.03);
      }
    return fitRegionSurface(x, y, h, 0.0, 5.0, 4);
  };
  const double t = std::tan(40.0 * std::numbers::pi / 180.0);
  const SurfaceFit hip = surface(
      [&](double u, double v) {
        return 6.0 + std::min({4.5 * t - t * std::abs(v), 6.0 * t - t * std::abs(u)});
      },
      0.03);
  EXPECT_EQ(hip.envelope, 1);
  EXPECT_EQ(hip.planes, 4);
  EXPECT_NEAR(hip.sigma, 0.03, 0.0015);
  const SurfaceFit gable =
      surface([&](double, double v) { return 6.0 + 4.5 * t - t * std::abs(v); }, 0.03);
  EXPECT_EQ(gable.envelope, 1);
  EXPECT_EQ(gable.planes, 2);
  EXPECT_NEAR(gable.sigma, 0.03, 0.0015);
  const SurfaceFit valley = surface([&](double u, double) { return 0.3 * std::abs(u); }, 0.03);
  EXPECT_EQ(valley.envelope, -1);
  EXPECT_EQ(valley.planes, 2);
  EXPECT_NEAR(valley.sigma, 0.03, 0.0015);
  // A rough flat surface (0.2 m, uncorrelated): one plane, nothing of the roughness removed.
  const SurfaceFit lawn = surface([&](double, double) { return 0.0; }, 0.2);
  EXPECT_EQ(lawn.envelope, 0);
  EXPECT_EQ(lawn.planes, 1);
  EXPECT_NEAR(lawn.sigma, 0.2, 0.01);
  // With one plane allowed, the hip roof keeps its shape in sigma_h (metres, not centimetres).
  std::vector<double> x{513000, 513010, 513000, 513010, 513005}, y{5403000, 5403000, 5403010, 5403010, 5403005};
  std::vector<double> h{0, 0, 0, 0, 5};
  EXPECT_EQ(fitRegionSurface(x, y, h, 0.0, 0.0, 4).planes, 1);  // too few points: a plane
}

TEST(RoughnessEstimate, GaussianNoiseOnTiltedPlanesAtUtmCoordinates) {
  const double x0 = 513000.0, y0 = 5403000.0;
  PointCloud cloud;
  // Two 10 m cells side by side: sigma 0.1 m on a 20% slope, sigma 0.3 m on a flat patch.
  addNoisyPlane(cloud, x0, y0, 10.0, 20000, 0.10, 1.0, 0.2, -0.1, 1);
  addNoisyPlane(cloud, x0 + 10.0, y0, 10.0, 20000, 0.30, 0.0, 0.0, 0.0, 2);
  const RasterF dtm = flatDtm(x0, y0, 20.0, 100.0f);
  const RoughnessResult result = estimateRoughness(cloud, &dtm, gridOptions(10.0));
  ASSERT_EQ(result.regions.size(), 2u);
  EXPECT_EQ(result.regionRaster.cols, 2);
  EXPECT_EQ(result.regionRaster.rows, 1);
  EXPECT_DOUBLE_EQ(result.regionRaster.transform.t[0], x0);
  EXPECT_DOUBLE_EQ(result.regionRaster.transform.t[3], y0 + 10.0);
  const RegionStats& a = result.stats[0];
  const RegionStats& b = result.stats[1];
  EXPECT_EQ(result.regions[0].id, "0_0");
  EXPECT_EQ(a.points, 20000u);
  EXPECT_TRUE(a.estimated);
  // Sampling error of a standard deviation from n = 20000: 0.5%; 2% is four of those.
  EXPECT_NEAR(a.sigmaH, 0.10, 0.002);
  EXPECT_NEAR(a.sigmaHRobust, 0.10, 0.003);  // MAD is less efficient: 0.8%
  EXPECT_NEAR(a.slopeDeg, std::atan(std::hypot(0.2, 0.1)) * 180 / M_PI, 0.1);
  EXPECT_NEAR(b.sigmaH, 0.30, 0.006);
  EXPECT_NEAR(b.sigmaHRobust, 0.30, 0.009);
  // No return numbers: pulse statistics unavailable, every point is a surface point.
  EXPECT_FALSE(result.returnsAvailable);
  EXPECT_FALSE(result.firstLastAvailable);
  EXPECT_EQ(result.firstLastNote, "the cloud has no return numbers");
  EXPECT_TRUE(std::isnan(a.multiReturnShare));
  EXPECT_EQ(a.surfacePoints, 20000u);

  // The same scene near the origin gives the same numbers (no float32 / large-coordinate loss).
  PointCloud shifted = cloud;
  for (auto& v : shifted.x) v -= x0;
  for (auto& v : shifted.y) v -= y0;
  const RasterF dtm0 = flatDtm(0, 0, 20.0, 100.0f);
  const RoughnessResult near = estimateRoughness(shifted, &dtm0, gridOptions(10.0));
  ASSERT_EQ(near.regions.size(), 2u);
  EXPECT_NEAR(near.stats[0].sigmaH, a.sigmaH, 1e-9);
  EXPECT_NEAR(near.stats[1].sigmaH, b.sigmaH, 1e-9);
}

TEST(RoughnessEstimate, RangeNoiseIsRemovedInQuadrature) {
  PointCloud cloud;
  addNoisyPlane(cloud, 0, 0, 10.0, 40000, 0.05, 0, 0, 0, 3);
  const RasterF dtm = flatDtm(0, 0, 10.0, 100.0f);
  EstimateOptions o = gridOptions(10.0);
  o.rangeNoiseM = 0.03;
  const RoughnessResult r = estimateRoughness(cloud, &dtm, o);
  ASSERT_EQ(r.stats.size(), 1u);
  EXPECT_NEAR(r.stats[0].sigmaHRaw, 0.05, 0.001);
  EXPECT_NEAR(r.stats[0].sigmaH, std::sqrt(r.stats[0].sigmaHRaw * r.stats[0].sigmaHRaw - 0.0009),
              1e-12);
  EXPECT_NEAR(r.stats[0].sigmaH, 0.04, 0.0015);
  // Noise larger than the spread: zero, not NaN.
  o.rangeNoiseM = 1.0;
  EXPECT_EQ(estimateRoughness(cloud, &dtm, o).stats[0].sigmaH, 0.0);
}

TEST(RoughnessEstimate, DtmHeightsAreRemovedBilinearly) {
  // Terrain with curvature (not a plane): z = ground(x,y) + noise. Without the DTM the curvature
  // would add to sigma; with it only the noise remains.
  RasterF dtm(22, 22);
  dtm.transform = GeoTransform::northUp(-1, 21, 1.0);
  auto ground = [](double x, double y) { return 50.0 + 0.05 * (x - 10) * (x - 10) + 0.1 * y; };
  for (int r = 0; r < 22; ++r)
    for (int c = 0; c < 22; ++c)
      dtm.at(c, r) = float(ground(dtm.transform.worldX(c + 0.5, r + 0.5),
                                  dtm.transform.worldY(c + 0.5, r + 0.5)));
  PointCloud cloud;
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> u(0.0, 20.0);
  std::normal_distribution<double> noise(0.0, 0.02);
  for (int i = 0; i < 20000; ++i) {
    const double x = u(rng), y = u(rng);
    cloud.x.push_back(x);
    cloud.y.push_back(y);
    // The bilinear DTM of a parabola overestimates by at most 0.05 * 0.25 = 1.25 cm between
    // centres; use the interpolated DTM as the truth so the test checks the normalization only.
    cloud.z.push_back(*sampleBilinear(dtm, x, y) + noise(rng));
  }
  const RoughnessResult r = estimateRoughness(cloud, &dtm, gridOptions(20.0));
  ASSERT_EQ(r.stats.size(), 1u);
  EXPECT_NEAR(r.stats[0].sigmaH, 0.02, 0.0006);
  EXPECT_EQ(r.heightSource, "dtm");
}

TEST(RoughnessEstimate, UsesHeightAboveGroundWhenNoDtmIsGiven) {
  PointCloud cloud;
  addNoisyPlane(cloud, 0, 0, 10.0, 1000, 0.2, 0, 0, 0, 7);
  ExtraDimension hag{"HeightAboveGround", "", 9, {}, std::nullopt};
  for (double z : cloud.z) hag.values.push_back(z - 100.0);
  hag.values[0] = -9999;  // nodata
  hag.noData = -9999;
  cloud.extra.push_back(hag);
  const RoughnessResult r = estimateRoughness(cloud, nullptr, gridOptions(10.0));
  EXPECT_EQ(r.heightSource, "HeightAboveGround");
  EXPECT_EQ(r.pointsWithoutHeight, 1u);
  EXPECT_EQ(r.stats[0].heightPoints, 999u);
  EXPECT_NEAR(r.stats[0].sigmaH, 0.2, 0.02);

  cloud.extra.clear();
  try {
    estimateRoughness(cloud, nullptr, gridOptions(10.0));
    FAIL();
  } catch (const Error& e) {
    EXPECT_STREQ(e.what(),
                 "roughness: no height above ground: give a DTM (--dtm) or a cloud normalized by "
                 "`lisar normalize` (HeightAboveGround)");
  }
}

TEST(RoughnessEstimate, FewPointsAreFlaggedNotEstimatedAndIdenticalHeightsGiveZero) {
  PointCloud cloud;
  // Cell (0,0): 30 points at exactly the same height; cell (1,0): one point; cell (2,0): 9.
  for (int i = 0; i < 30; ++i) {
    cloud.x.push_back(0.5 + (i % 6) * 1.5);
    cloud.y.push_back(0.5 + (i / 6) * 1.5);
    cloud.z.push_back(107.3);
  }
  cloud.x.push_back(15);
  cloud.y.push_back(5);
  cloud.z.push_back(101);
  for (int i = 0; i < 9; ++i) {
    cloud.x.push_back(21 + i);
    cloud.y.push_back(1 + i % 3);
    cloud.z.push_back(100 + i);
  }
  const RasterF dtm = flatDtm(0, 0, 30.0, 100.0f);
  const RoughnessResult r = estimateRoughness(cloud, &dtm, gridOptions(10.0));
  ASSERT_EQ(r.regions.size(), 3u);
  EXPECT_TRUE(r.stats[0].estimated);
  EXPECT_EQ(r.stats[0].sigmaH, 0.0);
  EXPECT_EQ(r.stats[0].sigmaHRobust, 0.0);
  EXPECT_NEAR(r.stats[0].meanHeight, 7.3, 1e-5);
  EXPECT_FALSE(r.stats[1].estimated);
  EXPECT_EQ(r.stats[1].points, 1u);
  EXPECT_TRUE(std::isnan(r.stats[1].sigmaH));
  EXPECT_FALSE(r.stats[2].estimated);  // 9 < 10
  EXPECT_EQ(r.stats[2].points, 9u);
  // With a lower minimum the 9-point cell is estimated.
  EXPECT_TRUE(estimateRoughness(cloud, &dtm, gridOptions(10.0, 9)).stats[2].estimated);
  try {
    estimateRoughness(cloud, &dtm, gridOptions(10.0, 3));
    FAIL();
  } catch (const Error& e) {
    EXPECT_STREQ(e.what(),
                 "roughness: --min-points 3 is too small (a plane has 3 parameters: at least 4 "
                 "points)");
  }
}

TEST(RoughnessEstimate, EmptyCellsAreNotRegionsAndPointsOffTheDtmAreCounted) {
  PointCloud cloud;
  addNoisyPlane(cloud, 0, 0, 10.0, 500, 0.1, 0, 0, 0, 8);
  addNoisyPlane(cloud, 40, 0, 10.0, 500, 0.1, 0, 0, 0, 9);  // off the DTM
  const RasterF dtm = flatDtm(0, 0, 10.0, 100.0f);
  const RoughnessResult r = estimateRoughness(cloud, &dtm, gridOptions(10.0));
  EXPECT_EQ(r.regionRaster.cols, 5);
  ASSERT_EQ(r.regions.size(), 2u);  // cells 1..3 hold no point
  EXPECT_EQ(r.regionRaster.at(1, 0), -1);
  EXPECT_EQ(r.regionRaster.at(4, 0), 1);
  EXPECT_EQ(r.pointsWithoutHeight, 500u);
  EXPECT_EQ(r.stats[1].points, 500u);
  EXPECT_EQ(r.stats[1].heightPoints, 0u);
  EXPECT_FALSE(r.stats[1].estimated);
}

TEST(RoughnessEstimate, OneCentimetreCellsWorkOnSmallCloudsAndAreRefusedWhereTooMany) {
  PointCloud cloud;
  // A 0.2 m x 0.2 m patch: 20 x 20 cells of 1 cm, 12 points per cell.
  for (int c = 0; c < 20; ++c)
    for (int r = 0; r < 20; ++r)
      for (int k = 0; k < 12; ++k) {
        cloud.x.push_back(0.01 * c + 0.001 + 0.0007 * k);
        cloud.y.push_back(0.01 * r + 0.001 + 0.0005 * ((k * 5) % 12));
        cloud.z.push_back(100.0 + (k % 2 ? 0.004 : -0.004));
      }
  const RasterF dtm = flatDtm(0, 0, 1.0, 100.0f);
  const RoughnessResult r = estimateRoughness(cloud, &dtm, gridOptions(0.01));
  EXPECT_EQ(r.regionRaster.cols, 20);
  EXPECT_EQ(r.regionRaster.rows, 20);
  ASSERT_EQ(r.regions.size(), 400u);
  for (const auto& s : r.stats) {
    ASSERT_EQ(s.points, 12u);
    ASSERT_TRUE(s.estimated);
    ASSERT_LT(s.sigmaH, 0.006);
  }
  // 1 cm cells over 10 km: 1e12 cells would need terabytes: refused before allocating. (A line
  // of points across the 10 km: a single far point would be an outlier, left out of the grid.)
  for (int i = 0; i <= 2000; ++i) {
    cloud.x.push_back(5.0 * i);
    cloud.y.push_back(5.0 * i);
    cloud.z.push_back(100.0);
  }
  try {
    estimateRoughness(cloud, &dtm, gridOptions(0.01));
    FAIL();
  } catch (const Error& e) {
    EXPECT_STREQ(e.what(),
                 "roughness: grid:0.01 of 0.01 m over the cloud's extent needs 1e+06 x 1e+06 = "
                 "1e+12 cells, more than the limit of 25000000 (--max-cells); use larger cells "
                 "or a smaller cloud");
  }
}

TEST(RoughnessEstimate, RejectsBadInput) {
  PointCloud cloud;
  const RasterF dtm = flatDtm(0, 0, 10.0, 100.0f);
  try {
    estimateRoughness(cloud, &dtm, gridOptions(10.0));
    FAIL();
  } catch (const Error& e) {
    EXPECT_STREQ(e.what(), "roughness: the point cloud is empty");
  }
  addNoisyPlane(cloud, 0, 0, 10.0, 10, 0.1, 0, 0, 0, 1);
  cloud.z[7] = std::nan("");
  try {
    estimateRoughness(cloud, &dtm, gridOptions(10.0));
    FAIL();
  } catch (const Error& e) {
    EXPECT_EQ(std::string(e.what()).rfind("roughness: point 7: non-finite coordinate", 0), 0u)
        << e.what();
  }
  cloud.z[7] = 100;
  cloud.crs = Crs::fromEpsg(32632);
  RasterF other = dtm;
  other.crsWkt = Crs::fromEpsg(25832).wkt();
  try {
    estimateRoughness(cloud, &other, gridOptions(10.0));
    FAIL();
  } catch (const Error& e) {
    EXPECT_STREQ(e.what(),
                 "roughness: the DTM's CRS differs from the point cloud's (WGS 84 / UTM zone "
                 "32N); resample the DTM into the cloud's CRS");
  }
  other.crsWkt = Crs::fromEpsg(32632).wkt();
  EXPECT_NO_THROW(estimateRoughness(cloud, &other, gridOptions(10.0)));
}

// Multi-return pulses with known first-minus-last differences.
struct PulseScene {
  PointCloud cloud;
  RasterF dtm = flatDtm(0, 0, 20.0, 100.0f);
};

// Cell (0,0) "forest": 1000 pulses, 400 of them with 3 returns: first at canopy height
// 8 + (i % 5) m, an intermediate at 3 m, last on the ground (0 m). Cell (1,0) "field": 1000
// single returns at 0.
PulseScene makePulseScene() {
  PulseScene s;
  PointCloud& c = s.cloud;
  double t = 1000.0;
  auto add = [&](double x, double y, double h, int rn, int nr, double time) {
    c.x.push_back(x);
    c.y.push_back(y);
    c.z.push_back(100.0 + h);
    c.returnNumber.push_back(std::uint8_t(rn));
    c.numberOfReturns.push_back(std::uint8_t(nr));
    c.gpsTime.push_back(time);
    c.classification.push_back(std::uint8_t(nr > 1 ? (rn == nr ? 2 : 5) : 2));
  };
  for (int i = 0; i < 1000; ++i) {
    const double x = 0.3 + (i % 30) * 0.32, y = 0.3 + (i / 30) * 0.28;
    t += 1e-5;
    if (i % 5 < 2) {  // 400 multi-return pulses
      const double canopy = 8.0 + (i % 5) * 0.5 + (i % 7) * 0.1;
      add(x, y, canopy, 1, 3, t);
      add(x, y, 3.0, 2, 3, t);
      add(x + 0.01, y, 0.0, 3, 3, t);
    } else {
      add(x, y, 0.01 * (i % 3), 1, 1, t);
    }
  }
  for (int i = 0; i < 1000; ++i) {
    t += 1e-5;
    add(10.3 + (i % 30) * 0.32, 0.3 + (i / 30) * 0.28, 0.0, 1, 1, t);
  }
  return s;
}

TEST(RoughnessPulses, MultiReturnShareAndFirstMinusLastAreExact) {
  PulseScene s = makePulseScene();
  EstimateOptions options = gridOptions(10.0);
  options.canopyCellM = 1.0;
  const RoughnessResult r = estimateRoughness(s.cloud, &s.dtm, options);
  ASSERT_EQ(r.regions.size(), 2u);
  EXPECT_TRUE(r.returnsAvailable);
  EXPECT_TRUE(r.firstLastAvailable);
  EXPECT_EQ(r.unmatchedPulses, 0u);
  const RegionStats& forest = r.stats[0];
  EXPECT_EQ(forest.points, 1800u);
  EXPECT_EQ(forest.pulses, 1000u);
  EXPECT_EQ(forest.multiPulses, 400u);
  EXPECT_EQ(forest.matchedPulses, 400u);
  EXPECT_DOUBLE_EQ(forest.multiReturnShare, 0.4);
  // Expected mean / max of the canopy heights of the multi-return pulses.
  double sum = 0, max = 0;
  std::vector<double> firsts;
  for (int i = 0; i < 1000; ++i) {
    const double h = i % 5 < 2 ? 8.0 + (i % 5) * 0.5 + (i % 7) * 0.1 : 0.01 * (i % 3);
    firsts.push_back(h);
    if (i % 5 < 2) sum += h, max = std::max(max, h);
  }
  EXPECT_NEAR(forest.firstLastMean, sum / 400, 1e-5);
  EXPECT_NEAR(forest.firstLastMax, max, 1e-5);
  EXPECT_TRUE(forest.vegetated);
  // Canopy height: the 95th percentile (linear interpolation) of the canopy-surface cells: the
  // highest first return per 1 m cell (cells from the region's first point, at 0.3, 0.3), less
  // the low cells beside a canopy cell that are neither in nor next to a 2 x 2 block of low
  // cells (pulses through a crown's edge).
  std::map<std::pair<int, int>, double> top;
  for (int i = 0; i < 1000; ++i) {
    const double x = 0.3 + (i % 30) * 0.32, y = 0.3 + (i / 30) * 0.28;
    const std::pair<int, int> cell{int(std::floor(x - 0.3 + 1e-9)), int(std::floor(y - 0.3 + 1e-9))};
    const auto it = top.find(cell);
    top[cell] = it == top.end() ? firsts[i] : std::max(it->second, firsts[i]);
  }
  std::vector<double> cells;
  int dropped = 0;
  auto lowCell = [&](int cx, int cy) {
    const auto it = top.find({cx, cy});
    return it != top.end() && it->second < 2.0;
  };
  for (const auto& [cell, h] : top) {
    bool besideCanopy = false;
    for (int dx = -1; dx <= 1; ++dx)
      for (int dy = -1; dy <= 1; ++dy) {
        const auto it = top.find({cell.first + dx, cell.second + dy});
        besideCanopy |= it != top.end() && it->second >= 2.0;
      }
    // A gap core: a low cell in a 2 x 2 block of low cells; a gap: a core or next to one.
    auto core = [&](int x, int y) {
      bool in = false;
      for (int cx = x - 1; cx <= x; ++cx)
        for (int cy = y - 1; cy <= y; ++cy)
          in |= lowCell(cx, cy) && lowCell(cx + 1, cy) && lowCell(cx, cy + 1) &&
                lowCell(cx + 1, cy + 1);
      return in;
    };
    bool gap = false;
    for (int dx = -1; dx <= 1; ++dx)
      for (int dy = -1; dy <= 1; ++dy) gap |= core(cell.first + dx, cell.second + dy);
    if (h < 2.0 && besideCanopy && !gap) {
      ++dropped;
      continue;
    }
    cells.push_back(h);
  }
  EXPECT_GT(dropped, 0);  // columns without a multi-return pulse
  std::sort(cells.begin(), cells.end());
  const double pos = 0.95 * double(cells.size() - 1);
  const double p95 = cells[std::size_t(pos)] +
                     (pos - std::floor(pos)) * (cells[std::size_t(pos) + 1] - cells[std::size_t(pos)]);
  EXPECT_NEAR(forest.canopyHeight, p95, 1e-5);
  // sigma_h uses first returns only: 1000 surface points, not the 1800 points; vegetated, so
  // sigma_h is that of the canopy surface (highest first return per 1 m cell).
  EXPECT_EQ(forest.surfacePoints, 1000u);
  EXPECT_TRUE(forest.canopySurface);
  // Canopy heights span 8.0 .. 9.1 m: the canopy surface's sigma is within that spread, far
  // below the 4 m of first returns mixing crowns and ground.
  EXPECT_GT(forest.sigmaHRaw, 0.05);
  EXPECT_LT(forest.sigmaHRaw, 0.55);
  // The cell tops here vary from cell to cell without spatial correlation: all nugget (the
  // noise of the first return's depth), so the noise-free canopy sigma is below the raw one.
  EXPECT_LE(forest.sigmaH, forest.sigmaHRaw);

  const RegionStats& field = r.stats[1];
  EXPECT_EQ(field.multiReturnShare, 0.0);
  EXPECT_FALSE(field.vegetated);
  EXPECT_TRUE(std::isnan(field.canopyHeight));
  EXPECT_TRUE(std::isnan(field.firstLastMean));
  EXPECT_EQ(field.sigmaH, 0.0);

  // Last returns as the surface: the forest's ground (0 m) plus the field's 1 cm relief.
  EstimateOptions last = gridOptions(10.0);
  last.surface = SurfacePoints::Last;
  const RoughnessResult rl = estimateRoughness(s.cloud, &s.dtm, last);
  EXPECT_EQ(rl.stats[0].surfacePoints, 1000u);
  EXPECT_FALSE(rl.stats[0].canopySurface);
  EXPECT_LT(rl.stats[0].sigmaH, 0.01);
}

// A flat canopy at 10 m (every pulse with 2 returns, points every 0.25 m over 12 m x 12 m) with
// a hole of ground points: a 1 m x 1 m hole is a pit (never a 2 x 2 block of low cells under
// any grid shift: left out, the canopy stays exactly flat); a 4 m x 4 m hole is a gap (kept:
// the ground there is part of the surface; the rule "low beside canopy is a crown edge" of
// before dropped all but its inner cells), and the canopy cells straddling its edge count by
// their share of ground returns.
RoughnessResult canopyWithHole(double holeSide) {
  PointCloud c;
  double t = 1000.0;
  for (int j = 0; j < 48; ++j)
    for (int i = 0; i < 48; ++i) {
      const double x = 0.125 + 0.25 * i, y = 0.125 + 0.25 * j;
      const bool hole = std::abs(x - 6.0) < holeSide / 2 && std::abs(y - 6.0) < holeSide / 2;
      t += 1e-5;
      for (int rn = 1; rn <= 2; ++rn) {
        c.x.push_back(x), c.y.push_back(y);
        c.z.push_back(100.0 + (rn == 1 && !hole ? 10.0 : 0.0));
        c.returnNumber.push_back(std::uint8_t(rn));
        c.numberOfReturns.push_back(2);
        c.gpsTime.push_back(t);
        c.classification.push_back(std::uint8_t(rn == 2 ? 2 : 5));
      }
    }
  const RasterF dtm = flatDtm(0, 0, 20.0, 100.0f);
  EstimateOptions options = gridOptions(20.0);
  options.canopyCellM = 1.0;
  return estimateRoughness(c, &dtm, options);
}

TEST(RoughnessCanopy, PitsLeftOutGapsCounted) {
  const RoughnessResult pit = canopyWithHole(1.0);
  ASSERT_EQ(pit.stats.size(), 1u);
  EXPECT_TRUE(pit.stats[0].canopySurface);
  EXPECT_EQ(pit.stats[0].sigmaHRaw, 0.0);
  EXPECT_EQ(pit.stats[0].sigmaH, 0.0);
  EXPECT_NEAR(pit.stats[0].canopyHeight, 10.0, 1e-6);
  // The gap: 1 m cells keyed from the first point (0.125, 0.125), on 16 grids shifted by
  // quarter cells. Along an axis the hole's 16 points fill 4 whole cells (unshifted, 12 cells
  // in all) or 3 whole cells and two partial ones holding 4 hole points between them (shifted,
  // 13 cells). The hole's cells are gap cells (height 0); a partial cell is a canopy cell (top
  // 10 m) beside them that counts with the share of its returns in the hole (no pass-through in
  // the crown here: p = 0). Per grid the ground share is then exactly 16 cells' worth of the
  // Nx x Ny cells, and sigma_raw^2 is the mean over the grids of 100 p (1 - p).
  const RoughnessResult gap = canopyWithHole(4.0);
  auto var = [](double nx, double ny) {
    const double p = 16.0 / (nx * ny);
    return 100.0 * p * (1 - p);
  };
  const double expected =
      std::sqrt((var(12, 12) + 3 * var(12, 13) + 3 * var(13, 12) + 9 * var(13, 13)) / 16);
  EXPECT_NEAR(gap.stats[0].sigmaHRaw, expected, 1e-9);
  EXPECT_GT(gap.stats[0].sigmaH, 2.0);  // the old rule: the hole's inner cells only, ~1.6 m
}

TEST(RoughnessPulses, FileOrderDoesNotMatter) {
  PulseScene s = makePulseScene();
  const RoughnessResult sorted = estimateRoughness(s.cloud, &s.dtm, gridOptions(10.0));
  // Shuffle all points: pulses must be matched through their GPS times.
  std::vector<std::size_t> perm(s.cloud.size());
  std::iota(perm.begin(), perm.end(), 0);
  std::shuffle(perm.begin(), perm.end(), std::mt19937(11));
  PointCloud shuffled;
  for (std::size_t i : perm) {
    shuffled.x.push_back(s.cloud.x[i]);
    shuffled.y.push_back(s.cloud.y[i]);
    shuffled.z.push_back(s.cloud.z[i]);
    shuffled.returnNumber.push_back(s.cloud.returnNumber[i]);
    shuffled.numberOfReturns.push_back(s.cloud.numberOfReturns[i]);
    shuffled.gpsTime.push_back(s.cloud.gpsTime[i]);
  }
  const RoughnessResult r = estimateRoughness(shuffled, &s.dtm, gridOptions(10.0));
  EXPECT_EQ(r.unmatchedPulses, 0u);
  EXPECT_EQ(r.stats[0].matchedPulses, 400u);
  EXPECT_NEAR(r.stats[0].firstLastMean, sorted.stats[0].firstLastMean, 1e-9);
  EXPECT_NEAR(r.stats[0].canopyHeight, sorted.stats[0].canopyHeight, 1e-9);
}

TEST(RoughnessPulses, WithoutGpsTimeOnlyFirstLastIsUnavailable) {
  PulseScene s = makePulseScene();
  s.cloud.gpsTime.clear();
  const RoughnessResult r = estimateRoughness(s.cloud, &s.dtm, gridOptions(10.0));
  EXPECT_TRUE(r.returnsAvailable);
  EXPECT_FALSE(r.firstLastAvailable);
  EXPECT_EQ(r.firstLastNote, "the cloud has no GPS times");
  EXPECT_DOUBLE_EQ(r.stats[0].multiReturnShare, 0.4);
  EXPECT_TRUE(std::isnan(r.stats[0].firstLastMean));
  EXPECT_TRUE(r.stats[0].estimated);
  // Every GPS time zero (LAS point format 0 read as zeros): also unavailable, with the reason.
  s.cloud.gpsTime.assign(s.cloud.size(), 0.0);
  const RoughnessResult z = estimateRoughness(s.cloud, &s.dtm, gridOptions(10.0));
  EXPECT_FALSE(z.firstLastAvailable);
  EXPECT_EQ(z.firstLastNote, "every GPS time is the same: pulses cannot be told apart");
  // Without return numbers: no pulse statistics at all, sigma_h from every point.
  s.cloud.returnNumber.clear();
  s.cloud.numberOfReturns.clear();
  const RoughnessResult n = estimateRoughness(s.cloud, &s.dtm, gridOptions(10.0));
  EXPECT_FALSE(n.returnsAvailable);
  EXPECT_TRUE(std::isnan(n.stats[0].multiReturnShare));
  EXPECT_FALSE(n.stats[0].vegetated);
  EXPECT_EQ(n.stats[0].surfacePoints, 1800u);
  EXPECT_TRUE(n.stats[0].estimated);
}

TEST(RoughnessPulses, BadReturnNumbersAndMissingLastReturnsAreCounted) {
  PulseScene s = makePulseScene();
  // Point 2 is the last return of pulse 0: make it return 4 of 3 (malformed).
  ASSERT_EQ(s.cloud.returnNumber[2], 3);
  s.cloud.returnNumber[2] = 4;
  const RoughnessResult r = estimateRoughness(s.cloud, &s.dtm, gridOptions(10.0));
  EXPECT_EQ(r.badReturnNumbers, 1u);
  EXPECT_EQ(r.unmatchedPulses, 1u);
  EXPECT_EQ(r.stats[0].matchedPulses, 399u);
  EXPECT_EQ(r.stats[0].multiPulses, 400u);
}

TEST(RoughnessRegions, LasClassesAreRegions) {
  PulseScene s = makePulseScene();
  EstimateOptions o;
  o.regions.kind = RegionKind::Classes;
  o.rasterCellM = 2.0;
  const RoughnessResult r = estimateRoughness(s.cloud, &s.dtm, o);
  ASSERT_EQ(r.regions.size(), 2u);
  EXPECT_EQ(r.regions[0].id, "2");
  EXPECT_EQ(r.regions[0].name, "ground");
  EXPECT_EQ(r.regions[1].name, "high vegetation");
  // Class 5: 400 first returns and 400 intermediates; class 2: every other point.
  EXPECT_EQ(r.stats[1].points, 800u);
  EXPECT_EQ(r.stats[0].points, 2000u);
  // The class raster holds the most frequent class of each 2 m cell's first returns.
  EXPECT_EQ(r.regionRaster.at(0, 0), 0);  // forest cells: 60% single ground returns
  EXPECT_EQ(r.regionRaster.at(7, 0), 0);
  PointCloud noClass = s.cloud;
  noClass.classification.clear();
  EXPECT_THROW(estimateRoughness(noClass, &s.dtm, o), Error);
}

}  // namespace
}  // namespace lisar::roughness

namespace lisar::roughness {
namespace {

// Every statistic is independent of the thread count (static chunks combined in order, regions
// computed independently): 400,000 points in GPS-time order with two-return pulses, and the
// same cloud shuffled (the sorted-by-time path), at 1, 2 and 5 threads.
TEST(RoughnessEstimate, ResultsIndependentOfThreadCount) {
  PointCloud cloud;
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> u(0.0, 200.0);
  std::normal_distribution<double> noise(0.0, 0.1);
  const std::size_t n = 400000;
  for (std::size_t i = 0; i < n; ++i) {
    const bool second = i > 0 && cloud.numberOfReturns[i - 1] == 2 && cloud.returnNumber[i - 1] == 1;
    const double x = second ? cloud.x[i - 1] : 513000.0 + u(rng);
    const double y = second ? cloud.y[i - 1] : 5403000.0 + u(rng);
    cloud.x.push_back(x);
    cloud.y.push_back(y);
    // A gable roof in one corner, trees (two returns) elsewhere, a rough lawn.
    const double roof = x < 513020 && y < 5403020 ? 8.0 - 0.7 * std::abs(x - 513010.0) : 0.0;
    cloud.z.push_back(250.0 + roof + noise(rng) + (second ? -2.0 : 0.0));
    cloud.returnNumber.push_back(second ? 2 : 1);
    cloud.numberOfReturns.push_back(second ? 2 : (x > 513100 && rng() % 2 == 0 ? 2 : 1));
    cloud.gpsTime.push_back(second ? cloud.gpsTime.back() : double(i) * 1e-5);
  }
  RasterF dtm(210, 210, 250.0f);
  dtm.transform = GeoTransform::northUp(513000.0 - 5, 5403000.0 + 205, 1.0);
  PointCloud shuffled = cloud;
  std::vector<std::size_t> order(n);
  std::iota(order.begin(), order.end(), std::size_t(0));
  std::shuffle(order.begin(), order.end(), rng);
  for (std::size_t k = 0; k < n; ++k) {
    shuffled.x[k] = cloud.x[order[k]], shuffled.y[k] = cloud.y[order[k]];
    shuffled.z[k] = cloud.z[order[k]], shuffled.gpsTime[k] = cloud.gpsTime[order[k]];
    shuffled.returnNumber[k] = cloud.returnNumber[order[k]];
    shuffled.numberOfReturns[k] = cloud.numberOfReturns[order[k]];
  }
  for (const PointCloud* c : {&cloud, &shuffled}) {
    std::vector<RoughnessResult> results;
    for (int threads : {1, 2, 5}) {
      EstimateOptions o = gridOptions(20.0);
      o.threads = threads;
      results.push_back(estimateRoughness(*c, &dtm, o));
    }
    const RoughnessResult& a = results[0];
    EXPECT_GT(a.stats.size(), 90u);
    EXPECT_TRUE(a.firstLastAvailable);
    for (std::size_t k = 1; k < results.size(); ++k) {
      const RoughnessResult& b = results[k];
      ASSERT_EQ(a.stats.size(), b.stats.size());
      EXPECT_EQ(a.unmatchedPulses, b.unmatchedPulses);
      EXPECT_EQ(a.pointsWithoutHeight, b.pointsWithoutHeight);
      for (std::size_t r = 0; r < a.stats.size(); ++r) {
        const RegionStats &x = a.stats[r], &y = b.stats[r];
        EXPECT_EQ(a.regions[r].id, b.regions[r].id);
        EXPECT_EQ(x.points, y.points);
        EXPECT_EQ(x.surfacePoints, y.surfacePoints);
        EXPECT_EQ(x.clippedPoints, y.clippedPoints);
        EXPECT_EQ(x.matchedPulses, y.matchedPulses);
        EXPECT_EQ(x.detrendPlanes, y.detrendPlanes);
        // Bitwise equal (NaN equal to NaN).
        for (auto [p, q] : {std::pair{x.sigmaH, y.sigmaH}, {x.sigmaHRobust, y.sigmaHRobust},
                            {x.firstLastMean, y.firstLastMean}, {x.canopyHeight, y.canopyHeight},
                            {x.multiReturnShare, y.multiReturnShare}})
          EXPECT_TRUE(p == q || (std::isnan(p) && std::isnan(q))) << r << ": " << p << " " << q;
      }
    }
    // The roof cell got its two facets.
    EXPECT_TRUE(std::any_of(a.stats.begin(), a.stats.end(), [](const RegionStats& st) {
      return st.envelope == 1 && st.detrendPlanes == 2;
    }));
  }
}

// Issue 20: one noise point (class 7) 500 m away and one unclassified point 15 km away neither
// stretch the grid nor join a region: the result is the clean cloud's, cell for cell.
TEST(RoughnessEstimate, NoiseAndFarOutliersDoNotStretchTheGridOrJoinARegion) {
  PointCloud clean;
  addNoisyPlane(clean, 513000, 5403000, 20.0, 2000, 0.1, 0, 0, 0, 11);
  clean.classification.assign(clean.size(), 2);
  PointCloud dirty = clean;
  auto add = [&](double x, double y, double z, std::uint8_t c) {
    dirty.x.push_back(x), dirty.y.push_back(y), dirty.z.push_back(z);
    dirty.classification.push_back(c);
  };
  add(513500, 5403010, 40.0, 7);    // low noise, 500 m east
  add(528000, 5403010, 100.0, 1);   // 15 km east
  const RasterF dtm = flatDtm(513000, 5403000, 20.0, 100.0f);
  const RoughnessResult r0 = estimateRoughness(clean, &dtm, gridOptions(10.0));
  const RoughnessResult r1 = estimateRoughness(dirty, &dtm, gridOptions(10.0));
  EXPECT_EQ(r0.noisePoints + r0.outlierPoints, 0u);
  EXPECT_EQ(r1.noisePoints, 1u);
  EXPECT_EQ(r1.outlierPoints, 1u);
  EXPECT_EQ(r1.regionRaster.cols, r0.regionRaster.cols);
  EXPECT_EQ(r1.regionRaster.rows, r0.regionRaster.rows);
  ASSERT_EQ(r1.regions.size(), 4u);
  ASSERT_EQ(r1.regions.size(), r0.regions.size());
  for (std::size_t i = 0; i < r0.regions.size(); ++i) {
    EXPECT_EQ(r1.regions[i].id, r0.regions[i].id);
    EXPECT_EQ(r1.stats[i].points, r0.stats[i].points);
    EXPECT_EQ(r1.stats[i].sigmaH, r0.stats[i].sigmaH);
  }
}

}  // namespace
}  // namespace lisar::roughness
