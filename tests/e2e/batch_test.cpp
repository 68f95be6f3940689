// End-to-end tests of `lisar batch`: the synthetic city whole and in 2x2 tiles (DTM, roughness
// and geocoded SAR agree, at the seams too), resuming, a failing tile, real tiles, Slurm.
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <memory>
#include <nlohmann/json.hpp>
#include <sstream>
#include <thread>

#include "lisar/core/error.hpp"
#include "lisar/core/raster.hpp"
#include "lisar/lidar/io.hpp"
#include "test_support.hpp"

namespace lisar {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

void writeJson(const fs::path& path, const json& j) { std::ofstream(path) << j.dump(2); }

// The scene of every run: no speckle, so that whole and tiled SAR images compare pixel by pixel
// (ground: auto, i.e. the synthetic cloud's own classes; SMRF depends on the extent it sees
// even far from any seam, see docs/notes/issue-9.md).
// The city mesh within 0.1 m (default 0.5 m): the greedy TIN's insertion order depends on the
// extent it sees, so with a loose bound a tile's mesh differs from the whole city's in the core
// and single SAR cells differ by a median 0.28 dB; within 0.1 m, 0.05 dB (docs/notes/issue-9.md).
// LISAR_BATCH_TEST_SCENE (JSON, merged in): for manual experiments only, e.g. the default bound
// '{"mesh": {"max_error": 0.5}}'.
json cityScene() {
  json scene = {{"sensor", {{"speckle", false}}}, {"mesh", {{"max_error", 0.1}}}};
  if (const char* extra = std::getenv("LISAR_BATCH_TEST_SCENE"))
    scene.merge_patch(json::parse(extra));
  return scene;
}

// A single-node Slurm (scripts/slurm-start.sh) runs the array and the dependent mosaic job.
bool slurmUp(std::string* why) {
  if (std::system("command -v sinfo >/dev/null 2>&1") != 0) return *why = "sinfo not found", false;
  if (std::system("timeout 5 sinfo -h -N -o %t 2>/dev/null | grep -qE 'idle|mix|alloc'") != 0)
    return *why = "no Slurm node is up (scripts/slurm-start.sh starts one)", false;
  return true;
}

// Submits `lisar batch --slurm` and waits (bounded) until the mosaic job has left the queue.
void runOnSlurm(const std::string& args, const fs::path& out) {
  const auto r = test::runLisar("batch --slurm " + args + " -o " + out.string());
  ASSERT_EQ(r.exitCode, 0) << r.out << r.err;
  const json jobs = json::parse(test::readFile(out / "slurm" / "jobs.json"));
  const std::string arrayJob = jobs["array"], mosaicJob = jobs["mosaic"];
  EXPECT_NE(r.out.find("array job " + arrayJob + " ("), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("mosaic job " + mosaicJob + " (afterok:" + arrayJob + ")"),
            std::string::npos)
      << r.out;
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::minutes(10);
  while (std::chrono::steady_clock::now() < deadline) {
    const std::string cmd = "timeout 5 squeue -h -j " + mosaicJob + " 2>/dev/null | grep -q .";
    if (std::system(cmd.c_str()) != 0) break;
    std::this_thread::sleep_for(std::chrono::seconds(2));
  }
}

// Shared by the tests of the suite: the city, its whole run, its 2x2 tiles and their batch.
struct City {
  test::TempDir dir;
  std::vector<fs::path> tiles, tiles9;
  test::CommandResult batch, batch9, single;
  std::string error;  // set-up failure
};
City* gCity = nullptr;

std::string tileArgs(const std::vector<fs::path>& tiles) {
  std::string s;
  for (const auto& t : tiles) s += " " + t.string();
  return s;
}

class BatchCity : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    gCity = new City;
    City& c = *gCity;
    const fs::path d = c.dir.path();
    auto r = test::runLisar("synth -o " + (d / "city").string() + " --extent 200 --density 4");
    if (r.exitCode != 0) return void(c.error = "synth: " + r.err);
    json whole = cityScene();
    whole["input"] = (d / "city" / "cloud.las").string();
    whole["output"] = (d / "whole").string();
    writeJson(d / "whole.json", whole);
    r = test::runLisar("run " + (d / "whole.json").string());
    if (r.exitCode != 0) return void(c.error = "whole run: " + r.err);
    r = test::runLisar("batch --split-input " + (d / "city" / "cloud.las").string() +
                       " --split 2 --split-align 10 -o " + (d / "tiles").string());
    if (r.exitCode != 0) return void(c.error = "split: " + r.err);
    std::istringstream lines(r.out);
    for (std::string line; std::getline(lines, line);) c.tiles.push_back(line);
    // 3 x 3 tiles: 70, 70 and 60 m wide (seams at +70 and +140 m).
    r = test::runLisar("batch --split-input " + (d / "city" / "cloud.las").string() +
                       " --split 3 --split-align 10 -o " + (d / "tiles9").string());
    if (r.exitCode != 0) return void(c.error = "split 3: " + r.err);
    std::istringstream lines9(r.out);
    for (std::string line; std::getline(lines9, line);) c.tiles9.push_back(line);
    writeJson(d / "scene.json", cityScene());
    c.batch = test::runLisar("batch " + (d / "scene.json").string() + tileArgs(c.tiles) + " -o " +
                             (d / "batch").string() + " --jobs 2");
    c.batch9 = test::runLisar("batch " + (d / "scene.json").string() + tileArgs(c.tiles9) + " -o " +
                              (d / "batch9").string() + " --jobs 2");
    // The whole city as one tile: the same radar lattice as the tiles, for the SAR comparison.
    c.single =
        test::runLisar("batch " + (d / "scene.json").string() + " " +
                       (d / "city" / "cloud.las").string() + " -o " + (d / "single").string());
  }
  static void TearDownTestSuite() {
    delete gCity;
    gCity = nullptr;
  }
  void SetUp() override {
    ASSERT_TRUE(gCity->error.empty()) << gCity->error;
    ASSERT_EQ(gCity->tiles.size(), 4u);
    ASSERT_EQ(gCity->tiles9.size(), 9u);
    ASSERT_EQ(gCity->batch.exitCode, 0) << gCity->batch.out << gCity->batch.err;
    ASSERT_EQ(gCity->batch9.exitCode, 0) << gCity->batch9.out << gCity->batch9.err;
    ASSERT_EQ(gCity->single.exitCode, 0) << gCity->single.out << gCity->single.err;
  }
  static fs::path path(const std::string& p) { return gCity->dir / p; }
};

