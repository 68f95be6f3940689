// Quicklooks: the hillshade against its closed form, north up, nodata transparent, the overlays,
// the PNG bytes and the index of a folder.
#include "lisar/report/quicklook.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "lisar/core/raster.hpp"
#include "test_support.hpp"

namespace lisar::report {
namespace {

const float kNan = std::numeric_limits<float>::quiet_NaN();

// A north-up raster of f(x, y) at the cell centres, cell size `cell`.
template <class F>
RasterF plane(int cols, int rows, double cell, F f, bool southUp = false) {
  RasterF r(cols, rows);
  r.transform = southUp ? GeoTransform{{0, cell, 0, 0, 0, cell}}
                        : GeoTransform::northUp(0, rows * cell, cell);
  for (int row = 0; row < rows; ++row)
    for (int col = 0; col < cols; ++col)
      r.at(col, row) = float(
          f(r.transform.worldX(col + 0.5, row + 0.5), r.transform.worldY(col + 0.5, row + 0.5)));
  return r;
}

// n . s for the sun at 315 deg azimuth, 45 deg high and a plane z = p x + q y.
double expectedShade(double p, double q) {
  // Sun vector (sin 315 cos 45, cos 315 cos 45, sin 45) = (-1/2, 1/2, 1/sqrt 2); the plane's
  // normal (-p, -q, 1) / sqrt(1 + p^2 + q^2).
  return std::max(0.0, (0.5 * p - 0.5 * q + std::sqrt(0.5)) / std::sqrt(1 + p * p + q * q));
}

TEST(Hillshade, PlanesMatchTheirClosedFormForEitherRowOrder) {
  for (bool southUp : {false, true}) {
    const auto flat = hillshade(plane(
        5, 4, 2.0, [](double, double) { return 7.0; }, southUp));
    for (float v : flat) EXPECT_NEAR(v, std::sqrt(0.5), 1e-6);
    // Rising to the east: facing west, towards the north-west sun.
    const auto east = hillshade(plane(
        5, 4, 2.0, [](double x, double) { return x; }, southUp));
    for (float v : east) EXPECT_NEAR(v, (0.5 + std::sqrt(0.5)) / std::sqrt(2.0), 1e-6);
    // Rising to the north: facing south, away from the sun.
    const auto north = hillshade(plane(
        5, 4, 2.0, [](double, double y) { return y; }, southUp));
    for (float v : north) EXPECT_NEAR(v, (-0.5 + std::sqrt(0.5)) / std::sqrt(2.0), 1e-6);
    const auto both = hillshade(plane(
        5, 4, 0.5, [](double x, double y) { return 2 * x - y; }, southUp));
    for (float v : both) EXPECT_NEAR(v, expectedShade(2, -1), 1e-6) << southUp;
  }
}

TEST(Hillshade, NodataStaysNodataAndItsNeighboursUseOneSidedDifferences) {
  RasterF r = plane(5, 3, 1.0, [](double x, double) { return 3 * x; });
  r.at(2, 1) = kNan;
  const auto shade = hillshade(r);
  EXPECT_TRUE(std::isnan(shade[1 * 5 + 2]));
  for (std::size_t i = 0; i < shade.size(); ++i)
    if (i != 7) {
      EXPECT_NEAR(shade[i], expectedShade(3, 0), 1e-6) << i;
    }
}

TEST(Quicklook, NorthIsTheTopRowAndNodataIsTransparent) {
  // Heights 0 (south row) .. 2 (north row), stored south-up; one cell without a value.
  RasterF r = plane(
      3, 3, 1.0, [](double, double y) { return std::floor(y); }, true);
  r.at(0, 0) = kNan;  // the south-west cell
  double lo = 0, hi = 0;
  const RgbaImage img = renderQuicklook({r}, {QuicklookStyle::Scalar, "stretched", ""}, &lo, &hi);
  ASSERT_EQ(img.width, 3);
  ASSERT_EQ(img.height, 3);
  EXPECT_EQ(lo, 0);
  EXPECT_EQ(hi, 2);
  auto px = [&](int col, int row) { return &img.rgba[(std::size_t(row) * 3 + col) * 4]; };
  const Rgb top = colourScale("stretched").at(1), bottom = colourScale("stretched").at(0);
  EXPECT_EQ((Rgb{px(1, 0)[0], px(1, 0)[1], px(1, 0)[2]}), top);  // north (highest) on top
  EXPECT_EQ((Rgb{px(1, 2)[0], px(1, 2)[1], px(1, 2)[2]}), bottom);
  EXPECT_EQ(px(1, 0)[3], 255);
  EXPECT_EQ(px(0, 2)[3], 0);  // the south-west nodata cell, now bottom left
}

TEST(Quicklook, CategoriesAreExactColoursAndUnknownValuesTransparent) {
  RasterF r(4, 1);
  r.transform = GeoTransform::northUp(0, 1, 1);
  r.nodata = 255;
  r.values = {1, 3, 255, 9};
  const RgbaImage img = renderQuicklook({r}, recipeFor("material_X.tif"));
  const ColourScale& m = colourScale("materials");
  EXPECT_EQ((Rgb{img.rgba[0], img.rgba[1], img.rgba[2]}), *m.colourOf(1, 0, 0));
  EXPECT_EQ((Rgb{img.rgba[4], img.rgba[5], img.rgba[6]}), *m.colourOf(3, 0, 0));
  EXPECT_EQ(img.rgba[3], 255);
  EXPECT_EQ(img.rgba[11], 0);  // nodata
  EXPECT_EQ(img.rgba[15], 0);  // not a material
}

TEST(Quicklook, BackscatterIsGreyOnFixedLimitsWithSemiTransparentOverlays) {
  RasterF db(3, 1), layover(3, 1), shadow(3, 1);
  for (RasterF* r : {&db, &layover, &shadow}) r->transform = GeoTransform::northUp(0, 1, 1);
  db.values = {-10, kNan, kNan};  // middle of -25..+5; zero power; outside the image
  layover.values = {1, 0, kNan};
  shadow.values = {0, 1, kNan};
  double lo = 0, hi = 0;
  const RgbaImage img = renderQuicklook({db, layover, shadow}, recipeFor("geocoded.tif"), &lo, &hi);
  EXPECT_EQ(lo, -25);
  EXPECT_EQ(hi, 5);
  const Overlay& l = layoverOverlay();
  const double grey = std::lround(127.5);  // t = 0.5 between black and white
  EXPECT_EQ(img.rgba[0], std::lround(grey + l.alpha * (l.colour.r - grey)));
  EXPECT_EQ(img.rgba[2], std::lround(grey + l.alpha * (l.colour.b - grey)));
  const Overlay& s = shadowOverlay();
  EXPECT_EQ(img.rgba[4 + 2], std::lround(s.alpha * s.colour.b));  // shadow over black
  EXPECT_EQ(img.rgba[4 + 3], 255);
  EXPECT_EQ(img.rgba[8 + 3], 0);  // no value in any band: transparent
}

TEST(Quicklook, HeightLimitsAreTheFirstAndNinetyNinthPercentile) {
  RasterF r(101, 1);
  r.transform = GeoTransform::northUp(0, 1, 1);
  for (int i = 0; i <= 100; ++i) r.values[std::size_t(i)] = float(1000 + i);
  double lo = 0, hi = 0;
  renderQuicklook({r}, recipeFor("dtm.tif"), &lo, &hi);
  EXPECT_EQ(lo, 1001);
  EXPECT_EQ(hi, 1099);
}

TEST(Quicklook, PngHoldsTheExactRgbaBytes) {
  test::TempDir dir;
  RgbaImage img;
  img.width = 5;
  img.height = 3;
  for (int i = 0; i < 5 * 3 * 4; ++i) img.rgba.push_back(std::uint8_t(i * 17 % 256));
  writeRgbaPng(dir / "a.png", img);
  for (int band = 1; band <= 4; ++band) {
    const RasterF read = readRasterF(dir / "a.png", band);
    ASSERT_EQ(read.cols, 5);
    ASSERT_EQ(read.rows, 3);
    for (std::size_t i = 0; i < 15; ++i) EXPECT_EQ(read.values[i], img.rgba[i * 4 + band - 1]);
  }
}

TEST(Quicklook, RasterReadWithoutItsCrsKeepsValuesTransformAndNodata) {
  test::TempDir dir;
  RasterF r = plane(3, 2, 2.0, [](double x, double y) { return x + 10 * y; });
  r.crsWkt = "EPSG:32632";
  r.nodata = -9999;
  r.at(1, 1) = -9999;
  writeGeoTiff(dir / "a.tif", r);
  const RasterF with = readRasterF(dir / "a.tif"), without = readRasterF(dir / "a.tif", 1, false);
  EXPECT_FALSE(with.crsWkt.empty());
  EXPECT_TRUE(without.crsWkt.empty());
  EXPECT_EQ(without.values, with.values);
  EXPECT_EQ(without.transform.t, with.transform.t);
  EXPECT_EQ(without.nodata, with.nodata);
}

TEST(Quicklook, FolderIndexCoversEveryMapAndSkipsHiddenFolders) {
  test::TempDir dir;
  std::filesystem::create_directories(dir / "roughness");
  std::filesystem::create_directories(dir / ".lisar");
  RasterF dtm = plane(6, 4, 1.0, [](double x, double y) { return 100 + x + y; });
  writeGeoTiff(dir / "dtm.tif", dtm);
  writeGeoTiff(dir / ".lisar" / "hidden.tif", dtm);
  std::filesystem::create_directories(dir / "synth" / "truth");
  writeGeoTiff(dir / "synth" / "truth" / "dtm.tif", dtm);  // reference maps come last
  Raster<std::uint8_t> cls(2, 2, 2);
  cls.transform = GeoTransform::northUp(0, 20, 10);
  writeGeoTiff(dir / "roughness" / "class_X.tif", cls);
  const auto entries = writeQuicklooks(dir.path());
  ASSERT_EQ(entries.size(), 3u);
  EXPECT_EQ(entries[2].png, "synth/truth/dtm.png");
  EXPECT_EQ(entries[0].raster, "dtm.tif");
  EXPECT_EQ(entries[0].png, "dtm.png");
  EXPECT_EQ(entries[1].png, "roughness/class_X.png");
  EXPECT_EQ(entries[1].scale, "classes");
  EXPECT_TRUE(std::filesystem::exists(dir / "dtm.png"));
  EXPECT_FALSE(std::filesystem::exists(dir / ".lisar" / "hidden.png"));
  const RasterF png = readRasterF(dir / "roughness" / "class_X.png", 1);
  EXPECT_EQ(png.values[0], colourScale("classes").colourOf(2, 0, 0)->r);
  const auto index = readQuicklookIndex(dir.path());
  ASSERT_EQ(index.size(), 3u);
  EXPECT_EQ(index[0].toJson(), entries[0].toJson());
  EXPECT_EQ(index[1].toJson(), entries[1].toJson());
}

}  // namespace
}  // namespace lisar::report
