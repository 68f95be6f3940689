// CityJSON import: closed-form solids with semantics, holes, the transform block, LoD choice,
// broken input, and the real files in $LISAR_DATA/cityjson.
#include "lisar/mesh/cityjson.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <map>

#include "lisar/core/error.hpp"
#include "test_support.hpp"

namespace lisar {
namespace {

std::array<double, 3> faceNormal(const TriangleMesh& m, std::size_t f) {
  const auto &a = m.vertices[m.faces[f][0]], &b = m.vertices[m.faces[f][1]],
             &c = m.vertices[m.faces[f][2]];
  const double ux = b[0] - a[0], uy = b[1] - a[1], uz = b[2] - a[2];
  const double vx = c[0] - a[0], vy = c[1] - a[1], vz = c[2] - a[2];
  return {uy * vz - uz * vy, uz * vx - ux * vz, ux * vy - uy * vx};
}
double faceArea(const TriangleMesh& m, std::size_t f) {
  const auto n = faceNormal(m, f);
  return std::sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2]) / 2;
}

void writeText(const std::filesystem::path& p, const std::string& text) {
  std::ofstream(p) << text;
}

// A 2 x 3 x 4 m box as an LoD1 Solid (outward CCW surfaces), integer vertices with a transform
// (scale 0.5, translate at UTM size), semantics: ground, roof, 4 walls.
const char* kBox = R"({
  "type": "CityJSON", "version": "2.0",
  "transform": {"scale": [0.5, 0.5, 0.5], "translate": [500000.0, 5400000.0, 10.0]},
  "metadata": {"referenceSystem": "https://www.opengis.net/def/crs/EPSG/0/32631"},
  "CityObjects": {
    "b1": {"type": "Building", "geometry": [{
      "type": "Solid", "lod": "1",
      "boundaries": [[
        [[0, 3, 2, 1]], [[4, 5, 6, 7]],
        [[0, 1, 5, 4]], [[1, 2, 6, 5]], [[2, 3, 7, 6]], [[3, 0, 4, 7]]
      ]],
      "semantics": {"surfaces": [{"type": "GroundSurface"}, {"type": "RoofSurface"},
                                 {"type": "WallSurface"}],
                    "values": [[0, 1, 2, 2, 2, 2]]}
    }]},
    "empty": {"type": "Building"}
  },
  "vertices": [[0,0,0],[4,0,0],[4,6,0],[0,6,0],[0,0,8],[4,0,8],[4,6,8],[0,6,8]]
})";

TEST(CityJson, BoxSolidWithSemanticsTransformAndCrs) {
  test::TempDir dir;
  writeText(dir / "box.city.json", kBox);
  CityJsonReport rep;
  const TriangleMesh m = readCityJson(dir / "box.city.json", {}, &rep);
  EXPECT_EQ(rep.version, "2.0");
  EXPECT_EQ(rep.objects, 1u);
  EXPECT_EQ(rep.skippedObjects, 1u);
  EXPECT_EQ(rep.polygons, 6u);
  ASSERT_EQ(m.faces.size(), 12u);
  EXPECT_EQ(m.vertices.size(), 8u);
  EXPECT_NE(m.crsWkt.find("32631"), std::string::npos);
  std::map<std::int32_t, double> areaByMaterial;
  double volume = 0;  // divergence theorem: outward faces give +volume
  for (std::size_t f = 0; f < m.faces.size(); ++f) {
    areaByMaterial[m.material[f]] += faceArea(m, f);
    const auto n = faceNormal(m, f);
    const auto& a = m.vertices[m.faces[f][0]];
    volume += ((a[0] - 500000.0) * n[0] + (a[1] - 5400000.0) * n[1] + (a[2] - 10.0) * n[2]) / 6;
    if (m.material[f] == kCityRoof) {
      EXPECT_GT(n[2], 0);
    }
    if (m.material[f] == kCityGround) {
      EXPECT_LT(n[2], 0);
    }
  }
  EXPECT_NEAR(areaByMaterial[kCityRoof], 2 * 3, 1e-9);
  EXPECT_NEAR(areaByMaterial[kCityGround], 2 * 3, 1e-9);
  EXPECT_NEAR(areaByMaterial[kCityWall], 2 * (2 + 3) * 4, 1e-9);
  EXPECT_NEAR(volume, 2 * 3 * 4, 1e-6);
  double maxX = 0, maxZ = 0;
  for (const auto& v : m.vertices) maxX = std::max(maxX, v[0]), maxZ = std::max(maxZ, v[2]);
  EXPECT_EQ(maxX, 500002.0);
  EXPECT_EQ(maxZ, 14.0);
}

