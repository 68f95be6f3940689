#include "lisar/report/report.hpp"

#include <algorithm>
#include <cstdio>
#include <sstream>

#include "lisar/core/atomic_file.hpp"
#include "lisar/core/error.hpp"
#include "lisar/core/json_options.hpp"
#include "lisar/report/html.hpp"

namespace lisar::report {

namespace fs = std::filesystem;
using nlohmann::json;

namespace {

std::string seconds(double s) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.2f", s);
  return buf;
}

// A path written by a stage, relative to the page (absolute paths under the folder become
// relative; others stay as they are).
std::string relativeTo(const std::string& path, const fs::path& dir) {
  const fs::path p(path);
  if (!p.is_absolute()) return p.generic_string();
  const fs::path rel = p.lexically_normal().lexically_relative(dir.lexically_normal());
  return rel.empty() ? p.generic_string() : rel.generic_string();
}

std::string link(const std::string& relative, const fs::path& dir) {
  if (!fs::exists(dir / relative))
    return concat("<code>", escapeHtml(relative), "</code> (missing)");
  return concat("<a href=\"", hrefFor(relative), "\">", escapeHtml(relative), "</a>");
}

void flatten(const json& value, const std::string& path, const json* user, const json* defaults,
             std::vector<SceneKey>& out) {
  // Objects recurse; the sensor's materials list and other arrays are one value.
  if (value.is_object() && !value.empty()) {
    for (const auto& [k, v] : value.items()) {
      const json* u = user && user->is_object() && user->contains(k) ? &(*user)[k] : nullptr;
      const json* d =
          defaults && defaults->is_object() && defaults->contains(k) ? &(*defaults)[k] : nullptr;
      flatten(v, path.empty() ? k : path + "." + k, u, d, out);
    }
    return;
  }
  std::string source = user ? "scene" : (defaults && *defaults == value ? "default" : "preset");
  std::string text = value.dump();
  if (text.size() > 160) text = text.substr(0, 157) + "...";
  out.push_back({path, text, source});
}

std::string sceneTable(const std::vector<SceneKey>& keys) {
  std::ostringstream s;
  s << "<table class=\"scene\"><tr><th>key</th><th>value</th><th>from</th></tr>\n";
  for (const SceneKey& k : keys)
    s << "<tr class=\"" << k.source << "\"><td><code>" << escapeHtml(k.key)
      << "</code></td><td><code>" << escapeHtml(k.value) << "</code></td><td><span class=\"tag "
      << k.source << "\">" << k.source << "</span></td></tr>\n";
  s << "</table>\n";
  return s.str();
}

std::string stageTable(const std::vector<StageRow>& stages, const fs::path& out) {
  std::ostringstream s;
  double total = 0;
  s << "<table class=\"stages\"><tr><th>stage</th><th>status</th><th>seconds</th><th>result</th>"
       "<th>outputs</th></tr>\n";
  for (const StageRow& st : stages) {
    total += st.seconds;
    s << "<tr><td>" << escapeHtml(st.name) << "</td><td>" << escapeHtml(st.status)
      << "</td><td class=\"num\">" << seconds(st.seconds) << "</td><td>" << escapeHtml(st.note)
      << "</td><td>";
    for (std::size_t i = 0; i < st.outputs.size() && i < 8; ++i)
      s << (i ? "<br/>" : "") << link(relativeTo(st.outputs[i], out), out);
    if (st.outputs.size() > 8) s << "<br/>and " << st.outputs.size() - 8 << " more (see Files)";
    s << "</td></tr>\n";
  }
  s << "<tr><th>total</th><th></th><th class=\"num\">" << seconds(total)
    << "</th><th></th><th></th></tr>\n</table>\n";
  return s.str();
}

std::string qualitySection(const fs::path& out, const json& scene,
                           const std::vector<std::string>& presetLog) {
  std::ostringstream s;
  const json& quality = scene.contains("quality") ? scene["quality"] : json("");
  s << "<p>scene key <code>quality</code> = <code>" << escapeHtml(quality.dump())
    << "</code></p>\n";
  if (!presetLog.empty()) {
    s << "<ul>\n";
    for (const std::string& line : presetLog) s << "<li>" << escapeHtml(line) << "</li>\n";
    s << "</ul>\n";
  }
  const fs::path file = out / "quality.json";
  if (fs::exists(file)) {
    const json q = readJsonFile(file.string());
    s << "<p>target " << escapeHtml(q.value("target_error_db", json()).dump()) << " dB, predicted "
      << escapeHtml(q.value("predicted_error_db", json()).dump()) << " dB, "
      << (q.value("reachable", true) ? "reachable" : "<b>not reachable</b>") << ", relative cost "
      << escapeHtml(q.value("relative_cost", json()).dump()) << " (<a href=\"quality.json\">"
      << "quality.json</a>)</p>\n";
    if (q.contains("contributions")) {
      s << "<table><tr><th>knob</th><th>dB</th><th>why</th></tr>\n";
      for (const json& c : q["contributions"])
        s << "<tr><td>" << escapeHtml(c.value("knob", std::string())) << "</td><td class=\"num\">"
          << escapeHtml(tickLabel(c.value("db", 0.0))) << "</td><td>"
          << escapeHtml(c.value("why", std::string())) << "</td></tr>\n";
      s << "</table>\n";
    }
    if (q.contains("log")) {
      s << "<ul>\n";
      for (const json& line : q["log"])
        s << "<li>" << escapeHtml(line.get<std::string>()) << "</li>\n";
      s << "</ul>\n";
    }
  } else if (presetLog.empty()) {
    s << "<p>No quality preset or target: every knob as the scene and the defaults set it.</p>\n";
  }
  return s.str();
}

std::string radarSection(const fs::path& dir, const std::string& prefix) {
  const fs::path meta = dir / "sar" / "metadata.json", png = dir / "sar" / "quicklook.png";
  if (!fs::exists(meta) || !fs::exists(png)) return "<p>No radar image.</p>\n";
  return concat(radarFigure(hrefFor(prefix + "sar/quicklook.png"), readJsonFile(meta.string())),
                "<p><a href=\"", hrefFor(prefix + "sar/image.exr"),
                "\">sar/image.exr</a>: every layer (intensity, single, double, shadow, layover, "
                "incidence, height, count); <a href=\"",
                hrefFor(prefix + "sar/metadata.json"), "\">sar/metadata.json</a>: the grid</p>\n");
}

}  // namespace