// Cell-by-cell comparison of a mosaic with the whole run's raster at the same world positions.
struct Agreement {
  std::size_t cells = 0, within = 0, seamCells = 0, seamWithin = 0, missing = 0;
  std::vector<double> absDiff;
  double share() const { return cells ? double(within) / cells : 0; }
  double seamShare() const { return seamCells ? double(seamWithin) / seamCells : 0; }
  double median() {
    if (absDiff.empty()) return NAN;
    std::nth_element(absDiff.begin(), absDiff.begin() + absDiff.size() / 2, absDiff.end());
    return absDiff[absDiff.size() / 2];
  }
};

// The inner edges of a batch's cores (world x and y): its seams.
struct Seams {
  std::vector<double> x, y;
  bool near(double px, double py, double band) const {
    for (double sx : x)
      if (std::abs(px - sx) < band) return true;
    for (double sy : y)
      if (std::abs(py - sy) < band) return true;
    return false;
  }
};
Seams seamsOf(const fs::path& batchDir) {
  const json plan = json::parse(test::readFile(batchDir / "batch.json"));
  double maxX = -INFINITY, maxY = -INFINITY;
  for (const json& t : plan["tiles"]) {
    maxX = std::max(maxX, t["core"][2].get<double>());
    maxY = std::max(maxY, t["core"][3].get<double>());
  }
  Seams s;
  for (const json& t : plan["tiles"]) {
    const double x = t["core"][2], y = t["core"][3];
    if (x < maxX && std::find(s.x.begin(), s.x.end(), x) == s.x.end()) s.x.push_back(x);
    if (y < maxY && std::find(s.y.begin(), s.y.end(), y) == s.y.end()) s.y.push_back(y);
  }
  return s;
}

// Cells within `seamBand` of a seam count as seam cells.
Agreement compare(const RasterF& whole, const RasterF& mosaic, double tolerance, const Seams& seams,
                  double seamBand) {
  Agreement a;
  for (int row = 0; row < mosaic.rows; ++row)
    for (int col = 0; col < mosaic.cols; ++col) {
      const double x = mosaic.transform.worldX(col + 0.5, row + 0.5);
      const double y = mosaic.transform.worldY(col + 0.5, row + 0.5);
      const int wc = int(std::floor(whole.transform.colOf(x)));
      const int wr = int(std::floor(whole.transform.rowOf(y)));
      if (!whole.inside(wc, wr)) continue;
      const float w = whole.at(wc, wr), m = mosaic.at(col, row);
      if (whole.isNodata(w)) continue;
      if (mosaic.isNodata(m)) {
        ++a.missing;
        continue;
      }
      const double diff = std::abs(double(w) - double(m));
      const bool ok = diff <= tolerance;
      const bool seam = seams.near(x, y, seamBand);
      ++a.cells;
      a.within += ok;
      a.seamCells += seam;
      a.seamWithin += seam && ok;
      a.absDiff.push_back(diff);
    }
  return a;
}

// The tiled batches: 2 x 2 (seams at +100 m) and 3 x 3 (+70, +140 m) tiles of the 200 m city.
const std::vector<std::pair<const char*, std::size_t>> kBatches = {{"batch", 4}, {"batch9", 9}};

