// lisar batch, library level: buffer, plan, split, crop, workers, mosaic, Slurm scripts.
#include "lisar/pipeline/batch.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <mutex>
#include <set>
#include <sstream>

#include "lisar/core/atomic_file.hpp"
#include "lisar/core/crs.hpp"
#include "lisar/core/error.hpp"
#include "lisar/core/raster.hpp"
#include "lisar/lidar/io.hpp"
#include "test_support.hpp"

namespace lisar::pipeline {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

// A cloud of points on a regular grid over [x0, x0+w) x [y0, y0+h) with z = f(x, y).
PointCloud gridCloud(double x0, double y0, double w, double h, double step,
                     const std::function<double(double, double)>& f) {
  PointCloud c;
  for (double y = y0 + step / 2; y < y0 + h; y += step)
    for (double x = x0 + step / 2; x < x0 + w; x += step) {
      c.x.push_back(x);
      c.y.push_back(y);
      c.z.push_back(f(x, y));
    }
  c.intensity.assign(c.size(), 7);
  c.crs = Crs::fromUserString("EPSG:32617");
  return c;
}

TEST(BatchBuffer, LargestOfGroundWindowLayoverAndShadowPlusTwoCells) {
  // h = 30 m at 35 degrees: layover reach 30 / tan 35 = 42.844 m beats an 18 m window.
  EXPECT_NEAR(batchBufferM(18, 30, 35, 1), 30 / std::tan(35 * M_PI / 180) + 2, 1e-9);
  // At 60 degrees the shadow reach 30 tan 60 = 51.96 m is the largest.
  EXPECT_NEAR(batchBufferM(18, 30, 60, 0.5), 30 * std::tan(60 * M_PI / 180) + 1, 1e-9);
  // A flat scene: the ground window.
  EXPECT_NEAR(batchBufferM(18, 2, 35, 1), 20, 1e-9);
}

TEST(BatchPlan, ExtentsCoresHeightRangeAndUnreadableTiles) {
  test::TempDir dir;
  // Two tiles side by side, cut at x = 500100; z from 100 to 130 m (a 30 m range).
  auto f = [](double x, double) { return 100 + 30 * (x - 500000) / 200; };
  writeLas(dir / "a.las", gridCloud(500000, 4000000, 100, 100, 1, f));
  writeLas(dir / "b.las", gridCloud(500100, 4000000, 100, 100, 1, f));
  std::ofstream(dir / "bad.las") << "not a LAS file";
  const BatchPlan plan = planBatch(json{{"sensor", {{"incidence_deg", 40.0}}}}, dir.path(),
                                   {dir / "a.las", dir / "b.las", dir / "bad.las"}, dir / "out");
  ASSERT_EQ(plan.tiles.size(), 3u);
  EXPECT_EQ(plan.tiles[0].name, "a");
  EXPECT_EQ(plan.tiles[0].points, 10000u);
  EXPECT_DOUBLE_EQ(plan.tiles[0].bounds.minX, 500000.5);
  EXPECT_DOUBLE_EQ(plan.tiles[0].bounds.maxX, 500099.5);
  // Cores snap to a 10 m lattice (a power of ten at most a fifth of the 99 m side):
  // [500000, 500100] and [500100, 500200] meet exactly.
  EXPECT_DOUBLE_EQ(plan.coreGrid, 10);
  EXPECT_DOUBLE_EQ(plan.tiles[0].core.minX, 500000);
  EXPECT_DOUBLE_EQ(plan.tiles[0].core.maxX, 500100);
  EXPECT_DOUBLE_EQ(plan.tiles[1].core.minX, 500100);
  EXPECT_DOUBLE_EQ(plan.tiles[1].core.maxX, 500200);
  // h_max: the largest per-tile 99.9th minus 1st percentile of z: the 1st percentile is the
  // second column (x = 500001.5, z = 100.225), the 99.9th the last (x = 500099.5, z = 114.925).
  EXPECT_NEAR(plan.hMaxM, 14.7, 0.002);
  EXPECT_NEAR(plan.bufferM, std::max(30.0, plan.hMaxM * std::tan(40 * M_PI / 180)) + 2, 1e-9);
  EXPECT_DOUBLE_EQ(plan.incidenceDeg, 40);
  EXPECT_TRUE(plan.tiles[0].error.empty());
  EXPECT_NE(plan.tiles[2].error.find("bad.las"), std::string::npos) << plan.tiles[2].error;

  writePlan(plan);
  const BatchPlan back = readPlan(dir / "out");
  ASSERT_EQ(back.tiles.size(), 3u);
  EXPECT_EQ(back.tiles[1].name, "b");
  EXPECT_DOUBLE_EQ(back.tiles[1].core.maxX, 500200);
  EXPECT_DOUBLE_EQ(back.bufferM, plan.bufferM);
  EXPECT_DOUBLE_EQ(back.coreGrid, 10);
  EXPECT_EQ(back.scene, plan.scene);
  EXPECT_EQ(back.tiles[2].error, plan.tiles[2].error);
}

TEST(BatchPlan, PerTileHMaxOnlyFromNeighboursWithinTheirReach) {
  test::TempDir dir;
  // Four 100 m tiles in a row (x 0..400, 1 m points); a 60 m tower on 20 x 20 m of tile a
  // (4 % of its points: inside its 99.9th percentile), the rest flat at z = 5.
  auto city = [](double x, double y) {
    return (x >= 40 && x < 60 && y >= 40 && y < 60) ? 65.0 : 5.0;
  };
  std::vector<fs::path> files;
  for (int i = 0; i < 4; ++i) {
    files.push_back(dir / concat("t", i, ".las"));
    writeLas(files.back(), gridCloud(100.0 * i, 0, 100, 100, 1, city));
  }
  const double cot35 = 1 / std::tan(35 * M_PI / 180), tan60 = std::tan(60 * M_PI / 180);
  // 35 degrees: the tower reaches 60 cot 35 + 2 = 87.7 m: tile b (0.5 m from a's last points)
  // gets it, tile c (its core starts 100.5 m from them) and d do not: the 30 m window + 2 m.
  BatchPlan plan = planBatch(json::object(), dir.path(), files, dir / "o");
  ASSERT_EQ(plan.tiles.size(), 4u);
  EXPECT_NEAR(plan.tiles[0].hMaxM, 60, 1e-6);
  EXPECT_NEAR(plan.tiles[1].hMaxM, 60, 1e-6);
  EXPECT_DOUBLE_EQ(plan.tiles[2].hMaxM, 0);
  EXPECT_DOUBLE_EQ(plan.tiles[3].hMaxM, 0);
  EXPECT_NEAR(plan.tiles[0].bufferM, 60 * cot35 + 2, 1e-6);
  EXPECT_NEAR(plan.tiles[1].bufferM, 60 * cot35 + 2, 1e-6);
  EXPECT_DOUBLE_EQ(plan.tiles[2].bufferM, 32);
  EXPECT_DOUBLE_EQ(plan.tiles[3].bufferM, 32);
  EXPECT_NEAR(plan.hMaxM, 60, 1e-6);
  EXPECT_NEAR(plan.bufferM, 60 * cot35 + 2, 1e-6);
  EXPECT_DOUBLE_EQ(plan.buffer(2), 32);  // metric tiles: tile units are metres
  // 60 degrees: the shadow reach 60 tan 60 + 2 = 105.9 m also covers tile c, not tile d
  // (200.5 m away).
  plan = planBatch(json{{"sensor", {{"incidence_deg", 60.0}}}}, dir.path(), files, dir / "o60");
  EXPECT_NEAR(plan.tiles[2].hMaxM, 60, 1e-6);
  EXPECT_NEAR(plan.tiles[2].bufferM, 60 * tan60 + 2, 1e-6);
  EXPECT_DOUBLE_EQ(plan.tiles[3].hMaxM, 0);
  EXPECT_DOUBLE_EQ(plan.tiles[3].bufferM, 32);
  // The plan file keeps the per-tile values.
  writePlan(plan);
  const BatchPlan back = readPlan(dir / "o60");
  EXPECT_NEAR(back.tiles[2].hMaxM, 60, 1e-6);
  EXPECT_DOUBLE_EQ(back.tiles[3].bufferM, 32);
}

TEST(BatchPlan, SparseTilesStoppingShortOfTheCutStillMeet) {
  test::TempDir dir;
  // Points every 3 m: tile a's last column is at x = 97.5, tile b's first at 101.5 (cut at 100),
  // so rounding the bounds to the 1 m DTM grid would leave a 4 m gap.
  auto flat = [](double, double) { return 5.0; };
  writeLas(dir / "a.las", gridCloud(0, 0, 100, 100, 3, flat));
  writeLas(dir / "b.las", gridCloud(100, 0, 100, 100, 3, flat));
  const BatchPlan plan =
      planBatch(json::object(), dir.path(), {dir / "a.las", dir / "b.las"}, dir / "o");
  EXPECT_DOUBLE_EQ(plan.tiles[0].bounds.maxX, 97.5);
  EXPECT_DOUBLE_EQ(plan.tiles[1].bounds.minX, 101.5);
  EXPECT_DOUBLE_EQ(plan.tiles[0].core.maxX, 100);
  EXPECT_DOUBLE_EQ(plan.tiles[1].core.minX, 100);
  EXPECT_DOUBLE_EQ(plan.tiles[0].core.minX, 0);
  EXPECT_DOUBLE_EQ(plan.tiles[1].core.maxX, 200);
}

TEST(BatchPlan, ErrorsNameTheProblem) {
  test::TempDir dir;
  EXPECT_THROW(planBatch(json::object(), dir.path(), {}, dir / "o"), Error);
  try {
    planBatch(json{{"dtm", {{"resolution", 0.0}}}}, dir.path(), {dir / "x.las"}, dir / "o");
    FAIL();
  } catch (const Error& e) {
    EXPECT_EQ(std::string(e.what()), "batch: dtm.resolution must be positive");
  }
  try {
    readPlan(dir / "nothing");
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("batch.json: no batch plan"), std::string::npos);
  }
  // Same file stem twice: unique tile names.
  writeLas(dir / "t.las", gridCloud(0, 0, 10, 10, 1, [](double, double) { return 0.0; }));
  fs::create_directories(dir / "sub");
  fs::copy_file(dir / "t.las", dir / "sub" / "t.las");
  const BatchPlan plan =
      planBatch(json::object(), dir.path(), {dir / "t.las", dir / "sub" / "t.las"}, dir / "o");
  EXPECT_EQ(plan.tiles[0].name, "t");
  EXPECT_EQ(plan.tiles[1].name, "t_2");
}

