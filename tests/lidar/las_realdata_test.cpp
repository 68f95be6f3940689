// Real LAS files from ../shared/data (LISAR_DATA); skipped with a message when it is unset.
#include <map>

#include "las_test_util.hpp"
#include "lisar/lidar/io.hpp"
#include "test_support.hpp"

namespace lisar {
namespace {

std::map<int, std::size_t> histogram(const std::vector<std::uint8_t>& v) {
  std::map<int, std::size_t> h;
  for (auto value : v) ++h[value];
  return h;
}

TEST(LasRealData, AutzenTrimReturnsBoundsAndLambertCrsInFeet) {
  LISAR_REQUIRE_DATA(data);
  const auto path = data / "las" / "autzen_trim.las";
  LasHeaderInfo header;
  std::size_t total = 0;
  readLasChunked(path, 4096, [&](const PointCloud& c) { total += c.size(); }, {}, &header);
  EXPECT_EQ(total, 110000u);
  EXPECT_EQ(header.crsSource, "OGC WKT VLR");  // GeoKeys say user-defined (32767)

  const PointCloud c = readPointCloud(path);
  ASSERT_EQ(c.size(), 110000u);
  EXPECT_EQ(c.sourceFormat, "LAS 1.2");
  EXPECT_EQ(c.lasPointFormat, 3);
  const auto returns = histogram(c.returnNumber);
  EXPECT_EQ(returns, (std::map<int, std::size_t>{{1, 99257}, {2, 9021}, {3, 1623}, {4, 99}}));
  EXPECT_EQ(c.red.size(), 110000u);
  EXPECT_EQ(c.gpsTime.size(), 110000u);
  const auto [xmin, xmax] = std::minmax_element(c.x.begin(), c.x.end());
  const auto [ymin, ymax] = std::minmax_element(c.y.begin(), c.y.end());
  const auto [zmin, zmax] = std::minmax_element(c.z.begin(), c.z.end());
  EXPECT_NEAR(*xmin, 636001, 1);
  EXPECT_NEAR(*xmax, 637179, 1);
  EXPECT_NEAR(*ymin, 848935, 1);
  EXPECT_NEAR(*ymax, 849498, 1);
  EXPECT_GE(*zmin, 406 - 1);
  EXPECT_LE(*zmax, 521 + 1);
  // Header bounds agree with the points.
  EXPECT_NEAR(header.min[0], *xmin, 0.01);
  EXPECT_NEAR(header.max[2], *zmax, 0.01);

  ASSERT_FALSE(c.crs.empty());
  EXPECT_TRUE(c.crs.isProjected());
  EXPECT_NE(c.crs.wkt().find("Lambert Conic Conformal"), std::string::npos) << c.crs.wkt();
  EXPECT_DOUBLE_EQ(c.crs.horizontalToMetre(), 0.3048);
  EXPECT_DOUBLE_EQ(c.crs.verticalToMetre(), 0.3048);
  EXPECT_EQ(c.crs.horizontalUnits(), "foot");
}

TEST(LasRealData, AutzenTrimRewrittenAsLas14IsIdentical) {
  LISAR_REQUIRE_DATA(data);
  const PointCloud c = readPointCloud(data / "las" / "autzen_trim.las");
  LasHeaderInfo header;
  readLasChunked(data / "las" / "autzen_trim.las", 1 << 20, [](const PointCloud&) {}, {}, &header);
  test::TempDir dir;
  LasWriteOptions options;  // the source's grid, so the rewrite is exact
  std::copy(header.scale, header.scale + 3, options.scale);
  options.offset = std::array<double, 3>{header.offset[0], header.offset[1], header.offset[2]};
  writeLas(dir / "a14.las", c, options);
  const PointCloud b = readPointCloud(dir / "a14.las");
  EXPECT_EQ(b.lasPointFormat, 7);
  EXPECT_EQ(b.x, c.x);
  EXPECT_EQ(b.y, c.y);
  EXPECT_EQ(b.z, c.z);
  EXPECT_EQ(b.intensity, c.intensity);
  EXPECT_EQ(b.returnNumber, c.returnNumber);
  EXPECT_EQ(b.numberOfReturns, c.numberOfReturns);
  EXPECT_EQ(b.classification, c.classification);
  EXPECT_EQ(b.gpsTime, c.gpsTime);
  // PF 7 stores scan angles in 0.006-degree steps, so whole degrees (PF 3) move by <= 0.003.
  ASSERT_EQ(b.scanAngleDeg.size(), c.scanAngleDeg.size());
  for (std::size_t i = 0; i < c.size(); ++i)
    ASSERT_NEAR(b.scanAngleDeg[i], c.scanAngleDeg[i], 0.003 + 1e-6) << "point " << i;
  EXPECT_EQ(b.red, c.red);
  EXPECT_EQ(b.pointSourceId, c.pointSourceId);
  EXPECT_DOUBLE_EQ(b.crs.horizontalToMetre(), 0.3048);

  // Rewritten in its own format (LAS 1.2, PF 3), even the scan angles are exact.
  options.versionMinor = 2;
  options.pointFormat = 3;
  writeLas(dir / "a12.las", c, options);
  const PointCloud d = readPointCloud(dir / "a12.las");
  EXPECT_EQ(d.scanAngleDeg, c.scanAngleDeg);
  EXPECT_EQ(d.x, c.x);
  EXPECT_EQ(d.gpsTime, c.gpsTime);
  EXPECT_DOUBLE_EQ(d.crs.horizontalToMetre(), 0.3048);  // from the WKT VLR (no GeoKeys)
}

TEST(LasRealData, MockCollectionIsUtm17nFromGeoKeys) {
  LISAR_REQUIRE_DATA(data);
  LasHeaderInfo header;
  Crs crs;
  readLasChunked(data / "las" / "mock_collection_0.las", 1000,
                 [&](const PointCloud& c) { crs = c.crs; }, {}, &header);
  EXPECT_EQ(header.crsSource, "GeoKeys");
  EXPECT_EQ(header.pointCount, 289u);
  EXPECT_EQ(header.versionMinor, 3);
  EXPECT_EQ(crs.epsg(), 32617);
  EXPECT_EQ(crs.horizontalToMetre(), 1.0);
}

TEST(LasRealData, Test14IsLas14WithWktInUsSurveyFeet) {
  LISAR_REQUIRE_DATA(data);
  LasHeaderInfo header;
  PointCloud c;
  readLasChunked(data / "las" / "test1_4.las", 1 << 20, [&](const PointCloud& k) { c = k; }, {},
                 &header);
  EXPECT_EQ(header.versionMinor, 4);
  EXPECT_EQ(header.pointFormat, 6);
  EXPECT_EQ(header.crsSource, "OGC WKT VLR");
  EXPECT_EQ(c.size(), 1000u);
  EXPECT_NE(c.crs.name().find("New Mexico Central (ftUS)"), std::string::npos) << c.crs.name();
  EXPECT_NEAR(c.crs.horizontalToMetre(), 1200.0 / 3937.0, 1e-15);
  EXPECT_NE(c.crs.horizontalUnits().find("US survey foot"), std::string::npos)
      << c.crs.horizontalUnits();
}

TEST(LasRealData, OtherFilesCrsAndClasses) {
  LISAR_REQUIRE_DATA(data);
  const PointCloud utm = readPointCloud(data / "las" / "autzen-utm.las");
  EXPECT_EQ(utm.size(), 1065u);
  EXPECT_EQ(utm.crs.epsg(), 26910);
  const PointCloud simple = readPointCloud(data / "las" / "simple.las");
  EXPECT_EQ(simple.size(), 1065u);
  EXPECT_TRUE(simple.crs.empty());
  ReadOptions withCrs;
  withCrs.crsOverride = Crs::fromEpsg(26910);
  EXPECT_EQ(readPointCloud(data / "las" / "simple.las", withCrs).crs.epsg(), 26910);
  const PointCloud crop = readPointCloud(data / "las" / "crop-on-edge.las");
  EXPECT_EQ(crop.size(), 510u);
  EXPECT_EQ(crop.crs.epsg(), 2154);
  EXPECT_GT(histogram(crop.classification)[6], 0u);
}

}  // namespace
}  // namespace lisar
