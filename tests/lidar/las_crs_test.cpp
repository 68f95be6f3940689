// CRS of LAS files: WKT VLR, GeoKeys (EPSG, user-defined + WKT, geographic, vertical), the
// user's --crs, precedence between them, and feet / US survey feet.
#include "las_test_util.hpp"
#include "lisar/lidar/io.hpp"
#include "test_support.hpp"

namespace lisar {
namespace {

using test::errorOf;
using test::geoKeyDirectory;
using test::insertVlr;
using test::readBytes;
using test::writeBytes;

class LasCrs : public ::testing::Test {
 protected:
  // LAS 1.<minor> file without any CRS record.
  std::string bare(int minor = 2) {
    PointCloud c;
    c.x = {1000, 2000};
    c.y = {3000, 4000};
    c.z = {10, 20};
    LasWriteOptions o;
    o.versionMinor = minor;
    o.pointFormat = minor == 4 ? 6 : 1;
    writeLas(dir_ / "bare.las", c, o);
    return readBytes(dir_ / "bare.las");
  }
  // Reads the file (chunked, to get the header) and returns its CRS; source in `source_`.
  Crs crsOf(const std::string& bytes, const ReadOptions& options = {}) {
    writeBytes(dir_ / "f.las", bytes);
    LasHeaderInfo header;
    Crs crs;
    readLasChunked(dir_ / "f.las", 100, [&](const PointCloud& c) { crs = c.crs; }, options,
                   &header);
    source_ = header.crsSource;
    // The whole-file reader agrees.
    EXPECT_EQ(readPointCloud(dir_ / "f.las", options).crs.wkt(), crs.wkt());
    return crs;
  }
  static std::string wktOf(int epsg) {
    std::string w = Crs::fromEpsg(epsg).wkt();
    w.push_back('\0');
    return w;
  }

