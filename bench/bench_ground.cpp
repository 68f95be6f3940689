// Ground / DTM / normalize: speed and accuracy.
//
//   bench_ground [--points N] [--runs R] [--pmf-points M] [--las FILE]... [--no-city] [--no-pmf]
//                [--smrf-threshold T] [--smrf-slope S] [--smrf-window W] [--smrf-mean-passes P]
//                [--smrf-square] [--threads T] [--no-stream] [--write-tiled N PATH] [--seed S]
//                [--dtm-variant mean|lowest|adaptive[:T[:R[:S]]]]... [--trim T|lowest]...
//                [--smrf-scalar E] [--smrf-low-outlier D] [--smrf-grow S]
//   bench_ground --scenes [--las FILE]... [--no-pmf] [--scene-seed N] [--scene-spacing M]
//
// --scenes: only the ground table (issue 17): the five hard synthetic scenes
// (ground_hardscenes.hpp) and every --las FILE (any format readPointCloud reads; reference
// ground = its class 2), with the default filter and each alternative (SMRF of issue 4, each
// new step alone, PMF): Type I / II / total / kappa and the filter's time.
//
// Every timing is given as wall seconds and process CPU seconds (user + system), with the load
// average before and after (the machine may be shared). --threads T: SMRF / normalize threads
// (0 = all cores). The streaming rows run the LAS-to-LAS functions the CLI uses
// (classifyGroundLasFile -> buildDtmFromLas -> normalizeLasFile, 1 M-point chunks) on the same
// cached file. --write-tiled N PATH: writes a LAS file of N points tiling copies of the cached
// city side by side (streamed, bounded memory) for the peak-memory runs of the CLI under
// /usr/bin/time -v (see docs/notes/issue-4.md), then exits.
//
// City (default 10 M points): the synthetic city (synth.hpp) scanned once and cached as LAS in
// $TMPDIR; then read + SMRF + DTM (1 m) + normalize timed (median of R runs), end-to-end points
// per second, PMF (PCL) timed on a corner crop of about M points beside SMRF on the same crop.
// Accuracy against the city's truth: Type I / II / total (reference ground = classes 2, 9 water
// and 11 road: the bare-earth surface), DTM RMSE by land use (cell mean of the true terrain),
// share of non-ground points with height above ground < -0.2 m.
// --las FILE: the same accuracy figures on a real file against its own class 2.
#include <sys/resource.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <map>
#include <string>
#include <thread>
#include <vector>

#include "bench_support.hpp"
#include "lisar/lidar/dtm.hpp"
#include "lisar/lidar/ground.hpp"
#include "lisar/lidar/ground_hardscenes.hpp"
#include "lisar/lidar/io.hpp"
#include "lisar/lidar/normalize.hpp"
#include "lisar/lidar/synth.hpp"
using lisar::bench::median;
using lisar::bench::cpuSeconds;
using lisar::bench::loadAverage;

