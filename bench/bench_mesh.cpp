// Greedy-insertion TIN on synthetic city DSMs (40 box buildings per 1024 x 1024 on smooth
// terrain, 1 m cells): triangles, true max / RMS vertical error over every sample, time (median
// of 3, wall and process CPU time) for M in {0.1, 0.5, 1, 2} m. Baselines in the same process:
// the insertion pass alone (no vertex removal: the plain greedy, as hmm runs it); and the
// figures fogleman/hmm gave on the acceptance machine (quoted; its city generator differs).
// Usage: bench_mesh [--quick] [--size N]...
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <ctime>
#include <string>
#include <vector>

#include "lisar/mesh/greedy_tin.hpp"
#include "lisar/mesh/synthetic_city.hpp"

namespace {

struct Row {
  std::size_t triangles, vertices;
  double maxError, rms, seconds, cpuSeconds;
};

Row run(const lisar::RasterF& dsm, double m, bool removal, int repeats) {
  std::vector<double> times, cpu;
  lisar::PixelTin tin;
  for (int i = 0; i < repeats; ++i) {
    lisar::GreedyTinOptions options;
    options.maxError = m;
    options.removeRedundant = removal;
    const auto start = std::chrono::steady_clock::now();
    const std::clock_t cpuStart = std::clock();
    tin = lisar::greedyTin(dsm.values.data(), dsm.cols, dsm.rows, options);
    cpu.push_back(double(std::clock() - cpuStart) / CLOCKS_PER_SEC);
    times.push_back(
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count());
  }
  std::sort(times.begin(), times.end());
  std::sort(cpu.begin(), cpu.end());
  const auto error = lisar::measureTinError(tin, dsm.values.data());
  return {tin.triangles.size(), tin.points.size(),       error.maxError,
          error.rmsError,       times[times.size() / 2], cpu[cpu.size() / 2]};
}

}  // namespace

int main(int argc, char** argv) {
  std::vector<int> sizes;
  int repeats = 3;
  for (int i = 1; i < argc; ++i) {
    if (!std::strcmp(argv[i], "--quick")) repeats = 1;
    if (!std::strcmp(argv[i], "--size") && i + 1 < argc) sizes.push_back(std::atoi(argv[++i]));
  }
  if (sizes.empty()) sizes = {1024, 4096};
  std::printf("%-6s %5s | %9s %9s %8s %7s %8s %8s | %9s %8s | %s\n", "size", "M", "triangles",
              "vertices", "max err", "RMS", "wall s", "cpu s", "no-remove", "cpu s",
              "hmm (quoted, acceptance machine)");
  for (const int size : sizes) {
    lisar::SyntheticCityOptions city;
    city.cols = city.rows = size;
    city.buildings = 40 * (size / 1024) * (size / 1024);
    city.seed = 42;
    const lisar::RasterF dsm = lisar::syntheticCity(city);
    for (const double m : {0.1, 0.5, 1.0, 2.0}) {
      const Row r = run(dsm, m, true, repeats);
      const Row base = run(dsm, m, false, repeats);
      std::string quoted = "";
      if (m == 1.0 && size == 1024) quoted = "5631 tris, 0.11 s";
      if (m == 1.0 && size == 4096) quoted = "91183 tris, 2.0 s";
      std::printf("%-6d %5.1f | %9zu %9zu %8.4f %7.4f %8.3f %8.3f | %9zu %8.3f | %s\n", size, m,
                  r.triangles, r.vertices, r.maxError, r.rms, r.seconds, r.cpuSeconds,
                  base.triangles, base.cpuSeconds, quoted.c_str());
      std::fflush(stdout);
    }
  }
  return 0;
}
