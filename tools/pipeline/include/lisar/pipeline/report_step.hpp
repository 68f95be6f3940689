#pragma once
// The pictures of a run and of a batch: the quicklooks stage of `lisar run` (a PNG beside every
// map raster of the output folder, and quicklooks.json), OUTPUT/report.html after the chain, and
// DIR/report.html with the mosaic's quicklooks after `lisar batch`. The drawing is the report
// module's; this file gathers what the pipeline knows (stages, scene, tiles).
#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "lisar/pipeline/batch.hpp"
#include "lisar/pipeline/pipeline.hpp"

namespace lisar::pipeline {

// The quicklooks stage's inputs (every map raster under out) and outputs (their PNGs and
// out/quicklooks.json).
std::vector<std::filesystem::path> quicklookInputs(const std::filesystem::path& out);
std::vector<std::filesystem::path> quicklookOutputs(const std::filesystem::path& out);
// Writes them; returns the stage's note.
std::string writeRunQuicklooks(const std::filesystem::path& out);

// out/report.html from the run's stages, the scene as run and as given, and the preset's log.
std::filesystem::path writeRunReport(const std::filesystem::path& out, const nlohmann::json& scene,
                                     const nlohmann::json& userScene,
                                     const std::vector<StageSummary>& stages,
                                     const std::vector<std::string>& qualityLog);

// The mosaic's quicklooks and DIR/report.html. results: the tiles of this invocation (empty for
// --mosaic-only: each tile is then "done" or "not run" by its DONE file).
std::filesystem::path writeBatchReport(const BatchPlan& plan,
                                       const std::vector<TileResult>& results, double seconds);

}  // namespace lisar::pipeline
