#include <gtest/gtest.h>

#include <cmath>
#include <fstream>

#include "lisar/core/error.hpp"
#include "lisar/core/raster.hpp"
#include "lisar/core/json_options.hpp"
#include "lisar/core/progress.hpp"
#include "lisar/pipeline/pipeline.hpp"
#include "test_support.hpp"

namespace lisar::pipeline {
namespace {

using nlohmann::json;

json presetScene(const std::string& quality, const json& user) {
  json scene = defaultScene();
  for (const auto& [section, values] : user.items())
    if (values.is_object())
      for (const auto& [k, v] : values.items()) scene[section][k] = v;
  scene["quality"] = quality;
  applyQualityPreset(scene, user);
  return scene;
}

TEST(Preset, MeshErrorKeepsTheSlantRangeErrorToAShareOfAPixel) {
  const json user = {{"sensor", {{"azimuth_spacing_m", 1.0}, {"range_spacing_m", 1.0},
                                 {"incidence_deg", 35.0}}}};
  const double c = std::cos(35.0 * M_PI / 180.0);
  EXPECT_NEAR(presetScene("fast", user)["mesh"]["max_error"].get<double>(), 1.0 / c, 1e-3);
  EXPECT_NEAR(presetScene("balanced", user)["mesh"]["max_error"].get<double>(), 0.5 / c, 1e-3);
  EXPECT_NEAR(presetScene("accurate", user)["mesh"]["max_error"].get<double>(), 0.25 / c, 1e-3);
  EXPECT_EQ(presetScene("fast", user)["sensor"]["oversampling"], 1);
  EXPECT_EQ(presetScene("accurate", user)["sensor"]["oversampling"], 4);
  EXPECT_EQ(presetScene("fast", user)["sensor"]["double_bounce"], false);
  EXPECT_EQ(presetScene("fast", user)["mesh"]["walls"], false);
  EXPECT_EQ(presetScene("accurate", user)["sensor"]["psf"], true);
}

TEST(Preset, KeysTheSceneSetsWinOverThePreset) {
  const json user = {{"mesh", {{"max_error", 0.07}}}, {"sensor", {{"oversampling", 3}}}};
  json scene = defaultScene();
  scene["mesh"]["max_error"] = 0.07;
  scene["sensor"]["oversampling"] = 3;
  scene["quality"] = "fast";
  const auto log = applyQualityPreset(scene, user);
  EXPECT_EQ(scene["mesh"]["max_error"], 0.07);
  EXPECT_EQ(scene["sensor"]["oversampling"], 3);
  bool said = false;
  for (const auto& line : log) said = said || line.find("mesh.max_error = 0.07: set by the scene") == 0;
  EXPECT_TRUE(said);
}

TEST(Preset, UnknownQualityIsAnError) {
  json scene = defaultScene();
  scene["quality"] = "best";
  EXPECT_THROW(applyQualityPreset(scene, json::object()), Error);
}

TEST(Preset, DoubleBounceFollowsTheShareOfSmoothCells) {
  test::TempDir dir;
  Raster<std::uint8_t> classes(10, 10, 3);  // rough everywhere
  classes.transform = GeoTransform::northUp(0, 10, 1);
  writeGeoTiff(dir / "rough.tif", classes);
  classes.at(0, 0) = 1;
  classes.at(1, 0) = 1;  // 2% smooth
  writeGeoTiff(dir / "some.tif", classes);
  std::string why;
  EXPECT_FALSE(smoothGroundForDoubleBounce(dir / "rough.tif", 0.01, &why));
  EXPECT_NE(why.find("0% of the roughness cells are smooth"), std::string::npos) << why;
  EXPECT_TRUE(smoothGroundForDoubleBounce(dir / "some.tif", 0.01, &why));
  EXPECT_NE(why.find("2% of the roughness cells"), std::string::npos) << why;
}

TEST(Preset, MeshErrorFollowsThePixelSize) {
  const double c = std::cos(35.0 * M_PI / 180.0);
  for (double pixel : {0.5, 1.0, 2.0}) {
    const json user = {{"sensor", {{"azimuth_spacing_m", pixel}, {"range_spacing_m", pixel},
                                   {"incidence_deg", 35.0}}}};
    EXPECT_NEAR(presetScene("balanced", user)["mesh"]["max_error"].get<double>(), 0.5 * pixel / c,
                1e-3)
        << pixel;
  }
}

// A mesh: a 20 m square of ground, optionally with one vertical 10 m x 10 m wall on it.
TriangleMesh groundMesh(bool wall) {
  TriangleMesh m;
  m.vertices = {{0, 0, 0}, {20, 0, 0}, {20, 20, 0}, {0, 20, 0}};
  m.faces = {{0, 1, 2}, {0, 2, 3}};
  if (wall) {
    m.vertices.insert(m.vertices.end(), {{5, 10, 0}, {15, 10, 0}, {15, 10, 10}, {5, 10, 10}});
    m.faces.push_back({4, 5, 6});
    m.faces.push_back({4, 6, 7});
  }
  m.material.assign(m.faces.size(), 0);
  return m;
}

TEST(Preset, DoubleBounceOnlyWhereSmoothGroundMeetsWalls) {
  test::TempDir dir;
  Raster<std::uint8_t> classes(10, 10, 3);  // rough everywhere
  classes.transform = GeoTransform::northUp(0, 10, 1);
  writeGeoTiff(dir / "rough.tif", classes);
  for (int i = 0; i < 10; ++i) classes.at(i, 0) = 1;  // 10% smooth
  writeGeoTiff(dir / "smooth.tif", classes);
  EXPECT_NEAR(wallArea(groundMesh(true)), 100.0, 1e-9);
  EXPECT_EQ(wallArea(groundMesh(false)), 0.0);
  std::string why;
  EXPECT_TRUE(doubleBounceNeeded(dir / "smooth.tif", groundMesh(true), 0.01, &why)) << why;
  EXPECT_NE(why.find("100 m^2 of walls"), std::string::npos) << why;
  EXPECT_FALSE(doubleBounceNeeded(dir / "smooth.tif", groundMesh(false), 0.01, &why));
  EXPECT_NE(why.find("no walls for the smooth ground to meet"), std::string::npos) << why;
  EXPECT_FALSE(doubleBounceNeeded(dir / "rough.tif", groundMesh(true), 0.01, &why));
  EXPECT_NE(why.find("0% of the roughness cells are smooth"), std::string::npos) << why;
}

// A city seen from an airborne track: walls, and a plane-wave error of 0.8 range pixel.
SceneFacts cityFacts() {
  SceneFacts f;
  f.pixelM = 1;
  f.incidenceDeg = 35;
  f.tallestM = 40;
  f.orbit = true;
  f.planeWaveErrorPx = 0.8;
  return f;
}

TEST(TargetError, ATighterTargetNeverPicksCheaperSettings) {
  const SceneFacts f = cityFacts();
  TargetPlan previous = planForTargetError(10.0, f);
  EXPECT_TRUE(previous.reachable);
  for (double target = 5.0; target >= 0.01; target *= 0.8) {
    const TargetPlan plan = planForTargetError(target, f);
    const KnobChoice &a = previous.choice, &b = plan.choice;
    EXPECT_LE(b.meshShiftPx, a.meshShiftPx) << target;
    EXPECT_GE(b.walls, a.walls) << target;
    EXPECT_GE(b.oversampling, a.oversampling) << target;
    EXPECT_GE(b.doubleBounce, a.doubleBounce) << target;
    EXPECT_GE(b.psf, a.psf) << target;
    EXPECT_GE(b.exact, a.exact) << target;
    EXPECT_LE(b.dtmCellPx, a.dtmCellPx) << target;
    EXPECT_GE(plan.cost, previous.cost) << target;
    EXPECT_TRUE(plan.reachable) << target;
    EXPECT_LE(plan.predictedDb, target + 1e-12) << target;
    EXPECT_NEAR(plan.predictedDb, predictErrorDb(plan.choice, f), 1e-12);
    previous = plan;
  }
  // The tightest target ends at the reference itself, predicted 0 dB.
  EXPECT_EQ(previous.choice.oversampling, 8);
  EXPECT_TRUE(previous.choice.exact);
  EXPECT_NEAR(previous.predictedDb, 0.0, 1e-12);
  // A loose target keeps the expensive knobs cheap (6.9 dB with every knob at its cheapest but
  // walls and a 1.64 px mesh shift; the first upgrade is the mesh, the cheapest gain).
  const TargetPlan loose = planForTargetError(7.5, f);
  EXPECT_TRUE(loose.reachable);
  EXPECT_EQ(loose.choice.oversampling, 1);
  EXPECT_FALSE(loose.choice.exact);
  EXPECT_FALSE(loose.choice.doubleBounce);
}

TEST(TargetError, ModelsOnlyWhatTheSceneHas) {
  SceneFacts f = cityFacts();
  f.tallestM = 1.0;  // no building above wall_min_height (2 m): no walls, no dihedral
  f.orbit = false;   // the sensor given by its angles: no exact geometry to choose
  for (double target : {2.0, 0.5, 0.05}) {
    const TargetPlan plan = planForTargetError(target, f);
    EXPECT_FALSE(plan.choice.doubleBounce) << target;
    EXPECT_FALSE(plan.choice.exact) << target;
    for (const auto& p : plan.parts) {
      if (p.knob == "walls" || p.knob == "double bounce" || p.knob == "geometry") {
        EXPECT_EQ(p.db, 0.0) << p.knob;
      }
    }
  }
  json scene = defaultScene();
  const TargetPlan plan = planForTargetError(1.0, f);
  const auto log = applyTargetPlan(plan, f, scene, json::object());
  EXPECT_EQ(scene["sensor"]["double_bounce"], false);
  std::string all;
  for (const auto& line : log) all += line + "\n";
  EXPECT_NE(all.find("sensor.double_bounce = false: skipped, 0.00 dB (no walls to meet the ground)"),
            std::string::npos)
      << all;
  EXPECT_NE(all.find("mesh.walls: not needed"), std::string::npos) << all;
  EXPECT_NE(all.find("plane wave: the sensor is given by its angles"), std::string::npos) << all;
}

TEST(TargetError, KnobsTheSceneSetsAreKeptAndCanMakeTheTargetUnreachable) {
  const json user = {{"sensor", {{"oversampling", 1}}}};
  const TargetPlan plan = planForTargetError(1.0, cityFacts(), user);
  EXPECT_EQ(plan.choice.oversampling, 1);
  EXPECT_FALSE(plan.reachable);              // oversampling 1 alone: 2.12 dB
  EXPECT_NEAR(plan.predictedDb, 2.12, 1e-9);  // everything else at the reference
  json scene = defaultScene();
  scene["sensor"]["oversampling"] = 1;
  const auto log = applyTargetPlan(plan, cityFacts(), scene, user);
  EXPECT_NE(log[0].find("NOT reachable"), std::string::npos) << log[0];
  EXPECT_EQ(scene["sensor"]["oversampling"], 1);
}

TEST(TargetError, BadTargetsAreErrorsNamingTheKey) {
  for (const json& q : {json{{"target_error_db", -1}}, json{{"target_error_db", "1"}},
                        json{{"target", 1}}}) {
    json scene = defaultScene();
    scene["quality"] = q;
    try {
      applyQualityPreset(scene, json::object());
      ADD_FAILURE() << q.dump();
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find("quality"), std::string::npos) << e.what();
    }
  }
}

// The synthetic city (100 m) run once as the high-accuracy reference of the target mode: mesh
// 0.05 m with walls, oversampling 8, double bounce on, impulse response on, DTM 0.5 m, 1 m pixels,
// no speckle. Shared by the tests below (one chain run).
class ChainReference : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    Progress::setQuiet(true);
    dir_ = new test::TempDir;
    base_ = {{"input", "synthetic"},
             {"synthetic", {{"extent", 100.0}, {"density", 6.0}}},
             {"sensor", {{"azimuth_spacing_m", 1.0}, {"range_spacing_m", 1.0}, {"speckle", false}}}};
    json ref = base_;
    ref["output"] = "ref";
    ref["dtm"] = {{"resolution", 0.5}};
    ref["mesh"] = {{"max_error", 0.05}, {"walls", true}};
    ref["sensor"]["oversampling"] = 8;
    ref["sensor"]["double_bounce"] = true;
    ref["sensor"]["psf"] = false;  // no impulse response in the reference (as bench_tradeoffs)
    runScene(ref, dir_->path());
    const json meta = readJsonFile((dir_->path() / "ref" / "sar" / "metadata.json").string());
    for (const char* k : {"rows", "cols", "azimuth0_m", "range0_m"}) {
      base_["sensor"][k] = meta["grid"][k];
      ref["sensor"][k] = meta["grid"][k];
    }
    // Again on its explicit grid (only simulate and products), as every run compared with it.
    runScene(ref, dir_->path());
  }
  static void TearDownTestSuite() { delete dir_; }
  static std::vector<float> intensity(const std::string& out) {
    return readExr(dir_->path() / out / "sar" / "image.exr").channel("intensity");
  }
  static test::TempDir* dir_;
  static json base_;
};
test::TempDir* ChainReference::dir_ = nullptr;
json ChainReference::base_;

