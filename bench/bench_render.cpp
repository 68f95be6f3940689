// SAR renderer benchmark: a synthetic city (ground grid + box buildings) rendered through the
// EGL/OpenGL renderer, time split into upload / render / read-back / CPU scatter; curves over
// the triangle count (0.1-5 M) x the image size (512^2-4096^2), the shadow / double-bounce knobs
// and the oversampling. Goal (issue 7): 550k triangles at 2048 x 2048 in <= 1 s on a 2-core CPU
// through llvmpipe.
//   bench_render [--quick] [--knobs] [--local-ground] [--runs N] [--grid-runs N] [--threads T]
//   [--device I]
//                [--case TRIANGLES SIZE K] [--bounces] [--gable-files DIR]
// --bounces (issue 15): the multi-bounce table instead: the 320k-triangle gable-roof scene at
// 0.1 m sampling and the 550k city at 2048^2 (local ground), mirror vs traced, max_bounces 2..5,
// Embree build and trace seconds apart, and on the city the error of each setting against the
// 5-bounce traced reference (RMSE of the intensity in dB over pixels lit in both, and the
// share of the reference's energy missing). --gable-files DIR writes DIR/gable.ply and
// DIR/sensor.json (the gable scene for timing the whole `lisar simulate` process).
#include <sys/resource.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <random>
#include <string>
#include <vector>

#include "bench_support.hpp"
#include "lisar/core/atomic_file.hpp"
#include "lisar/core/error.hpp"
#include "lisar/mesh/ply_io.hpp"
#include "lisar/simulate/renderer.hpp"
using lisar::bench::cpuSeconds;
using lisar::bench::median;

