// Streaming (chunked) ground / DTM / normalize and the chunked LAS writer: the same points,
// classes, DTM and heights as the in-memory functions, with a chunk far smaller than the
// cloud; results independent of the thread count; the fast octagon dilation against the
// step-by-step one; SMRF on a crop gives the same classes as on the whole cloud in the
// interior.
#include <cmath>
#include <random>

#include "las_test_util.hpp"
#include "lisar/core/error.hpp"
#include "lisar/lidar/dtm.hpp"
#include "lisar/lidar/ground.hpp"
#include "lisar/lidar/ground_grid.hpp"
#include "lisar/lidar/ground_testscene.hpp"
#include "lisar/lidar/io.hpp"
#include "lisar/lidar/normalize.hpp"
#include "test_support.hpp"

namespace lisar {
namespace {

using test::TempDir;

GroundTestScene streamScene() {
  GroundTestScene s;
  s.width = 90;
  s.depth = 70;
  s.slopeX = 0.05;
  s.noise = 0.1;
  s.originX = 500000.25;  // not a multiple of the cell: the grid alignment matters
  s.originY = 5400000.5;
  s.boxes = {{10, 10, 30, 30, 10}, {50, 20, 80, 35, 6}, {40, 45, 60, 65, 12}};
  return s;
}

// The scene as a LAS file (returns, GPS time, an extra dimension: every field travels).
PointCloud sceneCloud() {
  PointCloud c = makeGroundTestScene(streamScene());
  c.crs = Crs::fromEpsg(32632);
  c.enableAllAttributes();
  for (std::size_t i = 0; i < c.size(); ++i) {
    c.intensity[i] = std::uint16_t(i % 4000);
    c.gpsTime[i] = 1e5 + 0.001 * double(i);
    c.pointSourceId[i] = 7;
    if (i % 9 == 0) c.returnNumber[i] = 1, c.numberOfReturns[i] = 2;  // not a candidate
    if (i % 5 == 0) c.classification[i] = 1;  // a class-2 share for auto, but not every one
  }
  c.extra.push_back({"tag", "a test tag", 5, {}, std::nullopt});
  c.extra.back().values.resize(c.size());
  for (std::size_t i = 0; i < c.size(); ++i) c.extra.back().values[i] = double(i % 1000);
  return c;
}

void expectSamePoints(const PointCloud& a, const PointCloud& b) {
  ASSERT_EQ(a.size(), b.size());
  for (std::size_t i = 0; i < a.size(); ++i) {
    ASSERT_NEAR(a.x[i], b.x[i], 1e-9) << i;
    ASSERT_NEAR(a.y[i], b.y[i], 1e-9) << i;
    ASSERT_NEAR(a.z[i], b.z[i], 1e-9) << i;
  }
  EXPECT_EQ(a.classification, b.classification);
  EXPECT_EQ(a.returnNumber, b.returnNumber);
  EXPECT_EQ(a.numberOfReturns, b.numberOfReturns);
  EXPECT_EQ(a.intensity, b.intensity);
  EXPECT_EQ(a.gpsTime, b.gpsTime);
  ASSERT_EQ(a.extra.size(), b.extra.size());
  for (std::size_t d = 0; d < a.extra.size(); ++d) {
    EXPECT_EQ(a.extra[d].name, b.extra[d].name);
    EXPECT_EQ(a.extra[d].values, b.extra[d].values) << a.extra[d].name;
  }
}

TEST(LasStreamWriter, ChunksGiveTheSameFileContentAsWriteLas) {
  TempDir dir;
  const PointCloud cloud = sceneCloud();
  writeLas(dir / "whole.las", cloud);
  {
    LasStreamWriter w(dir / "chunks.las", cloud);
    PointCloud part;
    part.crs = cloud.crs;
    readLasChunked(dir / "whole.las", 1234, [&](const PointCloud& chunk) { w.append(chunk); });
    EXPECT_EQ(w.pointCount(), cloud.size());
    w.finish();
  }
  const LasHeaderInfo a = readLasHeader(dir / "whole.las");
  const LasHeaderInfo b = readLasHeader(dir / "chunks.las");
  EXPECT_EQ(b.pointCount, cloud.size());
  EXPECT_EQ(a.pointsByReturn, b.pointsByReturn);
  for (int k = 0; k < 3; ++k) {
    EXPECT_EQ(a.min[k], b.min[k]);
    EXPECT_EQ(a.max[k], b.max[k]);
  }
  expectSamePoints(readPointCloud(dir / "whole.las"), readPointCloud(dir / "chunks.las"));
}

TEST(LasStreamWriter, ErrorsNameThePointAndLeaveNoFile) {
  TempDir dir;
  const auto path = dir / "bad.las";
  PointCloud layout;
  PointCloud chunk;
  chunk.x = {0, 1};
  chunk.y = {0, 1};
  chunk.z = {0, 1};
  {
    LasStreamWriter w(path, layout);
    w.append(chunk);
    chunk.z[1] = NAN;
    EXPECT_EQ(test::errorOf([&] { w.append(chunk); }), path.string() + ": point 3: z is nan");
  }
  EXPECT_FALSE(std::filesystem::exists(path));
  chunk.z[1] = 1;
  chunk.extra.push_back({"h", "", 9, {1, 2}, std::nullopt});
  {
    LasStreamWriter w(path, layout);
    EXPECT_EQ(test::errorOf([&] { w.append(chunk); }),
              path.string() + ": a chunk has 1 extra dimensions, the file was opened with 0");
  }
  EXPECT_FALSE(std::filesystem::exists(path));
}

TEST(GroundStream, ClassesDtmAndHeightsEqualTheInMemoryResults) {
  TempDir dir;
  writeLas(dir / "in.las", sceneCloud());
  const PointCloud cloud = readPointCloud(dir / "in.las");
  const std::size_t chunk = 777;  // far smaller than the ~25,000 points
  ASSERT_GT(cloud.size(), 20 * chunk);
  for (GroundMethod method : {GroundMethod::Smrf, GroundMethod::Auto, GroundMethod::Class}) {
    for (int meanPasses : {0, 1}) {
      if (method != GroundMethod::Smrf && meanPasses) continue;
      SCOPED_TRACE(toString(method) + " mean passes " + std::to_string(meanPasses));
      GroundOptions go;
      go.method = method;
      go.smrf.meanPasses = meanPasses;
      PointCloud memory = cloud;
      const GroundResult r = classifyGround(memory, go);
      applyGroundClasses(memory, r.isGround);
      std::vector<std::uint8_t> reference(cloud.size());
      for (std::size_t i = 0; i < cloud.size(); ++i) reference[i] = cloud.classification[i] == 2;
      const GroundErrors e = compareGround(reference, r.isGround);

      const GroundFileResult s =
          classifyGroundLasFile(dir / "in.las", dir / "ground.las", go, {}, true, chunk);
      EXPECT_EQ(s.methodUsed, r.methodUsed);
      EXPECT_EQ(s.points, cloud.size());
      EXPECT_EQ(s.candidates, r.candidates);
      EXPECT_EQ(s.groundCount, r.groundCount);
      EXPECT_EQ(s.comparison.groundRejected, e.groundRejected);
      EXPECT_EQ(s.comparison.objectAccepted, e.objectAccepted);
      const PointCloud streamed = readPointCloud(dir / "ground.las");
      expectSamePoints(memory, streamed);
    }
  }
  // DTM and normalize from the SMRF output.
  GroundOptions go;
  go.method = GroundMethod::Smrf;
  classifyGroundLasFile(dir / "in.las", dir / "ground.las", go, {}, false, chunk);
  PointCloud ground = readPointCloud(dir / "ground.las");
  for (DtmCellValue value : {DtmCellValue::Mean, DtmCellValue::Lowest, DtmCellValue::Adaptive}) {
    DtmOptions dopt;
    dopt.cellValue = value;
    if (value == DtmCellValue::Adaptive) {  // a narrower rule than the default, so it fires here
      dopt.roughRadius = 2;
      dopt.coverShare = 0.3;
    }
    DtmStats a, b;
    const RasterF memoryDtm = buildDtm(ground, dopt, nullptr, &a);
    const RasterF streamedDtm = buildDtmFromLas(dir / "ground.las", dopt, {}, &b, chunk);
    EXPECT_EQ(memoryDtm.cols, streamedDtm.cols);
    EXPECT_EQ(memoryDtm.rows, streamedDtm.rows);
    EXPECT_EQ(memoryDtm.values, streamedDtm.values);
    for (int k = 0; k < 6; ++k) EXPECT_EQ(memoryDtm.transform.t[k], streamedDtm.transform.t[k]);
    EXPECT_EQ(a.cellsWithGround, b.cellsWithGround);
    EXPECT_EQ(a.cellsFilled, b.cellsFilled);
    EXPECT_EQ(a.cellsLowest, b.cellsLowest);
    if (value == DtmCellValue::Adaptive) {
      EXPECT_GT(a.cellsLowest, 0u);  // the rule is exercised
    }
    EXPECT_EQ(b.verticalUnits, "metre");
  }
  RasterF dtm = buildDtm(ground, {});
  for (int c = 0; c < 20; ++c) dtm.at(c, 3) = kDtmNodata;  // some points without ground
  for (bool replaceZ : {false, true}) {
    SCOPED_TRACE(replaceZ ? "replace z" : "keep z");
    NormalizeOptions no;
    no.replaceZ = replaceZ;
    PointCloud memory = ground;
    const NormalizeResult a = normalizeHeights(memory, dtm, no);
    const NormalizeResult b =
        normalizeLasFile(dir / "ground.las", dtm, dir / "normalized.las", no, {}, chunk);
    EXPECT_GT(a.withoutGround, 0u);
    EXPECT_EQ(a.withoutGround, b.withoutGround);
    EXPECT_EQ(a.removed, b.removed);
    EXPECT_EQ(a.points, b.points);
    // Written through LAS (float32 HAG) in both cases.
    writeLas(dir / "memory.las", memory);
    expectSamePoints(readPointCloud(dir / "memory.las"), readPointCloud(dir / "normalized.las"));
  }
}

TEST(GroundStream, ErrorsAreTheInMemoryOnes) {
  TempDir dir;
  PointCloud c = makeGroundTestScene(streamScene());
  c.classification.assign(c.size(), 1);
  writeLas(dir / "noground.las", c);
  GroundOptions go;
  go.method = GroundMethod::Class;
  EXPECT_EQ(test::errorOf([&] {
              classifyGroundLasFile(dir / "noground.las", dir / "o.las", go, {}, false, 100);
            }),
            "ground: --method class: the cloud has no class-2 (ground) points; use smrf");
  EXPECT_EQ(test::errorOf([&] { buildDtmFromLas(dir / "noground.las", {}, {}, nullptr, 100); }),
            "dtm: the cloud has no ground points (class 2, 9 or 11); classify it first with `lisar ground`");
  EXPECT_FALSE(std::filesystem::exists(dir / "o.las"));
}

TEST(GroundThreads, SmrfAndNormalizeDoNotDependOnTheThreadCount) {
  const PointCloud cloud = makeGroundTestScene(streamScene());
  const auto candidates = groundCandidates(cloud, false);
  SmrfOptions one;
  one.threads = 1;
  const auto reference = smrfGround(cloud, candidates, one);
  for (int threads : {2, 3, 8}) {
    SmrfOptions o;
    o.threads = threads;
    EXPECT_EQ(smrfGround(cloud, candidates, o), reference) << threads << " threads";
  }
  const RasterF dtm = buildDtm(cloud, {}, &reference);
  PointCloud a = cloud, b = cloud;
  NormalizeOptions n1, n3;
  n1.threads = 1;
  n3.threads = 3;
  normalizeHeights(a, dtm, n1);
  normalizeHeights(b, dtm, n3);
  EXPECT_EQ(a.findExtra("HeightAboveGround")->values, b.findExtra("HeightAboveGround")->values);
}

TEST(GroundGrid, OctagonDilationEqualsTheSteps) {
  std::mt19937 rng(3);
  std::uniform_real_distribution<float> u(-5, 5);
  for (auto [cols, rows] : {std::pair{1, 1}, {7, 3}, {40, 31}, {5, 60}}) {
    std::vector<float> in(std::size_t(cols) * rows);
    for (float& v : in) v = u(rng);
    for (int radius = 0; radius <= 13; ++radius) {
      std::vector<float> steps = in, tmp, fast;
      for (int k = 1; k <= radius; ++k) {
        grid::dilateStep(steps, tmp, cols, rows, k);
        steps.swap(tmp);
      }
      for (int threads : {1, 2}) {
        grid::dilateOctagon(in, fast, cols, rows, radius, threads);
        ASSERT_EQ(fast, steps) << cols << " x " << rows << ", radius " << radius;
      }
    }
  }
}

TEST(Smrf, ACropGivesTheSameClassesInItsInterior) {
  GroundTestScene s = streamScene();
  s.width = 160;
  s.depth = 120;
  s.boxes = {{10, 10, 30, 30, 10}, {50, 20, 80, 35, 6}, {100, 60, 130, 90, 12}};
  const PointCloud whole = makeGroundTestScene(s);
  SmrfOptions o;
  o.maxWindow = 12;
  const auto all = smrfGround(whole, groundCandidates(whole, false), o);
  // The crop: x > 40 m from the scene origin (a cut that is not on a cell border).
  PointCloud crop;
  std::vector<std::size_t> index;
  for (std::size_t i = 0; i < whole.size(); ++i)
    if (whole.x[i] - s.originX > 40.3) {
      crop.x.push_back(whole.x[i]);
      crop.y.push_back(whole.y[i]);
      crop.z.push_back(whole.z[i]);
      index.push_back(i);
    }
  const auto part = smrfGround(crop, std::vector<std::uint8_t>(crop.size(), 1), o);
  std::size_t interior = 0, differ = 0;
  for (std::size_t k = 0; k < crop.size(); ++k) {
    if (crop.x[k] - s.originX < 40.3 + 3 * o.maxWindow) continue;  // the interior
    ++interior;
    differ += part[k] != all[index[k]];
  }
  ASSERT_GT(interior, 10000u);
  EXPECT_EQ(differ, 0u) << "of " << interior;
}

}  // namespace
}  // namespace lisar
