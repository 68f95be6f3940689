// Roughness throughput on grid regions: points per second for 10 m cells, against a baseline in
// the same process (one pass computing each point's cell and summing z: the memory-bound floor).
// Target (issue 5): at least 5 million points/s on 2 cores. Prints the median of 5 runs, the
// process CPU time beside the wall time, and the load average before and after (on a shared
// machine the wall time says little; CPU seconds say what the code costs). The points are in
// random positions (worst case for memory locality; a scanner's file order is kinder).
#include <algorithm>
#include <chrono>
#include <cmath>
#include <ctime>
#include <cstdio>
#include <fstream>
#include <string>
#include <random>
#include <vector>

#include "lisar/roughness/estimate.hpp"
#include "bench_support.hpp"
using lisar::bench::loadAverage;

using namespace lisar;


int main(int argc, char** argv) {
  const std::string loadBefore = loadAverage();
  const std::size_t n = argc > 1 ? std::size_t(std::atof(argv[1])) : 10'000'000;
  const double extent = std::sqrt(double(n) / 10.0);  // 10 points / m^2
  PointCloud cloud;
  cloud.x.resize(n), cloud.y.resize(n), cloud.z.resize(n);
  cloud.returnNumber.resize(n), cloud.numberOfReturns.resize(n), cloud.gpsTime.resize(n);
  std::mt19937_64 rng(1);
  std::uniform_real_distribution<double> u(0.0, extent);
  std::normal_distribution<double> noise(0.0, 0.1);
  for (std::size_t i = 0; i < n; ++i) {
    // Pulses of 1 or 2 returns in GPS-time order, as a scanner writes them.
    const bool second = i > 0 && cloud.numberOfReturns[i - 1] == 2 && cloud.returnNumber[i - 1] == 1;
    cloud.x[i] = second ? cloud.x[i - 1] : 513000.0 + u(rng);
    cloud.y[i] = second ? cloud.y[i - 1] : 5403000.0 + u(rng);
    cloud.z[i] = 250.0 + noise(rng) + (second ? -2.0 : 0.0);
    cloud.returnNumber[i] = second ? 2 : 1;
    cloud.numberOfReturns[i] = second ? 2 : (rng() % 5 == 0 ? 2 : 1);
    cloud.gpsTime[i] = second ? cloud.gpsTime[i - 1] : double(i) * 1e-5;
  }
  RasterF dtm(int(extent) + 4, int(extent) + 4, 250.0f);
  dtm.transform = GeoTransform::northUp(513000.0 - 2, 5403000.0 + extent + 2, 1.0);

  auto median = [](std::vector<double> v) {
    std::sort(v.begin(), v.end());
    return v[v.size() / 2];
  };
  // Wall time, and process CPU time (all threads) beside it: on a shared, oversubscribed machine
  // the CPU time says what the code costs.
  std::vector<double> cpu1, cpu2;
  double lastCpu = 0;
  auto time = [&](auto&& f) {
    const auto t0 = std::chrono::steady_clock::now();
    const std::clock_t c0 = std::clock();
    f();
    lastCpu = double(std::clock() - c0) / CLOCKS_PER_SEC;
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  };
  std::vector<double> base, grid1, grid2;
  double sink = 0;
  for (int run = 0; run < 5; ++run) {
    base.push_back(time([&] {
      std::vector<double> sum(std::size_t(extent / 10 + 1) * std::size_t(extent / 10 + 1));
      const int cols = int(extent / 10 + 1);
      for (std::size_t i = 0; i < n; ++i) {
        const int c = int((cloud.x[i] - 513000.0) / 10), r = int((cloud.y[i] - 5403000.0) / 10);
        sum[std::size_t(r) * cols + c] += cloud.z[i];
      }
      sink += sum[0];
    }));
    for (int threads : {1, 2}) {
      roughness::EstimateOptions o;
      o.threads = threads;
      const double t = time([&] { sink += roughness::estimateRoughness(cloud, &dtm, o).stats.size(); });
      (threads == 1 ? grid1 : grid2).push_back(t);
      (threads == 1 ? cpu1 : cpu2).push_back(lastCpu);
    }
  }
  std::printf("roughness, grid:10, %zu points (%.0f m square, 10 pts/m^2, 20%% two-return pulses)\n",
              n, extent);
  std::printf("%-34s %10s %14s %8s %10s %16s\n", "case", "median s", "Mpoints/s", "ratio",
              "CPU s", "Mpoints/CPU-s");
  const double b = median(base);
  auto row = [&](const char* name, double t, double cpu) {
    std::printf("%-34s %10.3f %14.2f %8.2f %10.3f %16.2f\n", name, t, double(n) / t / 1e6, t / b,
                cpu, cpu > 0 ? double(n) / cpu / 1e6 : 0.0);
  };
  row("baseline: cell + sum z, 1 thread", b, 0);
  row("estimateRoughness, 1 thread", median(grid1), median(cpu1));
  row("estimateRoughness, 2 threads", median(grid2), median(cpu2));
  std::printf("load average (1, 5, 15 min): %s before, %s after\n", loadBefore.c_str(),
              loadAverage().c_str());
  std::printf("(sink %g)\n", sink);
  return 0;
}