namespace {

using namespace lisar;

// A city over [0, width] (x, range) x [0, length] (y, azimuth): a ground grid of cells x cells
// quads (2 triangles each, z gently undulating) and boxes of 10 triangles (no floor).
// With --local-ground every vertex carries the ground height under it (groundZ), so the double
// bounce mirrors each box in its own ground and the undulating grid is ground (the dihedrals
// exist); without it, one plane at the lowest vertex (almost no ground face lies in it).
bool gLocalGround = false;

TriangleMesh makeCity(std::size_t targetTriangles, double width, double length) {
  TriangleMesh mesh;
  const std::size_t groundTriangles = targetTriangles / 3;
  const int cells = std::max(1, int(std::sqrt(groundTriangles / 2.0)));
  const double cx = width / cells, cy = length / cells;
  for (int j = 0; j <= cells; ++j)
    for (int i = 0; i <= cells; ++i)
      mesh.vertices.push_back({i * cx, j * cy, 0.5 * std::sin(i * 0.05) * std::cos(j * 0.07)});
  auto vid = [&](int i, int j) { return std::uint32_t(j * (cells + 1) + i); };
  for (int j = 0; j < cells; ++j)
    for (int i = 0; i < cells; ++i) {
      mesh.faces.push_back({vid(i, j), vid(i + 1, j), vid(i + 1, j + 1)});
      mesh.faces.push_back({vid(i, j), vid(i + 1, j + 1), vid(i, j + 1)});
    }
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> ux(0, width - 30), uy(0, length - 30), us(6, 25),
      uh(5, 40);
  while (mesh.faces.size() + 10 <= targetTriangles) {
    const double x0 = ux(rng), y0 = uy(rng), x1 = x0 + us(rng), y1 = y0 + us(rng), h = uh(rng);
    const auto b = std::uint32_t(mesh.vertices.size());
    for (double z : {0.0, h})
      mesh.vertices.insert(mesh.vertices.end(),
                           {{x0, y0, z}, {x1, y0, z}, {x1, y1, z}, {x0, y1, z}});
    const std::uint32_t q[5][4] = {
        {0, 1, 5, 4}, {1, 2, 6, 5}, {2, 3, 7, 6}, {3, 0, 4, 7}, {4, 5, 6, 7}};
    for (const auto& f : q) {
      mesh.faces.push_back({b + f[0], b + f[1], b + f[2]});
      mesh.faces.push_back({b + f[0], b + f[2], b + f[3]});
    }
  }
  mesh.material.assign(mesh.faces.size(), 0);
  if (gLocalGround) {
    // The grid's height, bilinear within its cells (exact at the grid's own vertices).
    auto height = [&](double i, double j) { return 0.5 * std::sin(i * 0.05) * std::cos(j * 0.07); };
    for (const auto& v : mesh.vertices) {
      const double fi = std::clamp(v[0] / cx, 0.0, double(cells)),
                   fj = std::clamp(v[1] / cy, 0.0, double(cells));
      const double i0 = std::min(std::floor(fi), double(cells - 1)),
                   j0 = std::min(std::floor(fj), double(cells - 1));
      const double ti = fi - i0, tj = fj - j0;
      mesh.groundZ.push_back((1 - ti) * (1 - tj) * height(i0, j0) +
                             ti * (1 - tj) * height(i0 + 1, j0) +
                             (1 - ti) * tj * height(i0, j0 + 1) + ti * tj * height(i0 + 1, j0 + 1));
    }
  }
  return mesh;
}

struct Row {
  std::size_t triangles;
  int size, k;
  RenderStats stats;
  double cpuS = 0, wallS = 0;
};

Row measure(SarRenderer& renderer, std::size_t triangles, int size, int k, int runs,
            bool shadow = true, bool doubleBounce = true) {
  const double theta = 35 * M_PI / 180;
  // The city fills a size x size image at 1 m: `size` m of azimuth, size / sin(theta) m of
  // ground range.
  const TriangleMesh mesh = makeCity(triangles, size / std::sin(theta), size);
  SensorConfig sensor;
  sensor.incidenceDeg = 35;
  sensor.oversampling = k;
  sensor.speckle = false;
  sensor.doubleBounce = doubleBounce;
  sensor.shadow = shadow;
  sensor.materials = {SarMaterial{0.1, 1, 0.3, 0.2, 0}};
  sensor.rows = size;
  sensor.cols = size;
  sensor.azimuth0M = 0.5;
  sensor.range0M = 0.5 - 20 * std::cos(theta);  // leaves room for the layover of 40 m towers
  std::vector<double> prep, count, up, cull, render, read, scatter, total, cpu, wall;
  Row row{mesh.faces.size(), size, k, {}};
  for (int r = 0; r < runs; ++r) {
    RenderStats s;
    const double c0 = cpuSeconds();
    const auto w0 = std::chrono::steady_clock::now();
    renderer.render(mesh, sensor, &s);  // the image is freed here, as a caller would
    wall.push_back(std::chrono::duration<double>(std::chrono::steady_clock::now() - w0).count());
    cpu.push_back(cpuSeconds() - c0);
    prep.push_back(s.prepareS), count.push_back(s.countS);
    up.push_back(s.uploadS), cull.push_back(s.cullS), render.push_back(s.renderS);
    read.push_back(s.readbackS);
    scatter.push_back(s.scatterS), total.push_back(s.totalS);
    row.stats = s;
  }
  row.stats.prepareS = median(prep), row.stats.countS = median(count);
  row.stats.uploadS = median(up), row.stats.cullS = median(cull);
  row.stats.renderS = median(render);
  row.stats.readbackS = median(read), row.stats.scatterS = median(scatter);
  row.stats.totalS = median(total);
  row.wallS = median(wall);
  row.cpuS = median(cpu);
  return row;
}

// The issue-15 gable-roof building (16 m along azimuth, 10 m across, eaves 12 m, ridge 15 m)
// in the middle of a gently undulating 200 m terrain of 0.5 m cells (320,014 triangles), every
// vertex carrying its ground height (local mirror ground).
TriangleMesh makeGableScene() {
  TriangleMesh mesh;
  const int cells = 400;
  const double cell = 0.5;
  auto terrain = [](double x, double y) { return 0.12 * std::sin(x * 0.11) * std::cos(y * 0.07); };
  for (int j = 0; j <= cells; ++j)
    for (int i = 0; i <= cells; ++i)
      mesh.vertices.push_back({i * cell, j * cell, terrain(i * cell, j * cell)});
  auto vid = [&](int i, int j) { return std::uint32_t(j * (cells + 1) + i); };
  for (int j = 0; j < cells; ++j)
    for (int i = 0; i < cells; ++i) {
      mesh.faces.push_back({vid(i, j), vid(i + 1, j), vid(i + 1, j + 1)});
      mesh.faces.push_back({vid(i, j), vid(i + 1, j + 1), vid(i, j + 1)});
    }
  const double x0 = 95, x1 = 105, y0 = 92, y1 = 108, xm = 100, eaves = 12, ridge = 15;
  auto quad = [&](Vec3 a, Vec3 b, Vec3 c, Vec3 d) {
    const auto base = std::uint32_t(mesh.vertices.size());
    mesh.vertices.insert(mesh.vertices.end(), {a, b, c, d});
    mesh.faces.push_back({base, base + 1, base + 2});
    mesh.faces.push_back({base, base + 2, base + 3});
  };
  quad({x0, y0, 0}, {x0, y0, eaves}, {x0, y1, eaves}, {x0, y1, 0});
  quad({x1, y0, 0}, {x1, y1, 0}, {x1, y1, eaves}, {x1, y0, eaves});
  quad({x0, y0, 0}, {x1, y0, 0}, {x1, y0, eaves}, {x0, y0, eaves});
  quad({x0, y1, 0}, {x0, y1, eaves}, {x1, y1, eaves}, {x1, y1, 0});
  quad({x0, y0, eaves}, {xm, y0, ridge}, {xm, y1, ridge}, {x0, y1, eaves});
  quad({xm, y0, ridge}, {x1, y0, eaves}, {x1, y1, eaves}, {xm, y1, ridge});
  for (double y : {y0, y1}) {
    const auto base = std::uint32_t(mesh.vertices.size());
    mesh.vertices.insert(mesh.vertices.end(), {{x0, y, eaves}, {x1, y, eaves}, {xm, y, ridge}});
    mesh.faces.push_back({base, base + 1, base + 2});
  }
  mesh.material.assign(mesh.faces.size(), 1);
  std::fill(mesh.material.begin(), mesh.material.begin() + 2 * cells * cells, 0);
  for (const auto& v : mesh.vertices) mesh.groundZ.push_back(terrain(v[0], v[1]));
  return mesh;
}

SensorConfig gableSensor() {
  SensorConfig sensor;
  sensor.incidenceDeg = 45;
  sensor.azimuthSpacingM = sensor.rangeSpacingM = 0.5;
  sensor.oversampling = 5;  // 0.1 m sampling
  sensor.speckle = false;
  sensor.groundToleranceM = 0.05;
  sensor.materials = {SarMaterial{0.1, 1, 0.3, 0.1, 0}, SarMaterial{0.05, 1, 1.0, 0.1, 0}};
  return sensor;
}

void print(const Row& r, double baseline) {
  const double drawn = double(r.stats.triangles - r.stats.degenerate) + r.stats.shadowTriangles +
                       r.stats.mirrorTriangles;
  std::printf(
      "%10zu %5d x %-5d %2d %9lld %7.2fM %7.3f %7.3f %7.3f %7.3f %7.3f %8.3f %7.3f %7.3f %6.2f "
      "%7.3f %5.2f\n",
      r.triangles, r.size, r.size, r.k, r.stats.viewCols * r.stats.viewRows, drawn / 1e6,
      r.stats.prepareS, r.stats.countS, r.stats.uploadS, r.stats.cullS, r.stats.renderS,
      r.stats.readbackS, r.stats.scatterS, r.stats.totalS, r.stats.totalS / baseline, r.cpuS,
      r.cpuS / r.stats.totalS);
  std::fflush(stdout);
}

// One multi-bounce setting: median seconds of `runs` renders and the last image.
struct BounceRow {
  RenderStats stats;
  double wallS = 0, cpuS = 0;
  SarImage image;
};

BounceRow measureBounces(SarRenderer& renderer, const TriangleMesh& mesh, SensorConfig sensor,
                         const char* method, int bounces, int runs) {
  sensor.bounceMethod = method;
  sensor.maxBounces = bounces;
  sensor.doubleBounce = bounces > 1;
  BounceRow row;
  std::vector<double> wall, cpu, total, build, trace, render, scatter;
  for (int r = 0; r < runs; ++r) {
    const double c0 = cpuSeconds();
    const auto w0 = std::chrono::steady_clock::now();
    row.image = renderer.render(mesh, sensor, &row.stats);
    wall.push_back(std::chrono::duration<double>(std::chrono::steady_clock::now() - w0).count());
    cpu.push_back(cpuSeconds() - c0);
    total.push_back(row.stats.totalS), build.push_back(row.stats.embreeBuildS);
    trace.push_back(row.stats.traceS), render.push_back(row.stats.renderS);
    scatter.push_back(row.stats.scatterS);
  }
  row.wallS = median(wall), row.cpuS = median(cpu);
  row.stats.totalS = median(total), row.stats.embreeBuildS = median(build);
  row.stats.traceS = median(trace), row.stats.renderS = median(render);
  row.stats.scatterS = median(scatter);
  return row;
}

// RMSE (dB) of the intensity against the reference over the pixels lit in both (the error
// measure of docs/TRADEOFFS.md), and the share of the reference's energy the setting misses.
std::pair<double, double> errorAgainst(const SarImage& image, const SarImage& reference) {
  double se = 0, e = 0, eRef = 0;
  std::size_t n = 0;
  for (std::size_t i = 0; i < image.intensity.size(); ++i) {
    const double a = image.intensity[i], b = reference.intensity[i];
    e += a, eRef += b;
    if (a > 0 && b > 0) {
      const double d = 10 * std::log10(a / b);
      se += d * d, ++n;
    }
  }
  return {n ? std::sqrt(se / double(n)) : 0.0, eRef > 0 ? 1 - e / eRef : 0.0};
}

void bounceTable(SarRenderer& renderer, int runs) {
  std::printf("%-28s %-7s %2s %7s %7s %7s %7s %7s %7s %6s %8s %8s  %s\n", "scene", "method", "n",
              "total", "embree", "trace", "render", "scatter", "cpu", "ratio", "err_dB", "missing",
              "energy per bounce level (power x cell area)");
  auto line = [&](const char* scene, const char* method, int bounces, const BounceRow& r,
                  double base, const SarImage* reference) {
    std::string levels;
    for (double e : r.stats.energyPerBounce) levels += concat(levels.empty() ? "" : " ", e);
    double err = 0, missing = 0;
    if (reference) std::tie(err, missing) = errorAgainst(r.image, *reference);
    std::printf("%-28s %-7s %2d %7.3f %7.3f %7.3f %7.3f %7.3f %7.3f %6.2f %8.3f %7.2f%%  %s\n",
                scene, method, bounces, r.stats.totalS, r.stats.embreeBuildS, r.stats.traceS,
                r.stats.renderS, r.stats.scatterS, r.cpuS, r.stats.totalS / base, err,
                100 * missing, levels.c_str());
    std::fflush(stdout);
  };
  {
    const TriangleMesh mesh = makeGableScene();
    const SensorConfig sensor = gableSensor();
    const BounceRow mirror = measureBounces(renderer, mesh, sensor, "mirror", 2, runs);
    const std::string name = concat("gable ", mesh.faces.size(), " tri, 0.1 m");
    line(name.c_str(), "mirror", 2, mirror, mirror.stats.totalS, nullptr);
    for (int n = 2; n <= 5; ++n)
      line(name.c_str(), "traced", n, measureBounces(renderer, mesh, sensor, "traced", n, runs),
           mirror.stats.totalS, nullptr);
  }
  {
    const double theta = 35 * M_PI / 180;
    const bool local = gLocalGround;
    gLocalGround = true;
    const TriangleMesh mesh = makeCity(550000, 2048 / std::sin(theta), 2048);
    gLocalGround = local;
    SensorConfig sensor;
    sensor.incidenceDeg = 35;
    sensor.oversampling = 1;
    sensor.speckle = false;
    sensor.materials = {SarMaterial{0.1, 1, 0.3, 0.2, 0}};
    sensor.groundToleranceM = 0.5;  // the undulating grid is mirror ground (lisar run's default)
    sensor.rows = sensor.cols = 2048;
    sensor.azimuth0M = 0.5;
    sensor.range0M = 0.5 - 20 * std::cos(theta);
    const BounceRow reference = measureBounces(renderer, mesh, sensor, "traced", 5, 1);
    const BounceRow mirror = measureBounces(renderer, mesh, sensor, "mirror", 2, runs);
    const std::string name = concat("city ", mesh.faces.size(), " tri, 2048^2");
    line(name.c_str(), "mirror", 2, mirror, mirror.stats.totalS, &reference.image);
    const BounceRow single = measureBounces(renderer, mesh, sensor, "mirror", 1, runs);
    line(name.c_str(), "none", 1, single, mirror.stats.totalS, &reference.image);
    for (int n = 2; n <= 5; ++n)
      line(name.c_str(), "traced", n, measureBounces(renderer, mesh, sensor, "traced", n, runs),
           mirror.stats.totalS, &reference.image);
  }
}

void writeGableFiles(const std::string& dir) {
  ensureDirectory(dir);
  writePly(dir + "/gable.ply", makeGableScene());
  nlohmann::json sensor = {{"incidence_deg", 45},
                           {"azimuth_spacing_m", 0.5},
                           {"range_spacing_m", 0.5},
                           {"oversampling", 5},
                           {"speckle", false},
                           {"materials",
                            {{{"k", 0.1}, {"b", 1}, {"s", 0.3}, {"r", 0.1}},
                             {{"k", 0.05}, {"b", 1}, {"s", 1.0}, {"r", 0.1}}}}};
  writeFileAtomic(dir + "/sensor.json", sensor.dump(2) + "\n");
  std::printf("wrote %s/gable.ply and %s/sensor.json\n", dir.c_str(), dir.c_str());
}

}  // namespace