std::vector<SceneKey> sceneKeys(const json& scene, const json& userScene, const json& defaults) {
  std::vector<SceneKey> keys;
  flatten(scene, "", &userScene, &defaults, keys);
  // The top level has no user object of its own: flatten() was given the whole user scene.
  return keys;
}

fs::path writeRunReport(const RunReport& r) {
  std::ostringstream b;
  const std::string input = r.scene.value("input", std::string());
  b << "<p>input <code>" << escapeHtml(input) << "</code>, output <code>"
    << escapeHtml(r.out.string())
    << "</code>. Every picture and link is a file of this folder; "
       "the page needs no network.</p>\n<p>";
  const char* sections[][2] = {
      {"radar", "radar image"}, {"maps", "maps"},   {"classes", "classes"}, {"stages", "stages"},
      {"quality", "quality"},   {"scene", "scene"}, {"files", "files"}};
  for (const auto& [id, label] : sections)
    b << "<a href=\"#" << id << "\">" << label << "</a>"
      << (std::string(id) == "files" ? "" : " &#183; ");
  b << "</p>\n";
  // Pictures first (people look, then read), numbers after.
  b << "<h2 id=\"radar\">Radar image</h2>\n" << radarSection(r.out, "");
  const std::vector<QuicklookEntry> quicklooks = readQuicklookIndex(r.out);
  b << "<h2 id=\"maps\">Maps</h2>\n<p>North up; transparent (checkered) cells have no value.</p>\n"
    << quicklookGallery(quicklooks, "");
  b << "<h2 id=\"classes\">Roughness classes per band</h2>\n";
  const std::string classes = classShareTable(r.out / "roughness");
  b << (classes.empty() ? "<p>No roughness classes.</p>\n" : classes);
  b << "<h2 id=\"stages\">Stages</h2>\n" << stageTable(r.stages, r.out);
  b << "<h2 id=\"quality\">Quality decisions</h2>\n"
    << qualitySection(r.out, r.scene, r.qualityLog);
  b << "<h2 id=\"scene\">Scene as run</h2>\n<p><span class=\"tag default\">default</span> the "
       "default value, <span class=\"tag scene\">scene</span> set by the scene file, <span "
       "class=\"tag preset\">preset</span> set by the quality preset or target.</p>\n"
    << sceneTable(sceneKeys(r.scene, r.userScene, r.defaults));
  b << "<h2 id=\"files\">Files</h2>\n" << fileTable(r.out, r.out);
  const fs::path path = r.out / "report.html";
  writeFileAtomic(
      path, htmlPage("lisar run: " + (input == "synthetic" ? std::string("synthetic city")
                                                           : fs::path(input).filename().string()),
                     b.str()));
  return path;
}

