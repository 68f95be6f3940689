// DTM rasters: exact values on planes (cells and TIN-filled holes), mean vs lowest, nodata
// outside the hull, units, georeference, and the files written.
#include <cmath>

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
                 "dtm: the cloud has no ground points (class 2); classify it first with `lisar "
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
