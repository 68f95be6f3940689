// Height above ground: exact on a planar DTM, nodata outside and over NaN, a DTM covering part
// of the cloud, --replace-z, and units.
#include <cmath>

#include "lisar/core/error.hpp"
#include "lisar/lidar/normalize.hpp"
#include "test_support.hpp"

namespace lisar {
namespace {

// A 10 x 10 DTM, 1 m cells, origin (0, 10): value at the cell centre = 5 + 0.5 x + 0.25 y.
RasterF planeDtm() {
  RasterF dtm(10, 10, 0.0f);
  dtm.transform = GeoTransform::northUp(0, 10, 1);
  dtm.nodata = -9999.0;
  for (int r = 0; r < 10; ++r)
    for (int c = 0; c < 10; ++c) dtm.at(c, r) = float(5 + 0.5 * (c + 0.5) + 0.25 * (10 - r - 0.5));
  return dtm;
}

PointCloud points(std::vector<double> x, std::vector<double> y, std::vector<double> z) {
  PointCloud cloud;
  cloud.x = std::move(x);
  cloud.y = std::move(y);
  cloud.z = std::move(z);
  cloud.classification.assign(cloud.size(), 1);
  return cloud;
}

TEST(Normalize, BilinearHeightOnAPlaneIsExact) {
  PointCloud cloud = points({2.3, 7.9, 0.6}, {4.1, 1.7, 9.4}, {20, 8, 7});
  const NormalizeResult result = normalizeHeights(cloud, planeDtm());
  EXPECT_EQ(result.withoutGround, 0u);
  const ExtraDimension* hag = cloud.findExtra("HeightAboveGround");
  ASSERT_NE(hag, nullptr);
  EXPECT_EQ(hag->lasType, 9);
  ASSERT_TRUE(hag->noData.has_value());
  for (std::size_t i = 0; i < cloud.size(); ++i)
    EXPECT_NEAR(hag->values[i], cloud.z[i] - (5 + 0.5 * cloud.x[i] + 0.25 * cloud.y[i]), 1e-5);
  EXPECT_EQ(cloud.z[0], 20);  // z kept
}

TEST(Normalize, OutsideTheDtmOrOverNanGetsNodata) {
  RasterF dtm = planeDtm();
  dtm.at(5, 5) = NAN;  // cell x in [5, 6), y in [4, 5)
  // 0: outside; 1: inside the NaN cell; 2: next to it (own cell valid: its own value);
  // 3: in the outer half cell (clamped bilinear of edge cells).
  PointCloud cloud = points({-0.5, 5.5, 4.8, 9.9}, {5, 4.5, 4.5, 9.9}, {0, 10, 10, 30});
  const NormalizeResult result = normalizeHeights(cloud, dtm);
  EXPECT_EQ(result.withoutGround, 2u);
  const ExtraDimension& hag = *cloud.findExtra("HeightAboveGround");
  EXPECT_EQ(hag.values[0], kHeightAboveGroundNodata);
  EXPECT_EQ(hag.values[1], kHeightAboveGroundNodata);
  EXPECT_NEAR(hag.values[2], 10 - dtm.at(4, 5), 1e-5);
  EXPECT_NEAR(hag.values[3], 30 - dtm.at(9, 0), 1e-5);
}

TEST(Normalize, DtmCoveringPartOfTheCloudAndReplaceZ) {
  PointCloud cloud = points({1, 15, 3, 12}, {1, 1, 3, 20}, {10, 10, 9, 9});
  cloud.intensity = {11, 22, 33, 44};
  NormalizeOptions replace;
  replace.replaceZ = true;
  const NormalizeResult result = normalizeHeights(cloud, planeDtm(), replace);
  EXPECT_EQ(result.withoutGround, 2u);
  EXPECT_EQ(result.removed, 2u);
  ASSERT_EQ(cloud.size(), 2u);
  EXPECT_EQ(cloud.intensity, (std::vector<std::uint16_t>{11, 33}));
  EXPECT_NEAR(cloud.z[0], 10 - (5 + 0.5 + 0.25), 1e-5);
  EXPECT_NEAR(cloud.z[1], 9 - (5 + 1.5 + 0.75), 1e-5);
  EXPECT_NEAR(cloud.findExtra("HeightAboveGround")->values[1], cloud.z[1], 1e-12);
}

TEST(Normalize, HeightInMetresForFeetAndOverwritesAnOldDimension) {
  PointCloud cloud = points({2.5}, {2.5}, {20});
  cloud.crs = Crs::fromEpsg(2994);
  normalizeHeights(cloud, planeDtm());
  normalizeHeights(cloud, planeDtm());
  ASSERT_EQ(cloud.extra.size(), 1u);
  EXPECT_NEAR(cloud.extra[0].values[0], (20 - (5 + 1.25 + 0.625)) * 0.3048, 1e-6);
}

TEST(Normalize, EmptyDtmIsAnError) {
  PointCloud cloud = points({0}, {0}, {0});
  EXPECT_THROW(normalizeHeights(cloud, RasterF{}), Error);
}

}  // namespace
}  // namespace lisar
