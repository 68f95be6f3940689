// lisar roughness end to end: a LAS file and a DTM in, the contract's files out.
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "lisar/core/raster.hpp"
#include "lisar/lidar/io.hpp"
#include "test_support.hpp"

namespace lisar {
namespace {

// Two 10 m cells in UTM 32N: a checkerboard of +-0.1 m on a flat ground (single returns).
void writeScene(const test::TempDir& dir) {
  PointCloud c;
  for (int cell = 0; cell < 2; ++cell)
    for (int i = 0; i < 20; ++i)
      for (int j = 0; j < 20; ++j) {
        c.x.push_back(513000.25 + cell * 10 + i * 0.5);
        c.y.push_back(5403000.25 + j * 0.5);
        c.z.push_back(250.0 + ((i + j) % 2 ? 0.1 : -0.1) * (cell + 1));
      }
  c.crs = Crs::fromEpsg(32632);
  c.enableAllAttributes();
  for (std::size_t i = 0; i < c.size(); ++i) c.gpsTime[i] = 1000.0 + i;
  writeLas(dir / "in.las", c);
  RasterF dtm(24, 14, 250.0f);
  dtm.transform = GeoTransform::northUp(512998.0, 5403012.0, 1.0);
  dtm.crsWkt = c.crs.wkt();
  writeGeoTiff(dir / "dtm.tif", dtm);
}

TEST(RoughnessCli, WritesTheContractFiles) {
  test::TempDir dir;
  writeScene(dir);
  const auto out = dir / "out";
  const auto r = test::runLisar("roughness " + (dir / "in.las").string() + " --dtm " +
                                (dir / "dtm.tif").string() + " --regions grid:10 -o " +
                                out.string());
  ASSERT_EQ(r.exitCode, 0) << r.err;
  EXPECT_NE(r.out.find("roughness: 2 regions (2 estimated) from 800 points"), std::string::npos)
      << r.out;
  for (const char* name :
       {"sigma_h.tif", "sigma_h_robust.tif", "multi_return_share.tif", "first_last_mean.tif",
        "class_X.tif", "class_C.tif", "class_S.tif", "class_L.tif", "class_P.tif", "regions.csv",
        "regions.geojson", "materials.json", "material_L.tif"})
    EXPECT_TRUE(std::filesystem::exists(out / name)) << name;
  const RasterF sigma = readRasterF(out / "sigma_h.tif");
  ASSERT_EQ(sigma.cols, 2);
  ASSERT_EQ(sigma.rows, 1);
  // LAS stores millimetres: the checkerboard is exact, sigma = d sqrt(400/397).
  EXPECT_NEAR(sigma.at(0, 0), 0.1 * std::sqrt(400.0 / 397.0), 1e-4);
  EXPECT_NEAR(sigma.at(1, 0), 0.2 * std::sqrt(400.0 / 397.0), 1e-4);
  EXPECT_NE(sigma.crsWkt.find("UTM zone 32N"), std::string::npos);
  // Single returns: multi-return share 0 (not unavailable).
  EXPECT_EQ(readRasterF(out / "multi_return_share.tif").at(0, 0), 0.0f);
  // 0.1 m at P band / 35 deg (smooth < 2.63 cm, rough > 10.53 cm): intermediate; 0.2 m rough.
  const RasterF classP = readRasterF(out / "class_P.tif");
  EXPECT_EQ(classP.at(0, 0), 2.0f);
  EXPECT_EQ(classP.at(1, 0), 3.0f);
}

TEST(RoughnessCli, BadOptionsAreOneLineErrorsAndWriteNothing) {
  test::TempDir dir;
  writeScene(dir);
  const std::string base = "roughness " + (dir / "in.las").string() + " --dtm " +
                           (dir / "dtm.tif").string() + " -o " + (dir / "out").string();
  auto r = test::runLisar(base + " --bands X,Q");
  EXPECT_EQ(r.exitCode, 1);
  EXPECT_EQ(r.err, "lisar: --bands: unknown band 'Q' (allowed: X, C, S, L, P)\n");
  r = test::runLisar(base + " --incidence 90");
  EXPECT_EQ(r.exitCode, 1);
  EXPECT_EQ(r.err,
            "lisar: --incidence: 90 degrees is out of range (must be strictly between 0 and "
            "90)\n");
  r = test::runLisar(base + " --regions grid:0");
  EXPECT_EQ(r.exitCode, 1);
  r = test::runLisar(base + " --no-such-flag");
  EXPECT_NE(r.exitCode, 0);
  r = test::runLisar("roughness " + (dir / "in.las").string() + " -o " + (dir / "out").string());
  EXPECT_EQ(r.exitCode, 1);
  EXPECT_NE(r.err.find("no height above ground"), std::string::npos) << r.err;
  EXPECT_FALSE(std::filesystem::exists(dir / "out" / "sigma_h.tif"));
}

}  // namespace
}  // namespace lisar
