// End to end: `lisar synth -o DIR` writes the cloud and the truth files of the contract, the
// options reach the output, and bad options are one-line errors that write nothing.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "lisar/core/raster.hpp"
#include "lisar/lidar/io.hpp"
#include "test_support.hpp"

namespace lisar {
namespace {

namespace fs = std::filesystem;

TEST(SynthCommand, WritesTheContractFiles) {
  test::TempDir dir;
  const auto out = dir / "city";
  const auto r = test::runLisar("synth -o " + out.string() + " --extent 150 --density 1");
  ASSERT_EQ(r.exitCode, 0) << r.err;
  EXPECT_NE(r.out.find("flight lines"), std::string::npos) << r.out;
  for (const char* f : {"cloud.las", "truth/dtm.tif", "truth/dsm.tif", "truth/regions.tif",
                        "truth/regions.csv", "truth/buildings.geojson", "truth/scene.ply"})
    EXPECT_TRUE(fs::is_regular_file(out / f)) << f;
  LasHeaderInfo header;
  std::uint64_t points = 0;
  readLasChunked(
      out / "cloud.las", 50000, [&](const PointCloud& c) { points += c.size(); }, {}, &header);
  EXPECT_EQ(header.pointCount, points);
  EXPECT_GT(points, 20000u);  // ~1 pulse/m^2 over 150 m x 150 m
  EXPECT_GE(header.min[0], 513000.0);
  EXPECT_LE(header.max[0], 513150.0);
  EXPECT_GE(header.min[1], 5403000.0);
  EXPECT_LE(header.max[1], 5403150.0);
  const RasterF dtm = readRasterF(out / "truth/dtm.tif");
  EXPECT_EQ(dtm.cols, 300);  // 0.5 m truth cells
  std::ifstream js(out / "truth/synth.json");
  const auto meta = nlohmann::json::parse(js);
  EXPECT_EQ(meta["extent_m"], 150.0);
  EXPECT_EQ(meta["points"].get<std::uint64_t>(), points);
}

TEST(SynthCommand, OriginSeedAndCrsReachTheOutput) {
  test::TempDir dir;
  const auto a = dir / "a", b = dir / "b";
  ASSERT_EQ(test::runLisar("synth -o " + a.string() +
                           " --extent 100 --density 0.5 --seed 5 --origin 400000,5000000 "
                           "--crs EPSG:32633")
                .exitCode,
            0);
  ASSERT_EQ(test::runLisar("synth -o " + b.string() +
                           " --extent 100 --density 0.5 --seed 5 --origin 400000,5000000 "
                           "--crs EPSG:32633")
                .exitCode,
            0);
  const PointCloud cloud = readPointCloud(a / "cloud.las");
  ASSERT_TRUE(cloud.crs.epsg().has_value());
  EXPECT_EQ(*cloud.crs.epsg(), 32633);
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    ASSERT_GE(cloud.x[i], 400000.0);
    ASSERT_LT(cloud.x[i], 400100.0);
    ASSERT_GE(cloud.y[i], 5000000.0);
    ASSERT_LT(cloud.y[i], 5000100.0);
  }
  auto bytes = [](const fs::path& p) {
    std::ifstream f(p, std::ios::binary);
    std::stringstream s;
    s << f.rdbuf();
    return s.str();
  };
  EXPECT_TRUE(bytes(a / "cloud.las") == bytes(b / "cloud.las"));
  EXPECT_TRUE(bytes(a / "truth/scene.ply") == bytes(b / "truth/scene.ply"));
}

TEST(SynthCommand, BadOptionsAreOneLineErrorsAndWriteNothing) {
  test::TempDir dir;
  const auto out = dir / "never";
  struct Case {
    std::string args, message;
  };
  const Case cases[] = {
      {"--density 0", "lisar: synth: --density must be in (0, 100] pulses/m^2 (got 0)\n"},
      {"--extent 50", "lisar: synth: --extent must be in [100, 3000] m (got 50)\n"},
      {"--crs EPSG:4326",
       "lisar: synth: --crs EPSG:4326: the synthetic city needs a projected CRS in metres\n"},
      {"--origin 513000",
       "lisar: synth: --origin '513000': expected EASTING,NORTHING in metres (e.g. "
       "513000,5403000)\n"},
      {"--scan-angle 60", "lisar: synth: --scan-angle must be in [1, 40] degrees (got 60)\n"},
  };
  for (const Case& c : cases) {
    const auto r = test::runLisar("synth -o " + out.string() + " " + c.args);
    EXPECT_EQ(r.exitCode, 1) << c.args;
    EXPECT_EQ(r.err, c.message) << c.args;
    EXPECT_FALSE(fs::exists(out)) << c.args;
  }
  const auto unknown = test::runLisar("synth -o " + out.string() + " --bogus 1");
  EXPECT_NE(unknown.exitCode, 0);
  EXPECT_FALSE(fs::exists(out));
  const auto missing = test::runLisar("synth");
  EXPECT_NE(missing.exitCode, 0);
}

}  // namespace
}  // namespace lisar
