// Raster -> mesh stage: georeferenced vertices, orientation, tiles without cracks, walls,
// holes, materials, OBJ output and the CLI.
#include "lisar/mesh/raster_mesh.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <limits>
#include <map>
#include <sstream>

#include "lisar/core/error.hpp"
#include "lisar/mesh/obj_io.hpp"
#include "lisar/mesh/ply_io.hpp"
#include "lisar/mesh/synthetic_city.hpp"
#include "test_support.hpp"

namespace lisar {
namespace {

std::array<double, 3> normalOf(const TriangleMesh& m, std::size_t f) {
  const auto &a = m.vertices[m.faces[f][0]], &b = m.vertices[m.faces[f][1]],
             &c = m.vertices[m.faces[f][2]];
  const double ux = b[0] - a[0], uy = b[1] - a[1], uz = b[2] - a[2];
  const double vx = c[0] - a[0], vy = c[1] - a[1], vz = c[2] - a[2];
  return {uy * vz - uz * vy, uz * vx - ux * vz, ux * vy - uy * vx};  // |n| = 2 area
}

// Undirected edge -> number of faces using it; and the same for directed edges.
std::map<std::pair<std::uint32_t, std::uint32_t>, int> edgeUse(const TriangleMesh& m,
                                                               bool directed) {
  std::map<std::pair<std::uint32_t, std::uint32_t>, int> use;
  for (const auto& f : m.faces)
    for (int k = 0; k < 3; ++k) {
      std::uint32_t a = f[k], b = f[(k + 1) % 3];
      if (!directed && a > b) std::swap(a, b);
      ++use[{a, b}];
    }
  return use;
}

RasterF boxOnFlatGround() {
  // 10 x 10 sample roof at 10 m (cols 20..29, rows 10..19) on flat ground at 0.
  RasterF r(50, 40, 0.0f);
  r.transform = GeoTransform::northUp(500000.0, 5400000.0, 1.0);
  for (int row = 10; row < 20; ++row)
    for (int col = 20; col < 30; ++col) r.at(col, row) = 10.0f;
  return r;
}

TEST(RasterMesh, VerticesSitAtPixelCentresInTheRasterCrs) {
  SyntheticCityOptions city;
  city.cols = 120, city.rows = 90, city.buildings = 4, city.seed = 8;
  city.originX = 654321.0, city.originY = 5432109.0, city.cellSize = 0.5;
  RasterF dsm = syntheticCity(city);
  dsm.crsWkt = "PROJCS[\"test\"]";
  RasterMeshOptions o;
  o.tin.maxError = 0.5;
  RasterMeshReport rep;
  const TriangleMesh m = meshFromRaster(dsm, o, &rep);
  EXPECT_EQ(m.crsWkt, dsm.crsWkt);
  EXPECT_LE(rep.maxError, 0.5);
  EXPECT_EQ(rep.samples, 120u * 90u);
  for (const auto& v : m.vertices) {
    const double col = (v[0] - 654321.0) / 0.5 - 0.5, row = (5432109.0 - v[1]) / 0.5 - 0.5;
    ASSERT_EQ(col, std::round(col));  // exact in double at UTM size
    ASSERT_EQ(row, std::round(row));
    EXPECT_EQ(float(v[2]), dsm.at(int(col), int(row)));
  }
  // Corners of the mesh: the outer pixel centres.
  double minX = 1e300, maxY = -1e300;
  for (const auto& v : m.vertices) minX = std::min(minX, v[0]), maxY = std::max(maxY, v[1]);
  EXPECT_EQ(minX, 654321.25);
  EXPECT_EQ(maxY, 5432108.75);
  for (std::size_t f = 0; f < m.faces.size(); ++f) EXPECT_GT(normalOf(m, f)[2], 0) << f;
  ASSERT_EQ(m.material.size(), m.faces.size());
}

TEST(RasterMesh, TilesShareIdenticalBordersWithoutCracks) {
  SyntheticCityOptions city;
  city.cols = 150, city.rows = 110, city.buildings = 8, city.seed = 21;
  const RasterF dsm = syntheticCity(city);
  RasterMeshOptions o;
  o.tin.maxError = 0.3;
  o.tileSize = 64;
  RasterMeshReport rep;
  const TriangleMesh m = meshFromRaster(dsm, o, &rep);
  EXPECT_EQ(rep.tiles, 3u * 2u);  // steps of 63 samples
  EXPECT_LE(rep.maxError, 0.3);
  // Watertight: every edge has two faces, except the ones on the raster's outer border.
  const double x0 = dsm.transform.worldX(0.5, 0), x1 = dsm.transform.worldX(dsm.cols - 0.5, 0);
  const double y0 = dsm.transform.worldY(0, 0.5), y1 = dsm.transform.worldY(0, dsm.rows - 0.5);
  std::size_t borderEdges = 0;
  for (const auto& [e, n] : edgeUse(m, false)) {
    const auto &a = m.vertices[e.first], &b = m.vertices[e.second];
    const bool onBorder = (a[0] == x0 && b[0] == x0) || (a[0] == x1 && b[0] == x1) ||
                          (a[1] == y0 && b[1] == y0) || (a[1] == y1 && b[1] == y1);
    if (onBorder) {
      EXPECT_EQ(n, 1);
      ++borderEdges;
    } else {
      EXPECT_EQ(n, 2) << "crack at edge " << e.first << "-" << e.second;
    }
  }
  EXPECT_GT(borderEdges, 4u);
  // Area check: the tiles cover the extent exactly once.
  double area = 0;
  for (std::size_t f = 0; f < m.faces.size(); ++f) area += normalOf(m, f)[2] / 2;
  EXPECT_NEAR(area, double(dsm.cols - 1) * (dsm.rows - 1), 1e-6);
}

TEST(RasterMesh, WallsAreVerticalWatertightAndHaveTheBoxArea) {
  const RasterF r = boxOnFlatGround();
  RasterMeshOptions o;
  o.tin.maxError = 0.1;
  o.walls = true;
  RasterMeshReport rep;
  const TriangleMesh m = meshFromRaster(r, o, &rep);
  EXPECT_GT(rep.wallTriangles, 0u);
  double wallArea = 0, roofArea = 0, slopedArea = 0;
  const double cx = r.transform.worldX(25, 15), cy = r.transform.worldY(25, 15);
  for (std::size_t f = 0; f < m.faces.size(); ++f) {
    const auto n = normalOf(m, f);
    const double area = std::sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2]) / 2;
    if (std::fabs(n[2]) < 1e-9 * area) {
      wallArea += area;
      // Outward: from the building centre toward the face.
      const auto& a = m.vertices[m.faces[f][0]];
      EXPECT_GT(n[0] * (a[0] - cx) + n[1] * (a[1] - cy), 0) << "wall face " << f;
    } else {
      EXPECT_GT(n[2], 0);
      const double slope = std::hypot(n[0], n[1]) / n[2];
      if (slope > 1e-9) slopedArea += area;
      bool roof = true;
      for (const auto v : m.faces[f]) roof &= m.vertices[v][2] == 10.0;
      if (roof) roofArea += area;
    }
  }
  // Walls along the roof's outer pixel centres: perimeter 4 x 9 m, 10 m high.
  EXPECT_NEAR(wallArea, 4 * 9 * 10.0, 1e-6);
  EXPECT_NEAR(roofArea, 9 * 9.0, 1e-6);
  EXPECT_NEAR(slopedArea, 0.0, 1e-6);  // no steep facet is left
  // Watertight inside the raster border: every edge used once in each direction (consistent
  // orientation) except on the outer border.
  for (const auto& [e, n] : edgeUse(m, true)) {
    const auto &a = m.vertices[e.first], &b = m.vertices[e.second];
    const bool border = (a[0] == b[0] && (a[0] == 500000.5 || a[0] == 500049.5)) ||
                        (a[1] == b[1] && (a[1] == 5399999.5 || a[1] == 5399960.5));
    if (border) continue;
    EXPECT_EQ(n, 1) << "edge " << e.first << "->" << e.second;
    EXPECT_EQ(edgeUse(m, true).count({e.second, e.first}), 1u)
        << "open edge " << e.first << "->" << e.second;
  }
}