TEST_F(BatchCity, EveryTileDoneAndTheSummarySaysSo) {
  EXPECT_NE(gCity->batch.out.find("4 tiles: 4 done, 0 skipped (already done), 0 failed"),
            std::string::npos)
      << gCity->batch.out;
  EXPECT_NE(gCity->batch9.out.find("9 tiles: 9 done, 0 skipped (already done), 0 failed"),
            std::string::npos)
      << gCity->batch9.out;
  for (const auto& [name, count] : kBatches) {
    const json plan = json::parse(test::readFile(path(name) / "batch.json"));
    // h_max from the data: the city's buildings stand up to a few tens of metres.
    EXPECT_GT(plan["h_max_m"].get<double>(), 5);
    EXPECT_LT(plan["h_max_m"].get<double>(), 80);
    EXPECT_GE(plan["buffer_m"].get<double>(),
              plan["h_max_m"].get<double>() / std::tan(35 * M_PI / 180));
    ASSERT_EQ(plan["tiles"].size(), count);
    for (const json& t : plan["tiles"]) {
      const fs::path tile = path(name) / "tiles" / t["name"].get<std::string>();
      EXPECT_TRUE(fs::exists(tile / "DONE")) << tile;
      EXPECT_TRUE(fs::exists(tile / "log.txt")) << tile;
      // Per-tile buffer: at least the 30 m SMRF window (+2 cells), at most the plan's largest; the
      // buffered input holds more than the tile and stays inside its core grown by its buffer.
      const double b = t["buffer_m"];
      EXPECT_GE(b, 32.0) << tile;
      EXPECT_LE(b, plan["buffer_m"].get<double>()) << tile;
      EXPECT_GE(b, t["h_max_m"].get<double>() / std::tan(35 * M_PI / 180)) << tile;
      const LasHeaderInfo h = readLasHeader(tile / "input.las");
      EXPECT_GT(h.pointCount, t["points"].get<std::uint64_t>());
      EXPECT_GE(h.min[0], t["core"][0].get<double>() - b - 1e-3) << tile;
      EXPECT_GE(h.min[1], t["core"][1].get<double>() - b - 1e-3) << tile;
      EXPECT_LE(h.max[0], t["core"][2].get<double>() + b + 1e-3) << tile;
      EXPECT_LE(h.max[1], t["core"][3].get<double>() + b + 1e-3) << tile;
      std::printf("[ measured ] %s %s: h_max %.1f m, buffer %.1f m, %llu buffered points\n", name,
                  t["name"].get<std::string>().c_str(), t["h_max_m"].get<double>(), b,
                  static_cast<unsigned long long>(h.pointCount));
    }
    const json summary = json::parse(test::readFile(path(name) / "summary.json"));
    ASSERT_EQ(summary["tiles"].size(), count);
    for (const json& t : summary["tiles"]) EXPECT_GT(t["peak_rss_kb"].get<long>(), 0);
  }
}

TEST_F(BatchCity, DtmMosaicMatchesTheWholeRunAtTheSeamsToo) {
  const RasterF whole = readRasterF(path("whole/dtm.tif"));
  for (const auto& [name, count] : kBatches) {
    const Seams seams = seamsOf(path(name));
    ASSERT_EQ(seams.x.size(), count == 4 ? 1u : 2u);
    for (const char* product : {"mosaic/dtm.tif", "mosaic/dtm.vrt"}) {
      const std::string file = std::string(name) + "/" + product;
      const RasterF mosaic = readRasterF(path(file));
      EXPECT_NEAR(mosaic.cols, whole.cols, 1) << file;
      EXPECT_NEAR(mosaic.rows, whole.rows, 1) << file;
      Agreement a = compare(whole, mosaic, 0.05, seams, 5);
      EXPECT_GT(a.cells, 0.95 * whole.cols * whole.rows) << file;
      EXPECT_EQ(a.missing, 0u) << file;
      EXPECT_GE(a.share(), 0.99) << file << ": " << a.within << " of " << a.cells;
      EXPECT_GE(a.seamShare(), 0.99) << file << ": " << a.seamWithin << " of " << a.seamCells;
      std::printf(
          "[ measured ] %s: %.4f of %zu cells within 0.05 m, seams (5 m) %.4f of %zu, "
          "median |d| %.4f m\n",
          file.c_str(), a.share(), a.cells, a.seamShare(), a.seamCells, a.median());
    }
  }
}

TEST_F(BatchCity, RoughnessMosaicMatchesTheWholeRun) {
  const RasterF whole = readRasterF(path("whole/roughness/sigma_h.tif"));
  for (const auto& [name, count] : kBatches) {
    const RasterF mosaic = readRasterF(path(name) / "mosaic/sigma_h.tif");
    Agreement a = compare(whole, mosaic, 0.01, seamsOf(path(name)), 10);
    EXPECT_GT(a.cells, 0.9 * whole.cols * whole.rows) << name;
    EXPECT_GE(a.share(), 0.95) << name << ": " << a.within << " of " << a.cells;
    EXPECT_GE(a.seamShare(), 0.95) << name << ": " << a.seamWithin << " of " << a.seamCells;
    std::printf("[ measured ] %s sigma_h: %.4f of %zu regions within 0.01 m, seams %.4f of %zu\n",
                name, a.share(), a.cells, a.seamShare(), a.seamCells);
  }
}

