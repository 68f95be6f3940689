#include <gtest/gtest.h>

#include <cmath>

#include "lisar/core/error.hpp"
#include "lisar/core/raster.hpp"
#include "lisar/pipeline/pipeline.hpp"
#include "test_support.hpp"

namespace lisar::pipeline {
namespace {

using nlohmann::json;

json presetScene(const std::string& quality, const json& user) {
  json scene = defaultScene();
  for (const auto& [section, values] : user.items())
    if (values.is_object())
      for (const auto& [k, v] : values.items()) scene[section][k] = v;
  scene["quality"] = quality;
  applyQualityPreset(scene, user);
  return scene;
}

TEST(Preset, MeshErrorKeepsTheSlantRangeErrorToAShareOfAPixel) {
  const json user = {{"sensor", {{"azimuth_spacing_m", 1.0}, {"range_spacing_m", 1.0},
                                 {"incidence_deg", 35.0}}}};
  const double c = std::cos(35.0 * M_PI / 180.0);
  EXPECT_NEAR(presetScene("fast", user)["mesh"]["max_error"].get<double>(), 1.0 / c, 1e-3);
  EXPECT_NEAR(presetScene("balanced", user)["mesh"]["max_error"].get<double>(), 0.5 / c, 1e-3);
  EXPECT_NEAR(presetScene("accurate", user)["mesh"]["max_error"].get<double>(), 0.25 / c, 1e-3);
  EXPECT_EQ(presetScene("fast", user)["sensor"]["oversampling"], 1);
  EXPECT_EQ(presetScene("accurate", user)["sensor"]["oversampling"], 4);
  EXPECT_EQ(presetScene("fast", user)["sensor"]["double_bounce"], false);
  EXPECT_EQ(presetScene("fast", user)["mesh"]["walls"], false);
  EXPECT_EQ(presetScene("accurate", user)["sensor"]["psf"], true);
}

TEST(Preset, KeysTheSceneSetsWinOverThePreset) {
  const json user = {{"mesh", {{"max_error", 0.07}}}, {"sensor", {{"oversampling", 3}}}};
  json scene = defaultScene();
  scene["mesh"]["max_error"] = 0.07;
  scene["sensor"]["oversampling"] = 3;
  scene["quality"] = "fast";
  const auto log = applyQualityPreset(scene, user);
  EXPECT_EQ(scene["mesh"]["max_error"], 0.07);
  EXPECT_EQ(scene["sensor"]["oversampling"], 3);
  bool said = false;
  for (const auto& line : log) said = said || line.find("mesh.max_error = 0.07: set by the scene") == 0;
  EXPECT_TRUE(said);
}

TEST(Preset, UnknownQualityIsAnError) {
  json scene = defaultScene();
  scene["quality"] = "best";
  EXPECT_THROW(applyQualityPreset(scene, json::object()), Error);
}

TEST(Preset, DoubleBounceFollowsTheShareOfSmoothCells) {
  test::TempDir dir;
  Raster<std::uint8_t> classes(10, 10, 3);  // rough everywhere
  classes.transform = GeoTransform::northUp(0, 10, 1);
  writeGeoTiff(dir / "rough.tif", classes);
  classes.at(0, 0) = 1;
  classes.at(1, 0) = 1;  // 2% smooth
  writeGeoTiff(dir / "some.tif", classes);
  std::string why;
  EXPECT_FALSE(smoothGroundForDoubleBounce(dir / "rough.tif", 0.01, &why));
  EXPECT_NE(why.find("0% of the roughness cells are smooth"), std::string::npos) << why;
  EXPECT_TRUE(smoothGroundForDoubleBounce(dir / "some.tif", 0.01, &why));
  EXPECT_NE(why.find("2% of the roughness cells"), std::string::npos) << why;
}

}  // namespace
}  // namespace lisar::pipeline
