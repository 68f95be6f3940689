// End-to-end tests of the report: the demo's scene (scripts/demo.sh) and the real-data run write
// report.html and a quicklook beside every map; the page is well-formed, references only files
// that exist, and renders in headless Chromium with every image loaded, its legends' text and a
// picture that is not blank. The browser part skips with a message without `chromium`.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "html_check.hpp"
#include "lisar/core/error.hpp"
#include "lisar/core/raster.hpp"
#include "test_support.hpp"

namespace lisar {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

// The scene of the main job, read from scripts/demo.sh (its here-document), so the test runs
// exactly what a new user runs.
json demoScene() {
  const std::string script = test::readFile(fs::path(LISAR_SOURCE_DIR) / "scripts" / "demo.sh");
  const auto start = script.find("<<'JSON'\n");
  const auto end = script.find("\nJSON\n", start);
  if (start == std::string::npos || end == std::string::npos) return json();
  return json::parse(script.substr(start + 9, end - start - 9));
}

// Structure shared by every run folder: the report, a PNG beside every GeoTIFF, every reference
// present, no network.
void expectCompleteReport(const fs::path& out) {
  ASSERT_TRUE(fs::exists(out / "report.html"));
  const std::string html = test::readFile(out / "report.html");
  EXPECT_EQ(test::checkWellFormed(html), "");
  for (const std::string& f : test::referencedFiles(html))
    EXPECT_TRUE(fs::exists(out / f)) << "report.html references a missing file: " << f;
  std::size_t rasters = 0;
  for (auto it = fs::recursive_directory_iterator(out); it != fs::end(it); ++it) {
    if (it->path().filename() == ".lisar") it.disable_recursion_pending();
    if (it->path().extension() != ".tif") continue;
    ++rasters;
    const fs::path png = fs::path(it->path()).replace_extension(".png");
    EXPECT_TRUE(fs::exists(png)) << "no quicklook beside " << it->path();
    const std::string rel = png.lexically_relative(out).generic_string();
    EXPECT_NE(html.find("src=\"" + rel + "\""), std::string::npos) << rel << " not in the report";
  }
  EXPECT_GE(rasters, 20u);  // dtm, dsm, geocoded and the roughness maps at least
  for (const char* text : {"RMS height sigma_h", "smooth", "intermediate", "rough", "layover",
                           "shadow", "azimuth (m)", "slant range (m)", "Roughness classes per band",
                           "sar/quicklook.png", "products/geocoded.tif", "default"})
    EXPECT_NE(html.find(text), std::string::npos) << text;
  for (const char* band : {"X", "C", "S", "L", "P"})
    EXPECT_NE(html.find(concat("<tr><td>", band, "</td>")), std::string::npos) << band;
  EXPECT_EQ(html.find("<script"), std::string::npos);  // nothing to run, nothing to fetch
  EXPECT_EQ(html.find("@import"), std::string::npos);
  EXPECT_EQ(html.find("@font-face"), std::string::npos);
}

std::string chromium() {
  for (const char* name : {"chromium", "chromium-browser"}) {
    const std::string probe = concat("command -v ", name, " >/dev/null 2>&1");
    if (std::system(probe.c_str()) == 0) return name;
  }
  return "";
}

int runShell(const std::string& command) {
  const int status = std::system(command.c_str());
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

std::string browserFlags(const fs::path& profile) {
  // No sandbox (CI runs as root), no GPU, a throw-away profile, no network or first-run pages.
  return concat("--headless --no-sandbox --disable-gpu --disable-dev-shm-usage --no-first-run ",
                "--hide-scrollbars --user-data-dir=", profile.string(), " ");
}

TEST(Report, DemoSceneRendersInHeadlessChromium) {
  const json scene = demoScene();
  ASSERT_TRUE(scene.is_object()) << "scripts/demo.sh: no scene here-document found";
  test::TempDir dir;
  std::ofstream(dir / "scene.json") << scene.dump(2);
  const auto result = test::runLisar("run " + (dir / "scene.json").string());
  ASSERT_EQ(result.exitCode, 0) << result.err;
  EXPECT_NE(result.out.find("quicklooks"), std::string::npos) << result.out;
  EXPECT_NE(result.err.find("report -> " + (dir / "report.html").string()), std::string::npos)
      << result.err;
  const fs::path out = dir.path();  // the demo writes into the scene's folder
  expectCompleteReport(out);

  const std::string browser = chromium();
  if (browser.empty()) GTEST_SKIP() << "chromium is not installed: skipping the browser check";
  // 1. Every image decoded: a copy of the page (same folder, so relative paths hold) with a
  // script that records each <img>'s state into the DOM, read back with --dump-dom.
  std::string html = test::readFile(out / "report.html");
  std::size_t images = 0;
  for (std::size_t p = html.find("<img "); p != std::string::npos; p = html.find("<img ", p + 1))
    ++images;
  ASSERT_GT(images, 20u);
  const std::string check =
      "<script>window.addEventListener('load',function(){var im=document.images,ok=0,bad=[];"
      "for(var i=0;i<im.length;i++){if(im[i].complete&&im[i].naturalWidth>0)ok++;else "
      "bad.push(im[i].getAttribute('src'));}var p=document.createElement('pre');p.id='check';"
      "p.textContent='images='+im.length+' loaded='+ok+' broken='+bad.join(',')+';';"
      "document.body.appendChild(p);});</script>";
  html.insert(html.rfind("</body>"), check);
  std::ofstream(out / "report_check.html") << html;
  const fs::path profile = dir / "chromium-profile";
  const int dom = runShell(concat(
      "timeout 180 ", browser, " ", browserFlags(profile),
      "--virtual-time-budget=10000 --dump-dom 'file://", (out / "report_check.html").string(),
      "' >", (dir / "dom.html").string(), " 2>", (dir / "chromium.log").string()));
  ASSERT_EQ(dom, 0) << test::readFile(dir / "chromium.log");
  const std::string dumped = test::readFile(dir / "dom.html");
  const std::string expected = concat("images=", images, " loaded=", images, " broken=;");
  EXPECT_NE(dumped.find(expected), std::string::npos)
      << "expected " << expected << "; "
      << dumped.substr(std::min(dumped.size(), dumped.find("images=")), 400);
  // The legends are real text in the rendered document.
  for (const char* text :
       {"sigma_h, RMS height (m)", "intermediate", "backscatter beta0 (dB)", "azimuth (m)", "0.01"})
    EXPECT_NE(dumped.find(text), std::string::npos) << text;

  // 2. The page as a picture: a screenshot that is mostly not background and has contrast.
  const fs::path shot = dir / "report.png";
  const int screenshot = runShell(
      concat("timeout 180 ", browser, " ", browserFlags(profile),
             "--window-size=1280,2400 --virtual-time-budget=10000 --screenshot=", shot.string(),
             " 'file://", (out / "report.html").string(), "' >>", (dir / "chromium.log").string(),
             " 2>&1"));
  ASSERT_EQ(screenshot, 0) << test::readFile(dir / "chromium.log");
  ASSERT_TRUE(fs::exists(shot)) << test::readFile(dir / "chromium.log");
  const RasterF r = readRasterF(shot, 1), g = readRasterF(shot, 2), b = readRasterF(shot, 3);
  ASSERT_EQ(r.cols, 1280);
  std::size_t inked = 0, coloured = 0;
  double sum = 0, sumSq = 0;
  for (std::size_t i = 0; i < r.values.size(); ++i) {
    const double y = 0.299 * r.values[i] + 0.587 * g.values[i] + 0.114 * b.values[i];
    sum += y, sumSq += y * y;
    inked += y < 240;
    const double spread = std::max({r.values[i], g.values[i], b.values[i]}) -
                          std::min({r.values[i], g.values[i], b.values[i]});
    coloured += spread > 40;  // the maps' colours, not the text's grey
  }
  const double n = double(r.values.size());
  const double sd = std::sqrt(std::max(0.0, sumSq / n - (sum / n) * (sum / n)));
  EXPECT_GT(inked / n, 0.05) << "the page is almost blank";
  EXPECT_GT(coloured / n, 0.02) << "no coloured maps on the page";
  EXPECT_GT(sd, 20.0) << "no contrast";
}

TEST(Report, AutzenRunWritesTheReportAndEveryQuicklook) {
  LISAR_REQUIRE_DATA(data);
  test::TempDir dir;
  const json scene = {{"input", (data / "las" / "autzen_trim.las").string()},
                      {"output", "out"},
                      {"sensor", {{"azimuth_spacing_m", 2.0}, {"range_spacing_m", 2.0}}}};
  std::ofstream(dir / "scene.json") << scene.dump(2);
  const auto result = test::runLisar("run " + (dir / "scene.json").string());
  ASSERT_EQ(result.exitCode, 0) << result.err;
  expectCompleteReport(dir / "out");
  // The geocoded product is in feet (the cloud's CRS): its quicklook is still north up and
  // has one pixel per cell.
  const RasterF geocoded = readRasterF(dir / "out" / "products" / "geocoded.tif");
  const RasterF png = readRasterF(dir / "out" / "products" / "geocoded.png", 4);
  EXPECT_EQ(png.cols, geocoded.cols);
  EXPECT_EQ(png.rows, geocoded.rows);
  // A rerun redoes nothing, quicklooks included, and writes the report again.
  const auto again = test::runLisar("run " + (dir / "scene.json").string());
  ASSERT_EQ(again.exitCode, 0) << again.err;
  EXPECT_NE(again.out.find("quicklooks up to date"), std::string::npos) << again.out;
  EXPECT_NE(test::readFile(dir / "out" / "report.html").find("up to date"), std::string::npos);
}

std::size_t countOf(const std::string& text, const std::string& what) {
  std::size_t n = 0;
  for (std::size_t p = text.find(what); p != std::string::npos; p = text.find(what, p + 1)) ++n;
  return n;
}

TEST(Report, BatchReportMapsEveryTileByStatusAndShowsTheMosaic) {
  test::TempDir dir;
  const fs::path d = dir.path();
  auto r = test::runLisar("synth -o " + (d / "city").string() + " --extent 100 --density 3");
  ASSERT_EQ(r.exitCode, 0) << r.err;
  r = test::runLisar("batch --split-input " + (d / "city" / "cloud.las").string() +
                     " --split 2 --split-align 10 -o " + (d / "tiles").string());
  ASSERT_EQ(r.exitCode, 0) << r.err;
  std::string tiles;
  std::istringstream lines(r.out);
  for (std::string line; std::getline(lines, line);) tiles += " " + line;
  // A fifth tile that cannot be read: its header promises more points than the file holds.
  const std::string good = test::readFile(d / "tiles" / "cloud_0_0.las");
  std::ofstream(d / "corrupt.las", std::ios::binary) << good.substr(0, good.size() / 2);
  tiles += " " + (d / "corrupt.las").string();
  std::ofstream(d / "scene.json") << json{{"sensor", {{"speckle", false}}}}.dump();
  const std::string batch =
      "batch " + (d / "scene.json").string() + tiles + " -o " + (d / "b").string() + " --jobs 2";
  r = test::runLisar(batch);
  EXPECT_EQ(r.exitCode, 1) << r.out << r.err;  // the corrupt tile fails, the others finish
  EXPECT_NE(r.out.find("report -> " + (d / "b" / "report.html").string()), std::string::npos)
      << r.out;
  std::string html = test::readFile(d / "b" / "report.html");
  EXPECT_EQ(test::checkWellFormed(html), "");
  for (const std::string& f : test::referencedFiles(html))
    EXPECT_TRUE(fs::exists(d / "b" / f)) << "missing " << f;
  // The index map: the four cores green (ran); the corrupt tile has no core (empty extent) but
  // is red in the table and the legend.
  EXPECT_EQ(countOf(html, "fill=\"#1a9641\" fill-opacity=\"0.55\" stroke=\"#222\"><title>"), 4u);
  EXPECT_NE(html.find("<td class=\"status-failed\">failed</td>"), std::string::npos);
  for (const char* png :
       {"mosaic/dtm.png", "mosaic/dsm.png", "mosaic/sigma_h.png", "mosaic/geocoded.png"}) {
    EXPECT_TRUE(fs::exists(d / "b" / png)) << png;
    EXPECT_NE(html.find(concat("src=\"", png, "\"")), std::string::npos) << png;
  }
  EXPECT_NE(html.find("src=\"mosaic/sar/quicklook.png\""), std::string::npos);
  EXPECT_EQ(countOf(html, "/run/report.html\">"), 4u);  // each finished tile's own report
  // Again: the four are skipped as up to date.
  r = test::runLisar(batch);
  html = test::readFile(d / "b" / "report.html");
  EXPECT_EQ(countOf(html, "fill=\"#2c7bb6\" fill-opacity=\"0.55\" stroke=\"#222\"><title>"), 4u);
  EXPECT_EQ(countOf(html, "<td>skipped (up to date)</td>"), 4u);
}

}  // namespace
}  // namespace lisar