std::string tileIndexSvg(const std::vector<TileRow>& tiles) {
  // A tile that could not be read has no extent: it is listed under the map, not drawn.
  std::vector<const TileRow*> drawn;
  for (const TileRow& t : tiles)
    if (t.maxX > t.minX && t.maxY > t.minY) drawn.push_back(&t);
  if (drawn.empty()) return "";
  double minX = drawn[0]->minX, minY = drawn[0]->minY, maxX = drawn[0]->maxX, maxY = drawn[0]->maxY;
  for (const TileRow* t : drawn) {
    minX = std::min(minX, t->minX), minY = std::min(minY, t->minY);
    maxX = std::max(maxX, t->maxX), maxY = std::max(maxY, t->maxY);
  }
  const double spanX = maxX - minX, spanY = maxY - minY;
  const double scale = 560.0 / std::max(spanX, spanY), pad = 10;
  const double w = spanX * scale + 2 * pad, h = spanY * scale + 2 * pad;
  struct StatusStyle {
    const char* status;
    const char* label;
    const char* colour;
  };
  const StatusStyle styles[] = {{"done", "ran", "#1a9641"},
                                {"skipped", "skipped (up to date)", "#2c7bb6"},
                                {"failed", "failed", "#d7191c"},
                                {"not run", "not run", "#b0b0b0"}};
  auto styleOf = [&](const std::string& status) {
    for (const StatusStyle& s : styles)
      if (status == s.status) return s;
    return styles[3];
  };
  std::ostringstream s;
  s << "<svg xmlns=\"http://www.w3.org/2000/svg\" class=\"tiles\" width=\"" << std::lround(w)
    << "\" height=\"" << std::lround(h + 30) << "\" role=\"img\">";
  for (const TileRow* tile : drawn) {
    const TileRow& t = *tile;
    // North up: y grows downwards on the page.
    const double x0 = pad + (t.minX - minX) * scale, y0 = pad + (maxY - t.maxY) * scale;
    const double tw = (t.maxX - t.minX) * scale, th = (t.maxY - t.minY) * scale;
    const StatusStyle st = styleOf(t.status);
    s << "<rect x=\"" << x0 << "\" y=\"" << y0 << "\" width=\"" << tw << "\" height=\"" << th
      << "\" fill=\"" << st.colour << "\" fill-opacity=\"0.55\" stroke=\"#222\"><title>"
      << escapeHtml(concat(t.name, ": ", st.label, t.error.empty() ? "" : ": " + t.error))
      << "</title></rect><text x=\"" << x0 + tw / 2 << "\" y=\"" << y0 + th / 2
      << "\" font-size=\"11\" text-anchor=\"middle\">" << escapeHtml(t.name) << "</text>";
  }
  double x = pad;
  for (const StatusStyle& st : styles) {
    s << "<rect x=\"" << x << "\" y=\"" << h + 8 << "\" width=\"14\" height=\"14\" fill=\""
      << st.colour << "\" fill-opacity=\"0.55\" stroke=\"#222\"/><text x=\"" << x + 20 << "\" y=\""
      << h + 19.5 << "\" font-size=\"12\">" << st.label << "</text>";
    x += 150;
  }
  s << "</svg>";
  if (drawn.size() < tiles.size()) {
    s << "<p class=\"note\">not on the map (no extent):";
    for (const TileRow& t : tiles)
      if (!(t.maxX > t.minX && t.maxY > t.minY))
        s << " " << escapeHtml(concat(t.name, " (", styleOf(t.status).label, ")"));
    s << "</p>";
  }
  return s.str();
}

