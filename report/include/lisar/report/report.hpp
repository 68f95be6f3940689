#pragma once
// The report pages: OUTPUT/report.html of `lisar run` and DIR/report.html of `lisar batch`. Each
// opens offline from its folder: images and links are relative, style is inline, nothing loads
// from the network.
#include <cstdint>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

namespace lisar::report {

struct StageRow {
  std::string name, status, note;
  double seconds = 0;
  std::vector<std::string> outputs;  // absolute or relative to the run folder
};

struct RunReport {
  std::filesystem::path out;  // the run folder (report.html goes here)
  nlohmann::json scene;       // as run: defaults merged, presets applied
  nlohmann::json userScene;   // as given: tells which keys the user set
  nlohmann::json defaults;    // every key's default
  std::vector<StageRow> stages;
  std::vector<std::string> qualityLog;  // the preset's decisions (quality.json has the target's)
};

// Writes out/report.html (atomically): the scene with each key's source (default, scene,
// preset), the stages, the quality decisions, the radar image, every quicklook of
// out/quicklooks.json with its legend, the class shares per band and every file. Returns its path.
std::filesystem::path writeRunReport(const RunReport& report);

// One row of a scene table: "a.b.c", the value (JSON), and where it came from.
struct SceneKey {
  std::string key, value, source;  // source: "default", "scene" or "preset"
};
std::vector<SceneKey> sceneKeys(const nlohmann::json& scene, const nlohmann::json& userScene,
                                const nlohmann::json& defaults);

struct TileRow {
  std::string name;
  std::string status;  // "done", "skipped" (up to date), "failed", "not run"
  std::string error;
  double seconds = 0;
  std::uint64_t points = 0;
  double minX = 0, minY = 0, maxX = 0, maxY = 0;  // the tile's core
  std::string report;  // its run's report.html relative to the batch folder ("" if none)
};

struct BatchReport {
  std::filesystem::path out;  // the batch folder
  nlohmann::json scene;
  std::vector<TileRow> tiles;
  double seconds = 0;
  std::string units;  // of the tile coordinates
};

// Writes out/report.html: the tile index map (inline SVG, one rectangle per core coloured by
// status), the tile table, the mosaic's quicklooks (out/mosaic/quicklooks.json) and radar image,
// and links to the files. Returns its path.
std::filesystem::path writeBatchReport(const BatchReport& report);

// The index map alone (also used by the tests).
std::string tileIndexSvg(const std::vector<TileRow>& tiles);

}  // namespace lisar::report