  test::TempDir dir_;
  std::string source_;
};

TEST_F(LasCrs, NoCrsRecordMeansNoCrs) {
  const Crs crs = crsOf(bare());
  EXPECT_TRUE(crs.empty());
  EXPECT_EQ(source_, "none");
  EXPECT_EQ(crs.horizontalToMetre(), 1.0);
}

TEST_F(LasCrs, GeoKeysProjectedEpsg) {
  std::string bytes = bare();
  insertVlr(bytes, "LASF_Projection", 34735,
            geoKeyDirectory({{1024, 1}, {1025, 1}, {3072, 32617}, {3076, 9001}}));
  const Crs crs = crsOf(bytes);
  EXPECT_EQ(crs.epsg(), 32617);
  EXPECT_EQ(source_, "GeoKeys");
}

TEST_F(LasCrs, GeoKeysUsSurveyFeetAndInternationalFeet) {
  std::string bytes = bare();
  // NAD83(HARN) / Washington North (ftUS)
  insertVlr(bytes, "LASF_Projection", 34735, geoKeyDirectory({{1024, 1}, {3072, 2926}}));
  Crs crs = crsOf(bytes);
  EXPECT_EQ(crs.epsg(), 2926);
  EXPECT_NEAR(crs.horizontalToMetre(), 1200.0 / 3937.0, 1e-15);
  EXPECT_NEAR(crs.verticalToMetre(), 1200.0 / 3937.0, 1e-15);
  bytes = bare();
  // NAD83(HARN) / Oregon GIC Lambert (ft): international feet
  insertVlr(bytes, "LASF_Projection", 34735, geoKeyDirectory({{1024, 1}, {3072, 2994}}));
  crs = crsOf(bytes);
  EXPECT_EQ(crs.epsg(), 2994);
  EXPECT_DOUBLE_EQ(crs.horizontalToMetre(), 0.3048);
}

TEST_F(LasCrs, GeoKeysGeographicAndVertical) {
  std::string bytes = bare();
  insertVlr(bytes, "LASF_Projection", 34735, geoKeyDirectory({{1024, 2}, {2048, 4326}}));
  Crs crs = crsOf(bytes);
  EXPECT_EQ(crs.epsg(), 4326);
  EXPECT_TRUE(crs.isGeographic());
  bytes = bare();
  // UTM 32N + NAVD88 height in US survey feet (EPSG:6360): the vertical factor differs.
  insertVlr(bytes, "LASF_Projection", 34735,
            geoKeyDirectory({{1024, 1}, {3072, 32632}, {4096, 6360}}));
  crs = crsOf(bytes);
  EXPECT_EQ(crs.horizontalToMetre(), 1.0);
  EXPECT_NEAR(crs.verticalToMetre(), 1200.0 / 3937.0, 1e-15);
}

TEST_F(LasCrs, UserDefinedGeoKeysUseTheWkt) {
  std::string bytes = bare();
  insertVlr(bytes, "LASF_Projection", 2112, wktOf(2994));
  insertVlr(bytes, "LASF_Projection", 34735, geoKeyDirectory({{1024, 1}, {3072, 32767}}));
  const Crs crs = crsOf(bytes);
  EXPECT_EQ(source_, "OGC WKT VLR");
  EXPECT_EQ(crs.epsg(), 2994);
  EXPECT_DOUBLE_EQ(crs.horizontalToMetre(), 0.3048);
}

TEST_F(LasCrs, PrecedenceWktInLas14GeoKeysBeforeLases) {
  // LAS 1.4: the WKT wins over GeoKeys.
  std::string bytes = bare(4);
  insertVlr(bytes, "LASF_Projection", 2112, wktOf(2994));
  insertVlr(bytes, "LASF_Projection", 34735, geoKeyDirectory({{1024, 1}, {3072, 32617}}));
  EXPECT_EQ(crsOf(bytes).epsg(), 2994);
  EXPECT_EQ(source_, "OGC WKT VLR");
  // LAS 1.2: GeoKeys with a real EPSG code win over a WKT VLR.
  bytes = bare(2);
  insertVlr(bytes, "LASF_Projection", 2112, wktOf(2994));
  insertVlr(bytes, "LASF_Projection", 34735, geoKeyDirectory({{1024, 1}, {3072, 32617}}));
  EXPECT_EQ(crsOf(bytes).epsg(), 32617);
  EXPECT_EQ(source_, "GeoKeys");
  // liblas wrote WKT under its own user id; it is still a WKT.
  bytes = bare(2);
  insertVlr(bytes, "liblas", 2112, wktOf(32633));
  EXPECT_EQ(crsOf(bytes).epsg(), 32633);
}

TEST_F(LasCrs, UserCrsFillsInOrForces) {
  ReadOptions user;
  user.crsOverride = Crs::fromEpsg(25832);
  EXPECT_EQ(crsOf(bare(), user).epsg(), 25832);
  EXPECT_EQ(source_, "--crs");
  std::string bytes = bare();
  insertVlr(bytes, "LASF_Projection", 34735, geoKeyDirectory({{1024, 1}, {3072, 32617}}));
  EXPECT_EQ(crsOf(bytes, user).epsg(), 32617);  // the file's own CRS wins...
  user.forceCrs = true;
  EXPECT_EQ(crsOf(bytes, user).epsg(), 25832);  // ...unless forced
  EXPECT_EQ(source_, "--crs");
}

TEST_F(LasCrs, BrokenCrsRecordsAreErrorsWithTheOffset) {
  std::string bytes = bare();
  std::string keys = geoKeyDirectory({{1024, 1}, {3072, 32617}});
  keys[6] = 9;  // claims 9 keys
  insertVlr(bytes, "LASF_Projection", 34735, keys);
  writeBytes(dir_ / "keys.las", bytes);
  EXPECT_EQ(errorOf([&] { readPointCloud(dir_ / "keys.las"); }),
            (dir_ / "keys.las").string() +
                ": GeoKeyDirectory VLR at byte offset 227 declares 9 keys but holds only 2");
  bytes = bare();
  insertVlr(bytes, "LASF_Projection", 2112, std::string("PROJCS[\"broken\"", 15));
  writeBytes(dir_ / "wkt.las", bytes);
  const std::string message = errorOf([&] { readPointCloud(dir_ / "wkt.las"); });
  EXPECT_EQ(message.rfind((dir_ / "wkt.las").string() +
                              ": OGC WKT VLR at byte offset 227: cannot parse CRS WKT",
                          0),
            0u)
      << message;
  bytes = bare();
  insertVlr(bytes, "LASF_Projection", 34735, geoKeyDirectory({{1024, 1}, {3072, 12345}}));
  writeBytes(dir_ / "code.las", bytes);
  EXPECT_EQ(errorOf([&] { readPointCloud(dir_ / "code.las"); }),
            (dir_ / "code.las").string() + ": GeoKeys: EPSG:12345: unknown CRS code");
}

}  // namespace
}  // namespace lisar