TEST(BatchSplit, EveryPointInExactlyTheTileOfItsCell) {
  test::TempDir dir;
  writeLas(dir / "city.las",
           gridCloud(1000, 2000, 200, 200, 2, [](double x, double y) { return x + y; }));
  const auto files = splitLasIntoTiles(dir / "city.las", 2, dir / "tiles", 10);
  ASSERT_EQ(files.size(), 4u);
  std::size_t total = 0;
  for (int k = 0; k < 4; ++k) {
    const PointCloud t = readPointCloud(files[k]);
    total += t.size();
    EXPECT_EQ(t.size(), 2500u) << files[k];  // 50 x 50 points of the 2 m grid
    const int cx = k % 2, cy = k / 2;
    EXPECT_EQ(files[k].filename().string(), concat("city_", cx, "_", cy, ".las"));
    for (std::size_t i = 0; i < t.size(); ++i) {
      ASSERT_GE(t.x[i], 1000 + 100 * cx);
      ASSERT_LT(t.x[i], 1100 + 100 * cx);
      ASSERT_GE(t.y[i], 2000 + 100 * cy);
      ASSERT_LT(t.y[i], 2100 + 100 * cy);
      ASSERT_NEAR(t.z[i], t.x[i] + t.y[i], 1e-3);  // attributes travel with the point
      ASSERT_EQ(t.intensity[i], 7);
    }
    EXPECT_FALSE(t.crs.empty());
  }
  EXPECT_EQ(total, 10000u);
  EXPECT_THROW(splitLasIntoTiles(dir / "city.las", 0, dir / "t0"), Error);
}