int main(int argc, char** argv) {
  bool quick = false, knobs = false, bounces = false;
  std::string gableDir;
  int runs = 3, gridRuns = 1;
  struct {
    std::size_t triangles = 0;
    int size = 0, k = 1;
  } single;
  lisar::GlRendererOptions options;
  for (int i = 1; i < argc; ++i) {
    if (!std::strcmp(argv[i], "--quick"))
      quick = true;
    else if (!std::strcmp(argv[i], "--knobs"))
      knobs = true;
    else if (!std::strcmp(argv[i], "--bounces"))
      bounces = true;
    else if (!std::strcmp(argv[i], "--gable-files") && i + 1 < argc)
      gableDir = argv[++i];
    else if (!std::strcmp(argv[i], "--local-ground"))
      gLocalGround = true;
    else if (!std::strcmp(argv[i], "--runs") && i + 1 < argc)
      runs = std::atoi(argv[++i]);
    else if (!std::strcmp(argv[i], "--grid-runs") && i + 1 < argc)
      gridRuns = std::atoi(argv[++i]);
    else if (!std::strcmp(argv[i], "--case") && i + 3 < argc) {
      single.triangles = std::strtoul(argv[++i], nullptr, 10);
      single.size = std::atoi(argv[++i]);
      single.k = std::atoi(argv[++i]);
    } else if (!std::strcmp(argv[i], "--threads") && i + 1 < argc)
      options.threads = std::atoi(argv[++i]);
    else if (!std::strcmp(argv[i], "--device") && i + 1 < argc)
      options.device = std::atoi(argv[++i]);
    else {
      std::fprintf(
          stderr,
          "usage: bench_render [--quick] [--knobs] [--local-ground] [--runs N] [--grid-runs N] "
          "[--threads T] [--device I] [--case TRIANGLES SIZE K] [--bounces] [--gable-files DIR]\n");
      return 2;
    }
  }
  if (!gableDir.empty()) {
    writeGableFiles(gableDir);
    return 0;
  }
  auto renderer = lisar::makeGlSarRenderer(options);
  if (bounces) {
    std::printf(
        "renderer: %s\nload average %s; median of %d runs; seconds (render thread wall: "
        "total, Embree build, trace, GL render, scatter; cpu = process CPU-s per render);"
        "\nratio = total / the scene's mirror total; err_dB / missing against the "
        "city's 5-bounce traced render\n",
        renderer->description().c_str(), lisar::bench::loadAverage().c_str(), runs);
    bounceTable(*renderer, runs);
    return 0;
  }
  std::printf(
      "renderer: %s\nmedian of %d runs (grid of curves: %d); seconds; ratio = total / total of "
      "the reference "
      "(550k triangles, 2048 x 2048, k = 1)\n",
      renderer->description().c_str(), runs, gridRuns);
  if (gLocalGround) std::printf("local ground: every vertex mirrored in the ground under it\n");
  std::printf(
      "drawn = triangles drawn (visible + shadow + mirrored passes, all tiles); stage columns are "
      "the\n"
      "render thread's wall seconds (count and scatter overlap the GL passes on worker threads);\n"
      "cpu = process CPU seconds of one render (all threads, llvmpipe's included), cpu/wall = "
      "their ratio\n");
  std::printf("%10s %13s %2s %9s %8s %7s %7s %7s %7s %7s %8s %7s %7s %6s %7s %5s\n", "triangles",
              "image", "k", "samples", "drawn", "prepare", "count", "upload", "cull", "render",
              "readback", "scatter", "total", "ratio", "cpu", "c/w");
  if (single.triangles) {
    const Row row = measure(*renderer, single.triangles, single.size, single.k, runs);
    print(row, row.stats.totalS);
    return 0;
  }
  const Row reference = measure(*renderer, 550000, 2048, 1, runs);
  const double base = reference.stats.totalS;
  print(reference, base);
  if (quick) return 0;
  auto knobRows = [&] {
    std::printf(
        "-- knobs at 550k triangles, 2048 x 2048, k = 1: no shadow layer; no double bounce; "
        "neither\n");
    print(measure(*renderer, 550000, 2048, 1, runs, false, true), base);
    print(measure(*renderer, 550000, 2048, 1, runs, true, false), base);
    print(measure(*renderer, 550000, 2048, 1, runs, false, false), base);
  };
  if (knobs) {  // the reference and the knob rows only
    knobRows();
    return 0;
  }
  // The grid of curves: one run per case unless --grid-runs says more.
  for (int size : {512, 1024, 2048, 4096}) {
    std::printf("-- triangle count at %d x %d, k = 1\n", size, size);
    for (std::size_t n : {100000ul, 550000ul, 1000000ul, 2000000ul, 5000000ul})
      print(measure(*renderer, n, size, 1, gridRuns), base);
  }
  knobRows();
  std::printf("-- oversampling at 550k triangles, 2048 x 2048\n");
  for (int k : {2, 4}) print(measure(*renderer, 550000, 2048, k, gridRuns), base);
  return 0;
}