TEST_F(BatchCity, GeocodedBackscatterAndMasksMatchTheWholeCityOnTheSameRadarLattice) {
  const fs::path w = path("single/mosaic/geocoded.tif");
  const RasterF wholeDb = readRasterF(w, 1);
  for (const auto& [name, count] : kBatches) {
    SCOPED_TRACE(name);
    const Seams seams = seamsOf(path(name));
    const fs::path m = path(name) / "mosaic/geocoded.tif";
    const RasterF mosaicDb = readRasterF(m, 1);
    Agreement db = compare(wholeDb, mosaicDb, 1.0, seams, 5);
    EXPECT_GT(db.cells, 0.7 * wholeDb.cols * wholeDb.rows);
    const double median = db.median();
    // The sensor-view samples sit on the radar lattice in every tile; what is left is the
    // greedy TIN of a tile, which is not the whole city's (within 0.1 m of the DSM both), so
    // single cells differ a little (no bias); 5 x 5 m blocks (mean linear power) less.
    // Measured (2x2 / 3x3): median 0.051 / 0.057 dB, 97.1 / 97.0 % within 1 dB, seams 99.6 /
    // 97.2 %; blocks median 0.026 / 0.029 dB, p90 0.093 / 0.102 dB, seam blocks 100 %.
    EXPECT_LT(median, 0.1) << "median |d dB| per cell";
    EXPECT_GE(db.share(), 0.95);
    EXPECT_GE(db.seamShare(), 0.95);
    ASSERT_EQ(wholeDb.cols, mosaicDb.cols);
    ASSERT_EQ(wholeDb.rows, mosaicDb.rows);
    ASSERT_EQ(wholeDb.transform.t, mosaicDb.transform.t);
    std::vector<double> blockDiff;
    std::size_t seamBlocks = 0, seamBlocksWithin = 0;
    for (int r0 = 0; r0 + 5 <= wholeDb.rows; r0 += 5)
      for (int c0 = 0; c0 + 5 <= wholeDb.cols; c0 += 5) {
        double pw = 0, pm = 0;
        int n = 0;
        for (int r = r0; r < r0 + 5; ++r)
          for (int c = c0; c < c0 + 5; ++c) {
            const float a = wholeDb.at(c, r), b = mosaicDb.at(c, r);
            if (std::isnan(a) || std::isnan(b)) continue;
            pw += std::pow(10.0, a / 10), pm += std::pow(10.0, b / 10), ++n;
          }
        if (n < 13) continue;
        const double d = std::abs(10 * std::log10(pw / pm));
        blockDiff.push_back(d);
        const double x = wholeDb.transform.worldX(c0 + 2.5, 0);
        const double y = wholeDb.transform.worldY(0, r0 + 2.5);
        if (seams.near(x, y, 5)) {
          ++seamBlocks;
          seamBlocksWithin += d <= 1.0;
        }
      }
    ASSERT_GT(blockDiff.size(), 1000u);
    std::sort(blockDiff.begin(), blockDiff.end());
    const double blockMedian = blockDiff[blockDiff.size() / 2];
    const double blockP90 = blockDiff[blockDiff.size() * 9 / 10];
    EXPECT_LT(blockMedian, 0.05);
    EXPECT_LT(blockP90, 0.2);
    EXPECT_GE(double(seamBlocksWithin) / seamBlocks, 0.99)
        << seamBlocksWithin << " of " << seamBlocks;
    std::printf(
        "[ measured ] %s backscatter per cell: median |d| %.3f dB, %.4f within 1 dB (%zu "
        "cells), seams %.4f; 5 m blocks: median %.3f dB, p90 %.3f dB, seam blocks within "
        "1 dB %.4f of %zu\n",
        name, median, db.share(), db.cells, db.seamShare(), blockMedian, blockP90,
        double(seamBlocksWithin) / seamBlocks, seamBlocks);
    for (int band : {2, 3}) {
      const RasterF whole = readRasterF(w, band), mosaic = readRasterF(m, band);
      // Masks: share > 0.5 on both sides or on neither.
      std::size_t cells = 0, agree = 0;
      for (int row = 0; row < mosaic.rows; ++row)
        for (int col = 0; col < mosaic.cols; ++col) {
          const float a = whole.at(col, row), b = mosaic.at(col, row);
          if (std::isnan(a) || std::isnan(b)) continue;
          ++cells;
          agree += (a > 0.5f) == (b > 0.5f);
        }
      EXPECT_GT(cells, 0.8 * whole.cols * whole.rows);
      EXPECT_GE(double(agree) / cells, 0.98) << (band == 2 ? "layover" : "shadow");
      std::printf("[ measured ] %s %s mask agreement %.4f of %zu cells\n", name,
                  band == 2 ? "layover" : "shadow", double(agree) / cells, cells);
    }
  }
}

