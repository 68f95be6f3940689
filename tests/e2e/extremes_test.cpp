// The numerical extremes of DESIGN.md run through `lisar run` end to end: each gives a finite,
// documented result or a clear one-line error naming the file and the problem.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <fstream>
#include <functional>
#include <nlohmann/json.hpp>

#include "lisar/core/crs.hpp"
#include "lisar/core/raster.hpp"
#include "lisar/core/json_options.hpp"
#include "lisar/lidar/io.hpp"
#include "lisar/mesh/ply_io.hpp"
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

// A cloud of ground points (class 2) on a 1 m grid, x in [0, nx), y in [0, ny), z = height(x, y).
PointCloud gridCloud(int nx, int ny, const std::function<double(double, double)>& height) {
  PointCloud c;
  for (int i = 0; i < nx; ++i)
    for (int j = 0; j < ny; ++j) {
      const double x = i + 0.5, y = j + 0.5;
      c.x.push_back(513000 + x);
      c.y.push_back(5403000 + y);
      c.z.push_back(height(x, y));
    }
  c.enableAllAttributes();
  for (std::size_t i = 0; i < c.size(); ++i) c.classification[i] = 2, c.gpsTime[i] = double(i);
  c.crs = Crs::fromEpsg(32632);
  return c;
}

// One diffuse material for every id the roughness stage can give: sigma0 = 0.1 cos(theta_l).
constexpr double kK = 0.1;
json lambertSensor(double spacing, int oversampling) {
  json materials = json::array();
  for (int i = 0; i < 8; ++i) materials.push_back({{"k", kK}, {"b", 1.0}, {"s", 0.0}, {"r", 0.1}});
  return {{"azimuth_spacing_m", spacing}, {"range_spacing_m", spacing}, {"speckle", false},
          {"double_bounce", false}, {"oversampling", oversampling}, {"incidence_deg", 35.0},
          {"heading_deg", 0.0}, {"materials", materials}};
}

// Sum over the mesh's faces of sigma0 * area for the sensor u of heading 0, right-looking, 35 deg
// (every face visible: the scenes below have no occlusion).
double meshPower(const TriangleMesh& mesh) {
  const double t = 35 * M_PI / 180;
  const double u[3] = {-std::sin(t), 0, std::cos(t)};
  double sum = 0;
  for (const auto& f : mesh.faces) {
    const auto &a = mesh.vertices[f[0]], &b = mesh.vertices[f[1]], &c = mesh.vertices[f[2]];
    const double p[3] = {b[0] - a[0], b[1] - a[1], b[2] - a[2]};
    const double q[3] = {c[0] - a[0], c[1] - a[1], c[2] - a[2]};
    const double n[3] = {p[1] * q[2] - p[2] * q[1], p[2] * q[0] - p[0] * q[2], p[0] * q[1] - p[1] * q[0]};
    const double twice = std::sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2]);
    if (twice == 0) continue;
    const double cosL = std::abs(n[0] * u[0] + n[1] * u[1] + n[2] * u[2]) / twice;
    sum += kK * cosL * 0.5 * twice;
  }
  return sum;
}

struct Image {
  ExrImage exr;
  json meta;
  double cellArea() const {
    return meta["grid"]["azimuth_spacing_m"].get<double>() * meta["grid"]["range_spacing_m"].get<double>();
  }
  double energy() const {
    double sum = 0;
    for (float v : exr.channel("intensity")) sum += v;
    return sum * cellArea();
  }
};
Image readImage(const std::filesystem::path& out) {
  return {readExr(out / "sar" / "image.exr"), readJsonFile((out / "sar" / "metadata.json").string())};
}

void expectAllFinite(const Image& image) {
  for (const char* layer : {"intensity", "single", "shadow", "layover", "count"}) {
    std::size_t n = 0;
    finiteMean(image.exr.channel(layer), &n);
    EXPECT_EQ(n, image.exr.channel(layer).size()) << layer << " has non-finite pixels";
  }
  for (float v : image.exr.channel("intensity")) ASSERT_GE(v, 0.0f);
}

