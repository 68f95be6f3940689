// Polygon regions from vector files: reading, reprojection, overlap, outside the cloud.
#include <cmath>
#include <fstream>

#include "lisar/core/error.hpp"
#include "lisar/roughness/estimate.hpp"
#include "lisar/roughness/regions.hpp"
#include "test_support.hpp"

namespace lisar::roughness {
namespace {

constexpr double kE = 513000.0, kN = 5403000.0;

Region square(const std::string& id, const std::string& name, double x0, double y0, double size) {
  Region r;
  r.id = id;
  r.name = name;
  r.polygons.push_back({{{{x0, y0}, {x0 + size, y0}, {x0 + size, y0 + size}, {x0, y0 + size}}}});
  return r;
}

// Squares in UTM 32N: A [0,20)^2 and B [10,30)^2 overlap in [10,20)^2; C lies far outside.
std::vector<Region> testSquares() {
  return {square("A", "park", kE, kN, 20), square("B", "lot", kE + 10, kN + 10, 20),
          square("C", "elsewhere", kE + 1000, kN, 10)};
}

// One point per 1 m cell centre over [0, 40)^2, heights on a plane, CRS UTM 32N.
PointCloud gridCloud() {
  PointCloud c;
  for (int i = 0; i < 40; ++i)
    for (int j = 0; j < 40; ++j) {
      c.x.push_back(kE + i + 0.5);
      c.y.push_back(kN + j + 0.5);
      c.z.push_back(200.0 + ((i + j) % 2 ? 0.05 : -0.05));
    }
  c.crs = Crs::fromEpsg(32632);
  return c;
}

RasterF flatDtm() {
  RasterF dtm(42, 42, 200.0f);
  dtm.transform = GeoTransform::northUp(kE - 1, kN + 41, 1.0);
  return dtm;
}

std::string errorOf(const std::function<void()>& f) {
  try {
    f();
  } catch (const Error& e) {
    return e.what();
  }
  return "(no error)";
}

TEST(RoughnessPolygons, ParsesTheRegionSpec) {
  EXPECT_EQ(RegionSpec::parse("grid:2.5").gridSizeM, 2.5);
  EXPECT_EQ(RegionSpec::parse("grid").gridSizeM, 10.0);
  EXPECT_EQ(RegionSpec::parse("classes").kind, RegionKind::Classes);
  EXPECT_EQ(errorOf([] { RegionSpec::parse("grid:-1"); }),
            "--regions: 'grid:-1': the grid size must be a positive number of metres (e.g. "
            "grid:10)");
  EXPECT_THROW(RegionSpec::parse("grid:1x"), Error);
  EXPECT_THROW(RegionSpec::parse("grid:nan"), Error);
  EXPECT_EQ(errorOf([] { RegionSpec::parse("/nonexistent/regions.gpkg"); }),
            "--regions: '/nonexistent/regions.gpkg' is neither grid:SIZE, classes, nor an "
            "existing vector file");
}

TEST(RoughnessPolygons, OverlappingAndOutsidePolygonsInEveryFormat) {
  test::TempDir dir;
  const PointCloud cloud = gridCloud();
  const RasterF dtm = flatDtm();
  for (const std::string name : {"regions.geojson", "regions.gpkg", "regions.shp"}) {
    SCOPED_TRACE(name);
    writePolygonFile(dir / name, testSquares(), cloud.crs.wkt());
    EstimateOptions o;
    o.regions = RegionSpec::parse((dir / name).string());
    o.polygons = readPolygonRegions(dir / name, cloud.crs);
    ASSERT_EQ(o.polygons.size(), 3u);
    EXPECT_EQ(o.polygons[0].id, "A");
    EXPECT_EQ(o.polygons[1].name, "lot");
    const RoughnessResult r = estimateRoughness(cloud, &dtm, o);
    ASSERT_EQ(r.stats.size(), 3u);
    // Both overlapping polygons keep every point inside them.
    EXPECT_EQ(r.stats[0].points, 400u);
    EXPECT_EQ(r.stats[1].points, 400u);
    EXPECT_EQ(r.stats[2].points, 0u);  // outside the cloud: listed, not estimated
    EXPECT_FALSE(r.stats[2].estimated);
    EXPECT_NEAR(r.stats[0].sigmaH, 0.05 * std::sqrt(400.0 / 397.0), 1e-5);
    // The raster takes the first polygon (file order) containing each cell centre.
    const auto& map = r.regionRaster;
    EXPECT_EQ(map.cols, 40);
    EXPECT_EQ(map.at(15, 40 - 1 - 15), 0);  // overlap -> A
    EXPECT_EQ(map.at(25, 40 - 1 - 25), 1);  // B only
    EXPECT_EQ(map.at(35, 40 - 1 - 5), -1);  // neither
  }
}

TEST(RoughnessPolygons, AFileInAnotherCrsIsReprojected) {
  test::TempDir dir;
  const PointCloud cloud = gridCloud();
  // The same squares as WGS 84 longitude / latitude.
  std::vector<Region> geographic = testSquares();
  for (auto& region : geographic)
    for (auto& poly : region.polygons)
      for (auto& ring : poly.rings)
        for (auto& v : ring) {
          const auto ll = cloud.crs.geodeticFromNative(v[0], v[1]);
          v = {ll[1], ll[0]};
        }
  writePolygonFile(dir / "wgs84.geojson", geographic, Crs::fromEpsg(4326).wkt());
  const auto regions = readPolygonRegions(dir / "wgs84.geojson", cloud.crs);
  ASSERT_EQ(regions.size(), 3u);
  EXPECT_NEAR(regions[0].polygons[0].rings[0][0][0], kE, 1e-4);
  EXPECT_NEAR(regions[0].polygons[0].rings[0][0][1], kN, 1e-4);
  EstimateOptions o;
  o.regions.kind = RegionKind::Polygons;
  o.polygons = regions;
  const RasterF dtm = flatDtm();
  const RoughnessResult r = estimateRoughness(cloud, &dtm, o);
  EXPECT_EQ(r.stats[0].points, 400u);
  EXPECT_EQ(r.stats[1].points, 400u);

  // A file with a CRS and a cloud without one: no guess.
  EXPECT_EQ(errorOf([&] { readPolygonRegions(dir / "wgs84.geojson", Crs()); }),
            (dir / "wgs84.geojson").string() +
                ": the file's CRS is 'WGS 84' but the point cloud has none (give it one with "
                "--crs)");
}

TEST(RoughnessPolygons, BadFilesAreClearErrors) {
  test::TempDir dir;
  const Crs utm = Crs::fromEpsg(32632);
  // GeoJSON without a "crs" member is WGS 84 by definition; UTM coordinates there are an error.
  {
    std::ofstream f(dir / "nocrs.geojson");
    f << R"({"type":"FeatureCollection","features":[{"type":"Feature","properties":{"id":7},
      "geometry":{"type":"Polygon","coordinates":[[[513000,5403000],[513010,5403000],
      [513010,5403010],[513000,5403000]]]}}]})";
  }
  const std::string msg = errorOf([&] { readPolygonRegions(dir / "nocrs.geojson", utm); });
  EXPECT_NE(msg.find("nocrs.geojson: the file's CRS is geographic (WGS 84) but its coordinates "
                     "are not degrees"),
            std::string::npos)
      << msg;
  {
    std::ofstream f(dir / "point.geojson");
    f << R"({"type":"FeatureCollection","features":[{"type":"Feature","properties":{},
      "geometry":{"type":"Point","coordinates":[9.1,48.7]}}]})";
  }
  EXPECT_EQ(errorOf([&] { readPolygonRegions(dir / "point.geojson", utm); }),
            (dir / "point.geojson").string() + ": feature 0: geometry type Point is not a polygon");
  {
    std::ofstream f(dir / "garbage.geojson");
    f << "this is not json";
  }
  EXPECT_EQ(errorOf([&] { readPolygonRegions(dir / "garbage.geojson", utm); })
                .rfind((dir / "garbage.geojson").string() + ": cannot open as a vector file", 0),
            0u);
  writePolygonFile(dir / "ok.gpkg", testSquares(), utm.wkt());
  EXPECT_EQ(errorOf([&] { readPolygonRegions(dir / "ok.gpkg", utm, "parcel"); }),
            (dir / "ok.gpkg").string() + ": has no attribute 'parcel' (attributes: id, name)");
  // An explicit id attribute.
  const auto byName = readPolygonRegions(dir / "ok.gpkg", utm, "name");
  EXPECT_EQ(byName[2].id, "elsewhere");
}

TEST(RoughnessPolygons, PointInPolygonHonoursHoles) {
  Polygon p{{{{0, 0}, {10, 0}, {10, 10}, {0, 10}}, {{4, 4}, {6, 4}, {6, 6}, {4, 6}}}};
  EXPECT_TRUE(polygonContains(p, 1, 1));
  EXPECT_FALSE(polygonContains(p, 5, 5));
  EXPECT_FALSE(polygonContains(p, 11, 5));
  EXPECT_TRUE(polygonContains(p, 9.999, 5));
}

}  // namespace
}  // namespace lisar::roughness
