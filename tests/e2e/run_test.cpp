// End-to-end tests of `lisar run`: the whole chain on the synthetic city and on real data.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <map>
#include <sstream>
#include <nlohmann/json.hpp>

#include "lisar/core/crs.hpp"
#include "lisar/core/raster.hpp"
#include "lisar/lidar/io.hpp"
#include "test_support.hpp"

namespace lisar {
namespace {

using nlohmann::json;

void writeScene(const std::filesystem::path& path, const json& scene) {
  std::ofstream(path) << scene.dump(2);
}

TEST(Run, PrintDefaultsIsValidJsonWithEveryStage) {
  const auto result = test::runLisar("run --print-defaults");
  ASSERT_EQ(result.exitCode, 0) << result.err;
  const json defaults = json::parse(result.out);
  for (const char* key : {"input", "output", "ground", "dtm", "roughness", "mesh", "sensor",
                          "acquisition", "products"})
    EXPECT_TRUE(defaults.contains(key)) << key;
  EXPECT_EQ(defaults["input"], "synthetic");
}

TEST(Run, UnknownKeysAndBadValuesAreErrorsNamingTheKey) {
  test::TempDir dir;
  writeScene(dir / "a.json", {{"output", "o"}, {"mesh", {{"max_eror", 1.0}}}});
  auto result = test::runLisar("run " + (dir / "a.json").string());
  EXPECT_NE(result.exitCode, 0);
  EXPECT_NE(result.err.find("unknown key 'mesh.max_eror'"), std::string::npos) << result.err;
  EXPECT_NE(result.err.find((dir / "a.json").string()), std::string::npos) << result.err;
  writeScene(dir / "b.json", {{"output", "o"}, {"dtm", {{"resolution", "fine"}}}});
  result = test::runLisar("run " + (dir / "b.json").string());
  EXPECT_NE(result.exitCode, 0);
  EXPECT_NE(result.err.find("key 'dtm.resolution'"), std::string::npos) << result.err;
  writeScene(dir / "c.json", {{"input", "missing.las"}});
  result = test::runLisar("run " + (dir / "c.json").string());
  EXPECT_NE(result.exitCode, 0);
  EXPECT_NE(result.err.find("missing.las: no such file"), std::string::npos) << result.err;
}

// Stage status lines of the summary table: "name status ...".
std::map<std::string, std::string> statuses(const std::string& out) {
  std::map<std::string, std::string> s;
  std::istringstream in(out);
  std::string line;
  while (std::getline(in, line)) {
    std::istringstream words(line);
    std::string name, a, b;
    words >> name >> a >> b;
    if (a == "ran") s[name] = "ran";
    if (a == "up" && b == "to") s[name] = "up to date";
  }
  return s;
}

TEST(Run, SyntheticCityChainWritesGeoreferencedProductsAndSkipsUpToDateStages) {
  test::TempDir dir;
  const json scene = {{"output", "out"},
                      {"synthetic", {{"extent", 120.0}, {"density", 4.0}, {"seed", 3}}},
                      {"sensor", {{"azimuth_spacing_m", 1.0}, {"range_spacing_m", 1.0}}}};
  writeScene(dir / "scene.json", scene);
  auto result = test::runLisar("run " + (dir / "scene.json").string());
  ASSERT_EQ(result.exitCode, 0) << result.err;
  auto st = statuses(result.out);
  for (const char* stage : {"synth", "ground", "dtm", "normalize", "roughness", "mesh",
                            "simulate", "products"})
    EXPECT_EQ(st[stage], "ran") << stage << "\n" << result.out;
  const auto out = dir / "out";
  for (const char* file : {"ground.las", "dtm.tif", "normalized.las", "roughness/sigma_h.tif",
                           "mesh/city.ply", "sar/image.exr", "sar/quicklook.png",
                           "sar/metadata.json", "products/geocoded.tif", "products/radar.json"})
    EXPECT_TRUE(std::filesystem::exists(out / file)) << file;

  // The geocoded product is in the cloud's CRS and covers the cloud's extent.
  const RasterF geocoded = readRasterF(out / "products" / "geocoded.tif");
  EXPECT_EQ(Crs::fromWkt(geocoded.crsWkt).epsg().value_or(0), 32632);
  const PointCloud cloud = readPointCloud(out / "synth" / "cloud.las");
  const double x0 = geocoded.transform.worldX(0, 0), y0 = geocoded.transform.worldY(0, 0);
  const double x1 = geocoded.transform.worldX(geocoded.cols, geocoded.rows);
  const double y1 = geocoded.transform.worldY(geocoded.cols, geocoded.rows);
  const auto [minX, maxX] = std::minmax_element(cloud.x.begin(), cloud.x.end());
  const auto [minY, maxY] = std::minmax_element(cloud.y.begin(), cloud.y.end());
  EXPECT_LE(x0, *minX);
  EXPECT_GE(x1, *maxX);
  EXPECT_GE(y0, *maxY);
  EXPECT_LE(y1, *minY);
  EXPECT_LT(x1 - x0, (*maxX - *minX) + 2.0);
  std::size_t finite = 0;
  for (float v : geocoded.values) finite += std::isfinite(v);
  EXPECT_GT(finite, geocoded.values.size() / 2);  // most of the map has a backscatter value

  // The same scene again: nothing is redone.
  result = test::runLisar("run " + (dir / "scene.json").string());
  ASSERT_EQ(result.exitCode, 0) << result.err;
  st = statuses(result.out);
  for (const auto& [stage, status] : st) EXPECT_EQ(status, "up to date") << stage;

  // A mesh option changes: mesh and the stages after it run again, the ones before do not.
  json changed = scene;
  changed["mesh"] = {{"max_error", 1.0}};
  writeScene(dir / "scene.json", changed);
  result = test::runLisar("run " + (dir / "scene.json").string());
  ASSERT_EQ(result.exitCode, 0) << result.err;
  st = statuses(result.out);
  EXPECT_EQ(st["ground"], "up to date");
  EXPECT_EQ(st["roughness"], "up to date");
  EXPECT_EQ(st["mesh"], "ran");
  EXPECT_EQ(st["simulate"], "ran");
  EXPECT_EQ(st["products"], "ran");
}

TEST(Run, AutzenInFeetGivesAGeoTiffOverlayingTheCloudInItsOwnCrs) {
  LISAR_REQUIRE_DATA(data);
  test::TempDir dir;
  const auto input = data / "las" / "autzen_trim.las";
  writeScene(dir / "scene.json",
             {{"input", input.string()},
              {"output", "out"},
              {"sensor", {{"azimuth_spacing_m", 2.0}, {"range_spacing_m", 2.0}}},
              {"products", {{"geocode_resolution_m", 2.0}}}});
  const auto result = test::runLisar("run " + (dir / "scene.json").string());
  ASSERT_EQ(result.exitCode, 0) << result.err;
  const RasterF geocoded = readRasterF(dir / "out" / "products" / "geocoded.tif");
  const Crs crs = Crs::fromWkt(geocoded.crsWkt);
  EXPECT_NEAR(crs.horizontalToMetre(), 0.3048, 1e-9);  // the cloud's own CRS, in feet
  // The header extent: x 636001-637179, y 848935-849498 feet.
  const double x0 = geocoded.transform.worldX(0, 0), y0 = geocoded.transform.worldY(0, 0);
  const double x1 = geocoded.transform.worldX(geocoded.cols, geocoded.rows);
  const double y1 = geocoded.transform.worldY(geocoded.cols, geocoded.rows);
  const double cellFt = 2.0 / 0.3048;
  EXPECT_NEAR(x0, 636001, cellFt);
  EXPECT_NEAR(x1, 637179, cellFt);
  EXPECT_NEAR(y0, 849498, cellFt);
  EXPECT_NEAR(y1, 848935, cellFt);
}

}  // namespace
}  // namespace lisar