TEST(Extremes, NeedleTrianglesKeepTheirEnergy) {
  // A flat strip 300 m long in range and 1 m wide in azimuth: the TIN is two needles (a flat
  // raster always gives two triangles) of aspect ~300, thinner than two pixels.
  test::TempDir dir;
  const ChainRun run = runOn(dir, gridCloud(300, 2, [](double, double) { return 100.0; }),
                             {{"sensor", lambertSensor(1.0, 2)}});
  ASSERT_EQ(run.result.exitCode, 0) << run.result.err;
  const TriangleMesh mesh = readPly(run.out / "mesh" / "city.ply");
  double worst = 0;  // longest edge^2 / (2 area): the length-to-height ratio of a triangle
  for (const auto& f : mesh.faces) {
    const auto &a = mesh.vertices[f[0]], &b = mesh.vertices[f[1]], &c = mesh.vertices[f[2]];
    const double area = 0.5 * std::abs((b[0] - a[0]) * (c[1] - a[1]) - (c[0] - a[0]) * (b[1] - a[1]));
    double longest = 0;
    for (auto [p, q] : {std::pair{&a, &b}, {&b, &c}, {&c, &a}})
      longest = std::max(longest, std::hypot((*p)[0] - (*q)[0], (*p)[1] - (*q)[1]));
    if (area > 0) worst = std::max(worst, longest * longest / (2 * area));
  }
  EXPECT_GT(worst, 100.0) << mesh.faces.size() << " faces";
  const Image image = readImage(run.out);
  expectAllFinite(image);
  const double expected = meshPower(mesh);  // 0.1 cos(35) x 299 m^2
  EXPECT_NEAR(image.energy(), expected, 0.005 * expected);
  EXPECT_LT(image.meta["statistics"]["energy_unsampled"].get<double>(), 1e-3 * expected);
}

TEST(Extremes, CollinearOrIdenticalPointsAreAClearError) {
  {  // one line of points: a DSM one cell wide
    test::TempDir dir;
    const ChainRun run = runOn(dir, gridCloud(60, 1, [](double, double) { return 100.0; }));
    expectOneLineError(run.result, "stage mesh: mesh: the raster is 60 x 1 samples; a mesh needs "
                                   "at least 2 x 2");
  }
  {  // 100 copies of one point
    test::TempDir dir;
    PointCloud same = gridCloud(1, 1, [](double, double) { return 100.0; });
    PointCloud many = same;
    for (int i = 1; i < 100; ++i) {
      many.x.push_back(same.x[0]);
      many.y.push_back(same.y[0]);
      many.z.push_back(same.z[0]);
    }
    many.enableAllAttributes();
    for (auto& c : many.classification) c = 2;
    const ChainRun run = runOn(dir, many);
    expectOneLineError(run.result, "stage ");
  }
}

TEST(Extremes, AFacetFacingTheSensorCollapsesIntoOneRangeLineWithoutFloat32Loss) {
  // A plane rising away from the sensor at the incidence angle (normal = u): every point has the
  // same slant range, so the whole 40 m x 20 m facet lands in one range column, and each of its
  // pixels sums 64 x ~4350 = 280k sensor-view samples (48 m of slope at 1.1 cm). A float32
  // running sum of 280k equal addends drifts by ~n 2^-25 = 8e-3; the renderer sums in double.
  test::TempDir dir;
  const double tanT = std::tan(35 * M_PI / 180);
  const ChainRun run = runOn(dir, gridCloud(40, 20, [&](double x, double) { return 100 + x * tanT; }),
                             {{"sensor", lambertSensor(1.0, 64)}});
  ASSERT_EQ(run.result.exitCode, 0) << run.result.err;
  const TriangleMesh mesh = readPly(run.out / "mesh" / "city.ply");
  const Image image = readImage(run.out);
  expectAllFinite(image);
  EXPECT_EQ(image.exr.cols, 1) << "a facet facing the sensor is one range line";
  // Measured +0.2% on llvmpipe (energy 90.64 against 90.46): more than the summation could lose,
  // and the same in every line; it looks like samples lying exactly on the two triangles' shared
  // edge (this facet maps the edge onto the sample lattice), counted differently by the CPU count
  // sweep and the GPU. Reported in docs/notes/issue-10.md; the bound here is 0.5%.
  const double expected = meshPower(mesh);  // sigma0 = k at theta_l = 0
  EXPECT_NEAR(image.energy(), expected, 5e-3 * expected);
  // Each full azimuth line holds k x (slope length) x 1 m: 0.1 x 39 m / cos(35), and every full
  // line holds the same (the same 280k addends in each).
  double xMin = INFINITY, xMax = -INFINITY;
  for (const auto& v : mesh.vertices) xMin = std::min(xMin, v[0]), xMax = std::max(xMax, v[0]);
  const double line = kK * (xMax - xMin) / std::cos(35 * M_PI / 180) / image.cellArea();
  const auto& intensity = image.exr.channel("intensity");
  std::vector<float> full;
  for (int r = 0; r < image.exr.rows; ++r)
    if (std::abs(intensity[r] - line) < 5e-3 * line) full.push_back(intensity[r]);
  ASSERT_GE(int(full.size()), image.exr.rows - 3) << "line value " << line << ", first " << intensity[1];
  const auto [lo, hi] = std::minmax_element(full.begin(), full.end());
  EXPECT_LT(*hi - *lo, 2e-4 * line) << *lo << " .. " << *hi;
}

