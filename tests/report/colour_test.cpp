// Colour scales: the stops, the axes, the categories and the catalogue that picks them.
#include "lisar/report/colour.hpp"

#include <gtest/gtest.h>

#include <cmath>

#include "lisar/report/quicklook.hpp"

namespace lisar::report {
namespace {

TEST(ColourScale, ViridisEndsAndMidpointsAreTheStopsAndTheirMeans) {
  const ColourScale& s = colourScale("sigma_h");
  EXPECT_EQ(s.at(0), (Rgb{0x44, 0x01, 0x54}));
  EXPECT_EQ(s.at(1), (Rgb{0xfd, 0xe7, 0x25}));
  EXPECT_EQ(s.at(0.5), (Rgb{0x21, 0x91, 0x8c}));  // the 6th of 11 stops
  // Half way between the first two stops (0x440154, 0x482475), rounded half away from zero.
  EXPECT_EQ(s.at(0.05), (Rgb{70, 19, 101}));
  EXPECT_EQ(s.at(-3), s.at(0));
  EXPECT_EQ(s.at(7), s.at(1));
}

TEST(ColourScale, LogAxisPlacesDecadesEvenlyAndClamps) {
  const ColourScale& s = colourScale("sigma_h");
  ASSERT_EQ(s.kind, ScaleKind::Log10);
  EXPECT_DOUBLE_EQ(s.min, 0.01);
  EXPECT_DOUBLE_EQ(s.max, 10);
  EXPECT_NEAR(s.position(0.1, s.min, s.max), 1.0 / 3, 1e-12);
  EXPECT_NEAR(s.position(1.0, s.min, s.max), 2.0 / 3, 1e-12);
  EXPECT_EQ(s.position(0.001, s.min, s.max), 0.0);
  EXPECT_EQ(s.position(0.0, s.min, s.max), 0.0);  // no log of zero: the bottom of the scale
  EXPECT_EQ(s.position(100, s.min, s.max), 1.0);
  EXPECT_EQ(s.ticks(s.min, s.max), (std::vector<double>{0.01, 0.1, 1, 10}));
}

TEST(ColourScale, LinearTicksStepOneTwoFive) {
  const ColourScale& db = colourScale("backscatter_db");
  EXPECT_EQ(db.ticks(-25, 5), (std::vector<double>{-25, -20, -15, -10, -5, 0, 5}));
  const std::vector<double> share = colourScale("share").ticks(0, 1);
  ASSERT_EQ(share.size(), 6u);
  for (std::size_t i = 0; i < share.size(); ++i) EXPECT_NEAR(share[i], 0.2 * double(i), 1e-12);
  EXPECT_NEAR(db.position(-10, -25, 5), 0.5, 1e-12);
  // A constant raster (lo == hi) sits in the middle instead of dividing by zero.
  EXPECT_EQ(db.position(3, 3, 3), 0.5);
  EXPECT_TRUE(db.ticks(3, 3).empty());
}

TEST(ColourScale, ClassesAreTheSameFourColoursInEveryBandAndZeroIsTransparent) {
  for (const char* band : {"X", "C", "S", "L", "P"})
    EXPECT_EQ(recipeFor(std::string("roughness/class_") + band + ".tif").scale, "classes");
  const ColourScale& s = colourScale("classes");
  ASSERT_EQ(s.categories.size(), 4u);
  EXPECT_EQ(s.categories[0].label, "smooth");
  EXPECT_EQ(s.categories[1].label, "intermediate");
  EXPECT_EQ(s.categories[2].label, "rough");
  for (int v = 1; v <= 4; ++v) ASSERT_TRUE(s.colourOf(v, 0, 0)) << v;
  for (int a = 1; a <= 4; ++a)
    for (int b = a + 1; b <= 4; ++b) EXPECT_NE(*s.colourOf(a, 0, 0), *s.colourOf(b, 0, 0));
  EXPECT_FALSE(s.colourOf(0, 0, 0));                           // no estimate
  EXPECT_FALSE(colourScale("materials").colourOf(255, 0, 0));  // material nodata
  EXPECT_EQ(colourScale("materials").categories.size(), 5u);
}

TEST(ColourScale, CatalogueGivesEveryMapItsScale) {
  EXPECT_EQ(recipeFor("dtm.tif").style, QuicklookStyle::TintedHillshade);
  EXPECT_EQ(recipeFor("mesh/dsm.tif").style, QuicklookStyle::TintedHillshade);
  EXPECT_EQ(recipeFor("roughness/sigma_h_robust.tif").scale, "sigma_h");
  EXPECT_EQ(recipeFor("roughness/multi_return_share.tif").scale, "share");
  EXPECT_EQ(recipeFor("roughness/material_L.tif").scale, "materials");
  EXPECT_EQ(recipeFor("products/geocoded.tif").style, QuicklookStyle::Backscatter);
  EXPECT_EQ(recipeFor("synth/truth/whatever.tif").scale, "stretched");
  // The report's order: terrain, backscatter, sigma_h, then per band (X, C, S, L, P) its classes
  // and materials, then the other roughness maps, unknown maps last.
  const char* order[] = {"dtm.tif",
                         "dsm.tif",
                         "geocoded.tif",
                         "sigma_h.tif",
                         "class_X.tif",
                         "material_X.tif",
                         "class_C.tif",
                         "material_C.tif",
                         "class_P.tif",
                         "material_P.tif",
                         "multi_return_share.tif",
                         "point_count.tif",
                         "regions.tif"};
  for (std::size_t i = 1; i < std::size(order); ++i)
    EXPECT_LT(recipeFor(order[i - 1]).rank, recipeFor(order[i]).rank) << order[i];
  for (const ColourScale& s : colourScales()) {
    if (s.kind == ScaleKind::Categorical) continue;
    EXPECT_GE(s.stops.size(), 2u) << s.id;
    EXPECT_TRUE(s.limitsFromData || s.max > s.min) << s.id;
    EXPECT_FALSE(s.note.empty()) << s.id;
  }
}

}  // namespace
}  // namespace lisar::report