namespace {

lisar::SmrfOptions gSmrf;  // from the command line (defaults: the library's)
int gThreads = 0;
std::pair<std::size_t, std::string> gTiled;  // --write-tiled
bool gStream = true;
std::vector<double> gTrims;  // --trim T (repeatable): second-pass experiments
std::uint64_t gSeed = 1;     // --seed: the synthetic city's seed
// --dtm-variant mean|lowest|adaptive[:T[:R]] (repeatable): DTM cell-value variants on the same
// SMRF ground (Type I/II are SMRF's); "adaptive:T:R:S": residual RMS threshold T m, radius R
// cells, rejected share S (1 = off).
std::vector<std::pair<std::string, lisar::DtmOptions>> gVariants;

lisar::DtmOptions parseVariant(const std::string& v) {
  lisar::DtmOptions o;
  if (v == "mean") o.cellValue = lisar::DtmCellValue::Mean;
  else if (v == "lowest") o.cellValue = lisar::DtmCellValue::Lowest;
  else if (v.rfind("adaptive", 0) == 0) {
    o.cellValue = lisar::DtmCellValue::Adaptive;
    const auto a = v.find(':');
    if (a != std::string::npos) {
      o.roughCover = std::stod(v.substr(a + 1));
      const auto b = v.find(':', a + 1);
      if (b != std::string::npos) o.roughRadius = std::stoi(v.substr(b + 1));
      const auto c = b == std::string::npos ? b : v.find(':', b + 1);
      if (c != std::string::npos) o.coverShare = std::stod(v.substr(c + 1));
      const auto d = c == std::string::npos ? c : v.find(':', c + 1);
      if (d != std::string::npos) o.smoothRadius = std::stoi(v.substr(d + 1));
      const auto e = d == std::string::npos ? d : v.find(':', d + 1);
      if (e != std::string::npos) o.clampFilled = std::stoi(v.substr(e + 1)) != 0;
    }
  } else {
    std::fprintf(stderr, "bench_ground: bad --dtm-variant %s\n", v.c_str());
    std::exit(2);
  }
  return o;
}

// Share (%) of the points with !ref[i] and a height above ground < -0.2 m over `dtm`.
double negativeShare(const lisar::PointCloud& cloud, const lisar::RasterF& dtm,
                     const std::vector<std::uint8_t>& ref, int threads) {
  lisar::PointCloud c2;
  c2.x = cloud.x, c2.y = cloud.y, c2.z = cloud.z, c2.crs = cloud.crs;
  lisar::NormalizeOptions no;
  no.threads = threads;
  lisar::normalizeHeights(c2, dtm, no);
  const auto& h = c2.findExtra("HeightAboveGround")->values;
  std::size_t nonGround = 0, negative = 0;
  for (std::size_t i = 0; i < cloud.size(); ++i)
    if (!ref[i] && h[i] != lisar::kHeightAboveGroundNodata) {
      ++nonGround;
      negative += h[i] < -0.2;
    }
  return 100.0 * negative / std::max<std::size_t>(nonGround, 1);
}

std::string variantName(const lisar::DtmOptions& o) {
  char b[128];
  const char* clamp = o.clampFilled ? "" : ", no clamp";
  if (o.cellValue == lisar::DtmCellValue::Mean) return std::string("mean") + clamp;
  if (o.cellValue == lisar::DtmCellValue::Lowest) return std::string("lowest") + clamp;
  std::snprintf(b, sizeof b, "adaptive %.2f m or %.2f share, %dx%d, plane %dx%d%s", o.roughCover,
                o.coverShare, 2 * o.roughRadius + 1, 2 * o.roughRadius + 1,
                2 * o.smoothRadius + 1, 2 * o.smoothRadius + 1, clamp);
  return b;
}



using Clock = std::chrono::steady_clock;
double seconds(Clock::time_point a, Clock::time_point b) {
  return std::chrono::duration<double>(b - a).count();
}

std::vector<std::uint8_t> referenceGround(const lisar::PointCloud& c, bool synthetic) {
  std::vector<std::uint8_t> ref(c.size());
  for (std::size_t i = 0; i < c.size(); ++i) {
    const int k = c.classification[i];
    ref[i] = k == 2 || (synthetic && (k == 9 || k == 11));
  }
  return ref;
}

void printErrors(const char* scene, const char* method, const lisar::GroundErrors& e,
                 double secondsTaken, std::size_t points) {
  std::printf("| %-22s | %-5s | %7.2f%% | %7.2f%% | %7.2f%% | %8.3f s | %6.2f M/s |\n", scene,
              method, 100 * e.typeI(), 100 * e.typeII(), 100 * e.total(), secondsTaken,
              points / secondsTaken / 1e6);
}

// Share of reference non-ground points with HeightAboveGround < -0.2 m (nodata excluded).
void printNegatives(const char* scene, const lisar::PointCloud& c,
                    const std::vector<std::uint8_t>& ref) {
  const lisar::ExtraDimension* hag = c.findExtra("HeightAboveGround");
  std::size_t nonGround = 0, negative = 0, nodata = 0;
  for (std::size_t i = 0; i < c.size(); ++i) {
    if (hag->values[i] == lisar::kHeightAboveGroundNodata) {
      ++nodata;
      continue;
    }
    if (ref[i]) continue;
    ++nonGround;
    negative += hag->values[i] < -0.2;
  }
  std::printf("%s: %zu of %zu non-ground points with HAG < -0.2 m (%.3f%%); %zu points nodata\n",
              scene, negative, nonGround, 100.0 * negative / std::max<std::size_t>(nonGround, 1),
              nodata);
  // Where they are: by class, and by return (last/only or not).
  std::map<int, std::pair<std::size_t, std::size_t>> byClass;  // class -> (negative, all)
  std::size_t lastOrOnly = 0;
  for (std::size_t i = 0; i < c.size(); ++i) {
    if (ref[i] || hag->values[i] == lisar::kHeightAboveGroundNodata) continue;
    auto& e = byClass[c.classification.empty() ? -1 : c.classification[i]];
    ++e.second;
    if (hag->values[i] < -0.2) {
      ++e.first;
      if (c.hasReturns() && c.returnNumber[i] == c.numberOfReturns[i]) ++lastOrOnly;
    }
  }
  std::printf("  by class (negative / non-ground):");
  for (const auto& [k, e] : byClass) std::printf(" %d: %zu/%zu", k, e.first, e.second);
  std::printf("; last or only returns among the negatives: %zu\n", lastOrOnly);
}

lisar::PointCloud crop(const lisar::PointCloud& c, std::size_t target) {
  // A square at the south-west corner holding about `target` points.
  double minX = INFINITY, minY = INFINITY, maxX = -INFINITY, maxY = -INFINITY;
  for (std::size_t i = 0; i < c.size(); ++i) {
    minX = std::min(minX, c.x[i]), maxX = std::max(maxX, c.x[i]);
    minY = std::min(minY, c.y[i]), maxY = std::max(maxY, c.y[i]);
  }
  const double share = std::min(1.0, double(target) / double(c.size()));
  const double side = std::sqrt(share) * std::max(maxX - minX, maxY - minY);
  lisar::PointCloud out;
  out.crs = c.crs;
  for (std::size_t i = 0; i < c.size(); ++i)
    if (c.x[i] < minX + side && c.y[i] < minY + side) {
      out.x.push_back(c.x[i]);
      out.y.push_back(c.y[i]);
      out.z.push_back(c.z[i]);
      out.classification.push_back(c.classification[i]);
      out.returnNumber.push_back(c.returnNumber[i]);
      out.numberOfReturns.push_back(c.numberOfReturns[i]);
    }
  return out;
}

// The LAS-to-LAS streaming functions (what `lisar ground / dtm / normalize` run on LAS).
void streamBench(const std::filesystem::path& cache, int runs, const lisar::GroundOptions& go,
                 const lisar::NormalizeOptions& no) {
  const std::filesystem::path dir = cache.parent_path();
  const auto groundPath = dir / "lisar_bench_stream_ground.las";
  const auto normPath = dir / "lisar_bench_stream_normalized.las";
  std::vector<double> tg, td, tn, cg, cd, cn;
  std::size_t points = 0;
  const std::string loadBefore = loadAverage();
  for (int run = 0; run < runs; ++run) {
    const auto t0 = Clock::now();
    const double c0 = cpuSeconds();
    points = lisar::classifyGroundLasFile(cache, groundPath, go).points;
    const auto t1 = Clock::now();
    const double c1 = cpuSeconds();
    const lisar::RasterF dtm = lisar::buildDtmFromLas(groundPath, {});
    const auto t2 = Clock::now();
    const double c2 = cpuSeconds();
    lisar::normalizeLasFile(groundPath, dtm, normPath, no);
    const auto t3 = Clock::now();
    const double c3 = cpuSeconds();
    tg.push_back(seconds(t0, t1)), td.push_back(seconds(t1, t2)), tn.push_back(seconds(t2, t3));
    cg.push_back(c1 - c0), cd.push_back(c2 - c1), cn.push_back(c3 - c2);
  }
  std::filesystem::remove(groundPath);
  std::filesystem::remove(normPath);
  const double n = double(points);
  std::printf("\nstreaming, LAS file to LAS file (1 M-point chunks), median of %d runs; load "
              "average before: %s; after: %s\n\n",
              runs, loadBefore.c_str(), loadAverage().c_str());
  std::printf("| stage (streamed) | wall s | CPU s | M points/s (wall) |\n| --- | --- | --- | --- |\n");
  auto row = [&](const char* name, double s, double c) {
    std::printf("| %s | %.3f | %.3f | %.2f |\n", name, s, c, n / s / 1e6);
  };
  row("ground: read x2, smrf, write", median(tg), median(cg));
  row("dtm: read, 1 m + TIN fill", median(td), median(cd));
  row("normalize: read, HAG, write", median(tn), median(cn));
  row("end to end (file to file)", median(tg) + median(td) + median(tn),
      median(cg) + median(cd) + median(cn));
}

// N points: copies of the cached city side by side (shifted by its extent), streamed.
void writeTiled(const std::filesystem::path& cache, double extent, std::size_t target,
                const std::filesystem::path& out) {
  const lisar::PointCloud city = lisar::readPointCloud(cache);
  const int side = int(std::ceil(std::sqrt(double(target) / double(city.size()))));
  lisar::LasStreamWriter writer(out, city);
  lisar::PointCloud tile = city;
  std::size_t written = 0;
  for (int k = 0; written < target; ++k) {
    const double dx = (k % side) * extent, dy = (k / side) * extent;
    const std::size_t n = std::min(city.size(), target - written);
    tile = city;
    tile.resize(n);
    for (std::size_t i = 0; i < n; ++i) tile.x[i] += dx, tile.y[i] += dy;
    writer.append(tile);
    written += n;
  }
  writer.finish();
  std::printf("%s: %zu points (%d tiles a side, %.0f m tiles)\n", out.c_str(), written, side,
              extent);
}

void cityBench(std::size_t points, int runs, std::size_t pmfPoints) {
  // About 11 returns per m^2 at the default 10 pulses per m^2.
  const double extent = std::clamp(std::round(std::sqrt(double(points) / 11.0)), 100.0, 3000.0);
  lisar::SynthOptions so;
  so.extent = extent;
  so.seed = gSeed;
  const lisar::SyntheticCity city = lisar::generateCity(so);
  const char* tmp = std::getenv("TMPDIR");
  const std::filesystem::path cache = std::filesystem::path(tmp ? tmp : "/tmp") /
                                      ("lisar_bench_city_" + std::to_string(int(extent)) +
                                       (gSeed == 1 ? "" : "_seed" + std::to_string(gSeed)) +
                                       ".las");
  if (!std::filesystem::exists(cache)) {
    std::printf("scanning the synthetic city (%g m) into %s ...\n", extent, cache.c_str());
    lisar::writeLas(cache, lisar::scanCityToCloud(city));
  }
  if (gTiled.first) return writeTiled(cache, extent, gTiled.first, gTiled.second);
  std::vector<double> tRead, tGround, tDtm, tNorm, cRead, cGround, cDtm, cNorm;
  lisar::PointCloud cloud;
  std::vector<std::uint8_t> ground;
  lisar::RasterF dtm;
  lisar::GroundOptions go;
  go.method = lisar::GroundMethod::Smrf;
  go.smrf = gSmrf;
  go.smrf.threads = gThreads;
  lisar::NormalizeOptions no;
  no.threads = gThreads;
  const std::string loadBefore = loadAverage();
  for (int run = 0; run < runs; ++run) {
    const auto t0 = Clock::now();
    const double c0 = cpuSeconds();
    cloud = lisar::readPointCloud(cache);
    const auto t1 = Clock::now();
    const double c1 = cpuSeconds();
    ground = lisar::classifyGround(cloud, go).isGround;
    const auto t2 = Clock::now();
    const double c2 = cpuSeconds();
    dtm = lisar::buildDtm(cloud, {}, &ground);
    const auto t3 = Clock::now();
    const double c3 = cpuSeconds();
    lisar::normalizeHeights(cloud, dtm, no);
    const auto t4 = Clock::now();
    const double c4 = cpuSeconds();
    tRead.push_back(seconds(t0, t1));
    tGround.push_back(seconds(t1, t2));
    tDtm.push_back(seconds(t2, t3));
    tNorm.push_back(seconds(t3, t4));
    cRead.push_back(c1 - c0);
    cGround.push_back(c2 - c1);
    cDtm.push_back(c3 - c2);
    cNorm.push_back(c4 - c3);
  }
  const double n = double(cloud.size());
  const double total = median(tRead) + median(tGround) + median(tDtm) + median(tNorm);
  const double cpuTotal = median(cRead) + median(cGround) + median(cDtm) + median(cNorm);
  std::printf("\n## synthetic city %g m x %g m, %zu points, median of %d runs, threads %d "
              "(0 = all %u cores)\n\nload average before: %s; after: %s\n\n",
              extent, extent, cloud.size(), runs, gThreads, std::thread::hardware_concurrency(),
              loadBefore.c_str(), loadAverage().c_str());
  std::printf("| stage (in memory) | wall s | CPU s | M points/s (wall) |\n| --- | --- | --- | --- |\n");
  auto row = [&](const char* name, double s, double c) {
    std::printf("| %s | %.3f | %.3f | %.2f |\n", name, s, c, n / s / 1e6);
  };
  row("read LAS", median(tRead), median(cRead));
  row("ground (smrf)", median(tGround), median(cGround));
  row("dtm 1 m + TIN fill", median(tDtm), median(cDtm));
  row("normalize", median(tNorm), median(cNorm));
  row("end to end", total, cpuTotal);
  if (gStream) streamBench(cache, runs, go, no);

  const std::vector<std::uint8_t> ref = referenceGround(cloud, true);
  std::printf("\n| scene | method | Type I | Type II | total | time | speed |\n");
  std::printf("| --- | --- | --- | --- | --- | --- | --- |\n");
  printErrors("city (all)", "smrf", lisar::compareGround(ref, ground), median(tGround),
              cloud.size());
  {
    // Where the errors are: reference objects accepted and reference ground rejected, by class.
    std::map<int, std::pair<std::size_t, std::size_t>> byClass;  // class -> (wrong, all)
    for (std::size_t i = 0; i < cloud.size(); ++i) {
      auto& [wrong, all] = byClass[cloud.classification[i]];
      ++all;
      wrong += (ground[i] != 0) != (ref[i] != 0);
    }
    std::printf("city errors by class (wrong / points):");
    for (const auto& [k, v] : byClass) std::printf(" %d: %zu/%zu", k, v.first, v.second);
    std::printf("\n");
  }
  if (pmfPoints > 0) {
    const lisar::PointCloud part = crop(cloud, pmfPoints);
    const std::vector<std::uint8_t> partRef = referenceGround(part, true);
    lisar::GroundOptions pg = go;
    auto a = Clock::now();
    const auto smrf = lisar::classifyGround(part, pg).isGround;
    auto b = Clock::now();
    pg.method = lisar::GroundMethod::Pmf;
    const auto pmf = lisar::classifyGround(part, pg).isGround;
    auto c = Clock::now();
    char name[64];
    std::snprintf(name, sizeof name, "city crop %zu pts", part.size());
    printErrors(name, "smrf", lisar::compareGround(partRef, smrf), seconds(a, b), part.size());
    printErrors(name, "pmf", lisar::compareGround(partRef, pmf), seconds(b, c), part.size());
    std::printf("PMF / SMRF time on the crop: %.1fx\n", seconds(b, c) / seconds(a, b));
  }
  // DTM RMSE against the cell mean of the true terrain (4 x 4 samples), by the true land use.
  // Meadow and crop carry no class-2 truth points (their points are low vegetation), so the
  // DTM there is what the filter accepted; the mound (6 m, 37-degree flanks) is in meadows.
  const double originX = city.options().originE, originY = city.options().originN;
  auto rmseByLandUse = [&](const lisar::RasterF& d, std::size_t* nodata) {
    std::map<std::string, std::pair<double, std::size_t>> errors;
    std::size_t missing = 0;
    for (int r = 0; r < d.rows; ++r)
      for (int col = 0; col < d.cols; ++col) {
        const double cx = d.transform.worldX(col + 0.5, r + 0.5) - originX;
        const double cy = d.transform.worldY(col + 0.5, r + 0.5) - originY;
        if (cx < 0.5 || cy < 0.5 || cx > extent - 0.5 || cy > extent - 0.5) continue;
        const float v = d.at(col, r);
        if (d.isNodata(v)) {
          ++missing;
          continue;
        }
        double truth = 0;
        for (int j = 0; j < 4; ++j)
          for (int i = 0; i < 4; ++i)
            truth += city.terrainHeight(cx + (i - 1.5) * d.transform.cellWidth() / 4,
                                        cy + (j - 1.5) * d.transform.cellWidth() / 4);
        truth /= 16;
        const std::string& kind = city.region(city.regionAt(cx, cy)).className;
        const bool open = kind == "road" || kind == "ground" || kind == "water";
        for (const std::string& key : {kind, std::string(open ? "OPEN (road+ground+water)" : "")})
          if (!key.empty()) {
            errors[key].first += (v - truth) * (v - truth);
            ++errors[key].second;
          }
      }
    if (nodata) *nodata = missing;
    return errors;
  };
  std::size_t missing = 0;
  const auto errors = rmseByLandUse(dtm, &missing);
  std::printf("\nDTM (smrf ground, 1 m, default cell value, TIN-filled) RMSE vs truth; %zu cells nodata\n\n"
              "| land use | RMSE m | cells |\n| --- | --- | --- |\n", missing);
  for (const auto& [kind, e] : errors)
    std::printf("| %s | %.3f | %zu |\n", kind.c_str(), std::sqrt(e.first / e.second), e.second);
  auto rmOf = [&](const lisar::RasterF& d, const char* k) {
    const auto e2 = rmseByLandUse(d, nullptr);
    const auto it = e2.find(k);
    return it == e2.end() ? NAN : std::sqrt(it->second.first / it->second.second);
  };
  // DTM cell-value variants on SMRF's ground, and the default chain (`lisar ground` auto: the
  // file's class 2, then the default DTM).
  {
    std::printf("\n| DTM cell value (smrf ground) | cells lowest | RMSE open | RMSE buildings | "
                "RMSE low veg | HAG < -0.2, truth non-ground | HAG < -0.2, smrf non-ground | "
                "dtm wall s | dtm CPU s |\n| --- | --- | --- | --- | --- | --- | --- | --- | --- |\n");
    auto variants = gVariants;
    if (variants.empty()) variants.push_back({"default", lisar::DtmOptions{}});
    for (const auto& [name, dopt] : variants) {
      lisar::DtmStats st;
      const auto a = Clock::now();
      const double ca = cpuSeconds();
      const lisar::RasterF d2 = lisar::buildDtm(cloud, dopt, &ground, &st);
      const double wall = seconds(a, Clock::now()), cpu = cpuSeconds() - ca;
      std::printf("| %s | %zu of %zu | %.3f | %.3f | %.3f | %.3f%% | %.3f%% | %.3f | %.3f |\n",
                  variantName(dopt).c_str(), st.cellsLowest, st.cellsWithGround,
                  rmOf(d2, "OPEN (road+ground+water)"), rmOf(d2, "building"),
                  rmOf(d2, "low_vegetation"), negativeShare(cloud, d2, ref, gThreads),
                  negativeShare(cloud, d2, ground, gThreads), wall, cpu);
    }
    // The file's class 2 only (`lisar dtm --ground-classes 2`, PDAL's choice): the synthetic
    // city writes lawns, soil and forest floor as 2; roads 11 and water 9 are then TIN-filled.
    std::vector<std::uint8_t> class2(cloud.size());
    for (std::size_t i = 0; i < cloud.size(); ++i) class2[i] = cloud.classification[i] == 2;
    for (const auto& [name, dopt] : variants) {
      const lisar::RasterF d2 = lisar::buildDtm(cloud, dopt, &class2);
      std::printf("| auto chain, class 2 only, %s | | %.3f | %.3f | %.3f | %.3f%% | "
                  "(class-2 non-ground: %.3f%%) | | |\n",
                  variantName(dopt).c_str(), rmOf(d2, "OPEN (road+ground+water)"),
                  rmOf(d2, "building"), rmOf(d2, "low_vegetation"),
                  negativeShare(cloud, d2, ref, gThreads),
                  negativeShare(cloud, d2, class2, gThreads));
    }
    {
      lisar::PointCloud c2 = cloud;
      lisar::normalizeHeights(c2, lisar::buildDtm(cloud, {}, &class2), no);
      printNegatives("city normalize, auto chain with class 2 only, non-ground by the truth", c2,
                     ref);
    }
    {
      // The default chain: `lisar ground` (auto: the file's classes) then `lisar dtm` (ground =
      // classes 2, 9 water, 11 road surface: the reference ground of the city).
      const lisar::RasterF d3 = lisar::buildDtm(cloud, {}, &ref);
      std::printf("default chain (auto, DTM from classes 2, 9, 11, default cell value): RMSE open "
                  "%.3f, buildings %.3f, "
                  "low veg %.3f, HAG < -0.2 of the truth non-ground %.3f%%\n",
                  rmOf(d3, "OPEN (road+ground+water)"), rmOf(d3, "building"),
                  rmOf(d3, "low_vegetation"), negativeShare(cloud, d3, ref, gThreads));
    }
    const lisar::GroundErrors ge = lisar::compareGround(ref, class2);
    std::printf("auto chain ground (class 2) vs reference (2, 9, 11): Type I %.2f%%, Type II "
                "%.2f%%, total %.2f%%\n", 100 * ge.typeI(), 100 * ge.typeII(), 100 * ge.total());
  }
  // Experiments (--trim T..., --trim lowest): a second pass against the DTM: SMRF ground points
  // more than T m above the first DTM are dropped from the ground and the DTM is rebuilt (the
  // Type I/II columns count them as rejected); "lowest": the cell value is the lowest point.
  if (!gTrims.empty()) {
    std::printf("\n| second pass: drop ground > T above DTM | Type I | Type II | total | RMSE open | "
                "RMSE buildings | RMSE low veg | HAG < -0.2 (truth non-ground) |\n"
                "| --- | --- | --- | --- | --- | --- | --- | --- |\n");
    const std::vector<double> hag0 = cloud.findExtra("HeightAboveGround")->values;
    for (double t : gTrims) {
      // t = NaN: no trimming, the DTM's cell value is the lowest ground point instead.
      std::vector<std::uint8_t> g2 = ground;
      lisar::DtmOptions dopt;
      dopt.cellValue = lisar::DtmCellValue::Mean;  // session 2's experiments: the cell mean
      if (std::isnan(t))
        dopt.cellValue = lisar::DtmCellValue::Lowest;
      else
        for (std::size_t i = 0; i < cloud.size(); ++i)
          if (g2[i] && hag0[i] != lisar::kHeightAboveGroundNodata && hag0[i] > t) g2[i] = 0;
      const lisar::RasterF d2 = lisar::buildDtm(cloud, dopt, &g2);
      lisar::PointCloud c2;
      c2.x = cloud.x, c2.y = cloud.y, c2.z = cloud.z, c2.crs = cloud.crs;
      lisar::normalizeHeights(c2, d2, no);
      const auto& h2 = c2.findExtra("HeightAboveGround")->values;
      std::size_t nonGround = 0, negative = 0;
      for (std::size_t i = 0; i < cloud.size(); ++i)
        if (!ref[i] && h2[i] != lisar::kHeightAboveGroundNodata) {
          ++nonGround;
          negative += h2[i] < -0.2;
        }
      const auto e2 = rmseByLandUse(d2, nullptr);
      auto rm = [&](const char* k) {
        const auto it = e2.find(k);
        return it == e2.end() ? NAN : std::sqrt(it->second.first / it->second.second);
      };
      const lisar::GroundErrors ge = lisar::compareGround(ref, g2);
      std::printf("| %.2f m | %.2f%% | %.2f%% | %.2f%% | %.3f | %.3f | %.3f | %.3f%% |\n", t,
                  100 * ge.typeI(), 100 * ge.typeII(), 100 * ge.total(),
                  rm("OPEN (road+ground+water)"), rm("building"), rm("low_vegetation"),
                  100.0 * negative / std::max<std::size_t>(nonGround, 1));
    }
  }
  // Extent invariance: SMRF + DTM on a 300 m tile with a 60 m buffer (twice the window) against
  // the whole city's DTM, over the tile's cells (what `lisar batch` mosaics).
  {
    const double x0 = originX + 300, x1 = originX + 600, y0 = originY + 300, y1 = originY + 600;
    const double buffer = 60;
    lisar::PointCloud tile;
    tile.crs = cloud.crs;
    for (std::size_t i = 0; i < cloud.size(); ++i)
      if (cloud.x[i] >= x0 - buffer && cloud.x[i] < x1 + buffer && cloud.y[i] >= y0 - buffer &&
          cloud.y[i] < y1 + buffer) {
        tile.x.push_back(cloud.x[i]);
        tile.y.push_back(cloud.y[i]);
        tile.z.push_back(cloud.z[i]);
        tile.returnNumber.push_back(cloud.returnNumber[i]);
        tile.numberOfReturns.push_back(cloud.numberOfReturns[i]);
        tile.classification.push_back(cloud.classification[i]);
      }
    for (double shift : {0.0, 0.37}) {
    // shift: SMRF runs on the tile moved by `shift` m in x and y (its grid then lies off the
    // whole city's lattice, as session 1's grid at the tile's minimum corner did); the DTM is
    // built at the true coordinates from those classes.
    lisar::PointCloud moved = tile;
    for (std::size_t i = 0; i < moved.size(); ++i) moved.x[i] += shift, moved.y[i] += shift;
    const auto tileGround = lisar::classifyGround(moved, go).isGround;
    const lisar::RasterF tileDtm = lisar::buildDtm(tile, {}, &tileGround);
    std::size_t cells = 0, within = 0;
    double worst = 0;
    for (int r = 0; r < tileDtm.rows; ++r)
      for (int col = 0; col < tileDtm.cols; ++col) {
        const double cx = tileDtm.transform.worldX(col + 0.5, r + 0.5);
        const double cy = tileDtm.transform.worldY(col + 0.5, r + 0.5);
        if (cx < x0 || cx >= x1 || cy < y0 || cy >= y1) continue;
        const int wc = int(dtm.transform.colOf(cx)), wr = int(dtm.transform.rowOf(cy));
        const float a = tileDtm.at(col, r), b = dtm.at(wc, wr);
        if (tileDtm.isNodata(a) || dtm.isNodata(b)) continue;
        ++cells;
        within += std::fabs(a - b) <= 0.05;
        worst = std::max(worst, double(std::fabs(a - b)));
      }
    std::printf("\nextent: 300 m tile + 60 m buffer vs the whole city (SMRF grid shifted %.2f m), "
                "DTM cells in the tile: %zu of %zu within 0.05 m (%.2f%%), max |diff| %.3f m\n",
                shift, within, cells, 100.0 * within / std::max<std::size_t>(cells, 1), worst);
    }
  }
  std::vector<std::uint8_t> byFilter(cloud.size());
  for (std::size_t i = 0; i < cloud.size(); ++i) byFilter[i] = ground[i];
  printNegatives("city normalize, non-ground by the truth", cloud, ref);
  printNegatives("city normalize, non-ground by smrf", cloud, byFilter);
}

void lasBench(const std::string& path, bool withPmf) {
  lisar::PointCloud cloud = lisar::readPointCloud(path);
  if (!cloud.hasClassification()) {
    std::printf("%s: no classification, skipped\n", path.c_str());
    return;
  }
  const std::vector<std::uint8_t> ref = referenceGround(cloud, false);
  // Reference heights: many of autzen's class-1 points lie on the ground itself, so the errors
  // are also given over the reference objects at least 0.5 m above the class-2 DTM.
  lisar::PointCloud copy = cloud;
  lisar::normalizeHeights(copy, lisar::buildDtm(cloud, {}, &ref));
  const std::vector<double>& refHag = copy.findExtra("HeightAboveGround")->values;
  std::vector<std::uint8_t> clear(cloud.size());
  for (std::size_t i = 0; i < cloud.size(); ++i) clear[i] = ref[i] || refHag[i] >= 0.5;
  std::printf("\n## %s (%zu points, %zu class 2), against its own class 2\n\n", path.c_str(),
              cloud.size(), std::size_t(std::count(ref.begin(), ref.end(), 1)));
  std::printf("| scene | method | Type I | Type II | total | time | speed |\n");
  std::printf("| --- | --- | --- | --- | --- | --- | --- |\n");
  const std::string scene = std::filesystem::path(path).filename().string();
  lisar::GroundOptions go;
  go.smrf = gSmrf;
  std::vector<std::uint8_t> smrf;
  for (auto method : {lisar::GroundMethod::Smrf, lisar::GroundMethod::Pmf}) {
    if (method == lisar::GroundMethod::Pmf && !withPmf) continue;
    go.method = method;
    const auto a = Clock::now();
    auto g = lisar::classifyGround(cloud, go).isGround;
    const auto b = Clock::now();
    printErrors(scene.c_str(), lisar::toString(method).c_str(), lisar::compareGround(ref, g),
                seconds(a, b), cloud.size());
    printErrors((scene + " obj>=0.5m").c_str(), lisar::toString(method).c_str(),
                lisar::compareGround(ref, g, clear), seconds(a, b), cloud.size());
    if (method == lisar::GroundMethod::Smrf) smrf = g;
  }
  printNegatives((scene + " normalize (DTM from its class 2)").c_str(), copy, ref);
  {
    auto variants = gVariants;
    if (variants.empty()) variants.push_back({"default", lisar::DtmOptions{}});
    std::printf("\n| %s: DTM cell value | DTM from | cells lowest | HAG < -0.2, class non-ground | "
                "HAG < -0.2, smrf non-ground |\n| --- | --- | --- | --- | --- |\n", scene.c_str());
    for (const auto& [name, dopt] : variants)
      for (int from = 0; from < 2; ++from) {
        if (from == 1 && smrf.empty()) continue;
        lisar::DtmStats st;
        const lisar::RasterF d2 = lisar::buildDtm(cloud, dopt, from ? &smrf : &ref, &st);
        std::printf("| %s | %s | %zu of %zu | %.3f%% | %s |\n", variantName(dopt).c_str(),
                    from ? "smrf" : "its class 2 (auto chain)", st.cellsLowest,
                    st.cellsWithGround, negativeShare(cloud, d2, ref, 0),
                    from ? (std::to_string(negativeShare(cloud, d2, smrf, 0)) + "%").c_str()
                         : "");
      }
  }
  lisar::normalizeHeights(cloud, lisar::buildDtm(cloud, {}, &smrf));
  printNegatives((scene + " normalize (DTM from smrf), non-ground by class").c_str(), cloud, ref);
  printNegatives((scene + " normalize (DTM from smrf), non-ground by smrf").c_str(), cloud, smrf);
}

// --scenes: the hard synthetic scenes (ground_hardscenes.hpp) and every --las FILE (any format
// readPointCloud reads; reference ground = its class 2, noise 7/18 left out) with the default
// filter and each alternative: Type I / II / total / kappa, filter time. One table.
struct NamedMethod {
  std::string name;
  lisar::GroundOptions options;
};

std::vector<NamedMethod> tableMethods(bool withPmf) {
  std::vector<NamedMethod> m;
  lisar::GroundOptions base;
  base.method = lisar::GroundMethod::Smrf;
  base.smrf = gSmrf;
  base.smrf.threads = gThreads;
  m.push_back({"default", base});
  // Each issue-17 step alone and together, on the same SMRF (the default row takes the command
  // line's --smrf-* values).
  auto variant = [&](const char* name, double lowDepth, double grow) {
    lisar::GroundOptions v = base;
    v.smrf.lowOutlierDepth = lowDepth;
    v.smrf.growStep = grow;
    m.push_back({name, v});
  };
  variant("smrf (issue 4)", 0, 0);
  variant("smrf + low outliers", 1.0, 0);
  variant("smrf + grow 0.2", 0, 0.2);
  variant("smrf + low out. + grow 0.5", 1.0, 0.5);
  if (withPmf) {
    lisar::GroundOptions pmf = base;
    pmf.method = lisar::GroundMethod::Pmf;
    m.push_back({"pmf", pmf});
  }
  return m;
}

void tableRow(const std::string& scene, const std::string& method, const lisar::GroundErrors& e,
              double wall, std::size_t points) {
  std::printf("| %-20s | %-26s | %6.2f%% | %6.2f%% | %6.2f%% | %6.2f%% | %7.3f s | %5.2f M/s |\n",
              scene.c_str(), method.c_str(), 100 * e.typeI(), 100 * e.typeII(), 100 * e.total(),
              100 * e.kappa(), wall, points / wall / 1e6);
  std::fflush(stdout);
}

void scenesBench(const std::vector<std::string>& files, bool withPmf, std::uint32_t seed,
                 double spacing) {
  const auto methods = tableMethods(withPmf);
  std::printf(
      "\n## ground filters on the hard scenes (seed %u, spacing %.2f m) and files\n\n"
      "load average before: %s\n\n",
      seed, spacing, loadAverage().c_str());
  std::printf(
      "| scene | method | Type I | Type II | total | kappa | time | speed |\n"
      "| --- | --- | --- | --- | --- | --- | --- | --- |\n");
  std::vector<double> meanTotal(methods.size(), 0.0);
  int scenes = 0;
  auto run = [&](const std::string& name, const lisar::PointCloud& cloud,
                 const std::vector<std::uint8_t>& truth,
                 const std::vector<std::uint8_t>& considered, bool inMean) {
    for (std::size_t k = 0; k < methods.size(); ++k) {
      const auto a = Clock::now();
      const auto g = lisar::classifyGround(cloud, methods[k].options).isGround;
      const double wall = seconds(a, Clock::now());
      const lisar::GroundErrors e = lisar::compareGround(truth, g, considered);
      tableRow(name, methods[k].name, e, wall, cloud.size());
      if (inMean) meanTotal[k] += e.total();
    }
    scenes += inMean;
  };
  for (const auto kind : lisar::allHardGroundScenes()) {
    const lisar::HardGroundScene s = lisar::makeHardGroundScene(kind, seed, spacing);
    run(s.name, s.cloud, s.truth, {}, true);
  }
  for (const std::string& f : files) {
    lisar::PointCloud cloud = lisar::readPointCloud(f);
    if (!cloud.hasClassification()) {
      std::printf("| %s | (no classification: skipped) | | | | | | |\n", f.c_str());
      continue;
    }
    std::vector<std::uint8_t> truth(cloud.size()), considered(cloud.size());
    for (std::size_t i = 0; i < cloud.size(); ++i) {
      const int c = cloud.classification[i];
      truth[i] = c == 2;
      considered[i] = c != 7 && c != 18;
    }
    const std::string name = std::filesystem::path(f).filename().string();
    run(name, cloud, truth, considered, false);
    // Many of autzen's class-1 points lie on the ground (a vendor class, not a manual one), so
    // the errors are also given over the reference objects >= 0.5 m above its class-2 DTM.
    lisar::PointCloud copy = cloud;
    lisar::normalizeHeights(copy, lisar::buildDtm(cloud, {}, &truth));
    const std::vector<double>& hag = copy.findExtra("HeightAboveGround")->values;
    for (std::size_t i = 0; i < cloud.size(); ++i)
      considered[i] = considered[i] && (truth[i] || hag[i] >= 0.5);
    run(name + " obj>=0.5m", cloud, truth, considered, false);
  }
  for (std::size_t k = 0; k < methods.size(); ++k)
    std::printf("| **mean, %d scenes** | %-26s | | | %6.2f%% | | | |\n", scenes,
                methods[k].name.c_str(), 100 * meanTotal[k] / std::max(scenes, 1));
  std::printf("\nload average after: %s\n", loadAverage().c_str());
}

}  // namespace

