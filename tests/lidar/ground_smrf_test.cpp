// Ground filtering: raster morphology, SMRF and PMF on synthetic scenes with exact ground truth,
// the class rules, the error measures, and the extremes (one point, flat, steep, a 200 m roof).
#include <cmath>
#include <random>

#include "lisar/core/error.hpp"
#include "lisar/lidar/ground.hpp"
#include "lisar/lidar/ground_grid.hpp"
#include "lisar/lidar/ground_testscene.hpp"
#include "test_support.hpp"

namespace lisar {
namespace {

TEST(GroundGrid, DilatingOnePointGivesTheOctagonOfRadius3) {
  const int n = 9;
  std::vector<float> v(n * n, 0.0f), out;
  v[4 * n + 4] = 1.0f;
  for (int k = 1; k <= 3; ++k) {  // cross, square, cross
    grid::dilateStep(v, out, n, n, k);
    v.swap(out);
  }
  int count = 0;
  for (int r = 0; r < n; ++r)
    for (int c = 0; c < n; ++c) {
      const int dx = std::abs(c - 4), dy = std::abs(r - 4);
      const bool expected = std::max(dx, dy) <= 3 && dx + dy <= 4;
      EXPECT_EQ(v[r * n + c] == 1.0f, expected) << c << "," << r;
      count += v[r * n + c] == 1.0f;
    }
  EXPECT_EQ(count, 37);
}

TEST(GroundGrid, OpeningRemovesNarrowBumpsAndKeepsPlanes) {
  const int n = 30;
  std::vector<float> v(n * n);
  for (int r = 0; r < n; ++r)
    for (int c = 0; c < n; ++c) v[r * n + c] = 0.2f * c - 0.1f * r;
  std::vector<float> bumped = v;
  for (int r = 10; r < 13; ++r)
    for (int c = 10; c < 13; ++c) bumped[r * n + c] += 5.0f;  // 3x3 bump
  const std::vector<float> opened = grid::open(bumped, n, n, 2);
  for (int r = 4; r < n - 4; ++r)
    for (int c = 4; c < n - 4; ++c) {
      const bool nearBump = r >= 6 && r < 17 && c >= 6 && c < 17;
      if (!nearBump) {
        EXPECT_NEAR(opened[r * n + c], v[r * n + c], 1e-5) << c << "," << r;
      }
      EXPECT_LE(opened[r * n + c], bumped[r * n + c]);  // an opening never raises
    }
  for (int r = 10; r < 13; ++r)
    for (int c = 10; c < 13; ++c) EXPECT_LT(opened[r * n + c], v[r * n + c] + 1.0f);  // removed
  // Radius 1 (a cross, 3 cells wide) fits into the bump: it stays.
  EXPECT_GT(grid::open(bumped, n, n, 1)[11 * n + 11], v[11 * n + 11] + 4.5f);
}

TEST(GroundGrid, InpaintKeepsDataAndFillsConstantsExactly) {
  const int n = 16;
  std::vector<float> v(n * n, 7.5f);
  for (int r = 3; r < 12; ++r)
    for (int c = 2; c < 9; ++c) v[r * n + c] = NAN;
  ASSERT_TRUE(grid::inpaint(v, n, n));
  for (float x : v) EXPECT_FLOAT_EQ(x, 7.5f);

  std::vector<float> ramp(n * n);
  for (int r = 0; r < n; ++r)
    for (int c = 0; c < n; ++c) ramp[r * n + c] = float(c);
  std::vector<float> holed = ramp;
  for (int r = 4; r < 10; ++r)
    for (int c = 4; c < 10; ++c) holed[r * n + c] = NAN;
  ASSERT_TRUE(grid::inpaint(holed, n, n));
  for (int r = 0; r < n; ++r)
    for (int c = 0; c < n; ++c) {
      const float filled = holed[r * n + c];
      if (r < 4 || r >= 10 || c < 4 || c >= 10) {
        EXPECT_EQ(filled, ramp[r * n + c]);  // data kept
        continue;
      }
      EXPECT_GE(filled, 3.0f - 1e-4f);  // maximum principle: within the hole's border values
      EXPECT_LE(filled, 10.0f + 1e-4f);
      EXPECT_NEAR(filled, ramp[r * n + c], 1.5f) << c << "," << r;
    }
  std::vector<float> none(4, NAN);
  EXPECT_FALSE(grid::inpaint(none, 2, 2));
  EXPECT_TRUE(std::isnan(none[0]));
}

TEST(GroundGrid, SlopeOfAPlaneIsExact) {
  const int n = 5;
  std::vector<float> v(n * n);
  for (int r = 0; r < n; ++r)
    for (int c = 0; c < n; ++c) v[r * n + c] = 0.3f * 2 * c + 0.4f * 2 * r;  // cell = 2
  for (float s : grid::slope(v, n, n, 2.0)) EXPECT_NEAR(s, 0.5, 1e-6);
}

TEST(GroundErrors, TypeOneTypeTwoAndTotalByDefinition) {
  const GroundErrors e = compareGround({1, 1, 0, 0, 0}, {1, 0, 1, 0, 0});
  EXPECT_EQ(e.referenceGround, 2u);
  EXPECT_EQ(e.referenceObject, 3u);
  EXPECT_DOUBLE_EQ(e.typeI(), 0.5);
  EXPECT_DOUBLE_EQ(e.typeII(), 1.0 / 3.0);
  EXPECT_DOUBLE_EQ(e.total(), 0.4);
  const GroundErrors only = compareGround({1, 1, 0, 0, 0}, {1, 0, 1, 0, 0}, {1, 1, 0, 1, 1});
  EXPECT_DOUBLE_EQ(only.typeII(), 0.0);
  EXPECT_DOUBLE_EQ(only.total(), 0.25);
}

TEST(GroundClasses, GroundIsTwoOthersKeepTheirNonGroundClass) {
  PointCloud cloud;
  cloud.resize(5);
  cloud.classification = {0, 2, 6, 2, 5};
  applyGroundClasses(cloud, {1, 0, 0, 1, 0});
  EXPECT_EQ(cloud.classification, (std::vector<std::uint8_t>{2, 1, 6, 2, 5}));
  PointCloud bare;  // no classification array yet
  bare.resize(2);
  applyGroundClasses(bare, {0, 1});
  EXPECT_EQ(bare.classification, (std::vector<std::uint8_t>{1, 2}));
}

TEST(GroundCandidates, LastAndOnlyReturnsWithoutNoise) {
  PointCloud cloud;
  cloud.resize(5);
  cloud.returnNumber = {1, 2, 1, 1, 1};
  cloud.numberOfReturns = {2, 2, 1, 1, 3};
  cloud.classification = {1, 1, 7, 18, 1};
  EXPECT_EQ(groundCandidates(cloud, false), (std::vector<std::uint8_t>{0, 1, 0, 0, 0}));
  EXPECT_EQ(groundCandidates(cloud, true), (std::vector<std::uint8_t>{1, 1, 0, 0, 1}));
}

GroundTestScene townScene() {
  GroundTestScene s;
  s.width = 120;
  s.depth = 120;
  s.boxes = {{10, 10, 30, 30, 10}, {50, 20, 80, 35, 6}, {60, 60, 95, 90, 15}, {20, 70, 24, 74, 3}};
  return s;
}

TEST(Smrf, SeparatesBoxesFromTerrainOnASyntheticTown) {
  const PointCloud cloud = makeGroundTestScene(townScene());
  const std::vector<std::uint8_t> truth = groundTruthOf(cloud);
  const auto ground = smrfGround(cloud, groundCandidates(cloud, false), SmrfOptions{});
  const GroundErrors e = compareGround(truth, ground);
  EXPECT_LT(e.typeI(), 0.01) << "Type I";
  EXPECT_LT(e.typeII(), 0.01) << "Type II";
}

TEST(Smrf, SameResultInFeetAndAtUtmCoordinates) {
  GroundTestScene s = townScene();
  const PointCloud metres = makeGroundTestScene(s);
  const auto reference = smrfGround(metres, groundCandidates(metres, false), {});
  s.originX = 500000;
  s.originY = 5400000;
  const PointCloud utm = makeGroundTestScene(s);
  EXPECT_EQ(smrfGround(utm, groundCandidates(utm, false), {}), reference);
  // The same scene in international feet (EPSG:2994, NAD83(HARN) / Oregon GIC Lambert (ft)).
  PointCloud feet = metres;
  feet.crs = Crs::fromEpsg(2994);
  ASSERT_NEAR(feet.crs.horizontalToMetre(), 0.3048, 1e-9);
  for (std::size_t i = 0; i < feet.size(); ++i) {
    feet.x[i] /= 0.3048;
    feet.y[i] /= 0.3048;
    feet.z[i] /= 0.3048;
  }
  const GroundErrors e =
      compareGround(reference, smrfGround(feet, groundCandidates(feet, false), {}));
  EXPECT_LT(e.total(), 0.002);  // identical up to float rounding at cell borders
}

TEST(Smrf, SteepSlopeStaysGround) {
  GroundTestScene s;
  s.width = 80;
  s.depth = 80;
  s.slopeX = 0.5;  // 26.6 degrees
  s.slopeY = 0.2;
  s.boxes = {{30, 30, 50, 50, 12}};
  const PointCloud cloud = makeGroundTestScene(s);
  const GroundErrors e =
      compareGround(groundTruthOf(cloud), smrfGround(cloud, groundCandidates(cloud, false), {}));
  EXPECT_LT(e.typeI(), 0.02);
  EXPECT_LT(e.typeII(), 0.01);
}

TEST(Smrf, OnePointAndAFlatCloudAreAllGround) {
  PointCloud one;
  one.x = {3.0};
  one.y = {4.0};
  one.z = {5.0};
  EXPECT_EQ(smrfGround(one, {1}, {}), (std::vector<std::uint8_t>{1}));
  GroundTestScene s;
  s.width = 30;
  s.depth = 30;
  s.noise = 0;
  const PointCloud flat = makeGroundTestScene(s);
  const auto ground = smrfGround(flat, groundCandidates(flat, false), {});
  EXPECT_EQ(std::count(ground.begin(), ground.end(), 1), std::ptrdiff_t(flat.size()));
}

TEST(Smrf, NonCandidatesAndNonFiniteCoordinatesAreNeverGround) {
  GroundTestScene s;
  s.width = 20;
  s.depth = 20;
  PointCloud cloud = makeGroundTestScene(s);
  std::vector<std::uint8_t> candidates(cloud.size(), 1);
  candidates[5] = 0;
  cloud.z[7] = NAN;
  const auto ground = smrfGround(cloud, candidates, {});
  EXPECT_EQ(ground[5], 0);
  EXPECT_EQ(ground[7], 0);
  EXPECT_EQ(ground[6], 1);
}

// The classic failure: a roof larger than the window is taken for ground. With a window radius
// that covers it (> 100 m for 200 m x 200 m) it is not. The roof is 25 m high: higher than
// slope x half-width = 15 m, which SMRF needs to call it an object at all.
TEST(Smrf, Flat200mRoofNeedsAWindowThatCoversIt) {
  GroundTestScene s;
  s.width = 400;
  s.depth = 400;
  s.spacing = 1.5;
  s.boxes = {{100, 100, 300, 300, 25}};
  const PointCloud cloud = makeGroundTestScene(s);
  const std::vector<std::uint8_t> truth = groundTruthOf(cloud);
  const auto candidates = groundCandidates(cloud, false);
  SmrfOptions covering;
  covering.cell = 2.0;
  covering.maxWindow = 110.0;
  const GroundErrors good = compareGround(truth, smrfGround(cloud, candidates, covering));
  EXPECT_LT(good.typeII(), 0.001);
  EXPECT_LT(good.typeI(), 0.01);
  SmrfOptions small = covering;
  small.maxWindow = 18.0;
  const GroundErrors bad = compareGround(truth, smrfGround(cloud, candidates, small));
  EXPECT_GT(bad.typeII(), 0.9);  // the failure this option exists for
}

TEST(Smrf, RejectsBadOptionsByName) {
  PointCloud one;
  one.x = {0};
  one.y = {0};
  one.z = {0};
  SmrfOptions o;
  o.cell = 0;
  try {
    smrfGround(one, {1}, o);
    FAIL();
  } catch (const Error& e) {
    EXPECT_STREQ(e.what(), "smrf: cell must be > 0 (got 0)");
  }
}

TEST(Pmf, PclFilterSeparatesABox) {
  GroundTestScene s;
  s.width = 60;
  s.depth = 60;
  s.spacing = 0.7;
  s.boxes = {{20, 20, 40, 40, 8}};
  const PointCloud cloud = makeGroundTestScene(s);
  const GroundErrors e =
      compareGround(groundTruthOf(cloud), pmfGround(cloud, groundCandidates(cloud, false), {}));
  EXPECT_LT(e.typeI(), 0.05);
  EXPECT_LT(e.typeII(), 0.02);
}

TEST(ClassifyGround, AutoUsesTheFileClassesWhenThereAreEnough) {
  PointCloud cloud = makeGroundTestScene(townScene());
  for (std::size_t i = 0; i < cloud.size(); i += 3) cloud.classification[i] = 1;  // mislabel
  const GroundResult fromClass = classifyGround(cloud, {});
  EXPECT_EQ(fromClass.methodUsed, GroundMethod::Class);
  for (std::size_t i = 0; i < cloud.size(); ++i)
    ASSERT_EQ(fromClass.isGround[i], cloud.classification[i] == 2);
  // No class 2 at all: auto runs SMRF; --method class is an error.
  for (auto& c : cloud.classification) c = c == 2 ? 1 : c;
  const GroundResult fromSmrf = classifyGround(cloud, {});
  EXPECT_EQ(fromSmrf.methodUsed, GroundMethod::Smrf);
  EXPECT_GT(fromSmrf.groundCount, cloud.size() / 2);
  GroundOptions byClass;
  byClass.method = GroundMethod::Class;
  try {
    classifyGround(cloud, byClass);
    FAIL();
  } catch (const Error& e) {
    EXPECT_STREQ(e.what(),
                 "ground: --method class: the cloud has no class-2 (ground) points; use smrf");
  }
}

TEST(ClassifyGround, EmptyCloudAndNoCandidatesAreErrors) {
  EXPECT_THROW(classifyGround(PointCloud{}, {}), Error);
  PointCloud noise;
  noise.resize(2);
  noise.classification = {7, 7};
  GroundOptions o;
  o.method = GroundMethod::Smrf;
  try {
    classifyGround(noise, o);
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("no ground candidates"), std::string::npos);
  }
  EXPECT_EQ(groundMethodFromString("pmf"), GroundMethod::Pmf);
  EXPECT_THROW(groundMethodFromString("csf"), Error);
}

}  // namespace
}  // namespace lisar

