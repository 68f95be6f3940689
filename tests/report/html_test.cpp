// The report's building blocks: escaping, legends, class shares, scene sources, the tile map, and
// a whole run page checked as well-formed with every reference present.
#include "lisar/report/html.hpp"

#include <gtest/gtest.h>

#include <fstream>
#include <sstream>

#include "html_check.hpp"
#include "lisar/core/atomic_file.hpp"
#include "lisar/core/raster.hpp"
#include "lisar/report/report.hpp"
#include "test_support.hpp"

namespace lisar::report {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

TEST(Html, EscapesMarkupAndEncodesLinks) {
  EXPECT_EQ(escapeHtml("<a & 'b'>\""), "&lt;a &amp; &#39;b&#39;&gt;&quot;");
  EXPECT_EQ(hrefFor("my run/class_X#1.png"), "my%20run/class_X%231.png");
  EXPECT_EQ(test::referencedFiles("<a href=\"my%20run/x.tif\">x</a><img src=\"#i\"/>"),
            (std::vector<std::string>{"my run/x.tif"}));
}

TEST(Html, WellFormedCheckerCatchesWhatABrowserWouldForgive) {
  EXPECT_EQ(test::checkWellFormed("<!DOCTYPE html><p>a &amp; <br/>b</p>"), "");
  EXPECT_NE(test::checkWellFormed("<p>a & b</p>"), "");
  EXPECT_NE(test::checkWellFormed("<p><b>x</p></b>"), "");
  EXPECT_NE(test::checkWellFormed("<img src=x>"), "");
  EXPECT_NE(test::checkWellFormed("<div>"), "");
}

TEST(Legend, LogBarTicksSitAtTheirDecades) {
  const std::string svg = legendSvg(colourScale("sigma_h"), 0.01, 10);
  EXPECT_EQ(test::checkWellFormed(svg), "");
  for (const char* label : {">0.01<", ">0.1<", ">1<", ">10<", "sigma_h, RMS height (m)"})
    EXPECT_NE(svg.find(label), std::string::npos) << label;
  // The bar spans x = 10..310: 0.1 m is a third of the way along, 1 m two thirds.
  EXPECT_NE(svg.find("x1=\"110.0\""), std::string::npos) << svg;
  EXPECT_NE(svg.find("x1=\"210.0\""), std::string::npos) << svg;
  const std::string classes = legendSvg(colourScale("classes"), 0, 0);
  for (const char* label : {"smooth", "intermediate", "rough", "below_noise_floor"})
    EXPECT_NE(classes.find(label), std::string::npos) << label;
  const std::string db = legendSvg(colourScale("backscatter_db"), -25, 5);
  EXPECT_NE(db.find(">layover<"), std::string::npos);
  EXPECT_NE(db.find(">shadow<"), std::string::npos);
}

TEST(ClassShares, CountEveryCellOnceAndSumToOne) {
  test::TempDir dir;
  Raster<std::uint8_t> cls(5, 2);
  cls.transform = GeoTransform::northUp(0, 20, 10);
  cls.values = {1, 1, 1, 1, 2, 2, 2, 3, 3, 0};
  writeGeoTiff(dir / "class_X.tif", cls);
  const auto shares = classShares(dir / "class_X.tif");
  ASSERT_EQ(shares.size(), 5u);
  EXPECT_DOUBLE_EQ(shares[0], 0.1);
  EXPECT_DOUBLE_EQ(shares[1], 0.4);
  EXPECT_DOUBLE_EQ(shares[2], 0.3);
  EXPECT_DOUBLE_EQ(shares[3], 0.2);
  EXPECT_DOUBLE_EQ(shares[4], 0.0);
  writeFileAtomic(dir / "materials.json", json{{"incidence_deg", 35},
                                               {"noise_floor_m", 0.05},
                                               {"bands",
                                                {{{"band", "X"},
                                                  {"wavelength_m", 0.031},
                                                  {"smooth_below_m", 0.0012},
                                                  {"rough_above_m", 0.0047}}}}}
                                              .dump());
  const std::string table = classShareTable(dir.path());
  EXPECT_EQ(test::checkWellFormed(table), "");
  EXPECT_NE(table.find("<td class=\"num\">40.0</td><td class=\"num\">30.0</td><td "
                       "class=\"num\">20.0</td><td class=\"num\">0.0</td><td "
                       "class=\"num\">10.0</td>"),
            std::string::npos)
      << table;
}

TEST(SceneKeys, MarkDefaultsSceneValuesAndPresetChanges) {
  const json defaults = {{"a", 1}, {"b", {{"c", 5}, {"d", 4}, {"e", "x"}}}};
  const json user = {{"b", {{"c", 5}}}};
  const json scene = {{"a", 1}, {"b", {{"c", 5}, {"d", 3}, {"e", "x"}}}};
  const auto keys = sceneKeys(scene, user, defaults);
  ASSERT_EQ(keys.size(), 4u);
  EXPECT_EQ(keys[0].key, "a");
  EXPECT_EQ(keys[0].source, "default");
  EXPECT_EQ(keys[1].key, "b.c");
  EXPECT_EQ(keys[1].source, "scene");  // set by the user, even to the default value
  EXPECT_EQ(keys[2].key, "b.d");
  EXPECT_EQ(keys[2].source, "preset");
  EXPECT_EQ(keys[2].value, "3");
  EXPECT_EQ(keys[3].value, "\"x\"");
}

TEST(TileIndex, NorthIsUpAndEachStatusHasItsColour) {
  std::vector<TileRow> tiles(2);
  tiles[0] = {"south", "done", "", 1, 10, 0, 0, 100, 100, ""};
  tiles[1] = {"north", "failed", "bad <file>", 1, 10, 0, 100, 100, 200, ""};
  const std::string svg = tileIndexSvg(tiles);
  EXPECT_EQ(test::checkWellFormed(svg), "");
  // 560 px for 200 units: the northern tile's rectangle starts at the top (y = 10, the padding).
  EXPECT_NE(svg.find("<rect x=\"10\" y=\"10\" width=\"280\" height=\"280\" fill=\"#d7191c\""),
            std::string::npos)
      << svg;
  EXPECT_NE(svg.find("<rect x=\"10\" y=\"290\" width=\"280\" height=\"280\" fill=\"#1a9641\""),
            std::string::npos)
      << svg;
  EXPECT_NE(svg.find("bad &lt;file&gt;"), std::string::npos);
  for (const char* label : {">ran<", ">skipped (up to date)<", ">failed<"})
    EXPECT_NE(svg.find(label), std::string::npos) << label;
}

TEST(RunReport, PageIsWellFormedAndEveryReferenceExists) {
  test::TempDir dir;
  const fs::path out = dir / "run & co";  // a folder name that needs escaping and encoding
  fs::create_directories(out / "roughness");
  RasterF dtm(8, 6, 50.0f);
  dtm.transform = GeoTransform::northUp(500000, 5400060, 10);
  writeGeoTiff(out / "dtm.tif", dtm);
  writeQuicklooks(out);
  RunReport r;
  r.out = out;
  r.defaults = {{"input", "synthetic"}, {"output", "x"}, {"dtm", {{"resolution", 1.0}}}};
  r.userScene = {{"output", "x"}};
  r.scene = r.defaults;
  r.stages = {{"dtm", "ran", "8 x 6 cells <TIN>", 0.25, {(out / "dtm.tif").string()}}};
  const fs::path page = writeRunReport(r);
  const std::string html = test::readFile(page);
  EXPECT_EQ(test::checkWellFormed(html), "");
  const auto files = test::referencedFiles(html);
  EXPECT_FALSE(files.empty());
  for (const std::string& f : files) EXPECT_TRUE(fs::exists(out / f)) << f;
  EXPECT_NE(html.find("8 x 6 cells &lt;TIN&gt;"), std::string::npos);
  EXPECT_NE(html.find("src=\"dtm.png\""), std::string::npos);
  EXPECT_NE(html.find("No radar image."), std::string::npos);
  // Nothing from the network: the only URL is the SVG namespace.
  std::size_t urls = 0, svgNamespaces = 0;
  for (std::size_t p = html.find("http"); p != std::string::npos; p = html.find("http", p + 1))
    ++urls;
  for (std::size_t p = html.find("xmlns=\"http://www.w3.org/2000/svg\""); p != std::string::npos;
       p = html.find("xmlns=\"http://www.w3.org/2000/svg\"", p + 1))
    ++svgNamespaces;
  EXPECT_EQ(urls, svgNamespaces);
}

}  // namespace
}  // namespace lisar::report