// A radar-geometry mosaic (mosaic/sar/) and where its pixel (0, 0) sits on the lattice.
struct RadarMosaic {
  ExrImage image;
  json meta;
  long long row0 = 0, col0 = 0;
  const std::vector<float>& layer(const std::string& n) const { return image.channel(n); }
};
RadarMosaic readRadarMosaic(const fs::path& batchDir) {
  RadarMosaic m;
  m.image = readExr(batchDir / "mosaic/sar/image.exr");
  m.meta = json::parse(test::readFile(batchDir / "mosaic/sar/metadata.json"));
  const json& g = m.meta["grid"];
  m.row0 = std::llround(g["azimuth0_m"].get<double>() / g["azimuth_spacing_m"].get<double>());
  m.col0 = std::llround(g["range0_m"].get<double>() / g["range_spacing_m"].get<double>());
  return m;
}

// The map point at height z of radar pixel (row, col) of a plane-wave grid (DESIGN.md).
std::array<double, 2> groundPoint(const json& meta, double row, double col, double z) {
  const double psi = meta["sensor"]["heading_deg"].get<double>() * M_PI / 180;
  const double theta = meta["sensor"]["incidence_deg"].get<double>() * M_PI / 180;
  const double side = meta["sensor"]["look"] == "left" ? -1 : 1;
  const json& g = meta["grid"];
  const double a = g["azimuth0_m"].get<double>() + row * g["azimuth_spacing_m"].get<double>();
  const double r = g["range0_m"].get<double>() + col * g["range_spacing_m"].get<double>();
  const double along = (r + std::cos(theta) * z) / std::sin(theta);
  return {a * std::sin(psi) + along * side * std::cos(psi),
          a * std::cos(psi) - along * side * std::sin(psi)};
}