TEST(Extremes, AFacetParallelToTheLineOfSightGivesAFiniteImage) {
  // Flat ground, then a slope falling away from the sensor at 90 - 35 = 55 deg (its normal is
  // perpendicular to u: grazing, sigma0 = k cos(90) = 0), then lower flat ground, which lies
  // exactly on the grazing ray: lit or shadowed, the energy lies between the two readings.
  test::TempDir dir;
  const double cotT = 1 / std::tan(35 * M_PI / 180);
  auto height = [&](double x, double) { return 100 - std::clamp(x - 20, 0.0, 20.0) * cotT; };
  const ChainRun run = runOn(dir, gridCloud(60, 20, height), {{"sensor", lambertSensor(1.0, 4)}});
  ASSERT_EQ(run.result.exitCode, 0) << run.result.err;
  const Image image = readImage(run.out);
  expectAllFinite(image);
  const double cosT = std::cos(35 * M_PI / 180);
  const double upper = kK * cosT * 19.5 * 19, lower = kK * cosT * 19.5 * 19;  // each flat part
  EXPECT_GT(image.energy(), 0.95 * upper);
  EXPECT_LT(image.energy(), 1.05 * (upper + lower) + 0.01 * upper);
}

TEST(Extremes, AOneByOnePixelImageHoldsTheWholeSceneEnergy) {
  test::TempDir dir;
  const ChainRun run = runOn(dir, gridCloud(60, 60, [](double, double) { return 100.0; }),
                             {{"sensor", lambertSensor(200.0, 64)}});
  ASSERT_EQ(run.result.exitCode, 0) << run.result.err;
  const Image image = readImage(run.out);
  ASSERT_EQ(image.exr.rows, 1);
  ASSERT_EQ(image.exr.cols, 1);
  expectAllFinite(image);
  const double expected = meshPower(readPly(run.out / "mesh" / "city.ply"));  // 0.1 cos35 59^2
  EXPECT_NEAR(image.energy(), expected, 0.005 * expected);
}

