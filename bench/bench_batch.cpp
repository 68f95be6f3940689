// lisar batch at city scale: tiles per hour, points per second, memory per worker, and how the
// time grows with the area; baseline: the same city through one `lisar run` (no tiling).
//
//   bench_batch [--lisar PATH] [--extent M]... [--tile M] [--density D] [--jobs J] [--runs R]
//               [--no-whole]
//
// Per extent (default 200 and 400 m; 2000 m is the 4 km² city): `lisar synth`, split into tiles
// of --tile metres (default 100) with `lisar batch --split-input`, then `lisar batch --jobs J`
// timed (median of R runs, each in a fresh folder), and `lisar run` on the whole cloud.
// Memory per worker: the peak RSS of each tile's worker process (DIR/summary.json).
// Runs the lisar binary (default: ../tools/lisar beside this executable) so that workers are
// real processes, as in production.
#include <sys/resource.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "lisar/lidar/io.hpp"
#include "bench_support.hpp"
using lisar::bench::median;
using lisar::bench::loadAverage;

namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;


double childCpuSeconds() {
  struct rusage u {};
  getrusage(RUSAGE_CHILDREN, &u);
  return double(u.ru_utime.tv_sec + u.ru_stime.tv_sec) +
         1e-6 * double(u.ru_utime.tv_usec + u.ru_stime.tv_usec);
}

// Wall seconds of a command; *cpu: the CPU seconds of it and every process it waited for.
double timed(const std::string& command, double* cpu = nullptr) {
  const double cpu0 = childCpuSeconds();
  const auto start = Clock::now();
  const int rc = std::system((command + " >/dev/null 2>&1").c_str());
  const double s = std::chrono::duration<double>(Clock::now() - start).count();
  if (rc != 0) {
    std::fprintf(stderr, "bench_batch: '%s' failed (%d)\n", command.c_str(), rc);
    std::exit(1);
  }
  if (cpu) *cpu = childCpuSeconds() - cpu0;
  return s;
}


// Seconds per stage summed over the tiles, from each tile's log.txt lines
// "batch: NAME: STAGE STATUS SECONDS s ..."; "tile total" from DONE.
std::map<std::string, double> stageSeconds(const fs::path& out) {
  std::map<std::string, double> sum;
  for (const auto& entry : fs::directory_iterator(out / "tiles")) {
    std::ifstream log(entry.path() / "log.txt");
    const std::string prefix = "batch: " + entry.path().filename().string() + ": ";
    for (std::string line; std::getline(log, line);) {
      if (line.rfind(prefix, 0) != 0) continue;
      std::istringstream in(line.substr(prefix.size()));
      std::string stage, status, unit;
      double seconds = 0;
      if (in >> stage >> status >> seconds >> unit && unit == "s") sum[stage] += seconds;
    }
    std::ifstream done(entry.path() / "DONE");
    if (done) sum["tile total"] += nlohmann::json::parse(done).value("seconds", 0.0);
  }
  return sum;
}

std::string concatRow(double extent, double total, std::map<std::string, double>& stages) {
  std::ostringstream o;
  char b[96];
  std::snprintf(b, sizeof b, "%6.0f m: tiles' total %.1f s:", extent, total);
  o << b;
  double staged = 0;
  for (const char* stage :
       {"ground", "dtm", "normalize", "roughness", "mesh", "simulate", "products"}) {
    const double v = stages.count(stage) ? stages[stage] : 0;
    staged += v;
    std::snprintf(b, sizeof b, " %s %.1f s (%.0f %%)", stage, v, total > 0 ? 100 * v / total : 0);
    o << b;
  }
  std::snprintf(b, sizeof b, " other %.1f s (%.0f %%)", total - staged,
                total > 0 ? 100 * (total - staged) / total : 0);
  o << b;
  return o.str();
}

}  // namespace