TEST(RasterMesh, WithoutWallsTheBoxHasSteepFacets) {
  const RasterF r = boxOnFlatGround();
  RasterMeshOptions o;
  o.tin.maxError = 0.1;
  const TriangleMesh m = meshFromRaster(r, o);
  double steepArea = 0;
  for (std::size_t f = 0; f < m.faces.size(); ++f) {
    const auto n = normalOf(m, f);
    ASSERT_GT(n[2], 0);
    if (std::hypot(n[0], n[1]) > n[2])
      steepArea += std::sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2]) / 2;
  }
  // The steep band is one sample wide around the roof: about (perimeter 40 m) x 10 m.
  EXPECT_GT(steepArea, 360.0);
  EXPECT_LT(steepArea, 420.0);
}

TEST(RasterMesh, CutHolesLeavesOutTrianglesMostlyOverNodata) {
  // Valid samples only in the left 10 columns of 60: both bridging triangles are > 80% nodata.
  RasterF r(60, 60, -9999.0f);
  r.nodata = -9999.0;
  for (int row = 0; row < 60; ++row)
    for (int col = 0; col < 10; ++col) r.at(col, row) = 5.0f;
  RasterMeshOptions bridge, cut;
  bridge.tin.maxError = cut.tin.maxError = 0.1;
  cut.holes = Holes::Cut;
  RasterMeshReport rb, rc;
  const TriangleMesh mb = meshFromRaster(r, bridge, &rb);
  const TriangleMesh mc = meshFromRaster(r, cut, &rc);
  EXPECT_EQ(rb.samples, 600u);
  EXPECT_EQ(rb.cutTriangles, 0u);
  EXPECT_EQ(mb.faces.size(), 2u);  // flat valid samples: the rest is bridged
  EXPECT_EQ(rc.cutTriangles, 2u);
  EXPECT_EQ(mc.faces.size(), 0u);
  // A small hole is bridged by Cut as well (its triangles are mostly valid).
  RasterF small(60, 60, 5.0f);
  small.nodata = -9999.0;
  for (int row = 20; row < 30; ++row)
    for (int col = 20; col < 30; ++col) small.at(col, row) = -9999.0f;
  RasterMeshReport rs;
  EXPECT_EQ(meshFromRaster(small, cut, &rs).faces.size(), 2u);
  EXPECT_EQ(rs.samples, 3600u - 100u);
}

