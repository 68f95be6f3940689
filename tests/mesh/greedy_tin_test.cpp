// Greedy-insertion TIN: exact shapes, true error against an independent brute-force
// interpolation, nodata, budget, vertex removal and the extremes.
#include "lisar/mesh/greedy_tin.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>
#include <set>

#include "lisar/core/error.hpp"
#include "lisar/mesh/synthetic_city.hpp"
#include "test_support.hpp"

namespace lisar {
namespace {

constexpr float kNan = std::numeric_limits<float>::quiet_NaN();

// Max |TIN - h| over every valid sample by point location (independent of the rasterizer).
double bruteForceMaxError(const PixelTin& tin, const std::vector<float>& h) {
  double worst = 0;
  for (int r = 0; r < tin.rows; ++r)
    for (int c = 0; c < tin.cols; ++c) {
      const float v = h[std::size_t(r) * tin.cols + c];
      if (std::isnan(v)) continue;
      const double z = interpolateTin(tin, c, r);
      EXPECT_FALSE(std::isnan(z)) << "sample " << c << "," << r << " not covered";
      worst = std::max(worst, std::fabs(z - v));
    }
  return worst;
}

double signedArea2(const PixelTin& tin, const std::array<std::uint32_t, 3>& f) {
  const auto a = tin.points[f[0]], b = tin.points[f[1]], c = tin.points[f[2]];
  return double(b[0] - a[0]) * (c[1] - a[1]) - double(b[1] - a[1]) * (c[0] - a[0]);
}

TEST(GreedyTin, FlatRasterGivesTwoTrianglesEvenAtZeroTolerance) {
  std::vector<float> h(37 * 23, 12.5f);
  for (double m : {0.0, 0.1, 5.0}) {
    GreedyTinOptions o;
    o.maxError = m;
    const PixelTin tin = greedyTin(h.data(), 37, 23, o);
    EXPECT_EQ(tin.triangles.size(), 2u);
    EXPECT_EQ(tin.points.size(), 4u);
    EXPECT_EQ(measureTinError(tin, h.data()).maxError, 0.0);
  }
}

TEST(GreedyTin, TiltedPlaneIsExactWithTwoTriangles) {
  const int cols = 50, rows = 40;
  std::vector<float> h(cols * rows);
  for (int r = 0; r < rows; ++r)
    for (int c = 0; c < cols; ++c) h[r * cols + c] = float(100 + 0.25 * c - 0.5 * r);
  GreedyTinOptions o;
  o.maxError = 0.0;
  const PixelTin tin = greedyTin(h.data(), cols, rows, o);
  EXPECT_EQ(tin.triangles.size(), 2u);
  EXPECT_LT(measureTinError(tin, h.data()).maxError, 1e-9);
}

TEST(GreedyTin, TrianglesTileTheExtentPositively) {
  SyntheticCityOptions city;
  city.cols = 200, city.rows = 150, city.buildings = 6, city.seed = 3;
  const RasterF dsm = syntheticCity(city);
  GreedyTinOptions o;
  o.maxError = 0.5;
  const PixelTin tin = greedyTin(dsm.values.data(), dsm.cols, dsm.rows, o);
  double area = 0;
  for (const auto& f : tin.triangles) {
    const double a2 = signedArea2(tin, f);
    EXPECT_GT(a2, 0);
    area += a2 / 2;
  }
  EXPECT_DOUBLE_EQ(area, double(dsm.cols - 1) * (dsm.rows - 1));
  const TinErrorReport e = measureTinError(tin, dsm.values.data());
  EXPECT_EQ(e.covered, std::size_t(dsm.cols) * dsm.rows);  // every sample exactly once
  EXPECT_EQ(e.samples, std::size_t(dsm.cols) * dsm.rows);
  // T = 2V - 2 - (border vertices) for a triangulated rectangle.
  std::size_t border = 0;
  for (const auto& p : tin.points)
    border += (p[0] == 0 || p[1] == 0 || p[0] == dsm.cols - 1 || p[1] == dsm.rows - 1) ? 1 : 0;
  EXPECT_EQ(tin.triangles.size(), 2 * tin.points.size() - 2 - border);
}

TEST(GreedyTin, TrueErrorWithinBoundAtEverySampleOfACity) {
  SyntheticCityOptions city;
  city.cols = 96, city.rows = 80, city.buildings = 4, city.minSide = 8, city.maxSide = 20;
  city.seed = 11;
  const RasterF dsm = syntheticCity(city);
  for (double m : {0.1, 0.5, 2.0}) {
    GreedyTinOptions o;
    o.maxError = m;
    const PixelTin tin = greedyTin(dsm.values.data(), dsm.cols, dsm.rows, o);
    const double brute = bruteForceMaxError(tin, dsm.values);
    const TinErrorReport e = measureTinError(tin, dsm.values.data());
    EXPECT_LE(brute, m);
    EXPECT_NEAR(e.maxError, brute, 1e-9);
    EXPECT_GT(tin.triangles.size(), 2u);
  }
}

TEST(GreedyTin, SingleSpikeBecomesAVertexAndStaysLocal) {
  const int cols = 64, rows = 48;
  std::vector<float> h(cols * rows, 0.0f);
  h[17 * cols + 30] = 10.0f;
  GreedyTinOptions o;
  o.maxError = 0.5;
  const PixelTin tin = greedyTin(h.data(), cols, rows, o);
  bool spikeIsVertex = false;
  for (std::size_t i = 0; i < tin.points.size(); ++i)
    if (tin.points[i][0] == 30 && tin.points[i][1] == 17) {
      spikeIsVertex = true;
      EXPECT_EQ(tin.heights[i], 10.0f);
    }
  EXPECT_TRUE(spikeIsVertex);
  EXPECT_LE(bruteForceMaxError(tin, h), 0.5);
  // The spike's pyramid must be confined to its 3 x 3 neighbourhood: only a handful of
  // vertices, all within 1 sample of the spike or on the corners/border.
  EXPECT_LE(tin.triangles.size(), 24u);
  EXPECT_NEAR(interpolateTin(tin, 30, 19), 0.0, 0.5);
}

TEST(GreedyTin, NodataPutsNoConstraintAndNeverBecomesAVertex) {
  SyntheticCityOptions city;
  city.cols = 80, city.rows = 60, city.buildings = 3, city.seed = 5;
  RasterF dsm = syntheticCity(city);
  std::vector<float> h = dsm.values;
  for (int r = 20; r < 45; ++r)
    for (int c = 10; c < 50; ++c) h[r * 80 + c] = kNan;
  h[0] = kNan;  // a nodata corner takes its nearest valid neighbour's height
  GreedyTinOptions o;
  o.maxError = 0.25;
  const PixelTin tin = greedyTin(h.data(), 80, 60, o);
  for (std::size_t i = 0; i < tin.points.size(); ++i) {
    const auto p = tin.points[i];
    const float v = h[std::size_t(p[1]) * 80 + p[0]];
    if (p[0] == 0 && p[1] == 0) {
      EXPECT_EQ(tin.heights[i], h[1]);  // (1, 0) is the nearest valid sample
    } else {
      EXPECT_FALSE(std::isnan(v)) << "vertex on nodata at " << p[0] << "," << p[1];
    }
  }
  EXPECT_LE(bruteForceMaxError(tin, h), 0.25);
  const TinErrorReport e = measureTinError(tin, h.data());
  EXPECT_EQ(e.samples, std::size_t(80 * 60 - 25 * 40 - 1));
}

TEST(GreedyTin, AllNodataIsAnError) {
  std::vector<float> h(9, kNan);
  EXPECT_THROW(greedyTin(h.data(), 3, 3, {}), Error);
}

TEST(GreedyTin, TooSmallRasterIsAClearError) {
  std::vector<float> h(1, 1.0f);
  try {
    greedyTin(h.data(), 1, 1, {});
    FAIL() << "no error";
  } catch (const Error& e) {
    EXPECT_STREQ(e.what(), "greedy TIN: the raster is 1 x 1 samples; a TIN needs at least 2 x 2");
  }
  std::vector<float> h4 = {0, 1, 2, 5};
  GreedyTinOptions o;
  o.maxError = 0;
  const PixelTin tin = greedyTin(h4.data(), 2, 2, o);
  EXPECT_EQ(tin.triangles.size(), 2u);
}

TEST(GreedyTin, NegativeToleranceIsAnError) {
  std::vector<float> h(4, 0.0f);
  GreedyTinOptions o;
  o.maxError = -1;
  EXPECT_THROW(greedyTin(h.data(), 2, 2, o), Error);
}

TEST(GreedyTin, BudgetStopsAndReportsTheTrueErrorReached) {
  SyntheticCityOptions city;
  city.cols = 128, city.rows = 128, city.buildings = 8, city.seed = 2;
  const RasterF dsm = syntheticCity(city);
  GreedyTinOptions o;
  o.maxError = 0.01;
  o.maxTriangles = 40;
  GreedyTinStats stats;
  const PixelTin tin = greedyTin(dsm.values.data(), 128, 128, o, &stats);
  EXPECT_TRUE(stats.budgetReached);
  EXPECT_LE(tin.triangles.size(), 40u);
  EXPECT_GE(tin.triangles.size(), 38u);
  // The greedy's worst queued error is the max over every triangle's exact worst sample.
  EXPECT_NEAR(stats.errorReached, measureTinError(tin, dsm.values.data()).maxError, 1e-9);
  EXPECT_GT(stats.errorReached, 0.01);
}

TEST(GreedyTin, VertexRemovalNeverAddsTrianglesAndKeepsTheBound) {
  SyntheticCityOptions city;
  city.cols = 128, city.rows = 128, city.buildings = 6, city.seed = 9;
  const RasterF dsm = syntheticCity(city);
  GreedyTinOptions with, without;
  with.maxError = without.maxError = 0.5;
  without.removeRedundant = false;
  GreedyTinStats stats;
  const PixelTin a = greedyTin(dsm.values.data(), 128, 128, with, &stats);
  const PixelTin b = greedyTin(dsm.values.data(), 128, 128, without);
  EXPECT_EQ(a.triangles.size() + 2 * stats.removedVertices, b.triangles.size());
  EXPECT_GT(stats.removedVertices, 0u);
  EXPECT_LE(bruteForceMaxError(a, dsm.values), 0.5);
  EXPECT_LE(bruteForceMaxError(b, dsm.values), 0.5);
}

TEST(GreedyTin, NoiseAgainstTolerance) {
  // A plane plus Gaussian noise (sigma 0.1). At M >= 2 max|noise| two triangles provably
  // suffice (corner noise interpolates to at most max|noise|, plus the sample's own); at
  // M = 4 sigma the mesh stays coarse; at M = sigma it chases the noise.
  const int n = 128;
  std::mt19937 rng(7);
  std::normal_distribution<float> noise(0.0f, 0.1f);
  std::vector<float> h(n * n);
  float maxNoise = 0;
  for (int r = 0; r < n; ++r)
    for (int c = 0; c < n; ++c) {
      const float e = noise(rng);
      h[r * n + c] = 50.0f + 0.1f * c + e;
      maxNoise = std::max(maxNoise, std::fabs(h[r * n + c] - (50.0f + 0.1f * c)));
    }
  auto count = [&](double m) {
    GreedyTinOptions o;
    o.maxError = m;
    const PixelTin tin = greedyTin(h.data(), n, n, o);
    EXPECT_LE(measureTinError(tin, h.data()).maxError, m);
    return tin.triangles.size();
  };
  EXPECT_EQ(count(2.0 * maxNoise + 1e-4), 2u);
  const std::size_t at4Sigma = count(0.4), atSigma = count(0.1);
  EXPECT_LT(20 * at4Sigma, atSigma) << at4Sigma << " vs " << atSigma;
}

TEST(GreedyTin, BorderSeedsMakeSharedBordersIdentical) {
  // Two windows of one raster sharing column 63: their vertices on that column agree.
  SyntheticCityOptions city;
  city.cols = 127, city.rows = 70, city.buildings = 6, city.seed = 4;
  const RasterF dsm = syntheticCity(city);
  auto window = [&](int c0) {
    std::vector<float> w(64 * 70);
    for (int r = 0; r < 70; ++r)
      for (int c = 0; c < 64; ++c) w[r * 64 + c] = dsm.values[r * 127 + c0 + c];
    return w;
  };
  const std::vector<float> left = window(0), right = window(63);
  GreedyTinOptions o;
  o.maxError = 0.3;
  o.seedBorders = true;
  const PixelTin a = greedyTin(left.data(), 64, 70, o);
  const PixelTin b = greedyTin(right.data(), 64, 70, o);
  std::set<int> rowsA, rowsB;
  for (const auto& p : a.points)
    if (p[0] == 63) rowsA.insert(p[1]);
  for (const auto& p : b.points)
    if (p[0] == 0) rowsB.insert(p[1]);
  EXPECT_EQ(rowsA, rowsB);
  EXPECT_GT(rowsA.size(), 2u);
  EXPECT_LE(measureTinError(a, left.data()).maxError, 0.3);
  EXPECT_LE(measureTinError(b, right.data()).maxError, 0.3);
}

}  // namespace
}  // namespace lisar
