// End-to-end LAZ: `lisar run` on the Delft AHN3 LAZ tile (no CRS VLR: the scene's crs supplies
// it) with "compress": true; `lisar info` on LAZ; `lisar translate` LAS <-> LAZ keeping
// every byte that compression does not change.
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "lisar/core/crs.hpp"
#include "lisar/core/raster.hpp"
#include "lisar/lidar/io.hpp"
#include "test_support.hpp"

namespace lisar {
namespace {

TEST(LazEndToEnd, RunOnAhn3WithCompressedIntermediates) {
  LISAR_REQUIRE_DATA(data);
  test::TempDir dir;
  const nlohmann::json scene = {
      {"input", (data / "laz" / "ahn3_cropped_1.laz").string()},
      {"output", "out"},
      // AHN: RD New + NAP (compound); the DTM GeoTIFF keeps its horizontal part.
      {"crs", "EPSG:7415"},
      {"compress", true},
      {"sensor", {{"azimuth_spacing_m", 2.0}, {"range_spacing_m", 2.0}}},
      {"products", {{"geocode_resolution_m", 2.0}}}};
  std::ofstream(dir / "scene.json") << scene.dump(2);
  const auto r = test::runLisar("run " + (dir / "scene.json").string());
  ASSERT_EQ(r.exitCode, 0) << r.err;
  for (const char* name : {"ground.laz", "normalized.laz"}) {
    const auto path = dir / "out" / name;
    ASSERT_TRUE(std::filesystem::exists(path)) << name;
    const LasHeaderInfo h = readLasHeader(path);
    EXPECT_GT(h.compressor, 0) << name;
    EXPECT_EQ(h.pointCount, 640510u) << name;
  }
  EXPECT_FALSE(std::filesystem::exists(dir / "out" / "ground.las"));
  const PointCloud normalized = readPointCloud(dir / "out" / "normalized.laz");
  EXPECT_NE(normalized.findExtra("HeightAboveGround"), nullptr);
  EXPECT_EQ(normalized.crs.epsg().value_or(0), 7415);
  // The geocoded product is on the map in the scene's CRS (horizontal part: RD New).
  const RasterF geocoded = readRasterF(dir / "out" / "products" / "geocoded.tif");
  ASSERT_FALSE(geocoded.crsWkt.empty());
  EXPECT_TRUE(sameHorizontalCrs(geocoded.crsWkt, Crs::fromEpsg(28992).wkt())) << geocoded.crsWkt;
}

// One LAZ file cut into 100 m tiles by `lisar batch --tile-size` (no splitting pass: each tile
// reads its buffered box from the file): every point belongs to exactly one tile, every tile
// finishes, and the mosaic DTM covers the file.
TEST(LazEndToEnd, BatchCutsOneLazIntoTilesWithoutSplitting) {
  LISAR_REQUIRE_DATA(data);
  test::TempDir dir;
  const nlohmann::json scene = {{"crs", "EPSG:7415"},
                                {"dtm", {{"resolution", 2.0}}},
                                {"sensor", {{"azimuth_spacing_m", 2.0}, {"range_spacing_m", 2.0}}}};
  std::ofstream(dir / "scene.json") << scene.dump(2);
  const auto laz = data / "laz" / "ahn3_cropped_1.laz";
  const auto r = test::runLisar("batch " + (dir / "scene.json").string() + " " + laz.string() +
                                " --tile-size 100 -j 2 -o " + (dir / "b").string());
  ASSERT_EQ(r.exitCode, 0) << r.err;
  std::ifstream planFile(dir / "b" / "batch.json");
  const nlohmann::json plan = nlohmann::json::parse(planFile);
  EXPECT_EQ(plan.at("tile_size_m").get<double>(), 100.0);
  // x 84808..85000, y 447412..447641: lattice cells x 848, 849 and y 4474, 4475, 4476 (x 100 m).
  ASSERT_EQ(plan.at("tiles").size(), 6u);
  std::uint64_t points = 0;
  for (const auto& t : plan.at("tiles")) {
    EXPECT_TRUE(t.at("cut").get<bool>());
    EXPECT_EQ(t.at("error").get<std::string>(), "");
    const auto& core = t.at("core");
    EXPECT_NEAR(core.at(2).get<double>() - core.at(0).get<double>(), 100.0, 1e-9);
    EXPECT_EQ(std::fmod(core.at(0).get<double>(), 100.0), 0.0);
    points += t.at("points").get<std::uint64_t>();
    EXPECT_TRUE(std::filesystem::exists(dir / "b" / "tiles" / t.at("name").get<std::string>() /
                                        "DONE"));
  }
  EXPECT_EQ(points, 640510u);
  const RasterF mosaic = readRasterF(dir / "b" / "mosaic" / "dtm.tif");
  EXPECT_LE(mosaic.transform.t[0], 84808.3);
  EXPECT_GE(mosaic.transform.t[0] + mosaic.cols * mosaic.transform.cellWidth(), 84999.9);
}

TEST(LazEndToEnd, InfoNamesCompressionAndMissingCrs) {
  LISAR_REQUIRE_DATA(data);
  const auto r = test::runLisar("info " + (data / "laz" / "ahn3_cropped_1.laz").string());
  ASSERT_EQ(r.exitCode, 0) << r.err;
  EXPECT_NE(r.out.find("compression:     LAZ, compressor 2 (point-wise chunked), chunks of 50000 "
                       "points, 13 chunks"),
            std::string::npos)
      << r.out;
  EXPECT_NE(r.out.find("crs:             none"), std::string::npos) << r.out;
  const auto j =
      test::runLisar("info --json " + (data / "laz" / "1.2-with-color.copc.laz").string());
  ASSERT_EQ(j.exitCode, 0) << j.err;
  const auto info = nlohmann::json::parse(j.out);
  EXPECT_EQ(info["laz"]["compressor"], 3);
  EXPECT_EQ(info["laz"]["chunk_size"], "variable");
  EXPECT_EQ(info["point_count"], 1065);
}

TEST(LazEndToEnd, TranslateKeepsEveryByteCompressionDoesNotChange) {
  LISAR_REQUIRE_DATA(data);
  test::TempDir dir;
  const auto las = data / "las" / "1_4_w_evlr.las";
  ASSERT_EQ(test::runLisar("translate " + las.string() + " " + (dir / "a.laz").string()).exitCode,
            0);
  ASSERT_EQ(test::runLisar("translate " + (dir / "a.laz").string() + " " + (dir / "b.las").string())
                .exitCode,
            0);
  EXPECT_TRUE(test::readFile(dir / "b.las") == test::readFile(las));  // header, VLRs, EVLRs, records
  // LASzip's own LAZ of the same file has the same size: the same chunk bytes and table (the
  // LASzip VLR's version fields and description differ).
  EXPECT_EQ(std::filesystem::file_size(dir / "a.laz"),
            std::filesystem::file_size(data / "laz" / "1_4_w_evlr.laz"));
  // To PLY and back through the point cloud.
  ASSERT_EQ(test::runLisar("translate " + (dir / "a.laz").string() + " " + (dir / "c.ply").string())
                .exitCode,
            0);
  EXPECT_EQ(readPointCloud(dir / "c.ply").size(), 1000u);
  const auto bad = test::runLisar("translate " + las.string() + " " + (dir / "x.xyz").string());
  EXPECT_NE(bad.exitCode, 0);
  EXPECT_NE(bad.err.find("unknown output extension '.xyz'"), std::string::npos) << bad.err;
}

}  // namespace
}  // namespace lisar