TEST(RasterMesh, MaterialsFromAClassRaster) {
  const RasterF r = boxOnFlatGround();
  RasterF classes(50, 40, 3.0f);
  classes.transform = r.transform;
  for (int row = 0; row < 40; ++row)
    for (int col = 25; col < 50; ++col) classes.at(col, row) = 7.0f;
  RasterMeshOptions o;
  o.tin.maxError = 0.1;
  o.classes = &classes;
  const TriangleMesh m = meshFromRaster(r, o);
  ASSERT_EQ(m.material.size(), m.faces.size());
  for (std::size_t f = 0; f < m.faces.size(); ++f) {
    double x = 0;
    for (const auto v : m.faces[f]) x += m.vertices[v][0] / 3;
    EXPECT_EQ(m.material[f], r.transform.colOf(x) < 25 ? 3 : 7);
  }
}

TEST(RasterMesh, TooSmallRasterAndBadTileSizeAreErrors) {
  RasterF one(1, 1, 2.0f);
  EXPECT_THROW(meshFromRaster(one, {}), Error);
  RasterF r(10, 10, 1.0f);
  RasterMeshOptions o;
  o.tileSize = 1;
  EXPECT_THROW(meshFromRaster(r, o), Error);
}

TEST(ObjIo, WritesVerticesFacesAndMaterials) {
  test::TempDir dir;
  TriangleMesh m;
  m.vertices = {
      {500000.125, 5400000.5, 1.0}, {500001.0, 5400000.5, 2.0}, {500000.125, 5400001.5, 3.0}};
  m.faces = {{0, 1, 2}, {0, 2, 1}};
  m.material = {4, 2};
  writeObj(dir / "m.obj", m);
  std::ifstream in(dir / "m.obj");
  std::stringstream s;
  s << in.rdbuf();
  const std::string text = s.str();
  EXPECT_NE(text.find("mtllib m.mtl\n"), std::string::npos);
  EXPECT_NE(text.find("v 500000.125 5400000.5 1\n"), std::string::npos);
  EXPECT_NE(text.find("usemtl material_2\nf 1 3 2\nusemtl material_4\nf 1 2 3\n"),
            std::string::npos);
  std::ifstream mtl(dir / "m.mtl");
  std::stringstream t;
  t << mtl.rdbuf();
  EXPECT_NE(t.str().find("newmtl material_4"), std::string::npos);
  m.faces[1][2] = 9;
  try {
    writeObj(dir / "bad.obj", m);
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("face 1 refers to vertex 9 of 3"), std::string::npos);
  }
  EXPECT_FALSE(std::filesystem::exists(dir / "bad.obj"));
}

