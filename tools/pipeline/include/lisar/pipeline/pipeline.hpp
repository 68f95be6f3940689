#pragma once
// `lisar run SCENE.json`: the whole chain from one JSON scene file, in the spirit of PDAL
// pipelines. Each stage is a small class with a name, a one-line description, its options with
// documented defaults (defaultScene(), printed by `lisar run --print-defaults`) and a run step.
// Unknown keys are errors naming the key; relative paths are resolved against the scene file.
//
// Stages and their outputs (all under the scene's `output` folder):
//   synth      synth/cloud.las + synth/truth/   (only when input is "synthetic")
//   ground     ground.las        every point, class 2 ground (metric coordinates, see below)
//   dtm        dtm.tif           TIN-filled terrain model
//   normalize  normalized.las    + HeightAboveGround (m)
//   roughness  roughness/        sigma_h, band classes, materials.json, region tables
//   mesh       mesh/dsm.tif, mesh/city.ply   first-return DSM, greedy TIN with vertical walls,
//                                per-face material from the roughness of the sensor's band
//   simulate   sar/image.exr, sar/quicklook.png, sar/metadata.json
//   products   products/geocoded.tif (backscatter dB, layover, shadow in the cloud's own CRS),
//              products/radar.json (axes: azimuth time, slant range; corner latitude/longitude)
//   quicklooks NAME.png beside every NAME.tif, quicklooks.json (report_step.hpp)
// and after the chain, every time: report.html (the run as a page; lisar::report).
//
// Units: a cloud in feet is converted to metres once, in the ground stage (the projection stays,
// its unit becomes the metre: Crs::withMetreUnits); the geocoded product is written back in the
// cloud's own CRS and units, so it overlays the input in GIS.
//
// A stage whose outputs exist and are newer than its inputs, with the same options as last time
// (a stamp in OUTPUT/.lisar/<stage>.json), is not redone.
#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "lisar/mesh/triangle_mesh.hpp"

namespace lisar::pipeline {

// Every key of a scene file with its default value.
nlohmann::json defaultScene();

// Quality presets (`quality`: fast | balanced | accurate): knobs chosen from the scene's pixel
// size and incidence, each only where the user's scene does not set it. Returns one line per
// decision ("mesh.max_error = 0.61 m: ..."), for the run log. See docs/PIPELINE.md. A `quality`
// object {"target_error_db": X} is the target-error mode (below): validated here, applied by
// runScene once the cloud is known; the run writes OUTPUT/quality.json with the plan.
std::vector<std::string> applyQualityPreset(nlohmann::json& scene, const nlohmann::json& userScene);

// The double-bounce decision of the balanced preset: on when at least minSmoothShare of the
// roughness cells are smooth at the sensor's band (class raster value 1), since only smooth
// ground reflects towards walls.
bool smoothGroundForDoubleBounce(const std::filesystem::path& classRaster, double minSmoothShare,
                                 std::string* why);
// Vertical facets (|n_z| < 0.05) of a mesh, m^2: the walls a smooth ground can meet.
double wallArea(const TriangleMesh& mesh);
// Double bounce only where smooth ground meets walls at the band: smoothGroundForDoubleBounce
// and a mesh with at least 1 m^2 of walls. `why` says which condition decided.
bool doubleBounceNeeded(const std::filesystem::path& classRaster, const TriangleMesh& mesh,
                        double minSmoothShare, std::string* why);

// Target-error mode, `"quality": {"target_error_db": X}`: the knobs are chosen so that the
// predicted RMSE of beta0 (dB) against the high-accuracy reference of bench_tradeoffs stays at or
// below X. What the choice needs to know of the scene (known once the cloud is read):
struct SceneFacts {
  double pixelM = 1;             // the finer of the azimuth and range spacings
  double incidenceDeg = 35;
  double wavelengthM = 0.031;    // enters through the roughness classes of its band (double bounce)
  double tallestM = 0;           // height range of the cloud: bounds the tallest building
  double wallMinHeightM = 2;     // mesh.wall_min_height: lower buildings get no walls
  bool orbit = false;            // state vectors given: exact geometry is available
  double planeWaveErrorPx = 0;   // d^2/2R across the scene in range pixels (orbit only)
};
// One setting of every knob (the reference: shift 0.041 px, walls, 8, on, off, exact, 0.5).
struct KnobChoice {
  double meshShiftPx = 0.041;  // mesh.max_error * cos(theta) / pixel: slant shift of a height error
  bool walls = true;
  int oversampling = 8;
  bool doubleBounce = true;
  bool psf = true;            // the impulse response (only around pixels above psf_threshold)
  bool exact = true;          // exact range-Doppler geometry (only with an orbit)
  double dtmCellPx = 0.5;     // dtm.resolution / pixel
};
struct ErrorContribution {
  std::string knob;
  double db = 0;
  std::string why;
};
// Root sum square of the measured contribution of each knob (the table in pipeline.cpp, from
// bench_tradeoffs); `parts` gets each term.
double predictErrorDb(const KnobChoice& choice, const SceneFacts& facts,
                      std::vector<ErrorContribution>* parts = nullptr);
// A relative cost of a choice (the high-accuracy reference chain = about 1).
double relativeCost(const KnobChoice& choice, const SceneFacts& facts);
struct TargetPlan {
  KnobChoice choice;
  double targetDb = 0, predictedDb = 0, cost = 0;
  bool reachable = true;
  std::vector<ErrorContribution> parts;
};
// From the cheapest setting of every knob, upgrades one knob at a time — the upgrade that removes
// the most squared error per unit of cost — until the prediction meets the target. The sequence
// of upgrades does not depend on the target, so a tighter target only goes further along it and
// never picks a cheaper setting of any knob. Knobs the user's scene sets are fixed at its value.
TargetPlan planForTargetError(double targetDb, const SceneFacts& facts,
                              const nlohmann::json& userScene = nlohmann::json::object());
// Writes the plan's knobs into the scene (keys the user set win) and returns the log lines: each
// knob, modelled or skipped, its predicted contribution and why.
std::vector<std::string> applyTargetPlan(const TargetPlan& plan, const SceneFacts& facts,
                                         nlohmann::json& scene, const nlohmann::json& userScene);

struct StageSummary {
  std::string name;
  std::string status;  // "ran", "up to date"
  double seconds = 0;
  std::vector<std::string> outputs;
  std::string note;  // one line: what the stage did (counts, errors, what was modelled)
};

struct RunOptions {
  bool force = false;  // redo every stage
};

// Runs the scene (a parsed scene file; relative paths against baseDir). Throws lisar::Error
// with the stage name in the message.
std::vector<StageSummary> runScene(const nlohmann::json& scene,
                                   const std::filesystem::path& baseDir,
                                   const RunOptions& options = {});
std::vector<StageSummary> runSceneFile(const std::filesystem::path& sceneFile,
                                       const RunOptions& options = {});

}  // namespace lisar::pipeline
