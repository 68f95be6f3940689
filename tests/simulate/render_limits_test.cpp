// The render cost estimate (render_limits.hpp) against the renderer's own lattice, and the
// grazing-incidence refusal (issue 20, case 2).
#include "lisar/simulate/render_limits.hpp"

#include <gtest/gtest.h>

#include <cmath>

#include "lisar/core/error.hpp"
#include "lisar/simulate/renderer.hpp"

namespace lisar {
namespace {

// 80 m x 60 m of ground with a 20 m box on it.
TriangleMesh groundAndBox() {
  TriangleMesh m;
  auto quad = [&](Vec3 a, Vec3 b, Vec3 c, Vec3 d) {
    const auto base = static_cast<std::uint32_t>(m.vertices.size());
    m.vertices.insert(m.vertices.end(), {a, b, c, d});
    m.faces.push_back({base, base + 1, base + 2});
    m.faces.push_back({base, base + 2, base + 3});
  };
  quad({0, 0, 0}, {80, 0, 0}, {80, 60, 0}, {0, 60, 0});
  const double x0 = 30, x1 = 50, y0 = 20, y1 = 40, h = 20;
  quad({x0, y0, 0}, {x0, y0, h}, {x0, y1, h}, {x0, y1, 0});
  quad({x1, y0, 0}, {x1, y1, 0}, {x1, y1, h}, {x1, y0, h});
  quad({x0, y0, 0}, {x1, y0, 0}, {x1, y0, h}, {x0, y0, h});
  quad({x0, y1, 0}, {x0, y1, h}, {x1, y1, h}, {x1, y1, 0});
  quad({x0, y0, h}, {x1, y0, h}, {x1, y1, h}, {x0, y1, h});
  return m;
}

SensorConfig sensorAt(double incidence) {
  SensorConfig s;
  s.incidenceDeg = incidence;
  s.headingDeg = 10;
  s.azimuthSpacingM = s.rangeSpacingM = 1.0;
  s.speckle = false;
  return s;
}

TEST(RenderLimits, EstimateIsTheRenderersLattice) {
  auto renderer = makeGlSarRenderer();
  const TriangleMesh mesh = groundAndBox();
  for (const double incidence : {20.0, 35.0, 60.0, 85.0, 89.5}) {
    for (const bool doubleBounce : {false, true}) {
      SensorConfig s = sensorAt(incidence);
      s.doubleBounce = doubleBounce;
      RenderStats stats;
      const SarImage image = renderer->render(mesh, s, &stats);
      const RenderCost cost = estimateRenderCost(mesh, s);
      EXPECT_EQ(cost.gridRows, image.grid.rows) << incidence;
      EXPECT_EQ(cost.gridCols, image.grid.cols) << incidence;
      EXPECT_EQ(cost.viewCols, double(stats.viewCols)) << incidence;
      EXPECT_EQ(cost.viewRows, double(stats.viewRows)) << incidence;
    }
  }
}

TEST(RenderLimits, GrazingIncidenceIsRefusedNamingTheLargestThatFits) {
  const TriangleMesh mesh = groundAndBox();
  // 0.25 m pixels, 4 samples per pixel and axis: the boundary lies below 89.999 deg.
  auto sensorAt = [](double incidence) {
    SensorConfig s = lisar::sensorAt(incidence);
    s.azimuthSpacingM = s.rangeSpacingM = 0.25;
    s.oversampling = 4;
    return s;
  };
  const double largest = largestIncidenceWithinLimit(mesh, sensorAt(89.9999));
  ASSERT_GT(largest, 89.0);
  ASSERT_LT(largest, 89.999);
  // The boundary: `largest` fits, 0.01 deg more does not.
  const RenderCost at = estimateRenderCost(mesh, sensorAt(largest));
  const RenderCost above = estimateRenderCost(mesh, sensorAt(largest + 0.001));
  EXPECT_LE(at.samples(), at.sampleLimit());
  EXPECT_GT(above.samples(), above.sampleLimit());
  EXPECT_NO_THROW(checkRenderCost(mesh, sensorAt(largest)));
  try {
    checkRenderCost(mesh, sensorAt(89.9999));
    FAIL() << "89.9999 deg was accepted";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find(
                  concat("the largest incidence that fits this scene is ", largest, " deg")),
              std::string::npos)
        << e.what();
  }
  // Coarser sampling moves the boundary towards grazing.
  SensorConfig coarse = sensorAt(89.9999);
  coarse.azimuthSpacingM = coarse.rangeSpacingM = 1;
  EXPECT_GT(largestIncidenceWithinLimit(mesh, coarse), largest);
}

TEST(RenderLimits, ImageMemoryIsCheckedAgainstTheAvailableMemory) {
  SensorConfig s = sensorAt(35);
  s.rows = 16000, s.cols = 16000, s.azimuth0M = 0, s.range0M = 0;
  const RenderCost cost = estimateRenderCost(groundAndBox(), s);
  EXPECT_DOUBLE_EQ(cost.bytes(), 16000.0 * 16000.0 * kRenderBytesPerCell);
  ::setenv("LISAR_MEMORY_LIMIT", "1G", 1);
  EXPECT_THROW(checkRenderCost(groundAndBox(), s), Error);
  ::unsetenv("LISAR_MEMORY_LIMIT");
}

}  // namespace
}  // namespace lisar