TEST(CityJson, PolygonWithHoleAndLodChoice) {
  test::TempDir dir;
  writeText(dir / "hole.json", R"({
    "type": "CityJSON", "version": "1.0",
    "CityObjects": {"r": {"type": "Building", "geometry": [
      {"type": "MultiSurface", "lod": 2, "boundaries": [[[0, 1, 2, 3], [4, 7, 6, 5]]]},
      {"type": "MultiSurface", "lod": 1, "boundaries": [[[0, 1, 2]]]}
    ]}},
    "vertices": [[0,0,5],[10,0,5],[10,10,5],[0,10,5],[4,4,5],[6,4,5],[6,6,5],[4,6,5]]
  })");
  const TriangleMesh m = readCityJson(dir / "hole.json");
  double area = 0;
  for (std::size_t f = 0; f < m.faces.size(); ++f) {
    area += faceArea(m, f);
    EXPECT_GT(faceNormal(m, f)[2], 0);
    EXPECT_EQ(m.material[f], kCityUnknown);
  }
  EXPECT_NEAR(area, 100 - 4, 1e-9);
  CityJsonOptions lod1;
  lod1.lod = "1";
  const TriangleMesh m1 = readCityJson(dir / "hole.json", lod1);
  ASSERT_EQ(m1.faces.size(), 1u);
  EXPECT_NEAR(faceArea(m1, 0), 50, 1e-9);
}

TEST(CityJson, BrokenInputIsAnErrorNamingTheObject) {
  test::TempDir dir;
  std::string broken = kBox;
  broken.replace(broken.find("[[0, 3, 2, 1]]"), 14, "[[0, 3, 2, 99]]");
  writeText(dir / "broken.json", broken);
  try {
    readCityJson(dir / "broken.json");
    FAIL() << "no error";
  } catch (const Error& e) {
    EXPECT_EQ(std::string(e.what()),
              (dir / "broken.json").string() +
                  ": CityObject 'b1': vertex index 99 out of range (8 vertices)");
  }
  std::string badSemantics = kBox;
  badSemantics.replace(badSemantics.find("[[0, 1, 2, 2, 2, 2]]"), 20, "[[0, 1, 2, 2, 2, 7]]");
  writeText(dir / "sem.json", badSemantics);
  EXPECT_THROW(readCityJson(dir / "sem.json"), Error);
  writeText(dir / "v3.json",
            R"({"type": "CityJSON", "version": "3.0", "CityObjects": {}, "vertices": []})");
  EXPECT_THROW(readCityJson(dir / "v3.json"), Error);
  writeText(dir / "notjson.json", "{ nope");
  EXPECT_THROW(readCityJson(dir / "notjson.json"), Error);
  EXPECT_THROW(readCityJson(dir / "missing.json"), Error);
}

TEST(CityJson, RealFilesFromTheDataFolder) {
  LISAR_REQUIRE_DATA(data);
  CityJsonReport rep;
  const TriangleMesh dh = readCityJson(data / "cityjson" / "DH_01_subs.city.json", {}, &rep);
  EXPECT_EQ(rep.version, "1.1");
  EXPECT_GT(dh.faces.size(), 50u);
  EXPECT_TRUE(dh.crsWkt.empty());  // the file names no CRS
  std::map<std::int32_t, double> area;
  for (std::size_t f = 0; f < dh.faces.size(); ++f) area[dh.material[f]] += faceArea(dh, f);
  EXPECT_GT(area[kCityRoof], 0);
  EXPECT_GT(area[kCityWall], 0);
  EXPECT_GT(area[kCityGround], 0);
  // Roofs cover at least the ground footprint (pitched roofs more).
  EXPECT_GE(area[kCityRoof], 0.99 * area[kCityGround]);
  // Dutch RD coordinates (the transform applied): x ~ 78 km, y ~ 457 km.
  for (const auto& v : dh.vertices) {
    ASSERT_GT(v[0], 78000);
    ASSERT_LT(v[0], 80000);
    ASSERT_GT(v[1], 457000);
    ASSERT_LT(v[1], 459000);
  }
  CityJsonReport rep2;
  const TriangleMesh bag = readCityJson(data / "cityjson" / "multi_lod_3dbag.city.json", {}, &rep2);
  EXPECT_EQ(rep2.version, "2.0");
  EXPECT_EQ(rep2.objects, 10u);
  CityJsonOptions lod12;
  lod12.lod = "1.2";
  const TriangleMesh bag12 = readCityJson(data / "cityjson" / "multi_lod_3dbag.city.json", lod12);
  EXPECT_GT(bag.faces.size(), bag12.faces.size());  // LoD 2.2 is more detailed than 1.2
  for (const auto mat : bag12.material) EXPECT_EQ(mat, kCityUnknown);  // no semantics at 1.2
}

}  // namespace
}  // namespace lisar
