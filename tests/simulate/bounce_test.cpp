// Multi-bounce scattering (issue 15) against closed forms: the dihedral's two reciprocal orders
// (2x incoherent, 4x coherent) by the mirror and by traced paths, the mirror's return-leg check
// (no double bounce from a back wall the real geometry hides), the trihedral's triple bounce at
// its apex, a street canyon's four-bounce return at its virtual corner, the gable roof's
// roof -> far-ground double bounce, and the bookkeeping of the bounce layers.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>

#include "lisar/core/error.hpp"
#include "render_scenes.hpp"

namespace lisar {
namespace {

double column(const SarImage& image, double range) {
  return (range - image.grid.range0M) / image.grid.rangeSpacingM;
}
double row(const SarImage& image, double azimuth) {
  return (azimuth - image.grid.azimuth0M) / image.grid.azimuthSpacingM;
}
double sum(const std::vector<float>& v) {
  double s = 0;
  for (float x : v) s += x;
  return s;
}

// A horizontal plate x in [x - 30, x], y in [0, L] and a vertical plate in x = X facing the
// sensor (west), height h: the dihedral. Both specular (k = 0), ground s 0.5, wall s 1.
struct Dihedral {
  double h = 10, L = 40, x = 100;
  TriangleMesh mesh;
  SensorConfig sensor;
  explicit Dihedral(double incidence) {
    addRectangle(mesh, x - 30, 0, x, L, 0, 0);
    addQuad(mesh, {x, 0, 0}, {x, 0, h}, {x, L, h}, {x, L, 0}, 1);
    sensor = quietSensor(incidence, 0.5);
    sensor.doubleBounce = true;
    sensor.oversampling = 4;
    sensor.materials = {SarMaterial{0, 1, 0.5, 0.2, 0}, SarMaterial{0, 1, 1.0, 0.2, 0}};
  }
  // One order: ground reflectivity 0.5 x wall specular 1 x the wall's projected area.
  double oneOrder() const { return 0.5 * 1.0 * h * L * std::sin(sensor.incidenceDeg * kDeg); }
};

TEST(Bounces, DihedralHasBothReciprocalOrdersAtTheCornerRange) {
  for (double incidence : {35.0, 60.0}) {
    Dihedral scene(incidence);
    double energies[2][2] = {};  // [method][summation]
    for (int method = 0; method < 2; ++method)
      for (int coherent = 0; coherent < 2; ++coherent) {
        SensorConfig sensor = scene.sensor;
        sensor.bounceMethod = method == 0 ? "mirror" : "traced";
        sensor.summation = coherent ? "coherent" : "incoherent";
        RenderStats stats;
        const SarImage image = renderer().render(scene.mesh, sensor, &stats);
        EXPECT_EQ(stats.bounceMethod, sensor.bounceMethod);
        const double e = energy(image, image.doubles);
        energies[method][coherent] = e;
        const double closedForm = (coherent ? 4 : 2) * scene.oneOrder();
        EXPECT_NEAR(e, closedForm, 0.01 * closedForm)
            << incidence << " " << sensor.bounceMethod << " " << sensor.summation;
        ASSERT_EQ(stats.energyPerBounce.size(), 2u);
        EXPECT_NEAR(stats.energyPerBounce[1], e, 1e-9 * e);
        // Every azimuth line across the plates: the double bounce sits at the corner's slant
        // range (x sin(theta), z = 0), all of it within half a cell.
        const int cols = image.grid.cols;
        const double corner = column(image, scene.x * std::sin(incidence * kDeg));
        int lines = 0;
        for (int r = 0; r < image.grid.rows; ++r) {
          const double a = image.grid.azimuth0M + r * image.grid.azimuthSpacingM;
          if (a < 2 || a > scene.L - 2) continue;
          ++lines;
          const float* dbl = &image.doubles[std::size_t(r) * cols];
          double s = 0, moment = 0, near = 0;
          for (int c = 0; c < cols; ++c) {
            s += dbl[c], moment += c * double(dbl[c]);
            if (std::abs(c - corner) <= 0.5 + 1e-9) near += dbl[c];
          }
          ASSERT_GT(s, 0) << r;
          EXPECT_NEAR(moment / s, corner, 0.5) << r;
          EXPECT_GE(near, 0.999 * s) << r;
          if (coherent) {
            // Equal path lengths: the coherent sum holds all of the corner's double bounce.
            const std::size_t at = std::size_t(r) * cols + std::size_t(std::lround(corner));
            EXPECT_GE(image.dominant[at], (1 - 1e-3) * image.doubles[at]);
            EXPECT_LE(image.dominant[at], image.intensity[at]);
          }
        }
        EXPECT_GT(lines, 60);
      }
    // Mirror and traced within 1 % of each other.
    for (int coherent = 0; coherent < 2; ++coherent)
      EXPECT_NEAR(energies[0][coherent], energies[1][coherent], 0.01 * energies[0][coherent]);
  }
}

// The box of the closed-form test, 10 m deep (less than h tan(theta)), on ground 0.2 m above
// the mirror plane: a mirrored ray from the ground just before the west wall passes through the
// 0.2 m gap into the mirrored box and meets its back (east) wall from inside. That wall is
// hidden from the sensor, so the path cannot return.
TEST(Bounces, MirrorDoesNotReachAWallTheRealGeometryHides) {
  const double z = 0.2, h = 20, x0 = 100, x1 = 110, y0 = 20, y1 = 80;
  TriangleMesh mesh;
  addRectangle(mesh, 0, 0, 300, 100, z, 0);
  addQuad(mesh, {x0, y0, z}, {x0, y0, z + h}, {x0, y1, z + h}, {x0, y1, z}, 1);  // west
  addQuad(mesh, {x1, y0, z}, {x1, y1, z}, {x1, y1, z + h}, {x1, y0, z + h}, 1);  // east
  addQuad(mesh, {x0, y0, z}, {x1, y0, z}, {x1, y0, z + h}, {x0, y0, z + h}, 1);  // south
  addQuad(mesh, {x0, y1, z}, {x0, y1, z + h}, {x1, y1, z + h}, {x1, y1, z}, 1);  // north
  addQuad(mesh, {x0, y0, z + h}, {x1, y0, z + h}, {x1, y1, z + h}, {x0, y1, z + h}, 1);
  SensorConfig sensor = quietSensor(35);
  sensor.doubleBounce = true;
  sensor.oversampling = 2;
  sensor.groundHeightM = 0.0;
  sensor.groundToleranceM = 0.25;
  sensor.materials = {SarMaterial{0.1, 1, 0.5, 0.2, 0}, SarMaterial{0.1, 1, 1.0, 0.2, 0}};
  RenderStats stats;
  const SarImage image = renderer().render(mesh, sensor, &stats);
  const double st = std::sin(35 * kDeg);
  const int cols = image.grid.cols;
  const double foot = column(image, x0 * st);  // the mirror's foot: the west wall in z = 0
  double atFoot = 0, elsewhere = 0, inShadow = 0;
  for (int r = 0; r < image.grid.rows; ++r)
    for (int c = 0; c < cols; ++c) {
      const std::size_t at = std::size_t(r) * cols + c;
      (std::abs(c - foot) <= 1 ? atFoot : elsewhere) += image.doubles[at];
      if (image.shadow[at] > 0.5) inShadow += image.doubles[at];
    }
  EXPECT_GT(stats.mirrorHiddenSamples, 0u);  // the artifact's samples, dropped
  EXPECT_GT(atFoot, 0);
  EXPECT_EQ(elsewhere, 0.0);
  EXPECT_EQ(inShadow, 0.0);
}

// A trihedral corner reflector opening towards the sensor (heading 45: u has -x, +y, +z parts):
// ground z = 0, a wall in x = 100 facing -x and one in y = 50 facing +y, each 10 x 10 m, apex
// (100, 50, 0). Every triple path returns at the apex's range and azimuth.
TEST(Bounces, TrihedralTripleBounceAtTheApex) {
  TriangleMesh mesh;
  const double a = 10, X = 100, Y = 50;
  addRectangle(mesh, X - a, Y, X, Y + a, 0, 0);
  addQuad(mesh, {X, Y, 0}, {X, Y, a}, {X, Y + a, a}, {X, Y + a, 0}, 0);  // -x
  addQuad(mesh, {X - a, Y, 0}, {X - a, Y, a}, {X, Y, a}, {X, Y, 0}, 0);  // +y
  SensorConfig sensor = quietSensor(35, 0.5);
  sensor.headingDeg = 45;
  sensor.doubleBounce = true;
  sensor.maxBounces = 3;
  sensor.bounceMethod = "traced";
  sensor.oversampling = 4;
  sensor.materials = {SarMaterial{0, 1, 1.0, 0.05, 0}};
  RenderStats stats;
  const SarImage image = renderer().render(mesh, sensor, &stats);
  const SarGeometry g(sensor);
  const Vec3 apex{X, Y, 0};
  const double apexRow = row(image, g.azimuth(apex)), apexCol = column(image, g.slantRange(apex));
  ASSERT_EQ(image.triple.size(), image.grid.cells());
  double near = 0, total = 0;
  for (int r = 0; r < image.grid.rows; ++r)
    for (int c = 0; c < image.grid.cols; ++c) {
      const double v = image.triple[std::size_t(r) * image.grid.cols + c];
      total += v;
      if (std::abs(r - apexRow) <= 1.5 && std::abs(c - apexCol) <= 1.5) near += v;
    }
  ASSERT_GT(total, 0);
  EXPECT_GE(near, 0.99 * total) << near << " of " << total;
  // The double bounce lies along the three edges (their range / azimuth lines, +-1 cell).
  const Vec3 ends[3] = {{X, Y + a, 0}, {X - a, Y, 0}, {X, Y, a}};
  double onEdges = 0, doubles = 0;
  for (int r = 0; r < image.grid.rows; ++r)
    for (int c = 0; c < image.grid.cols; ++c) {
      const double v = image.doubles[std::size_t(r) * image.grid.cols + c];
      if (v == 0) continue;
      doubles += v;
      for (const Vec3& end : ends) {
        // Distance of the cell from the segment apex -> end in (row, column) units.
        const double er = row(image, g.azimuth(end)) - apexRow;
        const double ec = column(image, g.slantRange(end)) - apexCol;
        const double pr = r - apexRow, pc = c - apexCol;
        const double t = std::clamp((pr * er + pc * ec) / (er * er + ec * ec), 0.0, 1.0);
        if (std::hypot(pr - t * er, pc - t * ec) <= 1.5) {
          onEdges += v;
          break;
        }
      }
    }
  ASSERT_GT(doubles, 0);
  EXPECT_GE(onEdges, 0.99 * doubles) << onEdges << " of " << doubles;
}

// Two boxes with a 10 m street between (heading 0, sensor west): A x in [80, 90], 20 m high;
// B x in [100, 120], 40 m. The street lies in A's shadow and B's lower facade's returns are
// blocked by A, so the chains bounce on: B's facade, the street, A's east facade, B again
// (in any order of the three reflections in x and the one in z). Three reflections in x
// planes B, A, B are one reflection in x = 2B - A, so the chain is a dihedral corner there:
// the four-bounce return lies at the slant range (2B - A) sin(theta).
TEST(Bounces, StreetCanyonFourBounceReturnAtItsVirtualCorner) {
  TriangleMesh mesh;
  addRectangle(mesh, 0, 0, 200, 60, 0, 0);
  addBox(mesh, 80, 10, 90, 50, 20, 1);
  addBox(mesh, 100, 10, 120, 50, 40, 1);
  SensorConfig sensor = quietSensor(35, 0.5);
  sensor.doubleBounce = true;
  sensor.maxBounces = 5;
  sensor.bounceMethod = "traced";
  sensor.oversampling = 2;
  // Narrow lobes: only the (retro-reflecting) specular chains return.
  sensor.materials = {SarMaterial{0, 1, 0.8, 0.02, 0}, SarMaterial{0, 1, 1.0, 0.02, 0}};
  RenderStats stats;
  const SarImage image = renderer().render(mesh, sensor, &stats);
  ASSERT_EQ(stats.energyPerBounce.size(), 5u);
  const double virtualCorner = column(image, (2 * 100 - 90) * std::sin(35 * kDeg));
  const int cols = image.grid.cols;
  double total = 0, near = 0;
  int lines = 0;
  for (int r = 0; r < image.grid.rows; ++r) {
    const double a = image.grid.azimuth0M + r * image.grid.azimuthSpacingM;
    const float* b4 = &image.bounce4[std::size_t(r) * cols];
    double s = 0, moment = 0;
    for (int c = 0; c < cols; ++c) {
      s += b4[c], moment += c * double(b4[c]);
      if (std::abs(c - virtualCorner) <= 1) near += b4[c];
    }
    total += s;
    if (a < 15 || a > 45) continue;
    ++lines;
    ASSERT_GT(s, 0) << "line " << r;
    EXPECT_NEAR(moment / s, virtualCorner, 0.5) << "line " << r;
  }
  EXPECT_EQ(lines, 60);  // azimuth 15.25 ... 44.75
  EXPECT_GE(near, 0.99 * total);
  EXPECT_NEAR(stats.energyPerBounce[3], energy(image, image.bounce4), 1e-9 * total);
}

// The gable-roof building of the issue (16 m along azimuth, 10 m across, eaves 12 m, ridge
// 15 m) on flat ground at 45 degrees, traced to 2 bounces: no double bounce inside the shadow,
// and the back roof slope's specular reflection returns from the far ground at the range and
// with the energy its geometry gives.
struct GableScene {
  TriangleMesh mesh;
  SensorConfig sensor;
  double x0 = 100, x1 = 110, y0 = 22, y1 = 38, eaves = 12, ridge = 15;
  SarMaterial ground{0.1, 1, 0.3, 0.1, 0}, building{0.05, 1, 1.0, 0.1, 0};
  GableScene() {
    addRectangle(mesh, 0, 0, 200, 60, 0, 0);
    const double xm = 0.5 * (x0 + x1);
    addQuad(mesh, {x0, y0, 0}, {x0, y0, eaves}, {x0, y1, eaves}, {x0, y1, 0}, 1);  // west
    addQuad(mesh, {x1, y0, 0}, {x1, y1, 0}, {x1, y1, eaves}, {x1, y0, eaves}, 1);  // east
    addQuad(mesh, {x0, y0, 0}, {x1, y0, 0}, {x1, y0, eaves}, {x0, y0, eaves}, 1);  // south
    addQuad(mesh, {x0, y1, 0}, {x0, y1, eaves}, {x1, y1, eaves}, {x1, y1, 0}, 1);  // north
    auto gableEnd = [&](double y, bool north) {
      const auto b = static_cast<std::uint32_t>(mesh.vertices.size());
      mesh.vertices.insert(mesh.vertices.end(), {{x0, y, eaves}, {x1, y, eaves}, {xm, y, ridge}});
      mesh.faces.push_back(north ? std::array<std::uint32_t, 3>{b, b + 2, b + 1}
                                 : std::array<std::uint32_t, 3>{b, b + 1, b + 2});
      mesh.material.push_back(1);
    };
    gableEnd(y0, false);
    gableEnd(y1, true);
    addQuad(mesh, {x0, y0, eaves}, {xm, y0, ridge}, {xm, y1, ridge}, {x0, y1, eaves}, 1);
    addQuad(mesh, {xm, y0, ridge}, {x1, y0, eaves}, {x1, y1, eaves}, {xm, y1, ridge}, 1);
    sensor = quietSensor(45, 0.5);
    sensor.doubleBounce = true;
    sensor.bounceMethod = "traced";
    sensor.oversampling = 2;
    sensor.materials = {ground, building};
  }
};

TEST(Bounces, GableRoofNoDoubleInShadowAndRoofToFarGroundAtItsRange) {
  GableScene scene;
  RenderStats stats;
  const SarImage image = renderer().render(scene.mesh, scene.sensor, &stats);
  const SarGeometry g(scene.sensor);
  // The back (east) slope: normal (3, 0, 5) / |.|, the sensor's ray reflected in it, where
  // it meets the ground, and the return's range (half the path) for its lowest and highest
  // points. Everything on the slope reflects in the same direction.
  const double run = 0.5 * (scene.x1 - scene.x0), rise = scene.ridge - scene.eaves;
  const double nl = std::hypot(run, rise);
  const Vec3 n{rise / nl, 0, run / nl};
  const Vec3 down{-g.u[0], -g.u[1], -g.u[2]};
  const double dn = down[0] * n[0] + down[2] * n[2];
  const Vec3 w{down[0] - 2 * dn * n[0], 0, down[2] - 2 * dn * n[2]};
  ASSERT_LT(w[2], 0);  // towards the ground, away from the building
  auto returnRange = [&](double x, double z) {
    const double t = -z / w[2];
    const Vec3 p{x, 0, z}, q{x + t * w[0], 0, 0};
    return 0.5 * (g.slantRange(p) + t + g.slantRange(q));
  };
  const double rLo = returnRange(scene.x1, scene.eaves);
  const double rHi = returnRange(0.5 * (scene.x0 + scene.x1), scene.ridge);
  // Closed form of that energy: every tube of the slope's projected area, reflection 1 (s = 1),
  // the ground's law towards the sensor: 2 x diffuse (the reciprocal order) + specular.
  const double cosIn = -w[2], cosOut = g.u[2];
  Vec3 h{g.u[0] - w[0], 0, g.u[2] - w[2]};
  const double nh = h[2] / std::hypot(h[0], h[2]);
  const double law = 2 * scene.ground.k * std::pow(cosIn * cosOut, 0.5 * scene.ground.b) / cosIn +
                     scene.ground.s * std::pow(nh, 1 / scene.ground.r) * std::sqrt(cosOut / cosIn);
  const double projected = (scene.y1 - scene.y0) * nl * (n[0] * g.u[0] + n[2] * g.u[2]);
  const double closedForm = projected * law;
  double inBand = 0, inShadow = 0, lit = 0;
  const int cols = image.grid.cols;
  const double cLo = column(image, std::min(rLo, rHi)), cHi = column(image, std::max(rLo, rHi));
  for (int r = 0; r < image.grid.rows; ++r)
    for (int c = 0; c < cols; ++c) {
      const std::size_t at = std::size_t(r) * cols + c;
      if (image.shadow[at] > 0.5) {
        inShadow += image.doubles[at];
        ++lit;
      }
      if (c >= cLo - 1 && c <= cHi + 1) inBand += image.doubles[at];
    }
  EXPECT_GT(lit, 100);  // there is a shadow
  EXPECT_EQ(inShadow, 0.0);
  EXPECT_GT(std::min(rLo, rHi), scene.x1 * g.u[0] * -1 + 20);  // well beyond the building
  EXPECT_NEAR(inBand * 0.25, closedForm, 0.02 * closedForm) << rLo << " " << rHi;
}

// The single layer does not depend on max_bounces or the method (same view, same passes;
// explicit grid); a plane has no second surface in reach: every higher layer is empty.
TEST(Bounces, SingleLayerIsTheSameWhateverTheBounces) {
  GableScene scene;
  SensorConfig base = scene.sensor;
  const SarImage reference = renderer().render(scene.mesh, base);
  base.rows = reference.grid.rows, base.cols = reference.grid.cols;
  base.azimuth0M = reference.grid.azimuth0M, base.range0M = reference.grid.range0M;
  float maxSingle = 0;
  for (float v : reference.single) maxSingle = std::max(maxSingle, v);
  const SarImage traced2 = renderer().render(scene.mesh, base);
  for (auto [bounces, method] : std::initializer_list<std::pair<int, const char*>>{
           {1, "mirror"}, {2, "mirror"}, {3, "traced"}, {5, "traced"}, {2, "auto"}}) {
    SensorConfig sensor = base;
    sensor.maxBounces = bounces;
    sensor.doubleBounce = bounces > 1;
    sensor.bounceMethod = method;
    const SarImage image = renderer().render(scene.mesh, sensor);
    ASSERT_EQ(image.single.size(), traced2.single.size());
    float maxDiff = 0;
    for (std::size_t i = 0; i < image.single.size(); ++i)
      maxDiff = std::max(maxDiff, std::abs(image.single[i] - traced2.single[i]));
    // Bit for bit between methods; max_bounces 1 leaves the mirrored scene out of the view's
    // depth range (its last bits).
    if (bounces > 1)
      EXPECT_EQ(maxDiff, 0.f) << bounces << " " << method;
    else
      EXPECT_LE(maxDiff, 1e-5f * maxSingle);
    for (int level = 3; level <= 5; ++level)
      EXPECT_EQ(image.bounceLayer(level)->empty(), level > bounces) << level;
  }
  TriangleMesh plane;
  addRectangle(plane, 0, 0, 100, 80, 0, 0);
  SensorConfig sensor = scene.sensor;
  sensor.maxBounces = 5;
  RenderStats stats;
  const SarImage image = renderer().render(plane, sensor, &stats);
  ASSERT_EQ(stats.energyPerBounce.size(), 5u);
  EXPECT_GT(stats.energyPerBounce[0], 0);
  for (int level = 2; level <= 5; ++level) {
    EXPECT_EQ(sum(*image.bounceLayer(level)), 0.0) << level;
    EXPECT_EQ(stats.energyPerBounce[std::size_t(level - 1)], 0.0) << level;
  }
  EXPECT_EQ(stats.tracedReturns, 0u);
}

TEST(Bounces, SameSeedSameImageAndAnyThreadCount) {
  GableScene scene;
  SensorConfig sensor = scene.sensor;
  sensor.maxBounces = 3;
  sensor.summation = "coherent";
  sensor.speckle = true;
  sensor.seed = 42;
  const SarImage a = simulate(scene.mesh, sensor, renderer());
  const SarImage b = simulate(scene.mesh, sensor, renderer());
  GlRendererOptions one;
  one.threads = 1;
  auto serial = makeGlSarRenderer(one);
  const SarImage c = simulate(scene.mesh, sensor, *serial);
  ASSERT_GT(sum(a.doubles), 0);
  for (const SarImage* other : {&b, &c})
    for (auto layer : {&SarImage::intensity, &SarImage::single, &SarImage::doubles,
                       &SarImage::triple, &SarImage::dominant, &SarImage::count}) {
      ASSERT_EQ((a.*layer).size(), (other->*layer).size());
      EXPECT_EQ(
          std::memcmp((a.*layer).data(), (other->*layer).data(), (a.*layer).size() * sizeof(float)),
          0);
    }
}

TEST(Bounces, UtmOffsetChangesNothing) {
  GableScene scene;
  SensorConfig sensor = scene.sensor;
  sensor.maxBounces = 3;
  sensor.summation = "coherent";
  const SarImage near = renderer().render(scene.mesh, sensor);
  TriangleMesh far = scene.mesh;
  const Vec3 shift{513000.37, 5403000.81, 312.5};
  for (auto& v : far.vertices)
    for (int k = 0; k < 3; ++k) v[k] += shift[k];
  const SarImage image = renderer().render(far, sensor);
  ASSERT_EQ(image.grid.rows, near.grid.rows);
  ASSERT_EQ(image.grid.cols, near.grid.cols);
  for (auto layer :
       {&SarImage::single, &SarImage::doubles, &SarImage::intensity, &SarImage::dominant}) {
    float top = 0, diff = 0;
    for (std::size_t i = 0; i < (near.*layer).size(); ++i) {
      top = std::max(top, (near.*layer)[i]);
      diff = std::max(diff, std::abs((near.*layer)[i] - (image.*layer)[i]));
    }
    ASSERT_GT(top, 0);
    EXPECT_LE(diff, 1e-4f * top);
  }
  EXPECT_NEAR(sum(image.doubles), sum(near.doubles), 1e-5 * sum(near.doubles));
}

TEST(Bounces, ExtremeIncidencesStayFinite) {
  GableScene scene;
  for (double incidence : {0.5, 89.5})
    for (const char* method : {"traced", "mirror"}) {
      SensorConfig sensor = scene.sensor;
      sensor.incidenceDeg = incidence;
      sensor.bounceMethod = method;
      sensor.maxBounces = method == std::string("traced") ? 5 : 2;
      sensor.azimuthSpacingM = sensor.rangeSpacingM = 1;
      sensor.summation = "coherent";
      RenderStats stats;
      const SarImage image = renderer().render(scene.mesh, sensor, &stats);
      for (int level = 1; level <= sensor.maxBounces; ++level)
        for (float v : *image.bounceLayer(level)) ASSERT_TRUE(std::isfinite(v)) << incidence;
      for (float v : image.intensity) ASSERT_TRUE(std::isfinite(v)) << incidence;
      for (float v : image.dominant) ASSERT_TRUE(std::isfinite(v)) << incidence;
      for (double e : stats.energyPerBounce) EXPECT_TRUE(std::isfinite(e)) << incidence;
      EXPECT_GT(stats.energyPerBounce[0], 0);
    }
}

TEST(Bounces, AutoMethodSaysWhichAndWhy) {
  GableScene scene;  // one building: no facing steep faces
  SensorConfig sensor = scene.sensor;
  sensor.bounceMethod = "auto";
  RenderStats stats;
  renderer().render(scene.mesh, sensor, &stats);
  EXPECT_EQ(stats.bounceMethod, "mirror");
  EXPECT_EQ(stats.bounceReason.rfind("auto: none of ", 0), 0u) << stats.bounceReason;
  TriangleMesh street;  // two facades facing each other 10 m apart
  addRectangle(street, 0, 0, 200, 60, 0, 0);
  addBox(street, 80, 10, 90, 50, 20, 1);
  addBox(street, 100, 10, 120, 50, 40, 1);
  renderer().render(street, sensor, &stats);
  EXPECT_EQ(stats.bounceMethod, "traced");
  EXPECT_NE(stats.bounceReason.find("steep faces see another steep face"), std::string::npos)
      << stats.bounceReason;
  sensor.maxBounces = 3;
  renderer().render(scene.mesh, sensor, &stats);
  EXPECT_EQ(stats.bounceMethod, "traced");
  EXPECT_EQ(stats.bounceReason, "auto: max_bounces 3 needs traced paths");
}

TEST(Bounces, SensorKeysAreCheckedNamingTheKey) {
  auto error = [](const char* text) {
    try {
      parseSensor(nlohmann::json::parse(text), "s.json");
    } catch (const Error& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  EXPECT_EQ(error(R"({"incidence_deg": 30, "max_bounces": 6})"),
            "s.json: key 'max_bounces': 6 is out of range (1 <= max_bounces <= 5)");
  EXPECT_EQ(error(R"({"incidence_deg": 30, "max_bounces": 2.5})"),
            "s.json: key 'max_bounces': expected an integer (number)");
  EXPECT_EQ(error(R"({"incidence_deg": 30, "bounce_method": "rays"})"),
            "s.json: key 'bounce_method': 'rays' is not \"mirror\", \"traced\" or \"auto\"");
  EXPECT_EQ(error(R"({"incidence_deg": 30, "max_bounces": 3})"),
            "s.json: key 'bounce_method': \"mirror\" models the double bounce only; max_bounces "
            "3 needs \"traced\" or \"auto\"");
  EXPECT_EQ(error(R"({"incidence_deg": 30, "summation": "phase"})"),
            "s.json: key 'summation': 'phase' is not \"incoherent\" or \"coherent\"");
  EXPECT_EQ(error(R"({"incidence_deg": 30, "double_bounce": false, "max_bounces": 3})"),
            "s.json: key 'max_bounces': 3 contradicts 'double_bounce': false (use max_bounces 1)");
  const SensorConfig s =
      parseSensor(nlohmann::json::parse(R"({"incidence_deg": 30, "max_bounces": 4,
        "bounce_method": "traced", "summation": "coherent"})"),
                  "s.json");
  EXPECT_EQ(s.bounces(), 4);
  const SensorConfig again = parseSensor(s.toJson(), "again");
  EXPECT_EQ(again.maxBounces, 4);
  EXPECT_EQ(again.bounceMethod, "traced");
  EXPECT_EQ(again.summation, "coherent");
  const SensorConfig off =
      parseSensor(nlohmann::json::parse(R"({"incidence_deg": 30, "max_bounces": 1})"), "s");
  EXPECT_FALSE(off.doubleBounce);
  EXPECT_EQ(parseSensor(off.toJson(), "again").bounces(), 1);
}

}  // namespace
}  // namespace lisar
