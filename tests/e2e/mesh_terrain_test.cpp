// `lisar mesh DSM --terrain DTM`: terrain and city meshes as one file or two.
#include <gtest/gtest.h>

#include "lisar/core/raster.hpp"
#include "lisar/mesh/ply_io.hpp"
#include "test_support.hpp"

namespace lisar {
namespace {

TEST(MeshTerrain, OneMeshHoldsCityAndTerrainSeparateGivesTwoFiles) {
  test::TempDir dir;
  RasterF dtm(20, 20, 100.0f), dsm(20, 20, 100.0f);
  dtm.transform = dsm.transform = GeoTransform::northUp(513000, 5403020, 1.0);
  for (int r = 6; r < 12; ++r)
    for (int c = 6; c < 12; ++c) dsm.at(c, r) = 110.0f;  // a box building
  writeGeoTiff(dir / "dtm.tif", dtm);
  writeGeoTiff(dir / "dsm.tif", dsm);
  const std::string base = "mesh " + (dir / "dsm.tif").string() + " --max-error 0.1";
  auto r = test::runLisar(base + " -o " + (dir / "city.ply").string());
  ASSERT_EQ(r.exitCode, 0) << r.err;
  const std::size_t cityFaces = readPly(dir / "city.ply").faceCount();
  r = test::runLisar(base + " --terrain " + (dir / "dtm.tif").string() + " -o " +
                     (dir / "one.ply").string());
  ASSERT_EQ(r.exitCode, 0) << r.err;
  // A flat terrain raster is exactly two triangles.
  EXPECT_EQ(readPly(dir / "one.ply").faceCount(), cityFaces + 2);
  r = test::runLisar(base + " --terrain " + (dir / "dtm.tif").string() + " --separate -o " +
                     (dir / "two.ply").string());
  ASSERT_EQ(r.exitCode, 0) << r.err;
  const TriangleMesh terrain = readPly(dir / "two_terrain.ply");
  EXPECT_EQ(terrain.faceCount(), 2u);
  for (const auto& v : terrain.vertices) EXPECT_DOUBLE_EQ(v[2], 100.0);
  EXPECT_EQ(readPly(dir / "two.ply").faceCount(), cityFaces);
  r = test::runLisar(base + " --separate -o " + (dir / "x.ply").string());
  EXPECT_NE(r.exitCode, 0);
  EXPECT_NE(r.err.find("--separate needs --terrain"), std::string::npos) << r.err;
}

}  // namespace
}  // namespace lisar
