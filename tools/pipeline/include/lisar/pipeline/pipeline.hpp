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

namespace lisar::pipeline {

// Every key of a scene file with its default value.
nlohmann::json defaultScene();

// Quality presets (`quality`: fast | balanced | accurate): knobs chosen from the scene's pixel
// size and incidence, each only where the user's scene does not set it. Returns one line per
// decision ("mesh.max_error = 0.61 m: ..."), for the run log. See docs/PIPELINE.md.
std::vector<std::string> applyQualityPreset(nlohmann::json& scene, const nlohmann::json& userScene);

// The double-bounce decision of the balanced preset: on when at least minSmoothShare of the
// roughness cells are smooth at the sensor's band (class raster value 1), since only smooth
// ground reflects towards walls.
bool smoothGroundForDoubleBounce(const std::filesystem::path& classRaster, double minSmoothShare,
                                 std::string* why);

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
