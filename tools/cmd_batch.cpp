// lisar batch SCENE.json TILES... -o DIR: many LiDAR tiles through `lisar run`, unattended, on
// worker processes or on a Slurm cluster (see lisar/pipeline/batch.hpp).
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <memory>

#include "command_registry.hpp"
#include "lisar/core/atomic_file.hpp"
#include "lisar/core/error.hpp"
#include "lisar/core/json_options.hpp"
#include "lisar/core/output_lock.hpp"
#include "lisar/pipeline/batch.hpp"
#include "lisar/pipeline/report_step.hpp"

namespace {

namespace fs = std::filesystem;
using namespace lisar::pipeline;

struct Opts {
  std::string scene;
  std::vector<std::string> tiles;
  std::string out;
  int jobs = 1;
  int tileIndex = -1;
  bool mosaicOnly = false;
  bool slurm = false, slurmDryRun = false;
  std::string splitInput;
  int split = 0;
  double splitAlign = 0;
  double tileSizeM = 0;
  lisar::pipeline::SlurmOptions slurmOptions;
};

fs::path selfExecutable() {
  std::error_code ec;
  const fs::path p = fs::read_symlink("/proc/self/exe", ec);
  if (ec) throw lisar::Error("batch: cannot find the lisar executable (/proc/self/exe)");
  return p;
}

// The plan of DIR: reused when it was made for the same scene and tiles, else made and written.
BatchPlan planOrReuse(const Opts& o) {
  if (o.scene.empty() || o.tiles.empty())
    throw lisar::Error("batch: a scene file and at least one tile are needed (see --help)");
  const nlohmann::json scene = lisar::readJsonFile(o.scene);
  std::vector<fs::path> tiles(o.tiles.begin(), o.tiles.end());
  const fs::path planFile = fs::path(o.out) / "batch.json";
  if (fs::exists(planFile)) {
    BatchPlan previous = readPlan(o.out);
    // The same scene, tile size and input files (in order; tiles cut from one file share it).
    std::vector<fs::path> inputs;
    for (const BatchTile& t : previous.tiles)
      if (inputs.empty() || inputs.back() != t.input) inputs.push_back(t.input);
    bool same = previous.scene == scene && previous.tileSizeM == o.tileSizeM &&
                inputs.size() == tiles.size();
    for (std::size_t i = 0; same && i < tiles.size(); ++i)
      same = inputs[i] == fs::absolute(tiles[i]).lexically_normal();
    if (!same)
      throw lisar::Error(lisar::concat(planFile.string(),
                                       ": this folder holds a batch of another scene or other "
                                       "tiles; use a new output folder"));
    std::fprintf(stderr, "batch: resuming %s (%zu tiles)\n", o.out.c_str(),
                 previous.tiles.size());
    return previous;
  }
  BatchPlan plan =
      planBatch(scene, fs::absolute(o.scene).parent_path(), tiles, o.out, o.tileSizeM);
  writePlan(plan);
  std::fprintf(stderr, "batch: %zu tiles, h_max %.1f m, buffer %.1f m\n", plan.tiles.size(),
               plan.hMaxM, plan.bufferM);
  return plan;
}

lisar::tools::Action setup(CLI::App& sub) {
  auto o = std::make_shared<Opts>();
  sub.add_option("scene", o->scene, "Scene file (JSON) of lisar run; input and output are set per tile");
  sub.add_option("tiles", o->tiles, "LAS tiles (adjacent, same CRS)");
  sub.add_option("-o,--output", o->out,
                 "Output folder (plan, tiles/, mosaic/, slurm/, report.html)")
      ->required();
  sub.add_option("--jobs,-j", o->jobs, "Worker processes (default 1)")->check(CLI::PositiveNumber);
  sub.add_option("--tile-index", o->tileIndex,
                 "Process only this tile of DIR's plan (what each worker and Slurm task runs)")
      ->check(CLI::NonNegativeNumber);
  sub.add_flag("--mosaic-only", o->mosaicOnly, "Only mosaic DIR's finished tiles");
  sub.add_flag("--slurm", o->slurm, "Write and submit an sbatch job array and a mosaic job");
  sub.add_flag("--slurm-dry-run", o->slurmDryRun, "Write the Slurm scripts, do not submit");
  sub.add_option("--partition", o->slurmOptions.partition, "Slurm partition (default: the cluster's)");
  sub.add_option("--time", o->slurmOptions.timeLimit, "Slurm time limit per task (default 02:00:00)");
  sub.add_option("--mem", o->slurmOptions.memory, "Slurm memory per task, e.g. 4G");
  sub.add_option("--tile-size", o->tileSizeM,
                 "Cut each input into square tiles of this side (metres) on a lattice of its "
                 "multiples, read by bounding box when they run (a COPC file decodes only the "
                 "nodes that meet each buffered tile): no splitting pass")
      ->check(CLI::PositiveNumber);
  sub.add_option("--split-input", o->splitInput,
                 "Instead of a batch: split this LAS into --split x --split tiles in DIR");
  sub.add_option("--split", o->split, "Tiles per side for --split-input")->check(CLI::PositiveNumber);
  sub.add_option("--split-align", o->splitAlign,
                 "Tile edges on multiples of this (cloud units; default 0: none)");
  return [o]() -> int {
    if (!o->splitInput.empty()) {
      if (o->split < 1) throw lisar::Error("batch: --split-input needs --split N");
      for (const auto& f : splitLasIntoTiles(o->splitInput, o->split, o->out, o->splitAlign))
        std::printf("%s\n", f.c_str());
      return 0;
    }
    if (o->tileIndex >= 0) {  // one tile, in this process
      const BatchPlan plan = readPlan(o->out);
      const TileResult r = processTile(plan, std::size_t(o->tileIndex));
      std::printf("%s %s %.1f s\n", r.name.c_str(), r.status.c_str(), r.seconds);
      return 0;
    }
    // One batch per output folder (its workers, started below, run under this lock).
    const lisar::OutputLock lock(o->out);
    if (const auto stale = lisar::removeStaleTemporaries(o->out); stale.files)
      std::fprintf(stderr, "batch: removed %zu temporary files of killed runs\n", stale.files);
    if (o->mosaicOnly) {
      const BatchPlan plan = readPlan(o->out);
      std::size_t missing = 0;
      for (std::size_t i = 0; i < plan.tiles.size(); ++i) missing += !tileDone(plan, i);
      for (const auto& f : mosaicTiles(plan)) std::printf("%s\n", f.c_str());
      std::printf("report -> %s\n", writeBatchReport(plan, {}, 0).c_str());
      if (missing) std::fprintf(stderr, "batch: %zu tiles not done: mosaic incomplete\n", missing);
      return missing ? 1 : 0;
    }
    const BatchPlan plan = planOrReuse(*o);
    if (o->slurm || o->slurmDryRun) {
      o->slurmOptions.executable = selfExecutable();
      const SlurmScripts scripts = writeSlurmScripts(plan, o->slurmOptions);
      std::printf("%s\n%s\n", scripts.array.c_str(), scripts.mosaic.c_str());
      if (o->slurmDryRun) return 0;
      const SlurmSubmission s = submitSlurm(scripts);
      std::printf("array job %s (%zu tasks), mosaic job %s (afterok:%s)\n", s.arrayJob.c_str(),
                  plan.tiles.size(), s.mosaicJob.c_str(), s.arrayJob.c_str());
      lisar::writeFileAtomic(plan.outDir / "slurm" / "jobs.json",
                             nlohmann::json{{"array", s.arrayJob}, {"mosaic", s.mosaicJob}}.dump(2));
      return 0;
    }
    const auto start = std::chrono::steady_clock::now();
    const fs::path exe = selfExecutable();
    BatchRunOptions run;
    run.jobs = o->jobs;
    run.runner = [exe](const BatchPlan& p, std::size_t i) { return runTileSubprocess(p, i, exe); };
    const auto results = runTiles(plan, run);
    std::size_t failed = 0;
    for (const auto& r : results) failed += r.status == "failed";
    const auto mosaics = mosaicTiles(plan);
    const double seconds =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    lisar::writeFileAtomic(plan.outDir / "summary.json", summaryJson(results, seconds).dump(2));
    std::printf("%s", formatSummary(results, seconds).c_str());
    for (const auto& f : mosaics) std::printf("mosaic -> %s\n", f.c_str());
    std::printf("report -> %s\n", writeBatchReport(plan, results, seconds).c_str());
    return failed ? 1 : 0;
  };
}

lisar::tools::Command reg{"batch", "Run many LiDAR tiles through lisar run, with buffers and a mosaic",
                          setup};

}  // namespace