TEST(BatchCrop, CellCentresInsideTheCoreOnTheSameGridPaddedWithNodata) {
  RasterF r(10, 10);
  r.transform = GeoTransform::northUp(100, 200, 2);  // x 100..120, y 180..200
  for (int row = 0; row < 10; ++row)
    for (int col = 0; col < 10; ++col) r.at(col, row) = float(row * 10 + col);
  r.crsWkt = "x";
  // Core x 104..110 (cols 2..4), y 190..196 (rows 2..4).
  RasterF c = cropToExtent(r, {104, 190, 110, 196});
  ASSERT_EQ(c.cols, 3);
  ASSERT_EQ(c.rows, 3);
  EXPECT_DOUBLE_EQ(c.transform.t[0], 104);
  EXPECT_DOUBLE_EQ(c.transform.t[3], 196);
  EXPECT_EQ(c.at(0, 0), 22);
  EXPECT_EQ(c.at(2, 2), 44);
  EXPECT_EQ(c.crsWkt, "x");
  // Beyond the raster: padded with nodata, still on its grid.
  c = cropToExtent(r, {116, 180, 124, 184});
  ASSERT_EQ(c.cols, 4);
  ASSERT_EQ(c.rows, 2);
  EXPECT_EQ(c.at(0, 1), 98);
  EXPECT_EQ(c.at(1, 1), 99);
  EXPECT_TRUE(std::isnan(c.at(2, 1)));
  EXPECT_TRUE(c.isNodata(c.at(3, 0)));
}

