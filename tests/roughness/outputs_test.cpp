// The files a roughness run writes: rasters with the CRS, the region table, materials.json.
#include <fstream>
#include <nlohmann/json.hpp>
#include <random>
#include <sstream>

#include "lisar/core/error.hpp"
#include "lisar/roughness/outputs.hpp"
#include "test_support.hpp"

namespace lisar::roughness {
namespace {

// Three 10 m cells at UTM coordinates: exact checkerboard residuals of 0.02 m (below the noise
// floor), 0.2 m, and a cell with 3 points.
PointCloud threeCells() {
  PointCloud c;
  auto cell = [&](double x0, double d) {
    for (int i = 0; i < 20; ++i)
      for (int j = 0; j < 20; ++j) {
        c.x.push_back(x0 + 0.25 + i * 0.5);
        c.y.push_back(5403000.25 + j * 0.5);
        c.z.push_back(300.0 + 0.1 * i * 0.5 + ((i + j) % 2 ? d : -d));
      }
  };
  cell(513000.0, 0.02);
  cell(513010.0, 0.2);
  for (int k = 0; k < 3; ++k) {
    c.x.push_back(513025.0 + k);
    c.y.push_back(5403005.0);
    c.z.push_back(300.0);
  }
  c.crs = Crs::fromEpsg(32632);
  return c;
}

TEST(RoughnessOutputs, WritesRastersTableAndMaterials) {
  const PointCloud cloud = threeCells();
  RasterF dtm(40, 12, 300.0f);
  dtm.transform = GeoTransform::northUp(512995.0, 5403011.0, 1.0);
  EstimateOptions est;
  est.regions = RegionSpec::parse("grid:10");
  const RoughnessResult result = estimateRoughness(cloud, &dtm, est);
  ASSERT_EQ(result.regions.size(), 3u);
  test::TempDir dir;
  OutputOptions out;
  out.bands = parseBands("X,L,P");
  out.exr = true;
  writeRoughnessOutputs(result, est, out, dir.path());

  const double sigmaA = 0.02 * std::sqrt(400.0 / 397.0), sigmaB = 0.2 * std::sqrt(400.0 / 397.0);
  const RasterF sigma = readRasterF(dir / "sigma_h.tif");
  EXPECT_EQ(sigma.cols, 3);
  EXPECT_EQ(sigma.rows, 1);
  EXPECT_DOUBLE_EQ(sigma.transform.t[0], 513000.0);
  EXPECT_DOUBLE_EQ(sigma.transform.t[3], 5403010.0);
  EXPECT_NE(sigma.crsWkt.find("UTM zone 32N"), std::string::npos);
  EXPECT_NEAR(sigma.at(0, 0), sigmaA, 1e-6);
  EXPECT_NEAR(sigma.at(1, 0), sigmaB, 1e-6);
  EXPECT_TRUE(std::isnan(sigma.at(2, 0)));  // 3 points: not estimated
  EXPECT_NEAR(readRasterF(dir / "sigma_h_robust.tif").at(1, 0), 1.4826 * 0.2, 1e-6);
  for (const char* name : {"multi_return_share.tif", "first_last_mean.tif", "first_last_max.tif",
                           "canopy_height.tif"})
    EXPECT_TRUE(std::isnan(readRasterF(dir / name).at(0, 0))) << name;
  EXPECT_EQ(readRasterF(dir / "point_count.tif").at(2, 0), 3.0f);

  // L band at 35 deg: smooth < 0.8965 cm, rough > 3.586 cm. Cell A (2 cm) is below the 5 cm
  // noise floor: class 4; cell B (20 cm): rough at every band; P band (2.63 / 10.5 cm): rough.
  const RasterF classL = readRasterF(dir / "class_L.tif");
  EXPECT_EQ(classL.at(0, 0), 4.0f);
  EXPECT_EQ(classL.at(1, 0), 3.0f);
  EXPECT_EQ(classL.at(2, 0), 0.0f);
  ASSERT_TRUE(classL.nodata.has_value());
  EXPECT_EQ(*classL.nodata, 0.0);
  // Materials: A's sigma (2 cm) is smooth at P band (below 2.63 cm).
  const RasterF matP = readRasterF(dir / "material_P.tif");
  EXPECT_EQ(matP.at(0, 0), float(kMaterialSmooth));
  EXPECT_EQ(matP.at(1, 0), float(kMaterialRough));
  EXPECT_EQ(matP.at(2, 0), float(kMaterialNoEstimate));
  EXPECT_EQ(readRasterF(dir / "material_X.tif").at(0, 0), float(kMaterialRough));

  // regions.csv
  std::istringstream csv(test::readFile(dir / "regions.csv"));
  std::string header, row0, row1, row2;
  std::getline(csv, header);
  std::getline(csv, row0);
  std::getline(csv, row1);
  std::getline(csv, row2);
  EXPECT_EQ(header,
            "id,name,centre_x,centre_y,points,height_points,surface_points,estimated,sigma_h,"
            "sigma_h_raw,sigma_h_robust,slope_deg,clipped_points,detrend,sigma_source,mean_height,pulses,multi_pulses,matched_pulses,"
            "multi_return_share,first_last_mean,first_last_max,vegetated,canopy_height,class_X,"
            "material_X,class_L,material_L,class_P,material_P,flags");
  EXPECT_EQ(row0.substr(0, 51), "0_0,,513005.000,5403005.000,400,400,400,1,0.0200754");
  // Below the noise floor at every band; the material follows sigma_h's class: rough at X,
  // intermediate at L, smooth at P.
  EXPECT_NE(row0.find(",below_noise_floor,3,below_noise_floor,2,below_noise_floor,1,"),
            std::string::npos)
      << row0;
  EXPECT_TRUE(row0.ends_with(",below_noise_floor;pulses_unavailable;first_last_unavailable"))
      << row0;
  EXPECT_NE(row1.find(",rough,3,rough,3,rough,3,"), std::string::npos) << row1;
  EXPECT_TRUE(row2.ends_with(",none,0,none,0,none,0,insufficient_points;pulses_unavailable;"
                             "first_last_unavailable"))
      << row2;

  // regions.geojson: read back as polygon regions (cells as squares, ids kept).
  const auto features = readPolygonRegions(dir / "regions.geojson", cloud.crs);
  ASSERT_EQ(features.size(), 3u);
  EXPECT_EQ(features[1].id, "1_0");
  const auto& ring = features[1].polygons.at(0).rings.at(0);
  ASSERT_EQ(ring.size(), 4u);
  EXPECT_NEAR(ring[0][0], 513010.0, 1e-6);
  EXPECT_NEAR(ring[0][1], 5403010.0, 1e-6);
  const std::string geojson = test::readFile(dir / "regions.geojson");
  EXPECT_NE(geojson.find("\"sigma_h\": 0.2"), std::string::npos);
  EXPECT_NE(geojson.find("EPSG::32632"), std::string::npos);  // QGIS reads the CRS from here

  // materials.json: the renderer's list format, and region -> material per band.
  const auto doc = nlohmann::json::parse(test::readFile(dir / "materials.json"));
  ASSERT_EQ(doc["materials"].size(), roughnessMaterials().size());
  for (const auto& m : doc["materials"]) {
    EXPECT_EQ(m.size(), 5u);
    for (const char* key : {"k", "b", "s", "r", "dominant"}) EXPECT_TRUE(m.contains(key)) << key;
  }
  EXPECT_EQ(doc["material_names"][1], "smooth");
  EXPECT_EQ(doc["regions"], nlohmann::json({"0_0", "1_0", "2_0"}));
  ASSERT_EQ(doc["bands"].size(), 3u);
  EXPECT_EQ(doc["bands"][2]["band"], "P");
  EXPECT_EQ(doc["bands"][2]["region_material"],
            nlohmann::json({kMaterialSmooth, kMaterialRough, kMaterialNoEstimate}));
  EXPECT_EQ(doc["bands"][2]["raster"], "material_P.tif");

  const ExrImage exr = readExr(dir / "roughness.exr");
  EXPECT_EQ(exr.cols, 3);
  EXPECT_NEAR(exr.channel("sigma_h")[1], sigmaB, 1e-6);
  EXPECT_EQ(exr.channel("class_L")[1], 3.0f);

  const auto summary = nlohmann::json::parse(test::readFile(dir / "summary.json"));
  EXPECT_EQ(summary["regions"]["estimated"], 2);
  EXPECT_EQ(summary["regions"]["insufficient_points"], 1);
  EXPECT_EQ(summary["first_last_note"], "the cloud has no return numbers");
}

TEST(RoughnessOutputs, NoiseFloorAndBadOptions) {
  RegionStats s;
  s.estimated = true;
  s.sigmaH = 0.05;
  const BandThresholds t = bandThresholds(standardBands()[4], 35.0);
  EXPECT_EQ(regionClass(s, t, 0.05), SurfaceClass::BelowNoiseFloor);  // "at or below"
  s.sigmaH = 0.0501;
  EXPECT_EQ(regionClass(s, t, 0.05), SurfaceClass::Intermediate);  // P: 2.63 .. 10.5 cm
  s.estimated = false;
  EXPECT_EQ(regionClass(s, t, 0.05), SurfaceClass::None);

  const PointCloud cloud = threeCells();
  RasterF dtm(40, 12, 300.0f);
  dtm.transform = GeoTransform::northUp(512995.0, 5403011.0, 1.0);
  EstimateOptions est;
  const RoughnessResult result = estimateRoughness(cloud, &dtm, est);
  test::TempDir dir;
  OutputOptions out;
  out.noiseFloorM = -1;
  EXPECT_THROW(writeRoughnessOutputs(result, est, out, dir / "o"), Error);
  EXPECT_FALSE(std::filesystem::exists(dir / "o" / "sigma_h.tif"));
}


// A region that lost more than a quarter of its surface points to clipping is flagged mixed.
TEST(RoughnessOutputs, MostlyClippedRegionIsFlaggedMixed) {
  RoughnessResult result;
  result.returnsAvailable = result.firstLastAvailable = true;
  RegionStats st;
  st.points = st.surfacePoints = 100;
  st.estimated = true;
  st.sigmaH = 0.2;
  st.clippedPoints = 25;
  EXPECT_EQ(regionFlags(st, result, 0.05), "");
  st.clippedPoints = 26;
  EXPECT_EQ(regionFlags(st, result, 0.05), "mixed_surfaces");
  st.canopySurface = true;  // the canopy's sigma_h does not come from the clipped fit
  EXPECT_EQ(regionFlags(st, result, 0.05), "");
}


// Label regions get their cells as geometry in regions.geojson: an L of 3 cells (region 7) and
// one cell (region 9) of a 2 m label raster, polygonized; areas and ids read back through OGR.
TEST(RoughnessOutputs, LabelRegionsHaveTheirCellsAsGeometry) {
  PointCloud cloud;
  for (int i = 0; i < 8; ++i)
    for (int j = 0; j < 8; ++j) {
      cloud.x.push_back(513000.1 + i * 0.5), cloud.y.push_back(5403000.1 + j * 0.5);
      cloud.z.push_back(300.0 + 0.01 * ((i + j) % 2));
    }
  cloud.crs = Crs::fromEpsg(32632);
  RasterF dtm(10, 10, 300.0f);
  dtm.transform = GeoTransform::northUp(512999.0, 5403005.0, 1.0);
  EstimateOptions est;
  est.regions.kind = RegionKind::Labels;
  est.labels = Raster<std::int32_t>(2, 2, -1);
  est.labels.transform = GeoTransform::northUp(513000.0, 5403004.0, 2.0);
  est.labels.nodata = -1;
  est.labels.at(0, 0) = 7, est.labels.at(0, 1) = 7, est.labels.at(1, 1) = 7;  // an L
  est.labels.at(1, 0) = 9;
  const RoughnessResult result = estimateRoughness(cloud, &dtm, est);
  ASSERT_EQ(result.regions.size(), 2u);
  test::TempDir dir;
  OutputOptions out;
  out.bands = parseBands("L");
  writeRoughnessOutputs(result, est, out, dir.path());
  const auto features = readPolygonRegions(dir / "regions.geojson", cloud.crs);
  ASSERT_EQ(features.size(), 2u);
  auto area = [](const Region& r) {
    double a = 0;
    for (const Polygon& p : r.polygons)
      for (std::size_t k = 0; k < p.rings.size(); ++k) {
        const auto& ring = p.rings[k];
        double s = 0;
        for (std::size_t v = 0; v < ring.size(); ++v) {
          const auto& p0 = ring[v];
          const auto& p1 = ring[(v + 1) % ring.size()];
          s += (p0[0] - 513000) * (p1[1] - 5403000) - (p1[0] - 513000) * (p0[1] - 5403000);
        }
        a += (k == 0 ? 1 : -1) * std::abs(0.5 * s);
      }
    return a;
  };
  EXPECT_EQ(features[0].id, "7");
  EXPECT_NEAR(area(features[0]), 12.0, 1e-6);
  EXPECT_EQ(features[1].id, "9");
  EXPECT_NEAR(area(features[1]), 4.0, 1e-6);
}

}  // namespace
}  // namespace lisar::roughness
