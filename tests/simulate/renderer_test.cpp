// The SAR renderer against closed form (DESIGN.md "SAR geometry" and "Radiometry"): flat-plane
// brightness, energy conservation, box-building layover / shadow / dihedral positions, origin
// independence, extreme incidences, degenerate and sensor-facing facets, 1 x 1 and tiled images.
#include "lisar/simulate/renderer.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <numeric>

#include "lisar/core/error.hpp"
#include "lisar/simulate/psf.hpp"
#include "render_scenes.hpp"
#include "test_support.hpp"

namespace lisar {
namespace {

// Mean over the pixels whose whole footprint lies on the plane (away from its edges).
double interiorMean(const SarImage& image, int margin = 2) {
  double sum = 0;
  long n = 0;
  for (int r = margin; r < image.grid.rows - margin; ++r)
    for (int c = margin; c < image.grid.cols - margin; ++c) {
      sum += image.intensity[std::size_t(r) * image.grid.cols + c];
      ++n;
    }
  return n ? sum / n : NAN;
}

TEST(Renderer, ReportsTheGlRendererString) {
  EXPECT_NE(renderer().description().find("OpenGL"), std::string::npos) << renderer().description();
}

TEST(Renderer, AMissingEglDeviceIsAClearError) {
  GlRendererOptions options;
  options.device = 999;
  try {
    makeGlSarRenderer(options);
    FAIL() << "expected an error";
  } catch (const Error& e) {
    EXPECT_EQ(std::string(e.what()).rfind("EGL: device 999 does not exist (", 0), 0u) << e.what();
  }
  EXPECT_FALSE(listEglDevices().empty());
}

TEST(Renderer, FlatPlaneReadsSigma0OverSinTheta) {
  TriangleMesh mesh;
  addRectangle(mesh, 0, 0, 200, 150, 0);
  for (double incidence : {20.0, 35.0, 60.0}) {
    SensorConfig sensor = quietSensor(incidence);
    const SarImage image = renderer().render(mesh, sensor);
    const double expected = 0.2 / std::sin(incidence * kDeg);
    EXPECT_NEAR(interiorMean(image), expected, 0.01 * expected) << incidence;
    // The grid spans the plane: 150 azimuth lines, 200 sin(theta) m of slant range.
    EXPECT_EQ(image.grid.rows, 151);
    EXPECT_EQ(image.grid.cols, int(std::floor(200 * std::sin(incidence * kDeg))) + 1);
    // Ground range reads sigma0.
    sensor.range = RangeAxis::Ground;
    EXPECT_NEAR(interiorMean(renderer().render(mesh, sensor)), 0.2, 0.002) << incidence;
  }
}

TEST(Renderer, EnergyIsConservedAtAnyPixelSize) {
  // A flat plane and a slope facing the sensor (heading 0, right look: the sensor is west),
  // rising 20 degrees towards the east, away from the plane so nothing is hidden.
  TriangleMesh mesh;
  addRectangle(mesh, 0, 0, 120, 100, 0);
  const double slope = 20 * kDeg, run = 40;
  addQuad(mesh, {200, 0, 0}, {200 + run, 0, run * std::tan(slope)},
          {200 + run, 100, run * std::tan(slope)}, {200, 100, 0}, 0);
  const double slopeArea = 100 * run / std::cos(slope);
  for (double spacing : {1.0, 4.0, 0.25}) {
    SensorConfig sensor = quietSensor(35, spacing);
    sensor.materials = {SarMaterial{0.3, 1.0, 0.0, 1.0, 0.0}};  // sigma0 = 0.3 cos(theta_l)
    RenderStats stats;
    const SarImage image = renderer().render(mesh, sensor, &stats);
    const double expected =
        0.3 * std::cos(35 * kDeg) * 120 * 100 + 0.3 * std::cos(15 * kDeg) * slopeArea;
    EXPECT_NEAR(energy(image, image.single), expected, 0.005 * expected) << spacing;
    EXPECT_LT(stats.energyOutsideGrid, 1e-6 * expected);
  }
}

// The box scene of the layover / shadow / dihedral tests: heading 0, right look (sensor west),
// ground [0, 300] x [0, 100], box [100, 140] x [20, 80] of height h.
struct BoxScene {
  double h = 20, theta = 35 * kDeg;
  TriangleMesh mesh;
  SensorConfig sensor;
  BoxScene() {
    addRectangle(mesh, 0, 0, 300, 100, 0, 0);
    addBox(mesh, 100, 20, 140, 80, h, 1);
    sensor = quietSensor(35);
    sensor.doubleBounce = true;
    sensor.materials = {SarMaterial{0.1, 1, 0.5, 0.2, 0}, SarMaterial{0.1, 1, 1.0, 0.2, 0}};
  }
  // Column (fractional, pixel centres at integers) of a slant range -u.P.
  double column(const SarImage& image, double range) const {
    return (range - image.grid.range0M) / image.grid.rangeSpacingM;
  }
};

TEST(Renderer, BoxBuildingLayoverShadowAndDihedral) {
  BoxScene scene;
  scene.sensor.oversampling = 4;
  const SarImage image = renderer().render(scene.mesh, scene.sensor);
  const double st = std::sin(scene.theta), ct = std::cos(scene.theta);
  const int cols = image.grid.cols;
  const double footRange = 100 * st;  // -u.P of the west wall's foot
  int checked = 0;
  for (int r = 0; r < image.grid.rows; ++r) {
    const double azimuth = image.grid.azimuth0M + r * image.grid.azimuthSpacingM;
    if (azimuth < 25 || azimuth > 75) continue;  // lines across the box, away from its ends
    ++checked;
    const float* lay = &image.layover[std::size_t(r) * cols];
    const float* sh = &image.shadow[std::size_t(r) * cols];
    const float* dbl = &image.doubles[std::size_t(r) * cols];
    const double layoverLength = std::accumulate(lay, lay + cols, 0.0);
    const double shadowLength = std::accumulate(sh, sh + cols, 0.0);
    EXPECT_NEAR(layoverLength, scene.h * ct, 0.5) << "row " << r;
    EXPECT_NEAR(shadowLength, scene.h / ct, 0.5) << "row " << r;
    // Shadow starts at the roof's far edge and ends where the ground reappears.
    double shadowStart = 0;
    for (int c = 0; c < cols; ++c) shadowStart += sh[c] > 0 ? c * sh[c] : 0;
    shadowStart = shadowStart / shadowLength - shadowLength / 2;  // centroid - half length
    EXPECT_NEAR(shadowStart, scene.column(image, 140 * st - scene.h * ct), 0.5) << "row " << r;
    // Double bounce: one column, at the wall foot's slant range.
    double sum = 0, moment = 0;
    for (int c = 0; c < cols; ++c) sum += dbl[c], moment += c * double(dbl[c]);
    ASSERT_GT(sum, 0) << "row " << r;
    EXPECT_NEAR(moment / sum, scene.column(image, footRange), 0.5) << "row " << r;
    const int footCol = int(std::lround(scene.column(image, footRange)));
    EXPECT_NEAR(dbl[footCol], sum, 0.01 * sum) << "row " << r;
  }
  EXPECT_EQ(checked, 50);
  // Double-bounce energy (issue 15): both reciprocal orders (2x), each ground reflectivity 0.5
  // x wall specular 1.0 at N.H = 1 x the wall's projected area h L sin(theta) (the law's
  // sqrt(cos_i cos_o) = sin(theta) at a vertical wall; before issue 15: one order, h L).
  const double dihedral = 2 * 0.5 * 1.0 * scene.h * 60 * st;
  EXPECT_NEAR(energy(image, image.doubles), dihedral, 0.02 * dihedral);
  // Single bounce holds no double-bounce power: switching double bounce off leaves it alone.
  SensorConfig noDouble = scene.sensor;
  noDouble.doubleBounce = false;
  const SarImage single = renderer().render(scene.mesh, noDouble);
  EXPECT_NEAR(energy(single, single.single), energy(image, image.single), 1e-6);
  EXPECT_EQ(energy(single, single.doubles), 0.0);
  // The shadow knob skips only the shadow pass: the other layers keep their bits.
  SensorConfig noShadow = scene.sensor;
  noShadow.shadow = false;
  const SarImage unshadowed = renderer().render(scene.mesh, noShadow);
  EXPECT_EQ(std::memcmp(unshadowed.intensity.data(), image.intensity.data(),
                        image.intensity.size() * sizeof(float)),
            0);
  EXPECT_EQ(std::memcmp(unshadowed.layover.data(), image.layover.data(),
                        image.layover.size() * sizeof(float)),
            0);
  EXPECT_EQ(energy(unshadowed, unshadowed.shadow), 0.0);
  EXPECT_GT(energy(image, image.shadow), 0.0);
  // Height: the roof's layer reads h, the open ground 0.
  const int mid = image.grid.rows / 2;
  const int roofCol = int(std::lround(scene.column(image, 135 * st - scene.h * ct)));
  EXPECT_NEAR(image.height[std::size_t(mid) * cols + roofCol], scene.h, 0.05);
  EXPECT_NEAR(image.height[std::size_t(mid) * cols + 5], 0.0, 0.05);
  EXPECT_NEAR(image.incidence[std::size_t(mid) * cols + 5], 35.0, 1e-3);
}

TEST(Renderer, LeftLookingMirrorsTheBoxGeometry) {
  // Sensor east: the east wall (x = 140) lies over, the shadow falls west, the dihedral returns
  // at the east wall foot's range -u.P = -140 sin(theta).
  BoxScene scene;
  scene.sensor.look = LookSide::Left;
  const SarImage image = renderer().render(scene.mesh, scene.sensor);
  const double st = std::sin(scene.theta), ct = std::cos(scene.theta);
  const int cols = image.grid.cols, r = image.grid.rows / 2;
  const float* lay = &image.layover[std::size_t(r) * cols];
  const float* sh = &image.shadow[std::size_t(r) * cols];
  const float* dbl = &image.doubles[std::size_t(r) * cols];
  EXPECT_NEAR(std::accumulate(lay, lay + cols, 0.0), scene.h * ct, 0.5);
  EXPECT_NEAR(std::accumulate(sh, sh + cols, 0.0), scene.h / ct, 0.5);
  double sum = 0, moment = 0;
  for (int c = 0; c < cols; ++c) sum += dbl[c], moment += c * double(dbl[c]);
  ASSERT_GT(sum, 0);
  EXPECT_NEAR(moment / sum, scene.column(image, -140 * st), 0.5);
}

TEST(Renderer, SameImageAtTheOriginAndAtUtmCoordinates) {
  BoxScene scene;
  TriangleMesh utm = scene.mesh;
  const Vec3 shift{513000.37, 5403000.81, 312.5};
  for (auto& v : utm.vertices)
    for (int k = 0; k < 3; ++k) v[k] += shift[k];
  SensorConfig sensor = scene.sensor;
  sensor.headingDeg = 17;  // oblique: no sample sits on a cell edge by construction
  const SarImage a = renderer().render(scene.mesh, sensor);
  const SarImage b = renderer().render(utm, sensor);
  ASSERT_EQ(a.grid.rows, b.grid.rows);
  ASSERT_EQ(a.grid.cols, b.grid.cols);
  const SarGeometry g(sensor);
  EXPECT_NEAR(b.grid.azimuth0M - a.grid.azimuth0M, g.azimuth(shift), 1e-6);
  EXPECT_NEAR(b.grid.range0M - a.grid.range0M, g.slantRange(shift), 1e-6);
  double maxValue = 0, maxDiff = 0;
  for (std::size_t i = 0; i < a.intensity.size(); ++i) {
    maxValue = std::max(maxValue, double(a.intensity[i]));
    maxDiff = std::max(maxDiff, std::abs(double(a.intensity[i]) - b.intensity[i]));
    if (std::isfinite(a.height[i])) {
      EXPECT_NEAR(a.height[i] + shift[2], b.height[i], 1e-3);
    }
  }
  EXPECT_LE(maxDiff, 1e-5 * maxValue);
  EXPECT_NEAR(energy(a, a.intensity), energy(b, b.intensity), 1e-6 * energy(a, a.intensity));
}

TEST(Renderer, ExtremeIncidencesGiveFiniteCorrectImages) {
  TriangleMesh mesh;
  addRectangle(mesh, 0, 0, 400, 60, 0);
  for (double incidence : {0.5, 89.5}) {
    SensorConfig sensor = quietSensor(incidence, incidence < 1 ? 0.5 : 1.0);
    const SarImage image = renderer().render(mesh, sensor);
    for (float v : image.intensity) ASSERT_TRUE(std::isfinite(v));
    const double expected = 0.2 / std::sin(incidence * kDeg);
    const double area = 400 * 60;
    EXPECT_NEAR(energy(image, image.intensity), 0.2 * area, 0.005 * 0.2 * area) << incidence;
    if (image.grid.cols > 4) {
      EXPECT_NEAR(interiorMean(image), expected, 0.01 * expected) << incidence;
    } else {
      // At 0.5 degrees 400 m of ground span 3.5 m of slant range: check the full columns.
      const int c = 2;
      double sum = 0;
      for (int r = 2; r < image.grid.rows - 2; ++r) sum += image.intensity[r * image.grid.cols + c];
      EXPECT_NEAR(sum / (image.grid.rows - 4), expected, 0.01 * expected) << incidence;
    }
  }
}

TEST(Renderer, DegenerateTrianglesAreSkippedAndCounted) {
  TriangleMesh mesh;
  addRectangle(mesh, 0, 0, 100, 100, 0);
  const SensorConfig sensor = quietSensor(35);
  RenderStats clean;
  const SarImage reference = renderer().render(mesh, sensor, &clean);
  EXPECT_EQ(clean.degenerate, 0u);
  mesh.vertices.push_back({50, 50, 10});
  mesh.vertices.push_back({60, 60, 20});
  mesh.vertices.push_back({70, 70, 30});  // collinear
  const std::uint32_t n = static_cast<std::uint32_t>(mesh.vertices.size());
  mesh.faces.push_back({n - 3, n - 2, n - 1});
  mesh.faces.push_back({n - 3, n - 3, n - 2});  // repeated vertex
  mesh.material.insert(mesh.material.end(), {0, 0});
  RenderStats stats;
  const SarImage image = renderer().render(mesh, sensor, &stats);
  EXPECT_EQ(stats.degenerate, 2u);
  EXPECT_EQ(stats.triangles, 4u);
  EXPECT_NEAR(energy(image, image.intensity), energy(reference, reference.intensity),
              1e-6 * energy(reference, reference.intensity));
}

TEST(Renderer, FacetFacingTheSensorKeepsItsEnergyInOneRangeLine) {
  // A 30 m x 30 m square with normal exactly u: every point has the same range.
  const SensorConfig sensor = [] {
    SensorConfig s = quietSensor(35);
    s.headingDeg = 0;
    s.materials = {SarMaterial{0.25, 1.0, 0.0, 1.0, 0.0}};
    return s;
  }();
  const SarGeometry g(sensor);
  const Vec3 side = g.f, up = g.e;  // both perpendicular to u
  TriangleMesh mesh;
  auto corner = [&](double a, double b) {
    return Vec3{a * side[0] + b * up[0] + 10, a * side[1] + b * up[1] + 20,
                a * side[2] + b * up[2]};
  };
  addQuad(mesh, corner(0, 0), corner(0, 30), corner(30, 30), corner(30, 0), 0);
  RenderStats stats;
  const SarImage image = renderer().render(mesh, sensor, &stats);
  EXPECT_NEAR(energy(image, image.intensity), 0.25 * 900, 0.005 * 0.25 * 900);
  int columnsWithPower = 0;
  for (int c = 0; c < image.grid.cols; ++c) {
    double sum = 0;
    for (int r = 0; r < image.grid.rows; ++r) sum += image.intensity[r * image.grid.cols + c];
    columnsWithPower += sum > 0;
  }
  EXPECT_EQ(columnsWithPower, 1);
  EXPECT_NEAR(image.incidence[image.grid.cols * (image.grid.rows / 2)], 0.0, 0.1);
}

TEST(Renderer, OneByOneImage) {
  TriangleMesh mesh;
  addRectangle(mesh, 0, 0, 100, 100, 0);
  SensorConfig sensor = quietSensor(35, 10.0);
  sensor.oversampling = 16;
  sensor.rows = 1;
  sensor.cols = 1;
  sensor.azimuth0M = 50;
  sensor.range0M = 50 * std::sin(35 * kDeg);
  RenderStats stats;
  const SarImage image = renderer().render(mesh, sensor, &stats);
  ASSERT_EQ(image.intensity.size(), 1u);
  const double expected = 0.2 / std::sin(35 * kDeg);
  EXPECT_NEAR(image.intensity[0], expected, 0.01 * expected);
  // The rest of the plane's 10 m azimuth strip fell beyond the grid's range ends, and is counted.
  EXPECT_NEAR(stats.energyOutsideGrid + image.intensity[0] * 100.0, 0.2 * 10 * 100, 0.005 * 200);
}

TEST(Renderer, ImageWiderThanTheTextureLimitIsTiled) {
  // 20000 range columns: more than GL_MAX_TEXTURE_SIZE (16384 on llvmpipe); the sensor view is
  // rendered in tiles and the SAR grid lives on the CPU.
  TriangleMesh mesh;
  const double length = 20000 / std::sin(35 * kDeg);
  addRectangle(mesh, 0, 0, length, 3, 0);
  const SensorConfig sensor = quietSensor(35);
  RenderStats stats;
  const SarImage image = renderer().render(mesh, sensor, &stats);
  EXPECT_GT(image.grid.cols, 16384);
  EXPECT_GT(stats.tiles, 1);
  EXPECT_NEAR(energy(image, image.intensity), 0.2 * length * 3, 0.005 * 0.2 * length * 3);
  const double expected = 0.2 / std::sin(35 * kDeg);
  double sum = 0;
  for (int c = 100; c < 19900; ++c) sum += image.intensity[std::size_t(image.grid.cols) + c];
  EXPECT_NEAR(sum / 19800, expected, 0.01 * expected);
}

TEST(Renderer, SmallTilesGiveTheSameImage) {
  BoxScene scene;
  GlRendererOptions options;
  options.maxTileSize = 37;
  auto tiled = makeGlSarRenderer(options);
  RenderStats stats;
  const SarImage a = renderer().render(scene.mesh, scene.sensor);
  const SarImage b = tiled->render(scene.mesh, scene.sensor, &stats);
  EXPECT_GT(stats.tiles, 20);
  ASSERT_EQ(a.intensity.size(), b.intensity.size());
  EXPECT_NEAR(energy(a, a.intensity), energy(b, b.intensity), 1e-3 * energy(a, a.intensity));
  double diff = 0;
  for (std::size_t i = 0; i < a.intensity.size(); ++i)
    diff += std::abs(a.intensity[i] - b.intensity[i]);
  EXPECT_LE(diff, 1e-4 * energy(a, a.intensity));  // sum |a - b| x cell area (1 m^2)
}

// City tiles (issue 9): the sensor-view samples sit on a lattice anchored on the radar frame,
// not on each mesh's bounds, so two crops of one scene rendered onto grids on the same lattice
// (offset by whole pixels) give the whole run's pixels where they share triangles.
TEST(Renderer, CropsOnASharedLatticeMatchTheWholeRun) {
  // Heading 0: azimuth = y, so an azimuth line sees only the triangles of its y strip. Ground in
  // 10 m strips, a box in each crop alone and one in both.
  auto scene = [](double yLo, double yHi, double xLo) {
    TriangleMesh mesh;
    for (double y = 0; y < 100; y += 10)
      if (y >= yLo && y + 10 <= yHi) {
        if (xLo == 0) addRectangle(mesh, 0, y, 17, y + 10, 0, 0);
        addRectangle(mesh, 17, y, 300, y + 10, 0, 0);
      }
    const double boxes[3][3] = {{15, 35, 18}, {42, 58, 25.3}, {65, 85, 31}};
    for (const auto& b : boxes)
      if (b[0] >= yLo && b[1] <= yHi) addBox(mesh, 100.3, b[0], 131.7, b[1], b[2], 1);
    return mesh;
  };
  auto grid = [&](SensorConfig s, double azimuth0, int rows, double range0, int cols) {
    s.azimuth0M = azimuth0, s.rows = rows, s.range0M = range0, s.cols = cols;
    return s;
  };
  auto pixel = [](const SarImage& image, double azimuth, double range,
                  const std::vector<float>& layer) {
    const double r = (azimuth - image.grid.azimuth0M) / image.grid.azimuthSpacingM;
    const double c = (range - image.grid.range0M) / image.grid.rangeSpacingM;
    return layer[std::size_t(std::lround(r)) * image.grid.cols + std::size_t(std::lround(c))];
  };
  for (int sharedOrigin = 0; sharedOrigin < 2; ++sharedOrigin) {
    SensorConfig sensor = quietSensor(35);
    sensor.doubleBounce = true;
    sensor.oversampling = 2;
    sensor.materials = {SarMaterial{0.1, 1, 0.5, 0.2, 0}, SarMaterial{0.15, 1, 1.0, 0.2, 0.3}};
    if (sharedOrigin) sensor.originM = std::array<double, 3>{150, 50, 10};
    const double range0 = -40.5;  // whole pixels: the lattice of every grid below
    const SarImage whole = renderer().render(scene(0, 100, 0), grid(sensor, 0.5, 100, range0, 240));
    const SarImage a = renderer().render(scene(0, 60, 0), grid(sensor, -2.5, 66, range0 - 7, 230));
    const SarImage b =
        renderer().render(scene(40, 100, 17), grid(sensor, 38.5, 63, range0 + 5, 250));
    // Tolerance: sample counts exact; powers and masks to float rounding (the vertices are
    // relative to each mesh's origin unless origin_m is shared, and each tile has its own clip
    // matrix, so interpolated depths differ in the last bits). Without the anchored lattice
    // (rows from each mesh's lowest elevation) counts differ by up to 4 and sum |diff| is
    // 1.5e-3 of the power.
    double maxPower = 0, power = 0, l1 = 0;
    for (double azimuth = 40.5; azimuth < 60; ++azimuth)
      for (int c = 0; c < 200; ++c) {
        const double range = range0 + c + 60;  // beyond the ground that only a and whole have
        maxPower = std::max(maxPower, double(pixel(whole, azimuth, range, whole.intensity)));
      }
    for (double azimuth = 40.5; azimuth < 60; ++azimuth)
      for (int c = 0; c < 200; ++c) {
        const double range = range0 + c + 60;
        for (const SarImage* crop : {&a, &b}) {
          auto both = [&](const std::vector<float> SarImage::*layer) {
            return std::pair{pixel(whole, azimuth, range, whole.*layer),
                             pixel(*crop, azimuth, range, crop->*layer)};
          };
          const auto [w, t] = both(&SarImage::intensity);
          power += w, l1 += std::abs(w - t);
          ASSERT_NEAR(w, t, 1e-4 * maxPower) << azimuth << " " << range;
          ASSERT_NEAR(both(&SarImage::doubles).first, both(&SarImage::doubles).second,
                      1e-4 * maxPower);
          ASSERT_NEAR(both(&SarImage::shadow).first, both(&SarImage::shadow).second, 1e-4);
          ASSERT_NEAR(both(&SarImage::layover).first, both(&SarImage::layover).second, 1e-4);
          ASSERT_EQ(both(&SarImage::count).first, both(&SarImage::count).second)
              << azimuth << " " << range;
        }
      }
    EXPECT_GT(power, 0);
    EXPECT_LE(l1, 1e-5 * power) << sharedOrigin;
  }
}

// The count and scatter run on several threads (per-thread ranges of grid rows, each in the
// serial order): every layer must be the same bits for 1, 2 and 3 threads.
TEST(Renderer, ThreadCountDoesNotChangeABit) {
  BoxScene scene;
  addBox(scene.mesh, 170, 10, 190, 45, 33, 1);
  addBox(scene.mesh, 160.5, 50, 230, 95, 12.5, 0);
  scene.sensor.headingDeg = 11;
  scene.sensor.oversampling = 3;
  scene.sensor.materials[0].dominant = 0.4;
  std::vector<SarImage> images;
  std::vector<RenderStats> stats;
  for (int threads : {1, 2, 3}) {
    GlRendererOptions options;
    options.threads = threads;
    options.maxTileSize = 200;  // several tiles, so tile order matters too
    RenderStats s;
    images.push_back(makeGlSarRenderer(options)->render(scene.mesh, scene.sensor, &s));
    stats.push_back(s);
  }
  ASSERT_GT(stats[0].tiles, 2);
  for (std::size_t i = 1; i < images.size(); ++i) {
    for (auto layer : {&SarImage::intensity, &SarImage::single, &SarImage::doubles,
                       &SarImage::dominant, &SarImage::shadow, &SarImage::layover,
                       &SarImage::incidence, &SarImage::height, &SarImage::count}) {
      const auto &a = images[0].*layer, &b = images[i].*layer;
      ASSERT_EQ(a.size(), b.size());
      EXPECT_EQ(std::memcmp(a.data(), b.data(), a.size() * sizeof(float)), 0) << i;
    }
    EXPECT_EQ(stats[0].energyOutsideGrid, stats[i].energyOutsideGrid);
    EXPECT_EQ(stats[0].energyUnsampled, stats[i].energyUnsampled);
  }
  EXPECT_GT(energy(images[0], images[0].doubles), 0);
}

// The shadow and double-bounce passes draw only the faces that can change them; drawing every
// face must give the same bits (a small dense town on flat ground, so both culls drop faces).
TEST(Renderer, CulledPassesGiveTheSameImage) {
  BoxScene scene;
  for (int i = 0; i < 6; ++i)
    for (int j = 0; j < 4; ++j)
      addBox(scene.mesh, 150 + 22 * i + 3 * j, 5 + 24 * j, 165 + 22 * i + 3 * j, 22 + 24 * j,
             8 + 5 * ((i * 7 + j * 3) % 5), (i + j) % 2);
  scene.sensor.headingDeg = 7;
  scene.sensor.shadowMethod = "peel";  // the shadow pass's cull
  RenderStats culledStats, fullStats;
  GlRendererOptions options;
  options.cull = false;
  const SarImage culled = renderer().render(scene.mesh, scene.sensor, &culledStats);
  const SarImage full = makeGlSarRenderer(options)->render(scene.mesh, scene.sensor, &fullStats);
  EXPECT_LT(culledStats.shadowTriangles, fullStats.shadowTriangles);
  EXPECT_LT(culledStats.mirrorTriangles, fullStats.mirrorTriangles);
  for (auto layer :
       {&SarImage::intensity, &SarImage::doubles, &SarImage::shadow, &SarImage::count}) {
    const auto &a = culled.*layer, &b = full.*layer;
    ASSERT_EQ(a.size(), b.size());
    EXPECT_EQ(std::memcmp(a.data(), b.data(), a.size() * sizeof(float)), 0);
  }
  EXPECT_GT(energy(full, full.doubles), 0);
  EXPECT_GT(energy(full, full.shadow), 0);
}

TEST(Renderer, MeshErrorsNameTheFace) {
  TriangleMesh mesh;
  addRectangle(mesh, 0, 0, 10, 10, 0);
  mesh.material[1] = 3;
  try {
    renderer().render(mesh, quietSensor(35));
    FAIL();
  } catch (const Error& e) {
    EXPECT_STREQ(e.what(), "mesh: face 1: material 3 is not in the sensor's materials (1 given)");
  }
  mesh.material[1] = 0;
  mesh.vertices[2][0] = NAN;
  try {
    renderer().render(mesh, quietSensor(35));
    FAIL();
  } catch (const Error& e) {
    EXPECT_STREQ(e.what(), "mesh: vertex 2: coordinate is not finite");
  }
}

TEST(Renderer, EmptyMeshGivesAnEmptyOneByOneImage) {
  const SarImage image = renderer().render(TriangleMesh{}, quietSensor(35));
  ASSERT_EQ(image.intensity.size(), 1u);
  EXPECT_EQ(image.intensity[0], 0.f);
}

// Local mirror plane (TriangleMesh::groundZ): a box of height h on ground rising 5 % along
// azimuth (z = z0 + 0.05 y), its foot and roof following the slope, every vertex's ground
// given. The single plane (lowest vertex) finds no ground here; the local one must give the
// flat box's dihedral: at the wall foot's slant range of each azimuth line, with the energy
// 2 s_g s_w h L sin(theta) (both reciprocal orders, issue 15).
struct SlopedBoxScene {
  double h = 20, theta = 35 * kDeg, z0 = 12, slope = 0.05;
  TriangleMesh mesh;
  SensorConfig sensor;
  double ground(double y) const { return z0 + slope * y; }
  SlopedBoxScene() {
    auto P = [&](double x, double y, double above) { return Vec3{x, y, ground(y) + above}; };
    addQuad(mesh, P(0, 0, 0), P(300, 0, 0), P(300, 100, 0), P(0, 100, 0), 0);
    const double x0 = 100, y0 = 20, x1 = 140, y1 = 80;
    addQuad(mesh, P(x0, y0, 0), P(x0, y0, h), P(x0, y1, h), P(x0, y1, 0), 1);  // west (-x)
    addQuad(mesh, P(x1, y0, 0), P(x1, y1, 0), P(x1, y1, h), P(x1, y0, h), 1);  // east (+x)
    addQuad(mesh, P(x0, y0, 0), P(x1, y0, 0), P(x1, y0, h), P(x0, y0, h), 1);  // south (-y)
    addQuad(mesh, P(x0, y1, 0), P(x0, y1, h), P(x1, y1, h), P(x1, y1, 0), 1);  // north (+y)
    addQuad(mesh, P(x0, y0, h), P(x1, y0, h), P(x1, y1, h), P(x0, y1, h), 1);  // roof
    for (const auto& v : mesh.vertices) mesh.groundZ.push_back(ground(v[1]));
    sensor = quietSensor(35);
    sensor.doubleBounce = true;
    sensor.oversampling = 4;
    sensor.materials = {SarMaterial{0.1, 1, 0.5, 0.2, 0}, SarMaterial{0.1, 1, 1.0, 0.2, 0}};
  }
  double column(const SarImage& image, double range) const {
    return (range - image.grid.range0M) / image.grid.rangeSpacingM;
  }
};

TEST(Renderer, LocalGroundGivesTheDihedralOnSlopedTerrain) {
  SlopedBoxScene scene;
  const SarImage image = renderer().render(scene.mesh, scene.sensor);
  const double st = std::sin(scene.theta), ct = std::cos(scene.theta);
  const int cols = image.grid.cols;
  int checked = 0;
  for (int r = 0; r < image.grid.rows; ++r) {
    const double azimuth = image.grid.azimuth0M + r * image.grid.azimuthSpacingM;
    if (azimuth < 25 || azimuth > 75) continue;  // lines across the box, away from its ends
    ++checked;
    // -u.P of the west wall's foot at this line's centre (x = 100, z = ground(y)).
    const double foot = scene.column(image, 100 * st - scene.ground(azimuth) * ct);
    const float* dbl = &image.doubles[std::size_t(r) * cols];
    double sum = 0, moment = 0, near = 0;
    for (int c = 0; c < cols; ++c) {
      sum += dbl[c], moment += c * double(dbl[c]);
      if (std::abs(c - foot) < 1) near += dbl[c];
    }
    ASSERT_GT(sum, 0) << "row " << r;
    EXPECT_NEAR(moment / sum, foot, 0.5) << "row " << r;
    EXPECT_GE(near, 0.99 * sum) << "row " << r;
  }
  EXPECT_EQ(checked, 50);
  // Both orders x ground reflectivity 0.5 x wall specular 1.0 at N.H = 1 x the wall's projected
  // area h L sin(theta) (the flat test's; issue 15: was one order, h L).
  const double closedForm = 2 * 0.5 * 1.0 * scene.h * 60 * st;
  EXPECT_NEAR(energy(image, image.doubles), closedForm, 0.02 * closedForm);
  // Without ground_z: today's single plane at the lowest vertex (z0), which no ground face
  // lies in: no double bounce at all, and the same single bounce (up to float rounding: the
  // mirrored scene's extent sets the depth range, so depths differ in their last bits).
  TriangleMesh plain = scene.mesh;
  plain.groundZ.clear();
  SensorConfig onGrid = scene.sensor;  // the automatic grid spans the mirrored scene: fix it
  onGrid.rows = image.grid.rows, onGrid.cols = image.grid.cols;
  onGrid.azimuth0M = image.grid.azimuth0M, onGrid.range0M = image.grid.range0M;
  const SarImage again = renderer().render(scene.mesh, onGrid);
  const SarImage flat = renderer().render(plain, onGrid);
  EXPECT_NEAR(energy(again, again.doubles), closedForm, 0.02 * closedForm);
  EXPECT_EQ(energy(flat, flat.doubles), 0.0);
  ASSERT_EQ(flat.single.size(), again.single.size());
  float maxSingle = 0, maxDiff = 0;
  for (std::size_t i = 0; i < flat.single.size(); ++i) {
    maxSingle = std::max(maxSingle, again.single[i]);
    maxDiff = std::max(maxDiff, std::abs(flat.single[i] - again.single[i]));
  }
  EXPECT_LE(maxDiff, 1e-4 * maxSingle);
  EXPECT_NEAR(energy(flat, flat.single), energy(again, again.single),
              1e-6 * energy(again, again.single));
}

TEST(Renderer, LocalGroundInTheSinglePlaneGivesTheSameBits) {
  // ground_z equal to the single plane everywhere (0), or unknown (NaN: the plane is used):
  // the local path reproduces the single plane's image bit for bit.
  BoxScene scene;
  const SarImage reference = renderer().render(scene.mesh, scene.sensor);
  ASSERT_GT(energy(reference, reference.doubles), 0.0);
  for (double value : {0.0, double(NAN)}) {
    TriangleMesh local = scene.mesh;
    local.groundZ.assign(local.vertices.size(), value);
    const SarImage image = renderer().render(local, scene.sensor);
    for (auto layer : {&SarImage::intensity, &SarImage::doubles, &SarImage::count}) {
      const auto &a = image.*layer, &b = reference.*layer;
      ASSERT_EQ(a.size(), b.size());
      EXPECT_EQ(std::memcmp(a.data(), b.data(), a.size() * sizeof(float)), 0) << value;
    }
  }
  TriangleMesh bad = scene.mesh;
  bad.groundZ.assign(3, 0.0);
  try {
    renderer().render(bad, scene.sensor);
    FAIL();
  } catch (const Error& e) {
    EXPECT_STREQ(e.what(), "mesh: 3 ground_z values for 24 vertices");
  }
}

// A point-like strong scatterer: a small triangle facing the sensor (every point at one range),
// narrower in azimuth than one sensor-view sample, its centroid at `azimuth` (f.P) and `range`
// (-u.P); 0.36 m^2 of sigma0 = 50 on a 21 x 21 grid of 1 m pixels whose pixel (10, 10) is
// centred at azimuth 10, range 10 (so the power per cell area before the response is 18).
struct PointScene {
  TriangleMesh mesh;
  SensorConfig sensor;
};
PointScene pointScatterer(double azimuth, double range, int oversampling) {
  PointScene p;
  p.sensor = quietSensor(35);
  p.sensor.headingDeg = 0;
  p.sensor.oversampling = oversampling;
  p.sensor.materials = {SarMaterial{50.0, 1.0, 0.0, 1.0, 0.0}};
  p.sensor.psf = true;
  p.sensor.rows = p.sensor.cols = 21;
  p.sensor.azimuth0M = 0;
  p.sensor.range0M = 0;
  const SarGeometry g(p.sensor);
  // Centroid C with f.C = azimuth, -u.C = range, at z = 5 (heading 0: f = y, -u.P = sin x - cos z).
  const double z = 5, x = (range + z * std::cos(g.theta)) / std::sin(g.theta);
  const Vec3 c{x, azimuth, z};
  auto at = [&](double a, double b) {  // a along f, b along e (both perpendicular to u)
    return Vec3{c[0] + a * g.f[0] + b * g.e[0], c[1] + a * g.f[1] + b * g.e[1],
                c[2] + a * g.f[2] + b * g.e[2]};
  };
  // Centroid at (0, 0): (-0.15 + 0.15 + 0) / 3 and (-0.8 - 0.8 + 1.6) / 3.
  p.mesh.vertices = {at(-0.15, -0.8), at(0.15, -0.8), at(0.0, 1.6)};
  p.mesh.faces = {{0, 1, 2}};
  return p;
}

// Sub-pixel impulse response (closed form): a point scatterer at azimuth 10.3, range 9.63 (0.3
// row and -0.37 column from pixel (10, 10)'s centre) gives 18 x sinc^2((i - 0.3) / 1.5) sinc^2((j
// + 0.37) / 1.5), each factor normalised over its 17 samples, at pixel (10 + i, 10 + j); the
// whole-pixel response (psf_position "pixel") does not.
TEST(Renderer, PointScattererAtASubPixelPositionGetsTheShiftedSincSquared) {
  PointScene p = pointScatterer(10.3, 9.63, 2);  // k = 2: samples at azimuth 9.75 and 10.25
  RenderStats stats;
  const SarImage image = simulate(p.mesh, p.sensor, renderer(), &stats);
  ASSERT_EQ(image.grid.rows, 21);
  const int cols = 21;
  EXPECT_EQ(stats.energyUnsampled, 0);
  ASSERT_EQ(image.azimuthOffset.size(), std::size_t(21 * 21));
  // The renderer's positions: the triangle's centroid in azimuth (not its sample's line, 10.25)
  // and its exact range.
  EXPECT_NEAR(image.azimuthOffset[10 * cols + 10], 0.3, 1e-5);
  EXPECT_NEAR(image.rangeOffset[10 * cols + 10], -0.37, 1e-4);
  const auto wa = psfWeights(1.5, 8, false, 0.3), wr = psfWeights(1.5, 8, false, -0.37);
  double sum = 0, worst = 0;
  for (int r = 0; r < 21; ++r)
    for (int c = 0; c < cols; ++c) {
      const double v = image.intensity[std::size_t(r) * cols + c];
      sum += v;
      const int i = r - 10, j = c - 10;
      const double expected =
          std::abs(i) <= 8 && std::abs(j) <= 8 ? 18.0 * wa[i + 8] * wr[j + 8] : 0.0;
      worst = std::max(worst, std::abs(v - expected));
    }
  EXPECT_LT(worst, 1e-4 * 18.0);
  EXPECT_NEAR(sum, 18.0, 1e-4 * 18.0);  // energy: sigma0 A / cell area
  // The sinc^2 samples at the right offsets, against the formula itself.
  auto at = [&](int i, int j) {
    return double(image.intensity[std::size_t(10 + i) * cols + 10 + j]);
  };
  EXPECT_NEAR(at(0, -1) / at(0, 1), psfIntensity(-1 + 0.37, 1.5) / psfIntensity(1 + 0.37, 1.5),
              1e-3);
  EXPECT_NEAR(at(1, 0) / at(-1, 0), psfIntensity(1 - 0.3, 1.5) / psfIntensity(-1 - 0.3, 1.5), 1e-3);
  // The same scene with the whole-pixel response: symmetric about pixel (10, 10).
  p.sensor.psfPosition = "pixel";
  const SarImage whole = simulate(p.mesh, p.sensor, renderer());
  EXPECT_TRUE(whole.azimuthOffset.empty());
  auto wholeAt = [&](int i, int j) {
    return double(whole.intensity[std::size_t(10 + i) * cols + 10 + j]);
  };
  EXPECT_NEAR(wholeAt(0, -1) / wholeAt(0, 1), 1.0, 1e-4);
  EXPECT_GT(at(0, -1) / at(0, 1), 2.0);  // the sub-pixel one leans towards its true range
}

// A point scatterer at a pixel centre: offsets 0 (to float rounding) and the image of the
// whole-pixel response.
TEST(Renderer, PointScattererAtAPixelCentreGetsTheWholePixelResponse) {
  PointScene p = pointScatterer(10.0, 10.0, 1);  // k = 1: the sample line at azimuth 10
  const SarImage sub = simulate(p.mesh, p.sensor, renderer());
  const int cols = 21;
  EXPECT_NEAR(sub.azimuthOffset[10 * cols + 10], 0.0, 1e-5);
  EXPECT_NEAR(sub.rangeOffset[10 * cols + 10], 0.0, 1e-4);
  p.sensor.psfPosition = "pixel";
  const SarImage whole = simulate(p.mesh, p.sensor, renderer());
  ASSERT_EQ(sub.intensity.size(), whole.intensity.size());
  double worst = 0;
  for (std::size_t i = 0; i < sub.intensity.size(); ++i)
    worst = std::max(worst, double(std::abs(sub.intensity[i] - whole.intensity[i])));
  EXPECT_LT(worst, 1e-4 * 18.0);
  EXPECT_NEAR(whole.intensity[10 * cols + 10], 18.0 * std::pow(psfWeights(1.5, 8, false)[8], 2),
              1e-4);
}

// The shadow from range gaps of the visible pass (the default) against the peel pass (the
// nearest front-facing surface behind the visible one) on the box building of the closed-form
// test (h = 20 m on a plane that runs under it): the same layer, cell for cell, at k = 1, 2, 4,
// right and left looking, heading 0 and 7 degrees.
TEST(Renderer, GapShadowEqualsThePeelPassOnTheBox) {
  for (int k : {1, 2, 4})
    for (LookSide look : {LookSide::Right, LookSide::Left})
      for (double heading : {0.0, 7.0}) {
        BoxScene scene;
        scene.sensor.oversampling = k;
        scene.sensor.look = look;
        scene.sensor.headingDeg = heading;
        RenderStats gapStats, peelStats;
        const SarImage gaps = renderer().render(scene.mesh, scene.sensor, &gapStats);
        scene.sensor.shadowMethod = "peel";
        const SarImage peel = renderer().render(scene.mesh, scene.sensor, &peelStats);
        EXPECT_EQ(gapStats.shadowTriangles, 0u);
        EXPECT_GT(peelStats.shadowTriangles, 0u);
        ASSERT_EQ(gaps.shadow.size(), peel.shadow.size());
        // Cells differ only by float rounding of the visible coverage (under the roof, where
        // the peel pass finds the ground beneath and 1 - coverage is a few 1e-6).
        double worst = 0, sum = 0;
        std::size_t masks = 0;
        for (std::size_t i = 0; i < gaps.shadow.size(); ++i) {
          worst = std::max(worst, double(std::abs(gaps.shadow[i] - peel.shadow[i])));
          masks += (gaps.shadow[i] > 1e-4f) != (peel.shadow[i] > 1e-4f);
          sum += peel.shadow[i];
        }
        EXPECT_LE(worst, 2e-5) << k << " " << int(look) << " " << heading;
        EXPECT_EQ(masks, 0u) << k << " " << int(look) << " " << heading;
        EXPECT_GT(sum, 1400);  // about 50 lines of h / cos(theta) = 24.4 px
        for (auto layer : {&SarImage::intensity, &SarImage::layover, &SarImage::count}) {
          const auto &a = gaps.*layer, &b = peel.*layer;
          EXPECT_EQ(std::memcmp(a.data(), b.data(), a.size() * sizeof(float)), 0);
        }
      }
}

// A building standing in a hole of the ground mesh (as a DSM surface: no ground under the roof):
// the radar shadow still runs from the roof's far edge, h / cos(theta) in slant range. The range
// gaps find it; the peel pass finds only the hidden ground behind the far wall's foot
// (h sin^2(theta) / cos(theta)): the far wall's own band faces away from the sensor.
TEST(Renderer, GapShadowNeedsNoGroundUnderTheBuilding) {
  BoxScene scene;
  scene.mesh = TriangleMesh{};
  addRectangle(scene.mesh, 0, 0, 100, 100, 0, 0);
  addRectangle(scene.mesh, 140, 0, 300, 100, 0, 0);
  addRectangle(scene.mesh, 100, 0, 140, 20, 0, 0);
  addRectangle(scene.mesh, 100, 80, 140, 100, 0, 0);
  addBox(scene.mesh, 100, 20, 140, 80, scene.h, 1);
  scene.sensor.oversampling = 2;
  const SarImage gaps = renderer().render(scene.mesh, scene.sensor);
  scene.sensor.shadowMethod = "peel";
  const SarImage peel = renderer().render(scene.mesh, scene.sensor);
  const double st = std::sin(scene.theta), ct = std::cos(scene.theta);
  const int cols = gaps.grid.cols;
  int checked = 0;
  for (int r = 0; r < gaps.grid.rows; ++r) {
    const double azimuth = gaps.grid.azimuth0M + r * gaps.grid.azimuthSpacingM;
    if (azimuth < 25 || azimuth > 75) continue;
    ++checked;
    const float* g = &gaps.shadow[std::size_t(r) * cols];
    const float* p = &peel.shadow[std::size_t(r) * cols];
    EXPECT_NEAR(std::accumulate(g, g + cols, 0.0), scene.h / ct, 0.5) << "row " << r;
    EXPECT_NEAR(std::accumulate(p, p + cols, 0.0), scene.h * st * st / ct, 0.5) << "row " << r;
  }
  EXPECT_EQ(checked, 50);
}

}  // namespace
}  // namespace lisar
