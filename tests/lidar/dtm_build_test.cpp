// DTM rasters: exact values on planes (cells and TIN-filled holes), mean vs lowest, nodata
// outside the hull, units, georeference, and the files written.
#include <cmath>
#include <cstdint>
#include <random>
#include <string>
#include <utility>

#include "lisar/core/error.hpp"
#include "lisar/core/raster.hpp"
#include "lisar/lidar/dtm.hpp"
#include "test_support.hpp"

namespace lisar {
namespace {

double plane(double x, double y) { return 50.0 + 0.2 * x - 0.1 * y; }

// Noise-free ground on a 0.5 m grid offset by 0.25 m: every 1 m cell holds four points placed
// symmetrically about its centre, so the cell mean is the plane at the centre exactly. Points
// inside `hole` are roofs (class 6), 8 m up.
PointCloud planeWithHole(double size, double hx0, double hy0, double hx1, double hy1,
                         double offsetX = 0, double offsetY = 0) {
  PointCloud cloud;
  for (double y = 0.25; y < size; y += 0.5)
    for (double x = 0.25; x < size; x += 0.5) {
      const bool roof = x > hx0 && x < hx1 && y > hy0 && y < hy1;
      cloud.x.push_back(offsetX + x);
      cloud.y.push_back(offsetY + y);
      cloud.z.push_back(plane(x, y) + (roof ? 8.0 : 0.0));
      cloud.classification.push_back(roof ? 6 : 2);
    }
  return cloud;
}

TEST(Dtm, CellsAndTinFilledHolesMatchAPlane) {
  const PointCloud cloud = planeWithHole(40, 10, 12, 27, 30);
  DtmStats stats;
  const RasterF dtm = buildDtm(cloud, {}, nullptr, &stats);
  ASSERT_EQ(dtm.cols, 40);
  ASSERT_EQ(dtm.rows, 40);
  EXPECT_DOUBLE_EQ(dtm.transform.worldX(0, 0), 0.0);
  EXPECT_DOUBLE_EQ(dtm.transform.worldY(0, 0), 40.0);
  EXPECT_EQ(stats.cellsFilled, std::size_t(17 * 18));
  EXPECT_EQ(stats.cellsNodata, 0u);
  for (int r = 0; r < dtm.rows; ++r)
    for (int c = 0; c < dtm.cols; ++c)
      ASSERT_NEAR(dtm.at(c, r), plane(c + 0.5, 40 - r - 0.5), 2e-4) << c << "," << r;
}

TEST(Dtm, SameValuesAtUtmCoordinates) {
  const PointCloud cloud = planeWithHole(20, 5, 5, 12, 12, 500000.0, 5400000.0);
  const RasterF dtm = buildDtm(cloud, {});
  EXPECT_DOUBLE_EQ(dtm.transform.worldX(0, 0), 500000.0);
  for (int r = 0; r < dtm.rows; ++r)
    for (int c = 0; c < dtm.cols; ++c)
      ASSERT_NEAR(dtm.at(c, r), plane(c + 0.5, 20 - r - 0.5), 2e-4);
}

TEST(Dtm, MeanOrLowestOfTheGroundPointsInACell) {
  PointCloud cloud;
  cloud.x = {0.2, 0.5, 0.8, 0.5};
  cloud.y = {0.2, 0.5, 0.8, 0.5};
  cloud.z = {1.0, 2.0, 6.0, 100.0};
  cloud.classification = {2, 2, 2, 1};
  const RasterF mean = buildDtm(cloud, {});
  ASSERT_EQ(mean.cols * mean.rows, 1);
  EXPECT_FLOAT_EQ(mean.values[0], 3.0f);
  DtmOptions lowest;
  lowest.cellValue = DtmCellValue::Lowest;
  EXPECT_FLOAT_EQ(buildDtm(cloud, lowest).values[0], 1.0f);
  // An explicit mask wins over the classes.
  const std::vector<std::uint8_t> mask = {0, 0, 0, 1};
  EXPECT_FLOAT_EQ(buildDtm(cloud, {}, &mask).values[0], 100.0f);
}

// Adaptive cell value. Every 1 m cell of a 30 m square holds four points at +-0.25 m about its
// centre. West of x = 15 (a rough lawn): the plane +-0.25 m in a symmetric pattern (+, -, -, +:
// 0.25 m RMS, not absorbed by a plane), so the mean is the plane at the centre. East (a rough
// cover 1.2 m thick): the four points 0.6-1.8 m above the plane and a fifth return at the
// centre, on the plane (a gap); the lowest is the plane at the centre, the mean 0.96 m above it.
PointCloud lawnAndCover(double slopeX, double slopeY, std::uint8_t coverClass = 2) {
  PointCloud cloud;
  auto z = [&](double x, double y) { return 50.0 + slopeX * x + slopeY * y; };
  const double du[4] = {-0.25, 0.25, -0.25, 0.25}, dv[4] = {-0.25, -0.25, 0.25, 0.25};
  const double lawn[4] = {0.25, -0.25, -0.25, 0.25}, cover[4] = {0.6, 1.0, 1.4, 1.8};
  for (int r = 0; r < 30; ++r)
    for (int c = 0; c < 30; ++c) {
      const double cx = c + 0.5, cy = r + 0.5;
      const bool isCover = c >= 15;
      for (int k = 0; k < 4; ++k) {
        const double x = cx + du[k], y = cy + dv[k];
        cloud.x.push_back(x), cloud.y.push_back(y);
        cloud.z.push_back(z(x, y) + (isCover ? cover[k] : lawn[k]));
        cloud.classification.push_back(isCover ? coverClass : 2);
      }
      if (isCover) {
        cloud.x.push_back(cx), cloud.y.push_back(cy), cloud.z.push_back(z(cx, cy));
        cloud.classification.push_back(2);
      }
    }
  return cloud;
}

TEST(Dtm, AdaptiveTakesTheLowestUnderARoughCoverAndTheMeanOnARoughLawn) {
  const int radius = DtmOptions{}.roughRadius;  // the default neighbourhood: 4 cells
  ASSERT_EQ(radius, 4);
  for (const auto& [sx, sy] : {std::pair{0.0, 0.0}, {0.2, -0.1}, {0.6, 0.3}}) {
    SCOPED_TRACE(concat("slope ", sx, ", ", sy));
    const PointCloud cloud = lawnAndCover(sx, sy);
    DtmStats stats;
    const RasterF dtm = buildDtm(cloud, {}, nullptr, &stats);  // the default is adaptive
    DtmOptions meanOnly;
    meanOnly.cellValue = DtmCellValue::Mean;
    const RasterF mean = buildDtm(cloud, meanOnly);
    for (int r = 0; r < 30; ++r)
      for (int c = 0; c < 30; ++c) {
        const double truth = 50.0 + sx * (c + 0.5) + sy * (30 - r - 0.5);
        if (c >= 15) {  // cover: the lowest return, the plane; the mean lies 0.96 m up
          ASSERT_NEAR(dtm.at(c, r), truth, 2e-4) << c << "," << r;
          ASSERT_NEAR(mean.at(c, r), truth + 0.96, 2e-4);
        } else if (c < 15 - radius) {  // lawn beyond the neighbourhood: the mean (lowest 0.25 under)
          ASSERT_NEAR(dtm.at(c, r), truth, 2e-4) << c << "," << r;
        } else {  // lawn within `radius` cells of the cover: the neighbourhood is rough, the lowest
          ASSERT_NEAR(dtm.at(c, r), truth - 0.25 - 0.25 * std::fabs(sx - sy), 2e-4) << c;
        }
      }
    EXPECT_EQ(stats.cellsLowest, std::size_t(15 * 30 + radius * 30));  // cover + `radius` columns
  }
}

TEST(Dtm, AdaptiveCoverShareCountsLowLastReturnsThatAreNotGround) {
  // The cover's four points are not ground (class 3, only returns): only the gap return is
  // ground, so the residual test has too few points; 4 of 5 last returns rejected = a cover.
  // The cell value is then the lowest = the only ground point: the plane either way. Put the
  // ground return 0.1 m below and above the plane in alternate cells: lowest = mean = that
  // point, so give each cover cell a second ground return 0.4 m up: mean 0.15 m above the
  // lowest.
  PointCloud cloud = lawnAndCover(0.2, -0.1, 3);
  const std::size_t n = cloud.size();
  for (std::size_t i = 0; i < n; ++i)
    if (cloud.classification[i] == 2 && cloud.x[i] >= 15) {
      cloud.x.push_back(cloud.x[i] + 0.1), cloud.y.push_back(cloud.y[i]);
      cloud.z.push_back(cloud.z[i] + 0.02 + 0.4);
      cloud.classification.push_back(2);
    }
  // The cell's own mean where no cover (the 3 x 3 plane would average the alternating cells).
  DtmOptions base;
  base.smoothRadius = 0;
  auto cellValue = [&](const PointCloud& c, int col, int row) {
    return double(buildDtm(c, base).at(col, row));
  };
  const double truth = 50.0 + 0.2 * 20.5 - 0.1 * (30 - 10 - 0.5);
  EXPECT_NEAR(cellValue(cloud, 20, 10), truth, 2e-4);  // lowest (share 4/6 > 0.3)
  // The same non-ground returns as roads (11), water (9) or noise (7) are no cover: the mean
  // (9 and 11 are ground by default: here the DTM takes class 2 only).
  DtmOptions class2Only = base;
  class2Only.groundClasses = {2};
  for (std::uint8_t k : {7, 9, 11}) {
    PointCloud c = cloud;
    for (auto& cls : c.classification)
      if (cls == 3) cls = k;
    EXPECT_NEAR(buildDtm(c, class2Only).at(20, 10), truth + 0.21, 2e-4) << int(k);
  }
  // First returns of two (the cover's top over a ground return) are no cover candidates.
  {
    PointCloud c = cloud;
    c.returnNumber.assign(c.size(), 1);
    c.numberOfReturns.assign(c.size(), 1);
    for (std::size_t i = 0; i < c.size(); ++i)
      if (c.classification[i] == 3) c.numberOfReturns[i] = 2;
    EXPECT_NEAR(cellValue(c, 20, 10), truth + 0.21, 2e-4);
  }
  // coverShare 1 switches the share test off.
  DtmOptions noShare = base;
  noShare.coverShare = 1.0;
  EXPECT_NEAR(buildDtm(cloud, noShare).at(20, 10), truth + 0.21, 2e-4);
  // Non-ground returns in cells without ground (a roof beside a lawn) do not count.
  PointCloud roofs;
  for (double y = 0.25; y < 20; y += 0.5)
    for (double x = 0.25; x < 20; x += 0.5) {
      const bool roof = x > 10;
      roofs.x.push_back(x), roofs.y.push_back(y);
      roofs.z.push_back(roof ? 60.0 : 50.0 + (std::fmod(x + y, 1.0) < 0.5 ? 0.1 : -0.1));
      roofs.classification.push_back(roof ? 6 : 2);
    }
  DtmStats st;
  buildDtm(roofs, {}, nullptr, &st);
  EXPECT_EQ(st.cellsLowest, 0u);
}


std::string errorOf(const PointCloud& cloud, const DtmOptions& o) {
  try {
    buildDtm(cloud, o);
  } catch (const Error& e) {
    return e.what();
  }
  return "no error";
}

TEST(Dtm, GroundClassesAreTwoWaterAndRoadByDefault) {
  // One cell each: class 2 at 1, water (9) at 3, road surface (11) at 5, a building (6) at 50.
  PointCloud cloud;
  cloud.x = {0.5, 1.5, 2.5, 3.5};
  cloud.y = {0.5, 0.5, 0.5, 0.5};
  cloud.z = {1, 3, 5, 50};
  cloud.classification = {2, 9, 11, 6};
  DtmOptions noFill;
  noFill.fillHoles = false;
  const RasterF dtm = buildDtm(cloud, noFill);
  ASSERT_EQ(dtm.cols, 4);
  EXPECT_FLOAT_EQ(dtm.at(0, 0), 1.0f);
  EXPECT_FLOAT_EQ(dtm.at(1, 0), 3.0f);
  EXPECT_FLOAT_EQ(dtm.at(2, 0), 5.0f);
  EXPECT_TRUE(dtm.isNodata(dtm.at(3, 0)));
  noFill.groundClasses = {2};  // PDAL's choice
  const RasterF only2 = buildDtm(cloud, noFill);
  EXPECT_FLOAT_EQ(only2.at(0, 0), 1.0f);
  EXPECT_TRUE(only2.isNodata(only2.at(1, 0)));
  EXPECT_TRUE(only2.isNodata(only2.at(2, 0)));
  cloud.classification = {1, 9, 11, 6};
  EXPECT_EQ(errorOf(cloud, noFill),
            "dtm: the cloud has no ground points (class 2); classify it first with `lisar ground`");
}

TEST(Dtm, AdaptiveOptionsAreChecked) {
  const PointCloud cloud = lawnAndCover(0, 0);
  DtmOptions o;
  o.roughCover = 0;
  EXPECT_EQ(errorOf(cloud, o), "dtm: rough-cover threshold must be > 0 m (got 0)");
  o = {};
  o.coverShare = 1.5;
  EXPECT_EQ(errorOf(cloud, o), "dtm: cover share must be in (0, 1] (got 1.5)");
  o = {};
  o.roughRadius = -1;
  EXPECT_EQ(errorOf(cloud, o), "dtm: rough-cover radius must be 0..50 cells (got -1)");
  o = {};
  o.smoothRadius = 51;
  EXPECT_EQ(errorOf(cloud, o), "dtm: smoothing radius must be 0..50 cells (got 51)");
  o.cellValue = DtmCellValue::Mean;  // checked where the mode does not use it, too
  EXPECT_EQ(errorOf(cloud, o), "dtm: smoothing radius must be 0..50 cells (got 51)");
}

TEST(Dtm, NeighbourhoodPlaneCutsGroundNoiseAndKeepsSlopesExactly) {
  // A tilted plane, 16 points a cell at random positions, z noise of sigma 0.2 m (under the
  // 0.30 m cover threshold: no cover). The cell mean errs by sigma / 4 = 0.05 m RMS; the 3 x 3
  // plane at the centre by about sigma / sqrt(144) = 0.017 m. Without noise both are exact,
  // edge and corner cells (truncated neighbourhoods) included.
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  std::normal_distribution<double> noise(0.0, 0.2);
  for (const double sigma : {0.0, 0.2}) {
    SCOPED_TRACE(concat("sigma ", sigma));
    PointCloud cloud;
    for (int r = 0; r < 40; ++r)
      for (int c = 0; c < 40; ++c)
        for (int k = 0; k < 16; ++k) {
          const double x = c + u(rng), y = r + u(rng);
          cloud.x.push_back(x), cloud.y.push_back(y);
          cloud.z.push_back(plane(x, y) + (sigma > 0 ? noise(rng) : 0.0));
          cloud.classification.push_back(2);
        }
    DtmOptions meanOnly;
    meanOnly.smoothRadius = 0;
    const RasterF smooth = buildDtm(cloud, {}), mean = buildDtm(cloud, meanOnly);
    ASSERT_EQ(smooth.cols, 40);
    ASSERT_EQ(smooth.rows, 40);
    double sumSmooth = 0, sumMean = 0;
    int cells = 0;
    for (int r = 0; r < smooth.rows; ++r)
      for (int c = 0; c < smooth.cols; ++c) {
        ASSERT_FALSE(mean.isNodata(mean.at(c, r)));
        const double truth = plane(c + 0.5, smooth.transform.t[3] - r - 0.5);
        if (sigma == 0) {
          ASSERT_NEAR(smooth.at(c, r), truth, 1e-4) << c << "," << r;
        } else {
          sumSmooth += std::pow(smooth.at(c, r) - truth, 2);
          sumMean += std::pow(mean.at(c, r) - truth, 2);
          ++cells;
        }
      }
    if (sigma > 0) {
      const double rmsSmooth = std::sqrt(sumSmooth / cells), rmsMean = std::sqrt(sumMean / cells);
      EXPECT_NEAR(rmsMean, 0.05, 0.005);
      EXPECT_LT(rmsSmooth, 0.025);
      EXPECT_GT(rmsSmooth, 0.012);
    }
  }
}

TEST(Dtm, AFilledCellIsNoHigherThanItsLowestLastReturn) {
  // Ground at z = 50 west of x = 10 and east of x = 30 (a 40 x 10 m strip): the TIN fills the
  // gap at 50. In the gap, one only return (class 3) per cell at 49.6 + 0.01 col: the ground
  // cannot lie above it, so those cells take it. A first return of two at 49 and noise (class
  // 7) at 40 do not count; with clampFilled off the cells keep the TIN's 50.
  PointCloud cloud;
  auto add = [&](double x, double y, double z, std::uint8_t cls, std::uint8_t ret,
                 std::uint8_t of) {
    cloud.x.push_back(x), cloud.y.push_back(y), cloud.z.push_back(z);
    cloud.classification.push_back(cls);
    cloud.returnNumber.push_back(ret), cloud.numberOfReturns.push_back(of);
  };
  for (int r = 0; r < 10; ++r)
    for (int c = 0; c < 40; ++c) {
      const double x = c + 0.5, y = r + 0.5;
      if (c < 10 || c >= 30) {
        for (int k = 0; k < 4; ++k) add(x - 0.25 + 0.5 * (k % 2), y - 0.25 + 0.5 * (k / 2), 50, 2, 1, 1);
      } else {
        add(x, y, 49.6 + 0.01 * c, 3, 1, 1);
        add(x + 0.1, y, 49.0, 4, 1, 2);
        if (c == 20) add(x - 0.1, y, 40.0, 7, 1, 1);
      }
    }
  DtmStats stats;
  const RasterF dtm = buildDtm(cloud, {}, nullptr, &stats);
  DtmOptions noClamp;
  noClamp.clampFilled = false;
  const RasterF tin = buildDtm(cloud, noClamp);
  for (int r = 0; r < 10; ++r)
    for (int c = 10; c < 30; ++c) {
      ASSERT_NEAR(dtm.at(c, r), 49.6 + 0.01 * c, 1e-4) << c << "," << r;
      ASSERT_NEAR(tin.at(c, r), 50.0, 1e-4) << c << "," << r;
    }
  EXPECT_EQ(stats.cellsClamped, 200u);
  EXPECT_EQ(stats.cellsFilled, 200u);
}

TEST(Dtm, NodataOutsideTheConvexHullOfTheGround) {
  // Ground only in the cells whose centres satisfy x + y < 30 (a triangle whose hypotenuse
  // runs through cell centres); objects elsewhere set the extent to the 40 m square.
  PointCloud cloud = planeWithHole(40, -1, -1, -1, -1);
  for (std::size_t i = 0; i < cloud.size(); ++i)
    if (std::floor(cloud.x[i]) + std::floor(cloud.y[i]) + 1 >= 30) cloud.classification[i] = 5;
  DtmStats stats;
  const RasterF dtm = buildDtm(cloud, {}, nullptr, &stats);
  ASSERT_EQ(dtm.cols, 40);
  for (int r = 0; r < dtm.rows; ++r)
    for (int c = 0; c < dtm.cols; ++c) {
      const double x = c + 0.5, y = 40 - r - 0.5;
      if (x + y >= 30)
        EXPECT_EQ(dtm.at(c, r), kDtmNodata) << c << "," << r;
      else
        EXPECT_NEAR(dtm.at(c, r), plane(x, y), 2e-4);
    }
  EXPECT_GT(stats.cellsNodata, 500u);
}

TEST(Dtm, NoGroundPointsIsAnError) {
  PointCloud cloud;
  cloud.x = {0, 1};
  cloud.y = {0, 1};
  cloud.z = {0, 1};
  cloud.classification = {1, 6};
  try {
    buildDtm(cloud, {});
    FAIL();
  } catch (const Error& e) {
    EXPECT_STREQ(e.what(),
                 "dtm: the cloud has no ground points (class 2, 9 or 11); classify it first with `lisar "
                 "ground`");
  }
  DtmOptions bad;
  bad.resolution = -1;
  EXPECT_THROW(buildDtm(cloud, bad), Error);
}

TEST(Dtm, OnePointGivesOneCell) {
  PointCloud cloud;
  cloud.x = {10.5};
  cloud.y = {20.5};
  cloud.z = {3.0};
  cloud.classification = {2};
  const RasterF dtm = buildDtm(cloud, {});
  ASSERT_EQ(dtm.cols, 1);
  ASSERT_EQ(dtm.rows, 1);
  EXPECT_FLOAT_EQ(dtm.values[0], 3.0f);
  EXPECT_DOUBLE_EQ(dtm.transform.worldX(0, 0), 10.0);
  EXPECT_DOUBLE_EQ(dtm.transform.worldY(0, 0), 21.0);
}

TEST(Dtm, ResolutionInMetresOnAFeetCrs) {
  PointCloud cloud = planeWithHole(20, -1, -1, -1, -1);
  cloud.crs = Crs::fromEpsg(2994);  // international feet
  const RasterF dtm = buildDtm(cloud, {});
  EXPECT_NEAR(dtm.transform.cellWidth(), 1.0 / 0.3048, 1e-9);
  EXPECT_EQ(dtm.cols, int(std::floor(19.75 / (1 / 0.3048))) + 1);
  EXPECT_FALSE(dtm.crsWkt.empty());
}

TEST(Dtm, CollinearDataFillsNothing) {
  RasterF r(5, 3, kDtmNodata);
  r.nodata = kDtmNodata;
  for (int c = 0; c < 5; ++c) r.at(c, 1) = float(c);
  EXPECT_EQ(fillHolesTin(r), 0u);
  EXPECT_EQ(r.at(2, 0), kDtmNodata);
}

TEST(Dtm, CellsOnTheHullEdgeAreFilled) {
  // Data on the four corners only: every other cell lies inside or on the hull.
  RasterF r(4, 4, kDtmNodata);
  r.nodata = kDtmNodata;
  r.at(0, 0) = 0;
  r.at(3, 0) = 3;
  r.at(0, 3) = 0;
  r.at(3, 3) = 3;
  EXPECT_EQ(fillHolesTin(r), 12u);
  for (int row = 0; row < 4; ++row)
    for (int c = 0; c < 4; ++c) EXPECT_NEAR(r.at(c, row), float(c), 1e-5);
}

TEST(Dtm, WritesGeoTiffAndExr) {
  test::TempDir dir;
  PointCloud cloud = planeWithHole(10, -1, -1, -1, -1);
  for (std::size_t i = 0; i < cloud.size(); ++i)
    if (cloud.x[i] + cloud.y[i] > 12) cloud.classification[i] = 1;
  cloud.crs = Crs::fromEpsg(32617);
  const RasterF dtm = buildDtm(cloud, {});
  writeDtm(dir / "dtm.tif", dtm, "metre");
  const RasterF back = readRasterF(dir / "dtm.tif");
  ASSERT_EQ(back.cols, dtm.cols);
  ASSERT_TRUE(back.nodata.has_value());
  EXPECT_EQ(*back.nodata, kDtmNodata);
  EXPECT_EQ(back.values, dtm.values);
  EXPECT_FALSE(back.crsWkt.empty());
  writeDtm(dir / "dtm.exr", dtm, "metre");
  const ExrImage exr = readExr(dir / "dtm.exr");
  const std::vector<float>& z = exr.channel("Z");
  ASSERT_EQ(z.size(), dtm.values.size());
  for (std::size_t k = 0; k < z.size(); ++k) {
    if (dtm.values[k] == kDtmNodata)
      EXPECT_TRUE(std::isnan(z[k]));
    else
      EXPECT_EQ(z[k], dtm.values[k]);
  }
  EXPECT_THROW(writeDtm(dir / "dtm.png", dtm, "metre"), Error);
}

}  // namespace
}  // namespace lisar