namespace lisar {
namespace {

TEST(GroundGrid, SquareFiltersMatchBruteForce) {
  const int cols = 23, rows = 17;
  std::vector<float> values(cols * rows);
  std::mt19937 rng(7);
  std::uniform_real_distribution<float> u(-5, 5);
  for (float& x : values) x = u(rng);
  for (int radius : {1, 2, 5, 12, 30}) {
    std::vector<float> eroded, dilated;
    grid::erodeSquare(values, eroded, cols, rows, radius);
    grid::dilateSquare(values, dilated, cols, rows, radius);
    for (int r = 0; r < rows; ++r)
      for (int c = 0; c < cols; ++c) {
        float lo = INFINITY, hi = -INFINITY;
        for (int rr = std::max(0, r - radius); rr <= std::min(rows - 1, r + radius); ++rr)
          for (int cc = std::max(0, c - radius); cc <= std::min(cols - 1, c + radius); ++cc) {
            lo = std::min(lo, values[rr * cols + cc]);
            hi = std::max(hi, values[rr * cols + cc]);
          }
        ASSERT_EQ(eroded[r * cols + c], lo) << radius << " " << c << "," << r;
        ASSERT_EQ(dilated[r * cols + c], hi) << radius << " " << c << "," << r;
      }
  }
}

}  // namespace
}  // namespace lisar
