#include "lisar/pipeline/report_step.hpp"

#include <cstdio>

#include "lisar/core/atomic_file.hpp"
#include "lisar/core/error.hpp"
#include "lisar/core/json_options.hpp"
#include "lisar/core/raster.hpp"
#include "lisar/report/quicklook.hpp"
#include "lisar/report/report.hpp"

namespace lisar::pipeline {

namespace fs = std::filesystem;

std::vector<fs::path> quicklookInputs(const fs::path& out) { return report::mapRasters(out); }

std::vector<fs::path> quicklookOutputs(const fs::path& out) {
  std::vector<fs::path> outputs;
  for (const fs::path& raster : report::mapRasters(out))
    outputs.push_back(report::quicklookPath(raster));
  outputs.push_back(out / "quicklooks.json");
  return outputs;
}

std::string writeRunQuicklooks(const fs::path& out) {
  const auto entries = report::writeQuicklooks(out);
  return concat(entries.size(), " quicklooks (PNG beside each map), quicklooks.json");
}

fs::path writeRunReport(const fs::path& out, const nlohmann::json& scene,
                        const nlohmann::json& userScene, const std::vector<StageSummary>& stages,
                        const std::vector<std::string>& qualityLog) {
  report::RunReport r;
  r.out = out;
  r.scene = scene;
  r.userScene = userScene;
  r.defaults = defaultScene();
  r.qualityLog = qualityLog;
  // A stage that is up to date has no note of its own: the report shows the result and time of
  // the run that made its outputs (kept in .lisar/results.json).
  const fs::path resultsFile = out / ".lisar" / "results.json";
  nlohmann::json results = nlohmann::json::object();
  if (fs::exists(resultsFile)) {
    try {
      results = readJsonFile(resultsFile.string());
    } catch (const Error&) {
      results = nlohmann::json::object();  // a damaged record only loses the old notes
    }
  }
  for (const StageSummary& s : stages) {
    report::StageRow row{s.name, s.status, s.note, s.seconds, s.outputs};
    if (s.status == "ran") {
      results[s.name] = {{"note", s.note}, {"seconds", s.seconds}};
    } else if (results.contains(s.name) && results[s.name].is_object()) {
      char took[32];
      std::snprintf(took, sizeof took, " (%.2f s when it ran)",
                    results[s.name].value("seconds", 0.0));
      row.note = results[s.name].value("note", std::string()) + took;
    }
    r.stages.push_back(row);
  }
  writeFileAtomic(resultsFile, results.dump(2) + "\n");
  return report::writeRunReport(r);
}

fs::path writeBatchReport(const BatchPlan& plan, const std::vector<TileResult>& results,
                          double seconds) {
  const fs::path mosaic = plan.outDir / "mosaic";
  if (fs::exists(mosaic)) report::writeQuicklooks(mosaic);
  report::BatchReport r;
  r.out = plan.outDir;
  r.scene = plan.scene;
  r.seconds = seconds;
  r.units = plan.unitToMetre == 1 ? "metres" : concat("tile units, ", plan.unitToMetre, " m each");
  for (std::size_t i = 0; i < plan.tiles.size(); ++i) {
    const BatchTile& t = plan.tiles[i];
    report::TileRow row;
    row.name = t.name;
    row.minX = t.core.minX, row.minY = t.core.minY, row.maxX = t.core.maxX, row.maxY = t.core.maxY;
    row.status = tileDone(plan, i) ? "done" : "not run";
    row.error = t.error;
    for (const TileResult& res : results)
      if (res.name == t.name) {
        row.status = res.status, row.error = res.error, row.seconds = res.seconds;
        row.points = res.points;
      }
    const fs::path tileReport = plan.tileDir(i) / "run" / "report.html";
    if (fs::exists(tileReport))
      row.report = tileReport.lexically_relative(plan.outDir).generic_string();
    r.tiles.push_back(row);
  }
  return report::writeBatchReport(r);
}

}  // namespace lisar::pipeline