TEST(Extremes, AnImageWiderThanTheGpuTextureLimitIsTiled) {
  // 40,000 slant-range columns of 0.25 m: more than GL_MAX_TEXTURE_SIZE (16384 on llvmpipe,
  // 32768 on current NVIDIA); the sensor view is rendered in tiles, the SAR grid lives on the CPU.
  test::TempDir dir;
  const int length = int(std::ceil(10000 / std::sin(35 * M_PI / 180))) + 10;  // 10 km slant
  const ChainRun run = runOn(dir, gridCloud(length, 3, [](double, double) { return 100.0; }),
                             {{"sensor", lambertSensor(1.0, 2)}});
  ASSERT_EQ(run.result.exitCode, 0) << run.result.err;
  // The first run used 1 m pixels; now 0.25 m in range (only simulate and products run again).
  json scene = readJsonFile((dir / "scene.json").string());
  scene["sensor"]["range_spacing_m"] = 0.25;
  std::ofstream(dir / "scene.json") << scene.dump();
  const auto r = test::runLisar("run " + (dir / "scene.json").string());
  ASSERT_EQ(r.exitCode, 0) << r.err;
  const Image image = readImage(run.out);
  EXPECT_GT(image.exr.cols, 40000);
  EXPECT_GT(image.meta["statistics"]["tiles"].get<int>(), 1);
  expectAllFinite(image);
  const double expected = meshPower(readPly(run.out / "mesh" / "city.ply"));
  EXPECT_NEAR(image.energy(), expected, 0.005 * expected);
  // Flat ground reads sigma0 / sin(theta) = k cot(theta) in slant range, far from the ends.
  const auto& intensity = image.exr.channel("intensity");
  double sum = 0;
  for (int c = 1000; c < 39000; ++c) sum += intensity[c];
  const double flat = kK / std::tan(35 * M_PI / 180);
  EXPECT_NEAR(sum / 38000, flat, 0.01 * flat);
}

TEST(Extremes, AGridBeyondTheRenderersCellLimitIsAClearError) {
  test::TempDir dir;
  const ChainRun run = runOn(dir, boxScene(), {{"sensor", {{"azimuth_spacing_m", 0.001},
                                                           {"range_spacing_m", 0.001}}}});
  expectOneLineError(run.result, "stage simulate: simulate: a grid of ");
  EXPECT_NE(run.result.err.find("is larger than the limit"), std::string::npos) << run.result.err;
}

TEST(Extremes, PointsOutsideTheHeaderBoundsAndBadReturnNumbersStillRun) {
  // The documented result: the reader keeps every point (lisar info flags them); the chain runs on
  // the points as they are, over their real extent.
  test::TempDir clean, odd;
  const ChainRun a = runOn(clean, boxScene());
  ASSERT_EQ(a.result.exitCode, 0) << a.result.err;
  PointCloud cloud = boxScene();
  cloud.returnNumber[10] = 0;  // impossible
  cloud.returnNumber[20] = 3;  // 3 of 1
  writeLas(odd / "in.las", cloud);
  std::ifstream in(odd / "in.las", std::ios::binary);
  std::string bytes((std::istreambuf_iterator<char>(in)), {});
  const double maxX = 513030;  // the header claims x <= 513030; the cloud reaches 513059.5
  std::memcpy(bytes.data() + 179, &maxX, 8);
  in.close();
  std::ofstream(odd / "in.las", std::ios::binary | std::ios::trunc).write(bytes.data(), bytes.size());
  const auto info = test::runLisar("info --json " + (odd / "in.las").string());
  ASSERT_EQ(info.exitCode, 0) << info.err;
  const json j = json::parse(info.out);
  ASSERT_GT(j["points_outside_header_bounds"].get<int>(), 0);
  ASSERT_EQ(j["bad_return_numbers"], 2);
  json scene = {{"input", "in.las"}, {"output", "out"},
                {"sensor", {{"azimuth_spacing_m", 1.0}, {"range_spacing_m", 1.0}, {"speckle", false}}}};
  std::ofstream(odd / "scene.json") << scene.dump();
  const auto r = test::runLisar("run " + (odd / "scene.json").string());
  ASSERT_EQ(r.exitCode, 0) << r.err;
  const Image ia = readImage(a.out), ib = readImage(odd / "out");
  expectAllFinite(ib);
  EXPECT_EQ(ia.exr.rows, ib.exr.rows);  // the real extent, not the header's
  EXPECT_EQ(ia.exr.cols, ib.exr.cols);
  EXPECT_NEAR(ib.energy(), ia.energy(), 0.02 * ia.energy());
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
  std::ofstream(dir / "in.ply") << "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\n"
                                   "property float y\nproperty float z\nend_header\n"
                                   "0 0 0\n1 1 0\n2 2 inf\n";
  const auto inf = test::runLisar("run " + (dir / "scene.json").string());
  expectOneLineError(inf, "in.ply");
  EXPECT_NE(inf.err.find("2"), std::string::npos) << inf.err;
}

}  // namespace
}  // namespace lisar