TEST_F(BatchCity, RadarGeometryMosaicMatchesTheWholeCityOnTheSameLattice) {
  const RadarMosaic whole = readRadarMosaic(path("single"));
  const std::vector<std::string> layers = {"intensity", "single",    "double", "shadow",
                                           "layover",   "incidence", "height", "count"};
  EXPECT_EQ(whole.image.names.size(), layers.size());
  const double zMid = [] {
    RasterF dtm = readRasterF(gCity->dir / "whole/dtm.tif");
    std::vector<float> v;
    for (float x : dtm.values)
      if (!dtm.isNodata(x)) v.push_back(x);
    std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
    return double(v[v.size() / 2]);
  }();
  for (const auto& [name, count] : kBatches) {
    SCOPED_TRACE(name);
    const fs::path dir = path(name);
    const Seams seams = seamsOf(dir);
    const RadarMosaic m = readRadarMosaic(dir);
    // The conventions of a single run's sar/: every layer, the grid in the metadata, a quicklook.
    for (const auto& l : layers) EXPECT_NO_THROW(m.layer(l)) << l;
    ASSERT_EQ(m.meta["grid"]["rows"], m.image.rows);
    ASSERT_EQ(m.meta["grid"]["cols"], m.image.cols);
    EXPECT_EQ(m.meta["sensor"]["rows"], m.image.rows);
    const RasterF ql = readRasterF(dir / "mosaic/sar/quicklook.png");
    EXPECT_EQ(ql.cols, m.image.cols);
    EXPECT_EQ(ql.rows, m.image.rows);
    ASSERT_EQ(m.meta["mosaic"]["tiles"].size(), count);
    // Placement: every pixel of the mosaic is, exactly, a pixel of one tile's own image at the
    // stated offset (all layers), and the tiles' shares add up to the mosaic's valid pixels.
    const std::size_t n = m.image.channels[0].size();
    std::vector<char> matched(n, 0);
    std::size_t owned = 0, valid = 0;
    for (const json& t : m.meta["mosaic"]["tiles"]) {
      const ExrImage img =
          readExr(dir / "tiles" / t["tile"].get<std::string>() / "run/sar/image.exr");
      const long long dr = t["row_offset"], dc = t["col_offset"];
      owned += t["pixels"].get<std::size_t>();
      for (int r = 0; r < img.rows; ++r)
        for (int c = 0; c < img.cols; ++c) {
          const long long mr = r + dr, mc = c + dc;
          if (mr < 0 || mc < 0 || mr >= m.image.rows || mc >= m.image.cols) continue;
          const std::size_t i = std::size_t(mr * m.image.cols + mc);
          bool same = true;
          for (const auto& l : layers) {
            const float a = m.layer(l)[i], b = img.channel(l)[std::size_t(r) * img.cols + c];
            same &= a == b || (std::isnan(a) && std::isnan(b));
          }
          matched[i] |= same && !std::isnan(m.layer("count")[i]);
        }
    }
    for (std::size_t i = 0; i < n; ++i) {
      if (std::isnan(m.layer("count")[i])) continue;
      ++valid;
      ASSERT_TRUE(matched[i]) << "pixel " << i;
    }
    EXPECT_EQ(owned, valid);
    EXPECT_EQ(m.meta["mosaic"]["owned_but_outside_the_tile_image"], 0);
    // Against the whole city as one tile (the same lattice): coverage (no gaps at the seams),
    // energy, per-pixel intensity, masks.
    std::size_t common = 0, gaps = 0, extra = 0, within = 0, seamPixels = 0, seamWithin = 0;
    std::size_t maskCells = 0, shadowAgree = 0, layoverAgree = 0;
    double ew = 0, em = 0;
    std::vector<double> diff;
    const auto& wi = whole.layer("intensity");
    for (int r = 0; r < whole.image.rows; ++r)
      for (int c = 0; c < whole.image.cols; ++c) {
        const std::size_t iw = std::size_t(r) * whole.image.cols + c;
        const long long mr = r + whole.row0 - m.row0, mc = c + whole.col0 - m.col0;
        const bool inside = mr >= 0 && mc >= 0 && mr < m.image.rows && mc < m.image.cols;
        const std::size_t im = inside ? std::size_t(mr * m.image.cols + mc) : 0;
        const bool hasW = !std::isnan(whole.layer("count")[iw]);
        const bool hasM = inside && !std::isnan(m.layer("count")[im]);
        gaps += hasW && !hasM;
        extra += hasM && !hasW;
        if (!hasW || !hasM) continue;
        ++common;
        const double a = wi[iw], b = m.layer("intensity")[im];
        ew += a, em += b;
        ++maskCells;
        shadowAgree += (whole.layer("shadow")[iw] > 0.5f) == (m.layer("shadow")[im] > 0.5f);
        layoverAgree += (whole.layer("layover")[iw] > 0.5f) == (m.layer("layover")[im] > 0.5f);
        if (!(a > 0 && b > 0)) continue;
        const double d = std::abs(10 * std::log10(a / b));
        diff.push_back(d);
        within += d <= 1.0;
        const auto xy = groundPoint(whole.meta, r, c, zMid);
        if (seams.near(xy[0], xy[1], 5)) {
          ++seamPixels;
          seamWithin += d <= 1.0;
        }
      }
    ASSERT_GT(common, 80000u);  // 200 m x 200 m at 0.5 m x 0.5 m slant: ~91 000
    EXPECT_LE(gaps, common / 1000) << "pixels of the whole city missing in the mosaic";
    EXPECT_LE(extra, common / 1000);
    EXPECT_NEAR(em / ew, 1.0, 0.005) << "energy";
    std::nth_element(diff.begin(), diff.begin() + diff.size() / 2, diff.end());
    const double median = diff[diff.size() / 2];
    // Measured (2x2 / 3x3): median 0.043 / 0.049 dB, 92.7 / 92.6 % within 1 dB, seam pixels
    // 98.7 / 91.9 %, energy ratio 1.0001 / 1.0000, masks >= 98.3 %.
    EXPECT_LT(median, 0.1);
    EXPECT_GE(double(within) / diff.size(), 0.9);
    EXPECT_GE(double(shadowAgree) / maskCells, 0.98);
    EXPECT_GE(double(layoverAgree) / maskCells, 0.98);
    EXPECT_GE(double(seamWithin) / seamPixels, 0.9);
    std::printf(
        "[ measured ] %s radar mosaic %d x %d: %zu common pixels, %zu gaps, %zu extra; "
        "energy ratio %.4f; intensity median |d| %.3f dB, %.4f within 1 dB, seam pixels "
        "(5 m) %.4f of %zu; shadow %.4f, layover %.4f agree\n",
        name, m.image.rows, m.image.cols, common, gaps, extra, em / ew, median,
        double(within) / diff.size(), double(seamWithin) / seamPixels, seamPixels,
        double(shadowAgree) / maskCells, double(layoverAgree) / maskCells);
  }
}

TEST_F(BatchCity, MosaicOnlyWritesTheRadarMosaicAgain) {
  // What the Slurm mosaic job runs: `lisar batch --mosaic-only -o DIR`.
  const fs::path sar = path("batch9/mosaic/sar");
  const std::string before = test::readFile(sar / "image.exr"), meta = test::readFile(sar / "metadata.json");
  fs::remove_all(sar);
  const auto r = test::runLisar("batch --mosaic-only -o " + path("batch9").string());
  ASSERT_EQ(r.exitCode, 0) << r.out << r.err;
  EXPECT_NE(r.out.find((sar / "image.exr").string()), std::string::npos) << r.out;
  EXPECT_NE(r.out.find((sar / "quicklook.png").string()), std::string::npos) << r.out;
  EXPECT_EQ(test::readFile(sar / "image.exr"), before);
  EXPECT_EQ(test::readFile(sar / "metadata.json"), meta);
}

