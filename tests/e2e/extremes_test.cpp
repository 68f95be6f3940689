// The numerical extremes of DESIGN.md run through `lisar run` end to end: each gives a finite,
// documented result or a clear one-line error naming the file and the problem.
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <nlohmann/json.hpp>

#include "lisar/core/crs.hpp"
#include "lisar/core/raster.hpp"
#include "lisar/lidar/io.hpp"
#include "test_support.hpp"

namespace lisar {
namespace {

using nlohmann::json;

// A flat 60 m x 60 m square at z = 100 (UTM 32N) with one 10 m box, 1 point per m^2.
PointCloud boxScene(double originE = 513000, double originN = 5403000) {
  PointCloud c;
  for (double x = 0.5; x < 60; x += 1.0)
    for (double y = 0.5; y < 60; y += 1.0) {
      const bool roof = x > 25 && x < 35 && y > 25 && y < 35;
      c.x.push_back(originE + x);
      c.y.push_back(originN + y);
      c.z.push_back(roof ? 110.0 : 100.0 + 0.01 * std::sin(7 * x + 3 * y));
    }
  c.enableAllAttributes();
  for (std::size_t i = 0; i < c.size(); ++i) {
    c.classification[i] = c.z[i] > 105 ? 6 : 2;
    c.gpsTime[i] = double(i);
  }
  c.crs = Crs::fromEpsg(32632);
  return c;
}

struct ChainRun {
  test::CommandResult result;
  std::filesystem::path out;
};

ChainRun runOn(const test::TempDir& dir, const PointCloud& cloud, const json& extra = json::object()) {
  writeLas(dir / "in.las", cloud);
  json scene = {{"input", "in.las"},
                {"output", "out"},
                {"sensor", {{"azimuth_spacing_m", 1.0}, {"range_spacing_m", 1.0}, {"speckle", false}}}};
  for (const auto& [k, v] : extra.items()) {
    if (v.is_object() && scene.contains(k))
      for (const auto& [k2, v2] : v.items()) scene[k][k2] = v2;
    else
      scene[k] = v;
  }
  std::ofstream(dir / "scene.json") << scene.dump();
  return {test::runLisar("run " + (dir / "scene.json").string()), dir / "out"};
}

void expectOneLineError(const test::CommandResult& r, const std::string& text) {
  EXPECT_NE(r.exitCode, 0);
  EXPECT_NE(r.err.find(text), std::string::npos) << r.err;
  EXPECT_EQ(r.err.find("internal error"), std::string::npos) << r.err;
}

double finiteMean(const std::vector<float>& v, std::size_t* count = nullptr) {
  double sum = 0;
  std::size_t n = 0;
  for (float x : v)
    if (std::isfinite(x)) sum += x, ++n;
  if (count) *count = n;
  return n ? sum / n : NAN;
}

TEST(Extremes, EmptyCloudIsAClearError) {
  test::TempDir dir;
  PointCloud empty;
  empty.crs = Crs::fromEpsg(32632);
  const ChainRun run = runOn(dir, empty);
  expectOneLineError(run.result, "no points");
}

TEST(Extremes, NearNadirAndGrazingIncidenceGiveFiniteImages) {
  for (double incidence : {0.5, 89.5}) {
    test::TempDir dir;
    const ChainRun run = runOn(dir, boxScene(), {{"sensor", {{"incidence_deg", incidence}}}});
    ASSERT_EQ(run.result.exitCode, 0) << incidence << ": " << run.result.err;
    const ExrImage image = readExr(run.out / "sar" / "image.exr");
    std::size_t n = 0;
    const double mean = finiteMean(image.channel("intensity"), &n);
    EXPECT_EQ(n, image.channel("intensity").size()) << "every pixel finite at " << incidence;
    EXPECT_GT(mean, 0.0) << incidence;
  }
}

TEST(Extremes, IncidenceOfZeroOrNinetyDegreesIsAClearError) {
  for (double incidence : {0.0, 90.0}) {
    test::TempDir dir;
    const ChainRun run = runOn(dir, boxScene(), {{"sensor", {{"incidence_deg", incidence}}}});
    expectOneLineError(run.result, "incidence_deg");
  }
}

TEST(Extremes, TheSameSceneAtTheOriginAndAtUtmCoordinatesGivesTheSameImage) {
  test::TempDir a, b;
  PointCloud local = boxScene(0, 0), utm = boxScene();
  local.crs = Crs();  // a local frame without CRS
  const ChainRun ra = runOn(a, local), rb = runOn(b, utm);
  ASSERT_EQ(ra.result.exitCode, 0) << ra.result.err;
  ASSERT_EQ(rb.result.exitCode, 0) << rb.result.err;
  const ExrImage ia = readExr(ra.out / "sar" / "image.exr"), ib = readExr(rb.out / "sar" / "image.exr");
  ASSERT_EQ(ia.cols, ib.cols);
  ASSERT_EQ(ia.rows, ib.rows);
  const auto& va = ia.channel("intensity");
  const auto& vb = ib.channel("intensity");
  double sumA = 0, sumB = 0, maxDiff = 0;
  for (std::size_t i = 0; i < va.size(); ++i) {
    sumA += va[i];
    sumB += vb[i];
    maxDiff = std::max(maxDiff, double(std::abs(va[i] - vb[i])));
  }
  EXPECT_NEAR(sumA, sumB, 1e-3 * sumA);
  EXPECT_LT(maxDiff, 0.05 * (sumA / va.size()) + 1e-6);
}

TEST(Extremes, IdenticalHeightsGiveZeroRoughnessNotNan) {
  test::TempDir dir;
  PointCloud flat = boxScene();
  for (auto& z : flat.z) z = 100.0;
  for (auto& c : flat.classification) c = 2;
  const ChainRun run = runOn(dir, flat);
  ASSERT_EQ(run.result.exitCode, 0) << run.result.err;
  const RasterF sigma = readRasterF(run.out / "roughness" / "sigma_h.tif");
  std::size_t n = 0;
  const double mean = finiteMean(sigma.values, &n);
  EXPECT_GT(n, 0u);
  EXPECT_NEAR(mean, 0.0, 1e-3);  // LAS stores mm: quantisation only
}

TEST(Extremes, OnePointIsAClearErrorOrAFiniteResult) {
  test::TempDir dir;
  PointCloud one;
  one.x = {513000.5};
  one.y = {5403000.5};
  one.z = {100.0};
  one.enableAllAttributes();
  one.classification[0] = 2;
  one.crs = Crs::fromEpsg(32632);
  const ChainRun run = runOn(dir, one);
  if (run.result.exitCode == 0) {
    const ExrImage image = readExr(run.out / "sar" / "image.exr");
    std::size_t n = 0;
    finiteMean(image.channel("intensity"), &n);
    EXPECT_EQ(n, image.channel("intensity").size());
  } else {
    EXPECT_NE(run.result.err.find("stage "), std::string::npos) << run.result.err;
    EXPECT_EQ(run.result.err.find("internal error"), std::string::npos) << run.result.err;
  }
}

TEST(Extremes, NanCoordinatesInAPlyCloudAreRejectedWithThePointIndex) {
  test::TempDir dir;
  std::ofstream(dir / "in.ply") << "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\n"
                                   "property float y\nproperty float z\nend_header\n"
                                   "0 0 0\n1 nan 0\n2 2 2\n";
  std::ofstream(dir / "scene.json") << json{{"input", "in.ply"}, {"output", "out"}}.dump();
  const auto r = test::runLisar("run " + (dir / "scene.json").string());
  expectOneLineError(r, "in.ply");
  EXPECT_NE(r.err.find("1"), std::string::npos) << r.err;
}

}  // namespace
}  // namespace lisar
