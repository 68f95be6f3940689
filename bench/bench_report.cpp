// How long the pictures add to a run: the chain once (lisar run's stages up to products), then
// the quicklooks (a PNG beside every map) and report.html, each the median of --repeat runs, and
// their share of the chain. One line per scene: the demo's synthetic city (--extent, default 300)
// and, with --las FILE, a real cloud.
//   bench_report [--extent M] [--las FILE] [--repeat N]
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <string>
#include <vector>

#include "bench_support.hpp"
#include "lisar/pipeline/pipeline.hpp"
#include "lisar/pipeline/report_step.hpp"

namespace fs = std::filesystem;
using nlohmann::json;

namespace {

double since(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

void benchScene(const std::string& label, const json& scene, int repeat) {
  const fs::path dir =
      fs::temp_directory_path() / ("lisar_bench_report_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  const auto stages = lisar::pipeline::runScene(scene, dir, {true});
  double chain = 0, firstQuicklooks = 0;
  for (const auto& s : stages) (s.name == "quicklooks" ? firstQuicklooks : chain) += s.seconds;
  const fs::path out = dir / scene.value("output", std::string("out"));
  std::vector<double> quicklooks, report;
  std::size_t maps = 0;
  for (int i = 0; i < repeat; ++i) {
    auto start = std::chrono::steady_clock::now();
    maps = lisar::pipeline::quicklookInputs(out).size();
    lisar::pipeline::writeRunQuicklooks(out);
    quicklooks.push_back(since(start));
    start = std::chrono::steady_clock::now();
    lisar::pipeline::writeRunReport(out, scene, scene, stages, {});
    report.push_back(since(start));
  }
  const double q = lisar::bench::median(quicklooks), r = lisar::bench::median(report);
  std::printf("%-24s %6zu %10.2f %12.3f %10.3f %9.1f %%  (first quicklooks stage %.3f s)\n",
              label.c_str(), maps, chain, q, r, 100 * (q + r) / chain, firstQuicklooks);
  fs::remove_all(dir);
}

}  // namespace

int main(int argc, char** argv) {
  double extent = 300;
  std::string las;
  int repeat = 5;
  for (int i = 1; i < argc; ++i) {
    if (!std::strcmp(argv[i], "--extent") && i + 1 < argc)
      extent = std::atof(argv[++i]);
    else if (!std::strcmp(argv[i], "--las") && i + 1 < argc)
      las = argv[++i];
    else if (!std::strcmp(argv[i], "--repeat") && i + 1 < argc)
      repeat = std::atoi(argv[++i]);
    else {
      std::fprintf(stderr, "usage: bench_report [--extent M] [--las FILE] [--repeat N]\n");
      return 2;
    }
  }
  std::printf("load average %s; medians of %d runs\n", lisar::bench::loadAverage().c_str(), repeat);
  std::printf("%-24s %6s %10s %12s %10s %11s\n", "scene", "maps", "chain s", "quicklooks s",
              "report s", "share");
  // The demo's scene (scripts/demo.sh): 4 looks, 0.5 m pixels.
  const json sensor = {{"incidence_deg", 35},
                       {"band", "X"},
                       {"azimuth_spacing_m", 0.5},
                       {"range_spacing_m", 0.5},
                       {"looks", 4}};
  benchScene("synthetic " + std::to_string(int(extent)) + " m",
             {{"input", "synthetic"},
              {"output", "out"},
              {"synthetic", {{"seed", 1}, {"extent", extent}, {"density", 6}}},
              {"sensor", sensor}},
             repeat);
  if (!las.empty())
    benchScene(fs::path(las).filename().string(),
               {{"input", fs::absolute(las).string()}, {"output", "out"}, {"sensor", sensor}},
               repeat);
  std::printf("load average %s\n", lisar::bench::loadAverage().c_str());
  return 0;
}