int main(int argc, char** argv) {
  std::size_t points = 10'000'000, pmfPoints = 1'000'000;
  int runs = 3;
  bool city = true, withPmf = true, scenes = false;
  std::uint32_t sceneSeed = 1;
  double sceneSpacing = 1.0;
  std::vector<std::string> las;
  std::size_t tiledPoints = 0;
  std::string tiledPath;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto next = [&] {
      if (i + 1 >= argc) {
        std::fprintf(stderr, "bench_ground: %s needs a value\n", a.c_str());
        std::exit(2);
      }
      return std::string(argv[++i]);
    };
    if (a == "--points") points = std::size_t(std::stod(next()));
    else if (a == "--runs") runs = std::stoi(next());
    else if (a == "--pmf-points") pmfPoints = std::size_t(std::stod(next()));
    else if (a == "--las") las.push_back(next());
    else if (a == "--no-city") city = false;
    else if (a == "--scenes")
      scenes = true;
    else if (a == "--scene-seed")
      sceneSeed = std::uint32_t(std::stoul(next()));
    else if (a == "--scene-spacing")
      sceneSpacing = std::stod(next());
    else if (a == "--no-pmf") withPmf = false;
    else if (a == "--smrf-threshold") gSmrf.threshold = std::stod(next());
    else if (a == "--smrf-slope") gSmrf.slope = std::stod(next());
    else if (a == "--smrf-scalar") gSmrf.scalar = std::stod(next());
    else if (a == "--smrf-window") gSmrf.maxWindow = std::stod(next());
    else if (a == "--smrf-mean-passes") gSmrf.meanPasses = std::stoi(next());
    else if (a == "--smrf-square") gSmrf.squareWindows = true;
    else if (a == "--smrf-low-outlier")
      gSmrf.lowOutlierDepth = std::stod(next());
    else if (a == "--smrf-grow")
      gSmrf.growStep = std::stod(next());
    else if (a == "--threads") gThreads = std::stoi(next());
    else if (a == "--no-stream") gStream = false;
    else if (a == "--seed") gSeed = std::stoull(next());
    else if (a == "--dtm-variant") {
      const std::string v = next();
      gVariants.push_back({v, parseVariant(v)});
    }
    else if (a == "--trim") {
      const std::string v = next();
      gTrims.push_back(v == "lowest" ? NAN : std::stod(v));
    }
    else if (a == "--write-tiled") {
      tiledPoints = std::size_t(std::stod(next()));
      tiledPath = next();
    }
    else {
      std::fprintf(stderr, "bench_ground: unknown option %s\n", a.c_str());
      return 2;
    }
  }
  try {
    if (tiledPoints) {
      gTiled = {tiledPoints, tiledPath};
      cityBench(points, 0, 0);
      return 0;
    }
    if (scenes) {
      // The ground table alone: the scenes and the files.
      scenesBench(las, withPmf, sceneSeed, sceneSpacing);
      return 0;
    }
    for (const auto& f : las) lasBench(f, withPmf);
    if (city) cityBench(points, runs, withPmf ? pmfPoints : 0);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "bench_ground: %s\n", e.what());
    return 1;
  }
  return 0;
}
