// The synthetic city's files: byte-identical for the same seed, readable by lisar's readers,
// and agreeing with the in-memory truth and cloud.
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <sstream>

#include "lisar/core/raster.hpp"
#include "lisar/lidar/io.hpp"
#include "lisar/lidar/synth.hpp"
#include "lisar/mesh/ply_io.hpp"
#include "test_support.hpp"

namespace lisar {
namespace {

namespace fs = std::filesystem;

const char* const kFiles[] = {
    "cloud.las",         "truth/dtm.tif",       "truth/dsm.tif",           "truth/regions.tif",
    "truth/regions.csv", "truth/materials.csv", "truth/buildings.geojson", "truth/scene.ply",
    "truth/synth.json"};

SynthOptions fileCity() {
  SynthOptions o;
  o.extent = 200;
  o.density = 1.5;
  o.truthCell = 1.0;
  return o;
}

TEST(SynthFiles, SameSeedGivesByteIdenticalFilesOtherSeedDoesNot) {
  test::TempDir dir;
  SynthOptions o = fileCity();
  writeCity(generateCity(o), dir / "a");
  o.threads = 1;  // the thread count must not matter either
  writeCity(generateCity(o), dir / "b");
  o.seed = 7;
  writeCity(generateCity(o), dir / "c");
  for (const char* f : kFiles) {
    ASSERT_TRUE(fs::exists(dir / "a" / f)) << f;
    const std::string a = test::readFile(dir / "a" / f);
    EXPECT_GT(a.size(), 100u) << f;
    EXPECT_TRUE(a == test::readFile(dir / "b" / f)) << f << " differs for the same seed";
  }
  EXPECT_FALSE(test::readFile(dir / "a" / "cloud.las") == test::readFile(dir / "c" / "cloud.las"));
  EXPECT_FALSE(test::readFile(dir / "a" / "truth/buildings.geojson") ==
               test::readFile(dir / "c" / "truth/buildings.geojson"));
  // No temporary files left behind.
  for (const auto& e : fs::recursive_directory_iterator(dir / "a"))
    EXPECT_EQ(e.path().filename().string().find(".tmp"), std::string::npos) << e.path();
}

struct Written {
  test::TempDir dir;
  SyntheticCity city = generateCity(fileCity());
  PointCloud memory;
  SynthScanStats stats;
  Written() {
    stats = writeCity(city, dir.path());
    memory = scanCityToCloud(city);
  }
};
const Written& written() {
  static const Written w;
  return w;
}

TEST(SynthFiles, LasReadsBackAsTheScannedCloudInRealCoordinates) {
  const Written& w = written();
  const PointCloud las = readPointCloud(w.dir / "cloud.las");
  ASSERT_EQ(las.size(), w.memory.size());
  ASSERT_EQ(las.size(), w.stats.points);
  ASSERT_TRUE(las.crs.epsg().has_value());
  EXPECT_EQ(*las.crs.epsg(), 32632);
  EXPECT_EQ(las.lasPointFormat, 6);
  const ExtraDimension* region = las.findExtra("region_id");
  ASSERT_NE(region, nullptr);
  for (std::size_t i = 0; i < las.size(); ++i) {
    ASSERT_NEAR(las.x[i], w.memory.x[i], 0.0005 + 1e-9) << i;
    ASSERT_NEAR(las.y[i], w.memory.y[i], 0.0005 + 1e-9) << i;
    ASSERT_NEAR(las.z[i], w.memory.z[i], 0.0005 + 1e-9) << i;
    ASSERT_GE(las.x[i], 513000.0);
    ASSERT_LT(las.x[i], 513200.0);
    ASSERT_GE(las.y[i], 5403000.0);
    ASSERT_LT(las.y[i], 5403200.0);
    ASSERT_EQ(las.gpsTime[i], w.memory.gpsTime[i]);
    ASSERT_EQ(las.returnNumber[i], w.memory.returnNumber[i]);
    ASSERT_EQ(las.numberOfReturns[i], w.memory.numberOfReturns[i]);
    ASSERT_EQ(las.classification[i], w.memory.classification[i]);
    ASSERT_EQ(las.userData[i], w.memory.userData[i]);
    ASSERT_EQ(las.pointSourceId[i], w.memory.pointSourceId[i]);
    ASSERT_NEAR(las.scanAngleDeg[i], w.memory.scanAngleDeg[i], 0.003 + 1e-6);
    ASSERT_EQ(region->values[i], w.memory.extra[0].values[i]);
  }
  LasHeaderInfo header;
  readLasChunked(
      w.dir / "cloud.las", 100000, [](const PointCloud&) {}, {}, &header);
  EXPECT_EQ(header.versionMinor, 4);
  EXPECT_EQ(header.offset[0], 513000.0);
  EXPECT_EQ(header.offset[1], 5403000.0);
  std::uint64_t first = 0;
  for (std::size_t i = 0; i < las.size(); ++i) first += las.returnNumber[i] == 1;
  EXPECT_EQ(header.pointsByReturn[0], first);
}

TEST(SynthFiles, RastersMatchTheTruthAndGroundPointsLieOnTheDtm) {
  const Written& w = written();
  const RasterF dtm = readRasterF(w.dir / "truth/dtm.tif");
  const RasterF dsm = readRasterF(w.dir / "truth/dsm.tif");
  const RasterF regions = readRasterF(w.dir / "truth/regions.tif");
  ASSERT_EQ(dtm.cols, 200);
  ASSERT_EQ(dtm.rows, 200);
  EXPECT_EQ(dtm.transform.t[0], 513000.0);
  EXPECT_EQ(dtm.transform.t[3], 5403200.0);
  EXPECT_NE(dtm.crsWkt.find("32632"), std::string::npos);
  for (int r = 0; r < dtm.rows; r += 7)
    for (int c = 0; c < dtm.cols; c += 7) {
      const double x = c + 0.5, y = 200 - (r + 0.5);
      ASSERT_FLOAT_EQ(dtm.at(c, r), float(w.city.terrainHeight(x, y)));
      ASSERT_FLOAT_EQ(dsm.at(c, r), float(w.city.surfaceHeight(x, y)));
      ASSERT_GE(dsm.at(c, r), dtm.at(c, r) - 1e-3f);
      ASSERT_EQ(int(regions.at(c, r)), w.city.regionAt(x, y));
    }
  // Ground points against the written DTM (bilinear): within the roughness and the noise plus
  // the raster's interpolation error.
  const PointCloud& pc = w.memory;
  std::size_t n = 0;
  for (std::size_t i = 0; i < pc.size(); ++i) {
    if (pc.classification[i] != 2) continue;
    const auto z = sampleBilinear(dtm, pc.x[i], pc.y[i]);
    if (!z) continue;
    const double sigma = w.city.region(int(pc.extra[0].values[i])).floorRoughness;
    ASSERT_NEAR(pc.z[i], *z, 5.3 * sigma + 0.12 + 0.05) << "point " << i;
    ++n;
  }
  EXPECT_GT(n, 10000u);
}

TEST(SynthFiles, TablesFootprintsAndMeshDescribeTheScene) {
  const Written& w = written();
  // regions.csv: one row per region, areas summing to the scene.
  std::istringstream csv(test::readFile(w.dir / "truth/regions.csv"));
  std::string line;
  std::getline(csv, line);
  EXPECT_EQ(line,
            "id,name,class_name,asprs_class,rms_roughness_m,area_m2,material_id,material,"
            "floor_material_id,floor_rms_roughness_m,mean_offset_m");
  double area = 0;
  std::size_t rows = 0;
  while (std::getline(csv, line)) {
    std::vector<std::string> cells;
    std::stringstream ls(line);
    for (std::string cell; std::getline(ls, cell, ',');) cells.push_back(cell);
    ASSERT_EQ(cells.size(), 11u) << line;
    const SynthRegion& r = w.city.region(std::stoi(cells[0]));
    EXPECT_EQ(cells[1], r.name);
    EXPECT_EQ(std::stoi(cells[3]), r.asprsClass);
    EXPECT_NEAR(std::stod(cells[4]), r.roughness, 5e-5);
    area += std::stod(cells[5]);
    ++rows;
  }
  EXPECT_EQ(rows, w.city.regions().size());
  EXPECT_NEAR(area, 200.0 * 200.0, 0.1);

  // buildings.geojson: one polygon per building in the CRS; footprint area = region area.
  const auto geo = nlohmann::json::parse(test::readFile(w.dir / "truth/buildings.geojson"));
  EXPECT_EQ(geo["crs"]["properties"]["name"], "urn:ogc:def:crs:EPSG::32632");
  ASSERT_EQ(geo["features"].size(), w.city.buildings().size());
  for (const auto& f : geo["features"]) {
    const SynthBuilding& b = w.city.buildings().at(f["properties"]["id"].get<int>() - 1);
    EXPECT_EQ(f["properties"]["roof_type"], b.roofType);
    EXPECT_NEAR(f["properties"]["height_m"].get<double>(), b.height(), 1e-3);
    double polygonArea = 0;
    for (const auto& ring : f["geometry"]["coordinates"]) {
      ASSERT_EQ(ring.front(), ring.back());  // closed
      for (std::size_t k = 0; k + 1 < ring.size(); ++k)
        polygonArea += (ring[k][0].get<double>() * ring[k + 1][1].get<double>() -
                        ring[k + 1][0].get<double>() * ring[k][1].get<double>()) /
                       2;  // outer ring CCW (+), holes CW (-)
      EXPECT_GT(ring[0][0].get<double>(), 513000.0);
    }
    const double rasterArea = w.city.region(b.regionId).area;
    EXPECT_NEAR(polygonArea, rasterArea, 0.1 * polygonArea + 3.0) << b.kind << " " << b.id;
  }

  // scene.ply: terrain + buildings + crowns with material ids of materials.csv.
  const TriangleMesh mesh = readPly(w.dir / "truth/scene.ply");
  ASSERT_EQ(mesh.material.size(), mesh.faceCount());
  ASSERT_EQ(mesh.roughness.size(), mesh.faceCount());
  std::map<int, int> faces;
  for (int m : mesh.material) ++faces[m];
  for (SynthMaterial m : {SynthMaterial::Asphalt, SynthMaterial::Lawn, SynthMaterial::RoofFlat,
                          SynthMaterial::Wall, SynthMaterial::Foliage})
    EXPECT_GT(faces[int(m)], 0) << synthMaterialInfo(m).name;
  for (const auto& [m, count] : faces) EXPECT_TRUE(m >= 0 && m < kSynthMaterialCount) << m;
  for (const auto& v : mesh.vertices) {
    ASSERT_GE(v[0], 513000.0 - 5);
    ASSERT_LE(v[0], 513200.0 + 5);
  }
  // The highest vertex is the highest roof.
  double top = 0, roofTop = 0;
  for (const auto& v : mesh.vertices) top = std::max(top, v[2]);
  for (const SynthBuilding& b : w.city.buildings()) roofTop = std::max(roofTop, b.topZ);
  EXPECT_GE(top, roofTop - 1e-9);
}

}  // namespace
}  // namespace lisar