int main(int argc, char** argv) {
  fs::path lisar =
      fs::read_symlink("/proc/self/exe").parent_path().parent_path() / "tools" / "lisar";
  std::vector<double> extents;
  double tile = 100, density = 4;
  int jobs = 2, runs = 1;
  bool whole = true;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto next = [&] {
      if (i + 1 >= argc) {
        std::fprintf(stderr, "bench_batch: %s needs a value\n", a.c_str());
        std::exit(2);
      }
      return std::string(argv[++i]);
    };
    if (a == "--lisar")
      lisar = next();
    else if (a == "--extent")
      extents.push_back(std::stod(next()));
    else if (a == "--tile")
      tile = std::stod(next());
    else if (a == "--density")
      density = std::stod(next());
    else if (a == "--jobs")
      jobs = std::stoi(next());
    else if (a == "--runs")
      runs = std::stoi(next());
    else if (a == "--no-whole")
      whole = false;
    else {
      std::fprintf(stderr, "bench_batch: unknown option %s\n", a.c_str());
      return 2;
    }
  }
  if (extents.empty()) extents = {200, 400};
  const fs::path work =
      fs::temp_directory_path() / ("lisar_bench_batch_" + std::to_string(getpid()));
  fs::create_directories(work);
  const std::string L = lisar.string() + " -q ";
  std::printf(
      "lisar batch: %g pulses/m^2, %g m tiles, %d workers, median of %d run(s), %u cores, "
      "load average %s at the start\n",
      density, tile, jobs, runs, std::max(1u, std::thread::hardware_concurrency()),
      loadAverage().c_str());
  std::printf(
      "| %8s | %8s | %5s | %10s | %10s | %9s | %9s | %9s | %10s | %11s | %9s | %9s | %7s | %14s "
      "|\n",
      "extent", "km^2", "tiles", "points", "buffered", "batch s", "batch cpu", "tiles/h",
      "points/s", "peak MiB/wk", "whole s", "whole cpu", "ratio", "load after");
  std::vector<std::string> breakdown;
  for (double extent : extents) {
    const fs::path d = work / std::to_string(int(extent));
    fs::create_directories(d);
    timed(L + "synth -o " + (d / "city").string() + " --extent " + std::to_string(extent) +
          " --density " + std::to_string(density));
    const fs::path cloud = d / "city" / "cloud.las";
    const std::uint64_t points = lisar::readLasHeader(cloud).pointCount;
    const int n = std::max(1, int(std::lround(extent / tile)));
    timed(L + "batch --split-input " + cloud.string() + " --split " + std::to_string(n) +
          " --split-align 10 -o " + (d / "tiles").string());
    std::ofstream(d / "scene.json") << R"({"sensor": {"speckle": false}})";
    std::vector<double> times, cpus;
    double peakMax = 0;
    std::size_t tiles = 0;
    std::uint64_t buffered = 0;
    std::map<std::string, double> stages;
    for (int r = 0; r < runs; ++r) {
      const fs::path out = d / ("batch" + std::to_string(r));
      double cpu = 0;
      times.push_back(timed(L + "batch " + (d / "scene.json").string() + " " +
                                (d / "tiles").string() + "/*.las -o " + out.string() + " --jobs " +
                                std::to_string(jobs),
                            &cpu));
      cpus.push_back(cpu);
      std::ifstream in(out / "summary.json");
      const nlohmann::json summary = nlohmann::json::parse(in);
      tiles = summary["tiles"].size();
      buffered = 0;
      for (const auto& t : summary["tiles"]) {
        peakMax = std::max(peakMax, t["peak_rss_kb"].get<double>() / 1024);
        buffered += t["points"].get<std::uint64_t>();
      }
      if (r == 0) stages = stageSeconds(out);
      fs::remove_all(out);
    }
    double wholeSeconds = NAN, wholeCpu = NAN;
    if (whole) {
      std::ofstream(d / "whole.json") << nlohmann::json{
          {"input", cloud.string()},
          {"output", (d / "whole").string()},
          {"sensor", {{"speckle", false}}}}.dump();
      wholeSeconds = timed(L + "run " + (d / "whole.json").string(), &wholeCpu);
    }
    const double t = median(times), cpu = median(cpus);
    std::printf(
        "| %6.0f m | %8.3f | %5zu | %10llu | %10llu | %9.1f | %9.1f | %9.1f | %10.0f | %11.0f | "
        "%9.1f | %9.1f | %7.2f | %14s |\n",
        extent, extent * extent / 1e6, tiles, static_cast<unsigned long long>(points),
        static_cast<unsigned long long>(buffered), t, cpu, tiles / t * 3600, points / t, peakMax,
        wholeSeconds, wholeCpu, t / wholeSeconds, loadAverage().c_str());
    std::fflush(stdout);
    // Where a tile's time goes (first run, summed over the tiles).
    const double total = stages.count("tile total") ? stages["tile total"] : 0;
    std::string line = concatRow(extent, total, stages);
    breakdown.push_back(line);
    fs::remove_all(d);
  }
  fs::remove_all(work);
  std::printf(
      "ratio: batch time / whole-run time on the same city (the cost of buffers); cpu: "
      "CPU seconds of lisar and its workers; buffered: points in the tiles' buffered "
      "inputs\n\nper-tile time by stage (first run, summed over the tiles, share of the "
      "tiles' total; other = buffered input, radar lattice, crops):\n");
  for (const auto& l : breakdown) std::printf("%s\n", l.c_str());
  return 0;
}