fs::path writeBatchReport(const BatchReport& r) {
  std::ostringstream b;
  std::size_t counts[3] = {0, 0, 0};
  for (const TileRow& t : r.tiles)
    counts[t.status == "done" ? 0 : t.status == "skipped" ? 1 : 2] += 1;
  b << "<p>" << r.tiles.size() << " tiles: " << counts[0] << " ran, " << counts[1]
    << " skipped (up to date), " << counts[2] << " failed or not run; " << seconds(r.seconds)
    << " s. Output <code>" << escapeHtml(r.out.string()) << "</code>.</p>\n";
  b << "<h2 id=\"tiles\">Tile index</h2>\n"
    << tileIndexSvg(r.tiles) << "<p class=\"note\">each tile's core (" << escapeHtml(r.units)
    << "), north up</p>\n";
  b << "<table class=\"tiles\"><tr><th>tile</th><th>status</th><th>seconds</th><th>points</th>"
       "<th>report</th><th>error</th></tr>\n";
  for (const TileRow& t : r.tiles) {
    b << "<tr><td>" << escapeHtml(t.name) << "</td><td"
      << (t.status == "failed" ? " class=\"status-failed\"" : "") << ">"
      << escapeHtml(t.status == "skipped" ? "skipped (up to date)"
                    : t.status == "done"  ? "ran"
                                          : t.status)
      << "</td><td class=\"num\">" << seconds(t.seconds) << "</td><td class=\"num\">" << t.points
      << "</td><td>" << (t.report.empty() ? "" : link(t.report, r.out)) << "</td><td>"
      << escapeHtml(t.error) << "</td></tr>\n";
  }
  b << "</table>\n";
  b << "<h2 id=\"radar\">Radar mosaic</h2>\n" << radarSection(r.out / "mosaic", "mosaic/");
  b << "<h2 id=\"maps\">Mosaic maps</h2>\n<p>North up; transparent (checkered) cells have no "
       "value.</p>\n"
    << quicklookGallery(readQuicklookIndex(r.out / "mosaic"), "mosaic/");
  b << "<h2 id=\"scene\">Scene</h2>\n<pre>" << escapeHtml(r.scene.dump(2)) << "</pre>\n";
  b << "<h2 id=\"files\">Files</h2>\n<p><a href=\"batch.json\">batch.json</a> (the plan)"
    << (fs::exists(r.out / "summary.json") ? ", <a href=\"summary.json\">summary.json</a>" : "")
    << "; the mosaic:</p>\n"
    << fileTable(r.out / "mosaic", r.out);
  const fs::path path = r.out / "report.html";
  writeFileAtomic(path,
                  htmlPage("lisar batch: " + std::to_string(r.tiles.size()) + " tiles", b.str()));
  return path;
}

}  // namespace lisar::report
