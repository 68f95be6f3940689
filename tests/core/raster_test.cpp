#include <gtest/gtest.h>

#include "lisar/core/crs.hpp"
#include "lisar/core/error.hpp"
#include "lisar/core/raster.hpp"
#include "test_support_impl.hpp"

namespace lisar {
namespace {

TEST(Raster, GeoTiffRoundTripKeepsValuesTransformCrsAndNodata) {
  test::TempDir dir;
  RasterF r(3, 2);
  for (int i = 0; i < 6; ++i) r.values[i] = 0.5f * i;
  r.transform = GeoTransform::northUp(513000.0, 5403000.0, 0.5);
  r.crsWkt = Crs::fromEpsg(32632).wkt();
  r.nodata = -9999.0;
  r.at(2, 1) = -9999.0f;
  writeGeoTiff(dir / "r.tif", r);
  const RasterF back = readRasterF(dir / "r.tif");
  ASSERT_EQ(back.cols, 3);
  ASSERT_EQ(back.rows, 2);
  EXPECT_EQ(back.values[4], 2.0f);
  EXPECT_TRUE(back.isNodata(back.at(2, 1)));
  EXPECT_DOUBLE_EQ(back.transform.t[0], 513000.0);
  EXPECT_DOUBLE_EQ(back.transform.t[5], -0.5);
  EXPECT_EQ(Crs::fromWkt(back.crsWkt).epsg().value_or(0), 32632);
  // No temporary file left beside it.
  int files = 0;
  for (auto& e : std::filesystem::directory_iterator(dir.path())) files += e.is_regular_file();
  EXPECT_EQ(files, 1);
}

TEST(Raster, BilinearIsExactOnAPlaneAndRefusesNodata) {
  RasterF r(4, 4);
  r.transform = GeoTransform::northUp(0.0, 4.0, 1.0);
  for (int row = 0; row < 4; ++row)
    for (int col = 0; col < 4; ++col) {
      const double x = col + 0.5, y = 4.0 - (row + 0.5);
      r.at(col, row) = float(2.0 * x + 3.0 * y);
    }
  EXPECT_NEAR(*sampleBilinear(r, 1.7, 2.2), 2 * 1.7 + 3 * 2.2, 1e-5);
  EXPECT_FALSE(sampleBilinear(r, -0.1, 2.0).has_value());
  r.nodata = -1;
  r.at(1, 1) = -1;
  EXPECT_FALSE(sampleBilinear(r, 1.6, 2.6).has_value());
}

TEST(Raster, ExrRoundTripKeepsNamedLayers) {
  test::TempDir dir;
  std::vector<float> a{1, 2, 3, 4, 5, 6}, b{-1, 0, 1e-30f, 1e30f, 7, 8};
  writeExr(dir / "x.exr", 3, 2, {{"intensity", a.data()}, {"shadow", b.data()}});
  const ExrImage img = readExr(dir / "x.exr");
  EXPECT_EQ(img.cols, 3);
  EXPECT_EQ(img.channel("intensity"), a);
  EXPECT_EQ(img.channel("shadow"), b);
  EXPECT_THROW(img.channel("nope"), Error);
}

TEST(Crs, FeetUnitsAndGeodeticRoundTrip) {
  const Crs utm = Crs::fromUserString("EPSG:32632");
  EXPECT_EQ(utm.epsg().value_or(0), 32632);
  EXPECT_DOUBLE_EQ(utm.horizontalToMetre(), 1.0);
  const auto ll = utm.geodeticFromNative(513000.0, 5403000.0);
  EXPECT_NEAR(ll[0], 48.78, 0.02);  // Stuttgart
  EXPECT_NEAR(ll[1], 9.18, 0.02);
  const auto back = utm.nativeFromGeodetic(ll[0], ll[1]);
  EXPECT_NEAR(back[0], 513000.0, 1e-6);
  EXPECT_NEAR(back[1], 5403000.0, 1e-6);
  const Crs ft = Crs::fromEpsg(2994);  // NAD83(HARN) / Oregon Lambert (ft)
  EXPECT_NEAR(ft.horizontalToMetre(), 0.3048, 1e-9);
  EXPECT_THROW(Crs::fromEpsg(999999), Error);
  EXPECT_THROW(Crs::fromUserString("not a crs"), Error);
}

TEST(Crs, MetreVersionOfAFeetCrsPlacesPointsIdentically) {
  const Crs ft = Crs::fromEpsg(2994);  // Oregon Lambert, international feet
  const Crs m = ft.withMetreUnits();
  EXPECT_DOUBLE_EQ(m.horizontalToMetre(), 1.0);
  const auto llFeet = ft.geodeticFromNative(636500.0, 849200.0);
  const auto llMetre = m.geodeticFromNative(636500.0 * 0.3048, 849200.0 * 0.3048);
  EXPECT_NEAR(llFeet[0], llMetre[0], 1e-9);
  EXPECT_NEAR(llFeet[1], llMetre[1], 1e-9);
  EXPECT_EQ(Crs::fromEpsg(32632).withMetreUnits().epsg().value_or(0), 32632);
}

TEST(LocalFrame, EnuRoundTripAtUtmScale) {
  LocalFrame frame(48.78, 9.18, 250.0);
  const auto enu = frame.enuFromGeodetic(48.781, 9.181, 260.0);
  EXPECT_NEAR(enu[1], 111.2, 0.5);  // 0.001 deg of latitude
  const auto geo = frame.geodeticFromEnu(enu[0], enu[1], enu[2]);
  EXPECT_NEAR(geo[0], 48.781, 1e-10);
  EXPECT_NEAR(geo[2], 260.0, 1e-6);
}

}  // namespace
}  // namespace lisar
