// The whole chain on a synthetic city in one process (issue 18): `lisar run`'s stages through
// pipeline::runScene with --force, the per-stage wall time and points/s, and the chain's rate
// with the synth stage excluded (it stands in for reading a survey). Default: the 1 km^2 city at
// 10 pulses/m^2, seed 2 (10.9 M points). Usage: bench_chain [--extent M] [--density P]
// [--seed N] [--runs R] [--out DIR]. Prints the median of R runs per stage, the process's CPU
// time and peak RSS, and the load average before and after (the machine is shared).
#include <sys/resource.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <map>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "bench_support.hpp"
#include "lisar/lidar/io.hpp"
#include "lisar/pipeline/pipeline.hpp"

using namespace lisar;
namespace fs = std::filesystem;

int main(int argc, char** argv) {
  double extent = 1000, density = 10;
  long seed = 2;
  int runs = 1;
  fs::path out = fs::temp_directory_path() / "lisar_bench_chain";
  for (int a = 1; a < argc; ++a) {
    const std::string k = argv[a];
    if (a + 1 >= argc) {
      std::fprintf(stderr, "bench_chain: %s needs a value\n", k.c_str());
      return 2;
    }
    const char* v = argv[++a];
    if (k == "--extent")
      extent = std::atof(v);
    else if (k == "--density")
      density = std::atof(v);
    else if (k == "--seed")
      seed = std::atol(v);
    else if (k == "--runs")
      runs = std::max(1, std::atoi(v));
    else if (k == "--out")
      out = v;
    else {
      std::fprintf(stderr, "bench_chain: unknown option %s\n", k.c_str());
      return 2;
    }
  }
  const std::string loadBefore = bench::loadAverage();
  const nlohmann::json scene = {
      {"input", "synthetic"},
      {"synthetic", {{"seed", seed}, {"extent", extent}, {"density", density}}},
      {"output", out.string()}};
  std::vector<std::string> order;
  std::map<std::string, std::vector<double>> seconds;
  const double cpu0 = bench::cpuSeconds();
  for (int run = 0; run < runs; ++run) {
    pipeline::RunOptions options;
    options.force = true;
    for (const pipeline::StageSummary& s : pipeline::runScene(scene, fs::current_path(), options)) {
      if (run == 0) order.push_back(s.name);
      seconds[s.name].push_back(s.seconds);
    }
  }
  const double cpu = (bench::cpuSeconds() - cpu0) / runs;
  std::uint64_t points = 0;
  for (const fs::path& p : {out / "synth" / "cloud.las", out / "normalized.las"})
    if (fs::exists(p)) {
      points = readLasHeader(p).pointCount;
      break;
    }
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  std::printf(
      "chain: synthetic city %.0f m square, %.0f pulses/m^2, seed %ld, %llu points, %d run(s)\n",
      extent, density, seed, static_cast<unsigned long long>(points), runs);
  std::printf("%-12s %10s %14s\n", "stage", "median s", "Mpoints/s");
  double total = 0, withoutSynth = 0;
  for (const std::string& name : order) {
    const double t = bench::median(seconds[name]);
    total += t;
    if (name != "synth") withoutSynth += t;
    std::printf("%-12s %10.3f %14.2f\n", name.c_str(), t, t > 0 ? double(points) / t / 1e6 : 0.0);
  }
  std::printf("%-12s %10.3f %14.2f\n", "total", total, double(points) / total / 1e6);
  std::printf("%-12s %10.3f %14.2f   (target issue 18: >= 1.5)\n", "w/o synth", withoutSynth,
              double(points) / withoutSynth / 1e6);
  std::printf("CPU s per run (all threads): %.2f; peak RSS %.2f GB\n", cpu,
              double(u.ru_maxrss) / (1024.0 * 1024.0));
  std::printf("load average (1, 5, 15 min): %s before, %s after\n", loadBefore.c_str(),
              bench::loadAverage().c_str());
  return 0;
}