// A plan over fake tiles (no files), for the worker and mosaic tests.
BatchPlan fakePlan(const fs::path& out, int n) {
  BatchPlan plan;
  plan.outDir = out;
  for (int i = 0; i < n; ++i) {
    BatchTile t;
    t.name = concat("t", i);
    t.core = {double(10 * i), 0, double(10 * i + 10), 10};
    plan.tiles.push_back(t);
  }
  return plan;
}

TEST(BatchRun, AFailingTileIsReportedAndTheOthersFinish) {
  test::TempDir dir;
  const BatchPlan plan = fakePlan(dir / "out", 7);
  std::mutex m;
  std::set<std::size_t> ran;
  BatchRunOptions options;
  options.jobs = 3;
  options.runner = [&](const BatchPlan& p, std::size_t i) {
    {
      std::lock_guard lock(m);
      ran.insert(i);
    }
    if (i == 4) throw Error("tile t4: corrupt");
    TileResult r;
    r.name = p.tiles[i].name;
    r.status = "done";
    r.points = 100 * i;
    return r;
  };
  const auto results = runTiles(plan, options);
  ASSERT_EQ(results.size(), 7u);
  EXPECT_EQ(ran.size(), 7u);
  for (std::size_t i = 0; i < 7; ++i) {
    EXPECT_EQ(results[i].name, concat("t", i));
    EXPECT_EQ(results[i].status, i == 4 ? "failed" : "done");
  }
  EXPECT_EQ(results[4].error, "tile t4: corrupt");
  const std::string summary = formatSummary(results, 12.5);
  EXPECT_NE(summary.find("7 tiles: 6 done, 0 skipped (already done), 1 failed; 1700 buffered"),
            std::string::npos)
      << summary;
  EXPECT_EQ(summaryJson(results, 1)["tiles"][4]["error"], "tile t4: corrupt");
}

TEST(BatchRun, ProcessTileSkipsADoneTileAndRejectsABadIndex) {
  test::TempDir dir;
  BatchPlan plan = fakePlan(dir / "out", 2);
  plan.tiles[1].error = "b.las: broken";
  ensureDirectory(plan.tileDir(0));
  writeFileAtomic(plan.tileDir(0) / "DONE", "{}");
  EXPECT_EQ(processTile(plan, 0).status, "skipped");
  try {
    processTile(plan, 1);
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("tile t1"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("b.las: broken"), std::string::npos) << e.what();
  }
  try {
    processTile(plan, 5);
    FAIL();
  } catch (const Error& e) {
    EXPECT_EQ(std::string(e.what()), "batch: tile index 5 is out of range (the plan has 2 tiles)");
  }
}

