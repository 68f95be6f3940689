// `lisar info`: the JSON contract (point_count, crs.{name, epsg, horizontal_units,
// vertical_units}), histograms, bounds in native units and metres, and errors naming the file.
#include <nlohmann/json.hpp>

#include <cstring>
#include <fstream>

#include "lisar/lidar/io.hpp"
#include "test_support.hpp"

namespace lisar {
namespace {

using nlohmann::json;
using test::runLisar;

// 6 points of two pulses plus singles, in EPSG:2994 (international feet), classes 2 and 6.
std::filesystem::path writeSample(const test::TempDir& dir, bool withCrs = true) {
  PointCloud c;
  c.x = {1000, 1100, 1000, 1100, 1050, 1050};
  c.y = {2000, 2000, 2200, 2200, 2100, 2100};
  c.z = {10, 11, 12, 13, 50, 14};
  c.enableAllAttributes();
  c.returnNumber = {1, 1, 1, 1, 1, 2};
  c.numberOfReturns = {1, 1, 1, 1, 2, 2};
  c.classification = {2, 2, 2, 2, 6, 2};
  c.gpsTime = {10.5, 11, 12, 13, 20.25, 20.25};
  if (withCrs) c.crs = Crs::fromEpsg(2994);
  const auto path = dir / (withCrs ? "feet.las" : "nocrs.las");
  writeLas(path, c);
  return path;
}

json infoJson(const std::string& args) {
  const auto r = runLisar("info --json " + args);
  EXPECT_EQ(r.exitCode, 0) << r.err;
  return json::parse(r.out);
}

TEST(InfoE2e, JsonContractAndClosedFormSummary) {
  test::TempDir dir;
  const auto path = writeSample(dir);
  const json j = infoJson(path.string());
  EXPECT_EQ(j["point_count"], 6);
  EXPECT_EQ(j["format"], "LAS");
  EXPECT_EQ(j["version"], "1.4");
  EXPECT_EQ(j["point_format"], 6);
  EXPECT_EQ(j["crs"]["epsg"], 2994);
  EXPECT_NE(j["crs"]["name"].get<std::string>().find("Oregon GIC Lambert (ft)"),
            std::string::npos);
  EXPECT_EQ(j["crs"]["horizontal_units"], "foot");
  EXPECT_EQ(j["crs"]["vertical_units"], "foot");
  EXPECT_DOUBLE_EQ(j["crs"]["horizontal_to_metre"].get<double>(), 0.3048);
  EXPECT_EQ(j["crs"]["source"], "OGC WKT VLR");
  EXPECT_EQ(j["bounds"]["min"], json::array({1000.0, 2000.0, 10.0}));
  EXPECT_EQ(j["bounds"]["max"], json::array({1100.0, 2200.0, 50.0}));
  EXPECT_DOUBLE_EQ(j["bounds_metres"]["max"][0].get<double>(), 1100 * 0.3048);
  EXPECT_DOUBLE_EQ(j["bounds_metres"]["min"][2].get<double>(), 10 * 0.3048);
  EXPECT_EQ(j["return_numbers"], json({{"1", 5}, {"2", 1}}));
  EXPECT_EQ(j["number_of_returns"], json({{"1", 4}, {"2", 2}}));
  EXPECT_EQ(j["classes"], json({{"2", 5}, {"6", 1}}));
  EXPECT_EQ(j["gps_time"]["min"], 10.5);
  EXPECT_EQ(j["gps_time"]["max"], 20.25);
  const double area = 100 * 0.3048 * 200 * 0.3048;
  EXPECT_NEAR(j["area_m2"].get<double>(), area, 1e-9);
  EXPECT_NEAR(j["density_per_m2"].get<double>(), 6 / area, 1e-12);
  EXPECT_EQ(j["header_points_by_return"][0], 5);
  EXPECT_EQ(j["points_outside_header_bounds"], 0);
  EXPECT_EQ(j["bad_return_numbers"], 0);
}

TEST(InfoE2e, TextOutputShowsNativeAndMetreBounds) {
  test::TempDir dir;
  const auto r = runLisar("info " + writeSample(dir).string());
  ASSERT_EQ(r.exitCode, 0) << r.err;
  EXPECT_NE(r.out.find("points:          6\n"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("LAS 1.4, point format 6"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("bounds (native): x 1000.000 .. 1100.000"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("bounds (metres): x 304.800 .. 335.280"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("[EPSG:2994]"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("return numbers:   1: 5 2: 1"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("classes:          2: 5 6: 1"), std::string::npos) << r.out;
}

TEST(InfoE2e, NoCrsAndUserCrs) {
  test::TempDir dir;
  const auto path = writeSample(dir, false);
  json j = infoJson(path.string());
  EXPECT_EQ(j["crs"]["name"], "none");
  EXPECT_FALSE(j["crs"].contains("epsg"));
  EXPECT_EQ(j["crs"]["horizontal_units"], "unknown");
  EXPECT_EQ(j["crs"]["source"], "none");
  j = infoJson("--crs EPSG:32617 " + path.string());
  EXPECT_EQ(j["crs"]["epsg"], 32617);
  EXPECT_EQ(j["crs"]["horizontal_units"], "metre");
  EXPECT_EQ(j["crs"]["source"], "--crs");
  // The file's own CRS wins unless forced.
  const auto feet = writeSample(dir, true);
  EXPECT_EQ(infoJson("--crs EPSG:32617 " + feet.string())["crs"]["epsg"], 2994);
  EXPECT_EQ(infoJson("--crs EPSG:32617 --force-crs " + feet.string())["crs"]["epsg"], 32617);
}

TEST(InfoE2e, PcdAndPly) {
  test::TempDir dir;
  PointCloud c;
  c.x = {0, 10};
  c.y = {0, 5};
  c.z = {1, 2};
  writePointCloud(dir / "c.pcd", c);
  writePointCloud(dir / "c.ply", c);
  for (const char* name : {"c.pcd", "c.ply"}) {
    const json j = infoJson((dir / name).string());
    EXPECT_EQ(j["point_count"], 2);
    EXPECT_EQ(j["version"], nullptr);
    EXPECT_EQ(j["bounds"]["max"], json::array({10.0, 5.0, 2.0}));
    EXPECT_DOUBLE_EQ(j["density_per_m2"].get<double>(), 2.0 / 50.0);
  }
  EXPECT_EQ(infoJson((dir / "c.pcd").string())["format"], "PCD");
}

TEST(InfoE2e, ReadingErrorsExitNonZeroNamingTheFile) {
  test::TempDir dir;
  const auto good = writeSample(dir);
  std::ifstream in(good, std::ios::binary);
  std::string bytes((std::istreambuf_iterator<char>(in)), {});
  const auto truncated = dir / "truncated.las";
  std::ofstream(truncated, std::ios::binary).write(bytes.data(), 300);
  for (const auto& path : {truncated, dir / "missing.las"}) {
    for (const char* flags : {"", "--json "}) {
      const auto r = runLisar(std::string("info ") + flags + path.string());
      EXPECT_EQ(r.exitCode, 1);
      EXPECT_NE(r.err.find(path.string()), std::string::npos) << r.err;
      EXPECT_EQ(r.err.rfind("lisar: ", 0), 0u) << r.err;
      EXPECT_TRUE(r.out.empty()) << r.out;
    }
  }
  const auto laz = dir / "cloud.laz";
  std::filesystem::copy_file(good, laz);
  const auto r = runLisar("info " + laz.string());  // LAS content named .laz: read as LAS
  EXPECT_EQ(r.exitCode, 0) << r.err;
  EXPECT_NE(runLisar("info --no-such-flag " + good.string()).exitCode, 0);
  EXPECT_NE(runLisar("info --crs EPSG:12345 " + good.string()).exitCode, 0);
}

TEST(InfoE2e, FlagsPointsOutsideTheHeaderBoundsAndBadReturnNumbers) {
  test::TempDir dir;
  PointCloud c;
  c.x = {0, 10, 20};
  c.y = {0, 10, 20};
  c.z = {0, 1, 2};
  c.enableAllAttributes();
  c.returnNumber = {1, 3, 0};  // 3 of 2 and 0 are both impossible
  c.numberOfReturns = {1, 2, 1};
  const auto path = dir / "odd.las";
  writeLas(path, c);
  std::ifstream in(path, std::ios::binary);
  std::string bytes((std::istreambuf_iterator<char>(in)), {});
  const double maxX = 15;  // the header claims x <= 15: the point at x = 20 lies outside
  std::memcpy(bytes.data() + 179, &maxX, 8);
  std::ofstream(path, std::ios::binary | std::ios::trunc).write(bytes.data(), bytes.size());
  const json j = infoJson(path.string());
  EXPECT_EQ(j["points_outside_header_bounds"], 1);
  EXPECT_EQ(j["bad_return_numbers"], 2);
  EXPECT_EQ(j["header_bounds"]["max"][0], 15.0);
  EXPECT_EQ(j["bounds"]["max"][0], 20.0);
  const auto text = runLisar("info " + path.string());
  EXPECT_NE(text.out.find("warning:         1 points lie outside the header bounds"),
            std::string::npos)
      << text.out;
}

TEST(InfoE2e, RealAutzenTrim) {
  LISAR_REQUIRE_DATA(data);
  const json j = infoJson((data / "las" / "autzen_trim.las").string());
  EXPECT_EQ(j["point_count"], 110000);
  EXPECT_EQ(j["return_numbers"], json({{"1", 99257}, {"2", 9021}, {"3", 1623}, {"4", 99}}));
  EXPECT_EQ(j["crs"]["horizontal_units"], "foot");
  EXPECT_DOUBLE_EQ(j["crs"]["horizontal_to_metre"].get<double>(), 0.3048);
  EXPECT_FALSE(j["crs"].contains("epsg"));  // user-defined Lambert: no EPSG code
  const json m = infoJson((data / "las" / "mock_collection_0.las").string());
  EXPECT_EQ(m["crs"]["epsg"], 32617);
  EXPECT_EQ(m["point_count"], 289);
}

}  // namespace
}  // namespace lisar
