// Benchmark of the synthetic city: scene generation, the LiDAR scan alone, and the whole
// `lisar synth` (truth files + streamed LAS), at 1 km^2 and 10 pulses/m^2 by default, with one
// thread as the in-process baseline. Usage: bench_synth [EXTENT_M] [DENSITY] [RUNS] [THREADS]
#include <sys/resource.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <thread>
#include <vector>

#include "lisar/core/progress.hpp"
#include "lisar/lidar/synth.hpp"
#include "bench_support.hpp"
using lisar::bench::median;

namespace {

double seconds(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}


double peakRssMb() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return u.ru_maxrss / 1024.0;
}

struct Row {
  int threads;
  double generate, scan, write;
  std::uint64_t pulses, points;
};

Row measure(double extent, double density, int threads, int runs,
            const std::filesystem::path& dir) {
  lisar::SynthOptions o;
  o.extent = extent;
  o.density = density;
  o.threads = threads;
  std::vector<double> gen, scan, write;
  Row row{threads, 0, 0, 0, 0, 0};
  for (int r = 0; r < runs; ++r) {
    auto t0 = std::chrono::steady_clock::now();
    const lisar::SyntheticCity city = lisar::generateCity(o);
    gen.push_back(seconds(t0));
    t0 = std::chrono::steady_clock::now();
    std::uint64_t points = 0;
    const auto st = lisar::scanCity(city, [&](const lisar::PointCloud& c) { points += c.size(); });
    scan.push_back(seconds(t0));
    t0 = std::chrono::steady_clock::now();
    const lisar::SyntheticCity again = lisar::generateCity(o);  // what `lisar synth` runs
    lisar::writeCity(again, dir);
    write.push_back(seconds(t0));
    row.pulses = st.pulses;
    row.points = points;
  }
  row.generate = median(gen);
  row.scan = median(scan);
  row.write = median(write);
  return row;
}

}  // namespace

int main(int argc, char** argv) {
  const double extent = argc > 1 ? std::atof(argv[1]) : 1000.0;
  const double density = argc > 2 ? std::atof(argv[2]) : 10.0;
  const int runs = argc > 3 ? std::atoi(argv[3]) : 3;
  const int threads = argc > 4 ? std::atoi(argv[4]) : 2;
  lisar::Progress::setQuiet(true);
  const auto dir = std::filesystem::temp_directory_path() / "lisar_bench_synth";
  std::filesystem::remove_all(dir);
  std::printf("synthetic city %.0f m x %.0f m, %.1f pulses/m^2, median of %d runs\n", extent,
              extent, density, runs);
  std::printf("%-8s %12s %10s %14s %12s %12s %10s\n", "threads", "generate_s", "scan_s",
              "synth_total_s", "pulses", "points", "vs_1thr");
  const Row base = measure(extent, density, 1, runs, dir);
  const Row par = threads > 1 ? measure(extent, density, threads, runs, dir) : base;
  for (const Row& r : threads > 1 ? std::vector<Row>{base, par} : std::vector<Row>{base})
    std::printf("%-8d %12.2f %10.2f %14.2f %12llu %12llu %9.2fx\n", r.threads, r.generate, r.scan,
                r.write, static_cast<unsigned long long>(r.pulses),
                static_cast<unsigned long long>(r.points), base.write / r.write);
  std::uintmax_t lasBytes = std::filesystem::file_size(dir / "cloud.las");
  std::printf("cloud.las %.1f MB; peak RSS of this process %.0f MB; %u hardware threads\n",
              lasBytes / 1e6, peakRssMb(), std::thread::hardware_concurrency());
  std::filesystem::remove_all(dir);
  return 0;
}
