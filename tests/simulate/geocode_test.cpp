#include <gtest/gtest.h>

#include <cmath>

#include "lisar/simulate/geocode.hpp"

namespace lisar {
namespace {

PlaneWaveGrid utmGrid(double heading, bool right) {
  PlaneWaveGrid g;
  g.headingDeg = heading;
  g.incidenceDeg = 35.0;
  g.rightLooking = right;
  g.rows = 400;
  g.cols = 400;
  g.azimuthSpacing = 0.5;
  g.rangeSpacing = 0.5;
  const Vec3d origin{513000.0, 5403000.0, 250.0};
  const Vec3d f = g.azimuthDirection(), u = g.toSensor();
  g.azimuth0 = f[0] * origin[0] + f[1] * origin[1] - 100.0;
  g.range0 = -(u[0] * origin[0] + u[1] * origin[1] + u[2] * origin[2]) - 100.0;
  return g;
}

TEST(Geocode, DesignConventionsForHeadingZeroRightLooking) {
  const PlaneWaveGrid g = utmGrid(0.0, true);
  const Vec3d f = g.azimuthDirection(), l = g.lookDirection(), u = g.toSensor();
  EXPECT_NEAR(f[1], 1.0, 1e-15);  // flying north
  EXPECT_NEAR(l[0], 1.0, 1e-15);  // looking east
  EXPECT_NEAR(u[0], -std::sin(35 * M_PI / 180), 1e-15);
  // A point h metres up appears h cos(theta) nearer in slant range.
  const auto ground = g.radarFromMap({513010.0, 5403000.0, 0.0});
  const auto up = g.radarFromMap({513010.0, 5403000.0, 20.0});
  EXPECT_NEAR((ground[1] - up[1]) * g.rangeSpacing, 20.0 * std::cos(35 * M_PI / 180), 1e-9);
  EXPECT_NEAR(ground[0], up[0], 1e-12);
}

TEST(Geocode, MapRadarMapRoundTripOnTerrainWithinATenthOfAPixel) {
  for (double heading : {0.0, 190.0, 347.5}) {
    for (bool right : {true, false}) {
      const PlaneWaveGrid g = utmGrid(heading, right);
      RasterF dtm(300, 300);
      dtm.transform = GeoTransform::northUp(512850.0, 5403150.0, 1.0);
      for (int r = 0; r < dtm.rows; ++r)
        for (int c = 0; c < dtm.cols; ++c)
          dtm.at(c, r) = float(250.0 + 5.0 * std::sin(c * 0.02) + 0.1 * r);  // rolling terrain
      for (int k = 0; k < 50; ++k) {
        const double x = 512900.0 + 3.7 * k, y = 5403100.0 - 2.9 * k;
        const double z = *sampleBilinear(dtm, x, y);
        const auto rc = g.radarFromMap({x, y, z});
        const auto back = mapFromRadarOnDtm(g, rc[0], rc[1], dtm);
        ASSERT_TRUE(back.has_value());
        EXPECT_LT(std::hypot((*back)[0] - x, (*back)[1] - y), 0.1 * g.rangeSpacing)
            << "heading " << heading << " right " << right;
      }
    }
  }
}

TEST(Geocode, GeocodedLayerPutsARadarPixelBackOnItsMapCell) {
  const PlaneWaveGrid g = utmGrid(30.0, true);
  RasterF dtm(200, 200, 250.0f);
  dtm.transform = GeoTransform::northUp(512900.0, 5403100.0, 1.0);
  std::vector<float> image(std::size_t(g.rows) * g.cols, 0.0f);
  // Mark the radar pixel of the map cell (120, 80)'s centre.
  const double x = dtm.transform.worldX(120.5, 80.5), y = dtm.transform.worldY(120.5, 80.5);
  const auto rc = g.radarFromMap({x, y, 250.0});
  image[std::size_t(std::lround(rc[0])) * g.cols + std::lround(rc[1])] = 1.0f;
  const auto out = geocodeLayers(g, {{"mask", &image, false}}, dtm);
  EXPECT_EQ(out[0].at(120, 80), 1.0f);
  double total = 0;
  for (float v : out[0].values)
    if (!std::isnan(v)) total += v;
  EXPECT_LE(total, 4.0);  // a 0.5 m radar pixel lands on at most a few 1 m cells
}

}  // namespace
}  // namespace lisar