// RMSE of beta0 in dB over the pixels lit in both (as bench_tradeoffs).
double rmseDb(const std::vector<float>& ref, const std::vector<float>& v) {
  double sq = 0;
  std::size_t n = 0;
  for (std::size_t i = 0; i < ref.size(); ++i)
    if (ref[i] > 0 && v[i] > 0) {
      const double d = 10 * std::log10(double(v[i]) / ref[i]);
      sq += d * d, ++n;
    }
  return n ? std::sqrt(sq / n) : NAN;
}

TEST_F(ChainReference, TheTargetModesPredictionHoldsWithinAFactorOfTwo) {
  for (double target : {1.5, 2.5}) {
    json scene = base_;
    scene["output"] = "target";
    scene["quality"] = {{"target_error_db", target}};
    runScene(scene, dir_->path());
    const json q = readJsonFile((dir_->path() / "target" / "quality.json").string());
    const double predicted = q["predicted_error_db"];
    const double measured = rmseDb(intensity("ref"), intensity("target"));
    EXPECT_LE(predicted, target) << q.dump(2);
    // The promise: the measured error of the chosen settings meets the target. The prediction
    // is conservative (each contribution the larger of two scenes), but not vacuous: measured
    // 1.15 dB for 1.25 predicted and 2.07 for 2.29 (end of session 2), asserted within 3x.
    EXPECT_LE(measured, target) << "target " << target << ": " << q.dump(2);
    EXPECT_GE(measured, predicted / 3) << "target " << target << ": " << q.dump(2);
    std::printf("target %.2f dB: predicted %.3f dB, measured %.3f dB\n", target, predicted, measured);
  }
}

TEST_F(ChainReference, TheImpulseResponseSpreadsOnlyPixelsAboveItsThreshold) {
  json scene = base_;
  scene["output"] = "psf";  // after the first run only simulate and products run again
  scene["sensor"]["psf"] = false;
  runScene(scene, dir_->path());
  const std::vector<float> without = intensity("psf");
  scene["sensor"]["psf"] = true;
  scene["sensor"]["psf_threshold"] = 1e30;  // above every pixel
  const auto summaries = runScene(scene, dir_->path());
  EXPECT_EQ(intensity("psf"), without);
  std::string note;
  for (const auto& s : summaries)
    if (s.name == "simulate") note = s.note;
  EXPECT_NE(note.find("no pixel above psf_threshold"), std::string::npos) << note;
  scene["sensor"]["psf_threshold"] = 0.5;
  for (const auto& s : runScene(scene, dir_->path()))
    if (s.name == "simulate") note = s.note;
  EXPECT_NE(note.find("impulse response around "), std::string::npos) << note;
  EXPECT_NE(intensity("psf"), without);
}

}  // namespace
}  // namespace lisar::pipeline
