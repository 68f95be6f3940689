// SAR renderer benchmark: a synthetic city (ground grid + box buildings) rendered through the
// EGL/OpenGL renderer, time split into upload / render / read-back / CPU scatter; curves over
// the triangle count (0.1-5 M) x the image size (512^2-4096^2), the shadow / double-bounce knobs
// and the oversampling. Goal (issue 7): 550k triangles at 2048 x 2048 in <= 1 s on a 2-core CPU
// through llvmpipe.
//   bench_render [--quick] [--knobs] [--local-ground] [--runs N] [--grid-runs N] [--threads T] [--device I]
//                [--case TRIANGLES SIZE K]
#include <sys/resource.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <random>
#include <string>
#include <vector>

#include "lisar/simulate/renderer.hpp"
#include "bench_support.hpp"
using lisar::bench::median;
using lisar::bench::cpuSeconds;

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

}  // namespace

int main(int argc, char** argv) {
  bool quick = false, knobs = false;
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
      std::fprintf(stderr,
                   "usage: bench_render [--quick] [--knobs] [--local-ground] [--runs N] [--grid-runs N] "
                   "[--threads T] [--device I] [--case TRIANGLES SIZE K]\n");
      return 2;
    }
  }
  auto renderer = lisar::makeGlSarRenderer(options);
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