TEST(ObjIo, RoundTripAndForeignObj) {
  test::TempDir dir;
  TriangleMesh m;
  m.vertices = {{654321.123456789, 5432109.87654321, 12.5}, {1, 0, 0}, {0, 1, 0}, {1, 1, 1}};
  m.faces = {{0, 1, 2}, {1, 3, 2}};
  m.material = {-3, 12};
  m.crsWkt = "EPSG:32632";
  writeObj(dir / "r.obj", m);
  const TriangleMesh back = readObj(dir / "r.obj");
  EXPECT_EQ(back.vertices, m.vertices);  // %.17g: exact doubles
  EXPECT_EQ(back.crsWkt, "EPSG:32632");
  ASSERT_EQ(back.faces.size(), 2u);
  std::map<std::int32_t, std::array<std::uint32_t, 3>> byMaterial;
  for (std::size_t f = 0; f < 2; ++f) byMaterial[back.material[f]] = back.faces[f];
  EXPECT_EQ(byMaterial[-3], m.faces[0]);
  EXPECT_EQ(byMaterial[12], m.faces[1]);
  // Blender-style: v/vt/vn, a quad (fan), relative indices, named materials.
  std::ofstream(dir / "q.obj") << "o thing\nv 0 0 0\nv 2 0 0\nv 2 2 0\nv 0 2 0\nvt 0 0\n"
                                  "usemtl Roof\nf 1/1/1 2/1/1 3/1/1 4/1/1\nusemtl Wall\n"
                                  "f -4//1 -3//1 -1//1\n";
  const TriangleMesh q = readObj(dir / "q.obj");
  ASSERT_EQ(q.faces.size(), 3u);
  EXPECT_EQ(q.faces[1], (std::array<std::uint32_t, 3>{0, 2, 3}));
  EXPECT_EQ(q.faces[2], (std::array<std::uint32_t, 3>{0, 1, 3}));
  EXPECT_EQ(q.material, (std::vector<std::int32_t>{1, 1, 2}));
  std::ofstream(dir / "bad.obj") << "v 0 0 0\nv 1 0 0\nf 1 2 7\n";
  try {
    readObj(dir / "bad.obj");
    FAIL();
  } catch (const Error& e) {
    EXPECT_EQ(
        std::string(e.what()),
        (dir / "bad.obj").string() + ": line 3: face vertex 7 out of range (2 vertices so far)");
  }
}

TEST(MeshCli, MeshesAGeoTiffToPlyAndObj) {
  test::TempDir dir;
  RasterF r = boxOnFlatGround();
  writeGeoTiff(dir / "dsm.tif", r);
  auto res = test::runLisar("mesh " + (dir / "dsm.tif").string() + " -o " +
                            (dir / "m.ply").string() + " --max-error 0.1 --walls");
  ASSERT_EQ(res.exitCode, 0) << res.err;
  EXPECT_NE(res.out.find("max error 0.0000 m"), std::string::npos) << res.out;
  const TriangleMesh m = readPly(dir / "m.ply");
  EXPECT_GT(m.faces.size(), 2u);
  EXPECT_EQ(m.material.size(), m.faces.size());
  res = test::runLisar("mesh " + (dir / "dsm.tif").string() + " -o " + (dir / "m.obj").string());
  ASSERT_EQ(res.exitCode, 0) << res.err;
  EXPECT_TRUE(std::filesystem::exists(dir / "m.mtl"));
  res = test::runLisar("mesh " + (dir / "dsm.tif").string() + " -o " + (dir / "m.stl").string());
  EXPECT_EQ(res.exitCode, 1);
  EXPECT_NE(res.err.find("output must end in .ply or .obj"), std::string::npos) << res.err;
  res = test::runLisar("mesh " + (dir / "dsm.tif").string() + " -o " + (dir / "x.ply").string() +
                       " --bogus");
  EXPECT_NE(res.exitCode, 0);
  EXPECT_FALSE(std::filesystem::exists(dir / "x.ply"));
}

TEST(MeshCli, ConvertsCityJson) {
  LISAR_REQUIRE_DATA(data);
  test::TempDir dir;
  const auto res = test::runLisar("mesh " + (data / "cityjson" / "DH_01_subs.city.json").string() +
                                  " -o " + (dir / "city.ply").string());
  ASSERT_EQ(res.exitCode, 0) << res.err;
  EXPECT_NE(res.out.find("CityJSON 1.1"), std::string::npos) << res.out;
  const TriangleMesh m = readPly(dir / "city.ply");
  EXPECT_GT(m.faces.size(), 50u);
  EXPECT_EQ(m.material.size(), m.faces.size());
}

}  // namespace
}  // namespace lisar

namespace lisar {
namespace {

TEST(MeshCli, MeshesAPointCloudThroughItsFirstReturnDsm) {
  LISAR_REQUIRE_DATA(data);
  test::TempDir dir;
  const auto res = test::runLisar("mesh " + (data / "las" / "autzen-utm.las").string() + " -o " +
                                  (dir / "dsm.ply").string() + " --resolution 10 --max-error 0.5");
  ASSERT_EQ(res.exitCode, 0) << res.err;
  const TriangleMesh m = readPly(dir / "dsm.ply");
  EXPECT_GT(m.faces.size(), 2u);
  EXPECT_NE(m.crsWkt.find("26910"), std::string::npos);  // NAD83 / UTM 10N from the GeoKeys
  for (const auto& v : m.vertices) {                     // UTM 10N metres, Eugene, Oregon
    ASSERT_GT(v[0], 400000);
    ASSERT_LT(v[0], 700000);
    ASSERT_GT(v[1], 4800000);
    ASSERT_LT(v[1], 5000000);
  }
}

}  // namespace
}  // namespace lisar
