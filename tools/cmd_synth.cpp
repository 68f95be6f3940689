// lisar synth: the synthetic city with airborne LiDAR and its ground truth.
#include <cstdio>
#include <memory>
#include <sstream>

#include "command_registry.hpp"
#include "lisar/core/error.hpp"
#include "lisar/lidar/synth.hpp"

namespace {

struct Opts {
  std::string output;
  std::string origin;
  lisar::SynthOptions synth;
};

// "E,N" -> two numbers.
void parseOrigin(const std::string& text, lisar::SynthOptions& o) {
  std::istringstream in(text);
  double e = 0, n = 0;
  char comma = 0;
  if (!(in >> e >> comma >> n) || comma != ',' || !(in >> std::ws).eof())
    throw lisar::Error(lisar::concat(
        "synth: --origin '", text, "': expected EASTING,NORTHING in metres (e.g. 513000,5403000)"));
  o.originE = e;
  o.originN = n;
}

lisar::tools::Action setup(CLI::App& sub) {
  auto opts = std::make_shared<Opts>();
  lisar::SynthOptions& s = opts->synth;
  sub.add_option("-o,--output", opts->output,
                 "Output folder: cloud.las and truth/ (dtm, dsm, regions, buildings, scene.ply)")
      ->required();
  sub.add_option("--seed", s.seed, "Random seed (same seed and options: same files)")
      ->capture_default_str();
  sub.add_option("--extent", s.extent, "Side of the square scene in metres (100..3000)")
      ->capture_default_str();
  sub.add_option("--density", s.density, "Mean pulses per m^2 over the scene")
      ->capture_default_str();
  sub.add_option("--crs", s.crs, "Projected CRS in metres of the outputs")->capture_default_str();
  sub.add_option("--origin", opts->origin,
                 "Real coordinates E,N of the scene's south-west corner (default 513000,5403000)");
  sub.add_option("--altitude", s.altitude, "Flight height above the terrain datum (m)")
      ->capture_default_str();
  sub.add_option("--scan-angle", s.scanHalfAngleDeg, "Scan half angle (degrees): +-this")
      ->capture_default_str();
  sub.add_option("--overlap", s.overlap, "Side overlap of adjacent swaths (0..0.9)")
      ->capture_default_str();
  sub.add_option("--range-noise", s.rangeNoise, "1-sigma range noise (m)")->capture_default_str();
  sub.add_option("--threads", s.threads, "Worker threads (0: all cores)")->capture_default_str();
  return [opts] {
    if (!opts->origin.empty()) parseOrigin(opts->origin, opts->synth);
    const lisar::SyntheticCity city = lisar::generateCity(opts->synth);
    const lisar::SynthScanStats st = lisar::writeCity(city, opts->output);
    std::printf(
        "synth: %s: %.0f m x %.0f m, %zu buildings, %zu trees, %zu regions; %d flight lines, "
        "%llu pulses, %llu points (%.1f%% of pulses with several returns)\n",
        opts->output.c_str(), opts->synth.extent, opts->synth.extent, city.buildings().size(),
        city.treeCount(), city.regions().size(), st.flightLines,
        static_cast<unsigned long long>(st.pulses), static_cast<unsigned long long>(st.points),
        st.pulses ? 100.0 * double(st.multiReturnPulses) / double(st.pulses) : 0.0);
    return 0;
  };
}

lisar::tools::Command reg{"synth", "Synthetic city with airborne LiDAR and its ground truth",
                          setup};

}  // namespace