TEST_F(BatchCity, ResumesOnlyTheTileWhoseDoneMarkerIsGone) {
  const json plan = json::parse(test::readFile(path("batch/batch.json")));
  const std::string redo = plan["tiles"][1]["name"], keep = plan["tiles"][2]["name"];
  const fs::path redoDir = path("batch/tiles") / redo;
  const auto keptTime = fs::last_write_time(path("batch/tiles") / keep / "DONE");
  fs::remove(redoDir / "DONE");
  fs::remove_all(redoDir / "core");
  const auto r = test::runLisar("batch " + path("scene.json").string() + tileArgs(gCity->tiles) +
                                " -o " + path("batch").string() + " --jobs 2");
  ASSERT_EQ(r.exitCode, 0) << r.out << r.err;
  EXPECT_NE(r.out.find("4 tiles: 1 done, 3 skipped (already done), 0 failed"), std::string::npos)
      << r.out;
  EXPECT_TRUE(fs::exists(redoDir / "DONE"));
  EXPECT_TRUE(fs::exists(redoDir / "core" / "dtm.tif"));
  EXPECT_EQ(fs::last_write_time(path("batch/tiles") / keep / "DONE"), keptTime);
  // The same folder with other tiles is refused rather than mixed.
  const auto other = test::runLisar("batch " + path("scene.json").string() + " " +
                                    gCity->tiles[0].string() + " -o " + path("batch").string());
  EXPECT_EQ(other.exitCode, 1);
  EXPECT_NE(other.err.find("holds a batch of another scene or other tiles"), std::string::npos)
      << other.err;
}

TEST_F(BatchCity, AFailingTileIsReportedTheOthersFinishAndTheExitIsNonZero) {
  // A LAS whose header promises more points than the file holds.
  const std::string good = test::readFile(gCity->tiles[0]);
  std::ofstream(path("corrupt.las"), std::ios::binary) << good.substr(0, good.size() / 2);
  const auto r =
      test::runLisar("batch " + path("scene.json").string() + " " + gCity->tiles[0].string() + " " +
                     path("corrupt.las").string() + " -o " + path("failing").string());
  EXPECT_EQ(r.exitCode, 1) << r.out << r.err;
  EXPECT_NE(r.out.find("2 tiles: 1 done, 0 skipped (already done), 1 failed"), std::string::npos)
      << r.out;
  EXPECT_NE(r.out.find("tile corrupt ("), std::string::npos) << r.out;  // the failure names it
  EXPECT_NE(r.err.find("corrupt.las"), std::string::npos) << r.err;
  const std::string goodName = gCity->tiles[0].stem().string();
  EXPECT_TRUE(fs::exists(path("failing/tiles") / goodName / "DONE"));
  EXPECT_FALSE(fs::exists(path("failing/tiles/corrupt/DONE")));
  EXPECT_TRUE(fs::exists(path("failing/mosaic/dtm.tif")));  // the finished tile is mosaicked
}

TEST_F(BatchCity, SlurmArrayGivesTheSameMosaicAsTheLocalBatch) {
  std::string why;
  if (!slurmUp(&why)) GTEST_SKIP() << "Slurm test skipped: " << why;
  runOnSlurm(path("scene.json").string() + tileArgs(gCity->tiles), path("slurm"));
  for (const auto& t : gCity->tiles)
    EXPECT_TRUE(fs::exists(path("slurm/tiles") / t.stem() / "DONE"))
        << test::readFile(path("slurm/slurm/tile-0.log"));
  ASSERT_TRUE(fs::exists(path("slurm/mosaic/dtm.tif"))) << test::readFile(path("slurm/slurm/mosaic.log"));
  // The mosaic job writes the radar-geometry mosaic too: the same as the local batch's.
  const ExrImage localSar = readExr(path("batch/mosaic/sar/image.exr"));
  const ExrImage slurmSar = readExr(path("slurm/mosaic/sar/image.exr"));
  ASSERT_EQ(localSar.names, slurmSar.names);
  for (std::size_t l = 0; l < localSar.names.size(); ++l) {
    std::size_t differ = 0;
    for (std::size_t i = 0; i < localSar.channels[l].size(); ++i) {
      const float a = localSar.channels[l][i], b = slurmSar.channels[l][i];
      differ += !(a == b || (std::isnan(a) && std::isnan(b)));
    }
    EXPECT_EQ(differ, 0u) << localSar.names[l];
  }
  // The same per-tile command on the same tiles: the same numbers, cell for cell.
  for (const char* product : {"dtm.tif", "geocoded.tif"}) {
    const RasterF local = readRasterF(path("batch/mosaic") / product);
    const RasterF slurm = readRasterF(path("slurm/mosaic") / product);
    ASSERT_EQ(local.cols, slurm.cols);
    ASSERT_EQ(local.rows, slurm.rows);
    std::size_t differ = 0;
    for (std::size_t i = 0; i < local.values.size(); ++i)
      differ += !(local.values[i] == slurm.values[i] ||
                  (std::isnan(local.values[i]) && std::isnan(slurm.values[i])));
    EXPECT_EQ(differ, 0u) << product;
  }
}

TEST(Batch, CommandLineErrors) {
  test::TempDir dir;
  auto r = test::runLisar("batch -o " + (dir / "o").string());
  EXPECT_EQ(r.exitCode, 1);
  EXPECT_NE(r.err.find("batch: a scene file and at least one tile are needed"), std::string::npos)
      << r.err;
  r = test::runLisar("batch --bogus -o x");
  EXPECT_NE(r.exitCode, 0);
  EXPECT_NE(r.err.find("--bogus"), std::string::npos) << r.err;
  r = test::runLisar("batch --tile-index 0 -o " + (dir / "none").string());
  EXPECT_EQ(r.exitCode, 1);
  EXPECT_NE(r.err.find("batch.json: no batch plan"), std::string::npos) << r.err;
}

