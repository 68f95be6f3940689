#include "lisar/report/html.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <sstream>

#include "lisar/core/error.hpp"
#include "lisar/core/json_options.hpp"
#include "lisar/core/raster.hpp"
#include "lisar/roughness/bands.hpp"

namespace lisar::report {

namespace fs = std::filesystem;

namespace {

std::string num(double v, int digits = 3) {
  char buf[48];
  std::snprintf(buf, sizeof buf, "%.*g", digits, v);
  return buf;
}
std::string px(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.1f", v);
  return buf;
}

// Nice ticks over [0, extent] for the radar axes (about five, 1-2-5 steps).
std::vector<double> axisTicks(double extent) {
  ColourScale linear;
  return linear.ticks(0, extent);
}

const char* kStyle = R"(
body{font-family:sans-serif;margin:1.5em auto;max-width:1200px;color:#222;background:#fff}
h1{font-size:1.6em}h2{font-size:1.25em;border-bottom:1px solid #ccc;margin-top:1.6em}
table{border-collapse:collapse;margin:0.5em 0}td,th{border:1px solid #ccc;padding:2px 6px;
vertical-align:top;font-size:0.9em}th{background:#f0f0f0;text-align:left}
td.num{text-align:right;font-variant-numeric:tabular-nums}
tr.default td{color:#888}span.tag{font-size:0.8em;border-radius:3px;padding:0 4px;color:#fff}
span.default{background:#999}span.scene{background:#2c7bb6}span.preset{background:#e08214}
.gallery{display:flex;flex-wrap:wrap;gap:16px}
figure{margin:0;border:1px solid #ddd;padding:8px;width:340px}
figure img.map{width:320px;height:auto;image-rendering:pixelated;background:
repeating-conic-gradient(#eee 0 25%,#fff 0 50%) 0 0/16px 16px}
figcaption{font-size:0.9em}p.note{font-size:0.8em;color:#555;margin:2px 0}
.radar{display:grid;gap:0;margin:0.5em 0}.radar img{display:block;image-rendering:pixelated}
code{font-size:0.9em}.status-failed{color:#b00}.files td{font-size:0.85em}
)";

}  // namespace

std::string escapeHtml(const std::string& text) {
  std::string out;
  out.reserve(text.size());
  for (char ch : text) {
    switch (ch) {
      case '&':
        out += "&amp;";
        break;
      case '<':
        out += "&lt;";
        break;
      case '>':
        out += "&gt;";
        break;
      case '"':
        out += "&quot;";
        break;
      case '\'':
        out += "&#39;";
        break;
      default:
        out += ch;
    }
  }
  return out;
}

std::string hrefFor(const std::string& relativePath) {
  static const char* digits = "0123456789ABCDEF";
  std::string out;
  for (unsigned char ch : relativePath) {
    if (std::isalnum(ch) || ch == '/' || ch == '.' || ch == '_' || ch == '~' || ch == '-') {
      out += char(ch);
    } else {
      out += '%';
      out += digits[ch >> 4];
      out += digits[ch & 15];
    }
  }
  return out;
}

std::string htmlPage(const std::string& title, const std::string& body) {
  return concat("<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\"/>\n",
                "<title>", escapeHtml(title), "</title>\n<style>", kStyle, "</style>\n</head>\n",
                "<body>\n<h1>", escapeHtml(title), "</h1>\n", body, "</body>\n</html>\n");
}

std::string legendSvg(const ColourScale& scale, double lo, double hi) {
  std::ostringstream s;
  const double width = 320, left = 10, bar = 300;
  if (scale.kind == ScaleKind::Categorical) {
    const double height = 22 + 18.0 * double(scale.categories.size());
    s << "<svg xmlns=\"http://www.w3.org/2000/svg\" class=\"legend\" width=\"" << width
      << "\" height=\"" << height << "\" role=\"img\"><text x=\"" << left
      << "\" y=\"13\" font-size=\"12\" font-weight=\"bold\">" << escapeHtml(scale.title)
      << "</text>";
    double y = 20;
    for (const Category& c : scale.categories) {
      s << "<rect x=\"" << left << "\" y=\"" << y << "\" width=\"14\" height=\"14\" fill=\""
        << hex(c.colour) << "\" stroke=\"#444\"/><text x=\"" << left + 20 << "\" y=\"" << y + 11.5
        << "\" font-size=\"12\">" << c.value << " " << escapeHtml(c.label) << "</text>";
      y += 18;
    }
    s << "</svg>";
    return s.str();
  }
  const bool overlays = scale.id == "backscatter_db";
  const double height = overlays ? 74 : 54;
  const std::string gradient = "g-" + scale.id;
  s << "<svg xmlns=\"http://www.w3.org/2000/svg\" class=\"legend\" width=\"" << width
    << "\" height=\"" << height << "\" role=\"img\"><defs><linearGradient id=\"" << gradient
    << "\">";
  for (std::size_t i = 0; i < scale.stops.size(); ++i)
    s << "<stop offset=\"" << num(double(i) / double(scale.stops.size() - 1), 4)
      << "\" stop-color=\"" << hex(scale.stops[i]) << "\"/>";
  s << "</linearGradient></defs><text x=\"" << left
    << "\" y=\"13\" font-size=\"12\" font-weight=\"bold\">" << escapeHtml(scale.title)
    << "</text><rect x=\"" << left << "\" y=\"18\" width=\"" << bar
    << "\" height=\"14\" fill=\"url(#" << gradient << ")\" stroke=\"#444\"/>";
  std::vector<double> ticks = scale.ticks(lo, hi);
  if (ticks.empty()) ticks = {lo};
  for (double t : ticks) {
    const double x = left + bar * scale.position(t, lo, hi);
    s << "<line x1=\"" << px(x) << "\" y1=\"32\" x2=\"" << px(x)
      << "\" y2=\"37\" stroke=\"#444\"/><text x=\"" << px(x)
      << "\" y=\"49\" font-size=\"11\" text-anchor=\"middle\">" << escapeHtml(tickLabel(t))
      << "</text>";
  }
  if (overlays) {
    double x = left;
    for (const Overlay* o : {&layoverOverlay(), &shadowOverlay()}) {
      s << "<rect x=\"" << x << "\" y=\"57\" width=\"14\" height=\"14\" fill=\"" << hex(o->colour)
        << "\" fill-opacity=\"" << o->alpha << "\" stroke=\"#444\"/><text x=\"" << x + 20
        << "\" y=\"68.5\" font-size=\"12\">" << escapeHtml(o->label) << "</text>";
      x += 110;
    }
  }
  s << "</svg>";
  return s.str();
}

std::string quicklookGallery(const std::vector<QuicklookEntry>& entries,
                             const std::string& prefix) {
  std::ostringstream s;
  s << "<div class=\"gallery\">\n";
  for (const QuicklookEntry& e : entries) {
    const ColourScale& scale = colourScale(e.scale);
    s << "<figure><img class=\"map\" src=\"" << hrefFor(prefix + e.png) << "\" alt=\""
      << escapeHtml(e.title) << "\" width=\"" << e.cols << "\" height=\"" << e.rows
      << "\"/><figcaption><b>" << escapeHtml(e.title) << "</b> &#8212; <a href=\""
      << hrefFor(prefix + e.raster) << "\">" << escapeHtml(e.raster) << "</a> (" << e.cols
      << " &#215; " << e.rows << ")<br/>" << legendSvg(scale, e.lo, e.hi) << "<p class=\"note\">"
      << escapeHtml(scale.note);
    if (scale.limitsFromData)
      s << escapeHtml(concat(": ", tickLabel(e.lo), " to ", tickLabel(e.hi)));
    s << "</p></figcaption></figure>\n";
  }
  s << "</div>\n";
  return s.str();
}

std::string radarFigure(const std::string& pngHref, const nlohmann::json& metadata) {
  if (!metadata.contains("grid")) return "";
  const nlohmann::json& g = metadata["grid"];
  const int rows = g.value("rows", 0), cols = g.value("cols", 0);
  const double da = g.value("azimuth_spacing_m", 1.0), dr = g.value("range_spacing_m", 1.0);
  if (rows <= 0 || cols <= 0) return "";
  const bool ground =
      metadata.contains("sensor") && metadata["sensor"].value("range", std::string()) == "ground";
  const std::string rangeName = ground ? "ground range" : "slant range";
  // Metric aspect: a metre of azimuth and a metre of range are the same length on the page.
  const double heightM = rows * da, widthM = cols * dr;
  const double scale = 640.0 / std::max(heightM, widthM);
  const double w = widthM * scale, h = heightM * scale, axisW = 70, axisH = 46;
  std::ostringstream s;
  s << "<div class=\"radar\" style=\"grid-template-columns:" << px(axisW) << "px " << px(w)
    << "px;grid-template-rows:" << px(h) << "px " << px(axisH) << "px\">";
  // Azimuth axis (rows, top to bottom), label rotated.
  s << "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"" << px(axisW) << "\" height=\"" << px(h)
    << "\"><text transform=\"translate(14," << px(h / 2)
    << ") rotate(-90)\" font-size=\"12\" text-anchor=\"middle\">azimuth (m)</text>";
  for (double t : axisTicks(heightM)) {
    const double y = t * scale;
    s << "<line x1=\"" << axisW - 6 << "\" y1=\"" << px(y) << "\" x2=\"" << axisW << "\" y2=\""
      << px(y) << "\" stroke=\"#444\"/><text x=\"" << axisW - 8 << "\" y=\"" << px(y + 4)
      << "\" font-size=\"11\" text-anchor=\"end\">" << tickLabel(t) << "</text>";
  }
  s << "</svg><img src=\"" << pngHref << "\" alt=\"radar image\" width=\"" << px(w)
    << "\" height=\"" << px(h) << "\" style=\"width:" << px(w) << "px;height:" << px(h)
    << "px\"/><div></div>";
  s << "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"" << px(w) << "\" height=\"" << axisH
    << "\">";
  for (double t : axisTicks(widthM)) {
    const double x = std::clamp(t * scale, 0.5, w - 0.5);
    s << "<line x1=\"" << px(x) << "\" y1=\"0\" x2=\"" << px(x)
      << "\" y2=\"6\" stroke=\"#444\"/><text x=\"" << px(x)
      << "\" y=\"18\" font-size=\"11\" text-anchor=\"middle\">" << tickLabel(t) << "</text>";
  }
  s << "<text x=\"" << px(w / 2) << "\" y=\"38\" font-size=\"12\" text-anchor=\"middle\">"
    << rangeName << " (m), near range left</text></svg></div>\n";
  s << "<p class=\"note\">" << rows << " azimuth lines &#215; " << cols << " range columns, "
    << num(da) << " m &#215; " << num(dr) << " m pixels; offsets from the first line (azimuth "
    << num(g.value("azimuth0_m", 0.0), 10) << " m) and the near edge (range "
    << num(g.value("range0_m", 0.0), 10) << " m)</p>\n";
  if (metadata.contains("quicklook")) {
    const nlohmann::json& q = metadata["quicklook"];
    ColourScale grey = colourScale("backscatter_db");
    grey.id = "radar_db";  // its own gradient id; the stretch of this image, not the fixed one
    grey.title = "intensity (dB), this image's stretch";
    s << legendSvg(grey, q.value("min_db", 0.0), q.value("max_db", 1.0)) << "<p class=\"note\">"
      << escapeHtml(q.value("stretch", std::string())) << "</p>\n";
  }
  return s.str();
}

std::vector<double> classShares(const fs::path& classRaster) {
  const RasterF classes = readRasterF(classRaster, 1, false);
  std::vector<double> shares(5, 0.0);
  for (float v : classes.values) {
    const int k = classes.isNodata(v) ? 0 : int(v);
    shares[std::size_t(k >= 0 && k <= 4 ? k : 0)] += 1;
  }
  for (double& s : shares) s /= std::max<std::size_t>(1, classes.values.size());
  return shares;
}

std::string classShareTable(const fs::path& dir) {
  const fs::path materialsFile = dir / "materials.json";
  if (!fs::exists(materialsFile)) return "";
  const nlohmann::json doc = readJsonFile(materialsFile.string());
  if (!doc.contains("bands")) return "";
  using roughness::SurfaceClass;
  const SurfaceClass order[] = {SurfaceClass::Smooth, SurfaceClass::Intermediate,
                                SurfaceClass::Rough, SurfaceClass::BelowNoiseFloor,
                                SurfaceClass::None};
  const ColourScale& classes = colourScale("classes");
  std::ostringstream s;
  s << "<table class=\"classes\"><tr><th>band</th><th>wavelength (m)</th><th>smooth below "
       "(m)</th><th>rough above (m)</th>";
  for (SurfaceClass c : order) {
    const auto colour = classes.colourOf(double(c), 0, 0);
    s << "<th>";
    if (colour)
      s << "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"12\" height=\"12\"><rect "
           "width=\"12\" "
           "height=\"12\" fill=\""
        << hex(*colour) << "\"/></svg> ";
    s << escapeHtml(c == SurfaceClass::None ? "no estimate" : roughness::surfaceClassName(c))
      << " (%)</th>";
  }
  s << "</tr>\n";
  for (const nlohmann::json& band : doc["bands"]) {
    const std::string name = band.value("band", std::string());
    const fs::path raster = dir / ("class_" + name + ".tif");
    if (!fs::exists(raster)) continue;
    const std::vector<double> shares = classShares(raster);
    s << "<tr><td>" << escapeHtml(name) << "</td><td class=\"num\">"
      << num(band.value("wavelength_m", 0.0)) << "</td><td class=\"num\">"
      << num(band.value("smooth_below_m", 0.0)) << "</td><td class=\"num\">"
      << num(band.value("rough_above_m", 0.0)) << "</td>";
    for (SurfaceClass c : order) {
      char buf[16];
      std::snprintf(buf, sizeof buf, "%.1f", 100 * shares[std::size_t(c)]);
      s << "<td class=\"num\">" << buf << "</td>";
    }
    s << "</tr>\n";
  }
  s << "</table>\n<p class=\"note\">share of the map's cells (10 m regions by default); the "
       "thresholds at incidence "
    << num(doc.value("incidence_deg", 0.0)) << " deg; below noise floor: sigma_h at or under "
    << num(doc.value("noise_floor_m", 0.0)) << " m</p>\n";
  return s.str();
}

std::string fileTable(const fs::path& dir, const fs::path& pageDir) {
  std::vector<std::pair<std::string, std::uintmax_t>> files;
  std::error_code ec;
  for (auto it = fs::recursive_directory_iterator(dir, ec); !ec && it != fs::end(it);
       it.increment(ec)) {
    const std::string name = it->path().filename().string();
    if (!name.empty() && name[0] == '.') {
      if (it->is_directory()) it.disable_recursion_pending();
      continue;
    }
    if (!it->is_regular_file() || name.find(".tmp") != std::string::npos) continue;
    files.emplace_back(it->path().lexically_relative(pageDir).generic_string(), it->file_size(ec));
  }
  std::sort(files.begin(), files.end());
  std::ostringstream s;
  s << "<table class=\"files\"><tr><th>file</th><th>size</th></tr>\n";
  for (const auto& [path, size] : files) {
    const double kib = double(size) / 1024.0;
    s << "<tr><td><a href=\"" << hrefFor(path) << "\">" << escapeHtml(path)
      << "</a></td><td class=\"num\">"
      << (kib < 1024 ? concat(num(kib, 3), " KiB") : concat(num(kib / 1024, 3), " MiB"))
      << "</td></tr>\n";
  }
  s << "</table>\n";
  return s.str();
}

}  // namespace lisar::report