TEST(BatchMosaic, VrtAndMergedGeoTiffOverTheDoneCoresOnly) {
  test::TempDir dir;
  const BatchPlan plan = fakePlan(dir / "out", 3);
  const std::string wkt = Crs::fromUserString("EPSG:32617").wkt();
  for (int i = 0; i < 3; ++i) {
    RasterF core(10, 10, float(i + 1));
    core.transform = GeoTransform::northUp(10.0 * i, 10, 1);
    core.crsWkt = wkt;
    core.nodata = std::numeric_limits<float>::quiet_NaN();
    ensureDirectory(plan.tileDir(i) / "core");
    writeGeoTiff(plan.tileDir(i) / "core" / "dtm.tif", core);
    if (i != 1) writeFileAtomic(plan.tileDir(i) / "DONE", "{}");  // tile 1 not finished
  }
  const auto files = mosaicTiles(plan);
  ASSERT_EQ(files.size(), 2u);
  EXPECT_EQ(files[0], dir / "out" / "mosaic" / "dtm.vrt");
  EXPECT_EQ(files[1], dir / "out" / "mosaic" / "dtm.tif");
  for (const auto& f : files) {
    const RasterF m = readRasterF(f);
    ASSERT_EQ(m.cols, 30);
    ASSERT_EQ(m.rows, 10);
    EXPECT_DOUBLE_EQ(m.transform.t[0], 0);
    EXPECT_DOUBLE_EQ(m.transform.t[3], 10);
    EXPECT_EQ(m.at(5, 5), 1);
    EXPECT_TRUE(m.isNodata(m.at(15, 5))) << m.at(15, 5);  // the unfinished tile is a hole
    EXPECT_EQ(m.at(25, 5), 3);
    EXPECT_FALSE(m.crsWkt.empty());
  }
  EXPECT_FALSE(fs::exists(dir / "out" / "mosaic" / "dtm.tmp.tif"));
}

TEST(BatchSlurm, ScriptsRunTheSamePerTileCommandAndTheMosaicAfterwards) {
  test::TempDir dir;
  const BatchPlan plan = fakePlan(dir / "out", 4);
  SlurmOptions o;
  o.executable = "/opt/lisar/bin/lisar";
  o.partition = "ci";
  o.memory = "4G";
  const SlurmScripts s = writeSlurmScripts(plan, o);
  std::stringstream a, m;
  a << std::ifstream(s.array).rdbuf();
  m << std::ifstream(s.mosaic).rdbuf();
  const std::string out = (dir / "out").string();
  EXPECT_NE(a.str().find("#SBATCH --array=0-3\n"), std::string::npos) << a.str();
  EXPECT_NE(a.str().find("#SBATCH --partition=ci\n"), std::string::npos);
  EXPECT_NE(a.str().find("#SBATCH --mem=4G\n"), std::string::npos);
  EXPECT_NE(
      a.str().find("exec '/opt/lisar/bin/lisar' batch --tile-index \"$SLURM_ARRAY_TASK_ID\" -o '" +
                   out + "'\n"),
      std::string::npos)
      << a.str();
  EXPECT_NE(m.str().find("exec '/opt/lisar/bin/lisar' batch --mosaic-only -o '" + out + "'\n"),
            std::string::npos)
      << m.str();
  EXPECT_EQ(a.str().rfind("#!/bin/bash\n", 0), 0u);

  EXPECT_EQ(parseSbatchJobId("123\n"), "123");
  EXPECT_EQ(parseSbatchJobId("456;cluster\n"), "456");
  EXPECT_EQ(parseSbatchJobId("Submitted batch job 789\n"), "789");
  EXPECT_EQ(parseSbatchJobId("sbatch: error: invalid partition\n"), std::nullopt);
  EXPECT_EQ(parseSbatchJobId(""), std::nullopt);
}

}  // namespace
}  // namespace lisar::pipeline