// The four real tiles (UTM 17N, 100 m each).
std::vector<fs::path> realTiles(const fs::path& data) {
  std::vector<fs::path> tiles;
  for (int i = 0; i < 4; ++i) tiles.push_back(data / "las" / concat("mock_collection_", i, ".las"));
  return tiles;
}

// The mosaic covers the union of the tiles' cores, without holes along the seams.
void expectSeamlessRealMosaic(const fs::path& out) {
  const json plan = json::parse(test::readFile(out / "batch.json"));
  double minX = INFINITY, maxX = -INFINITY, minY = INFINITY, maxY = -INFINITY;
  for (const json& t : plan["tiles"]) {
    minX = std::min(minX, t["core"][0].get<double>());
    minY = std::min(minY, t["core"][1].get<double>());
    maxX = std::max(maxX, t["core"][2].get<double>());
    maxY = std::max(maxY, t["core"][3].get<double>());
  }
  const RasterF dtm = readRasterF(out / "mosaic" / "dtm.tif");
  EXPECT_DOUBLE_EQ(dtm.transform.t[0], minX);
  EXPECT_DOUBLE_EQ(dtm.transform.t[3], maxY);
  EXPECT_NEAR(dtm.cols * dtm.transform.cellWidth(), maxX - minX, 1e-6);
  EXPECT_NEAR(dtm.rows * dtm.transform.cellHeight(), maxY - minY, 1e-6);
  // The sparse real tiles leave nodata along the collection's outer edge (outside the ground
  // points' hull), never along the inner seams.
  std::vector<double> seamsX, seamsY;
  for (const json& t : plan["tiles"]) {
    if (t["core"][2].get<double>() < maxX) seamsX.push_back(t["core"][2]);
    if (t["core"][3].get<double>() < maxY) seamsY.push_back(t["core"][3]);
  }
  ASSERT_FALSE(seamsX.empty());
  ASSERT_FALSE(seamsY.empty());
  std::size_t holes = 0, seamCells = 0, seamHoles = 0;
  for (int row = 0; row < dtm.rows; ++row)
    for (int col = 0; col < dtm.cols; ++col) {
      const double x = dtm.transform.worldX(col + 0.5, 0), y = dtm.transform.worldY(0, row + 0.5);
      const bool hole = dtm.isNodata(dtm.at(col, row));
      holes += hole;
      if (x - minX < 10 || maxX - x < 10 || y - minY < 10 || maxY - y < 10) continue;
      bool seam = false;
      for (double sx : seamsX) seam |= std::abs(x - sx) < 3;
      for (double sy : seamsY) seam |= std::abs(y - sy) < 3;
      seamCells += seam;
      seamHoles += seam && hole;
    }
  EXPECT_GT(seamCells, 0u);
  EXPECT_EQ(seamHoles, 0u) << "of " << seamCells << " cells along the seams";
  EXPECT_LT(double(holes) / dtm.values.size(), 0.1) << holes << " nodata cells";
  EXPECT_NE(dtm.crsWkt.find("17N"), std::string::npos);
}

TEST(BatchRealData, FourMockCollectionTilesLocally) {
  LISAR_REQUIRE_DATA(data);
  test::TempDir dir;
  writeJson(dir / "scene.json", json::object());
  const auto r =
      test::runLisar("batch " + (dir / "scene.json").string() + tileArgs(realTiles(data)) + " -o " +
                     (dir / "out").string() + " --jobs 2");
  ASSERT_EQ(r.exitCode, 0) << r.out << r.err;
  EXPECT_NE(r.out.find("4 tiles: 4 done"), std::string::npos) << r.out;
  expectSeamlessRealMosaic(dir / "out");
}

TEST(BatchSlurm, RealTilesThroughAnArrayJobAndADependentMosaic) {
  LISAR_REQUIRE_DATA(data);
  std::string why;
  if (!slurmUp(&why)) GTEST_SKIP() << "Slurm test skipped: " << why;
  test::TempDir dir;
  writeJson(dir / "scene.json", json::object());
  runOnSlurm((dir / "scene.json").string() + tileArgs(realTiles(data)), dir / "out");
  for (int i = 0; i < 4; ++i)
    EXPECT_TRUE(fs::exists(dir / "out" / "tiles" / concat("mock_collection_", i) / "DONE"))
        << test::readFile(dir / "out" / "slurm" / concat("tile-", i, ".log"));
  ASSERT_TRUE(fs::exists(dir / "out" / "mosaic" / "dtm.tif"))
      << test::readFile(dir / "out" / "slurm" / "mosaic.log");
  expectSeamlessRealMosaic(dir / "out");
}

}  // namespace
}  // namespace lisar
