#include "lisar/pipeline/pipeline.hpp"

#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <limits>
#include <memory>

#include "lisar/core/atomic_file.hpp"
#include "lisar/core/crs.hpp"
#include "lisar/core/error.hpp"
#include "lisar/core/json_options.hpp"
#include "lisar/core/memory.hpp"
#include "lisar/core/output_lock.hpp"
#include "lisar/core/progress.hpp"
#include "lisar/core/raster.hpp"
#include "lisar/lidar/dsm.hpp"
#include "lisar/lidar/dtm.hpp"
#include "lisar/lidar/ground.hpp"
#include "lisar/lidar/io.hpp"
#include "lisar/lidar/normalize.hpp"
#include "lisar/lidar/synth.hpp"
#include "lisar/mesh/face_attributes.hpp"
#include "lisar/mesh/ply_io.hpp"
#include "lisar/mesh/raster_mesh.hpp"
#include "lisar/pipeline/acquisition.hpp"
#include "lisar/pipeline/report_step.hpp"
#include "lisar/pipeline/scene_check.hpp"
#include "lisar/roughness/bands.hpp"
#include "lisar/roughness/estimate.hpp"
#include "lisar/roughness/outputs.hpp"
#include "lisar/simulate/geocode.hpp"
#include "lisar/simulate/outputs.hpp"
#include "lisar/simulate/renderer.hpp"
#include "lisar/simulate/sensor.hpp"

namespace lisar::pipeline {

namespace fs = std::filesystem;
using nlohmann::json;

json defaultScene() {
  // Each value is the default; the comments in docs/PIPELINE.md say what each key means.
  return json{
      {"input", "synthetic"},  // a LAS/PCD/PLY file, or "synthetic" for the built-in city
      {"output", "lisar_out"},
      {"crs", ""},  // "EPSG:n" for a cloud without a CRS (the file's CRS wins otherwise)
      {"compress", false},  // true: ground, normalized and the synthetic cloud as .laz
      {"synthetic", {{"seed", 1}, {"extent", 200.0}, {"density", 6.0}}},
      {"ground",
       {{"method", "auto"},
        {"all_returns", false},
        // The lidar module's measured SMRF defaults (`lisar ground` uses the same ones).
        {"smrf",
         {{"cell", SmrfOptions{}.cell},
          {"slope", SmrfOptions{}.slope},
          {"max_window", SmrfOptions{}.maxWindow},
          {"threshold", SmrfOptions{}.threshold},
          {"scalar", SmrfOptions{}.scalar},
          {"low_outlier_depth", SmrfOptions{}.lowOutlierDepth},
          {"grow_step", SmrfOptions{}.growStep}}}}},
      {"dtm", {{"resolution", 1.0}}},
      {"roughness",
       {{"regions", "grid:10"},
        {"min_points", 10},
        {"surface", "first"},
        {"range_noise_m", 0.0},
        {"noise_floor_m", 0.05}}},
      {"mesh",
       {{"resolution", 1.0},
        {"max_error", 0.5},
        {"max_triangles", 0},
        {"walls", true},
        {"wall_min_height", 2.0},
        {"wall_min_slope_deg", 60.0}}},
      {"sensor",
       {{"incidence_deg", 35.0},
        {"heading_deg", 0.0},
        {"look", "right"},
        {"band", "X"},
        {"azimuth_spacing_m", 0.5},
        {"range_spacing_m", 0.5},
        {"range", "slant"},
        {"looks", 1},
        {"seed", 0},
        {"oversampling", 2},
        {"double_bounce", true},
        {"speckle", true},
        {"psf", false}}},
      {"acquisition", defaultAcquisition()},
      {"products", {{"geocode_resolution_m", 0.0}}},  // 0: the DTM's resolution
      {"quality", ""},  // "", fast, balanced, accurate: presets (applyQualityPreset)
  };
}

namespace {
bool userSet(const json& user, const std::string& section, const std::string& key) {
  return user.contains(section) && user[section].is_object() && user[section].contains(key);
}
}  // namespace

std::vector<std::string> applyQualityPreset(json& scene, const json& user) {
  std::vector<std::string> log;
  if (scene["quality"].is_object()) {
    const json& q = scene["quality"];
    rejectUnknownKeys(q, {"target_error_db"}, "quality");
    if (!q.contains("target_error_db") || !q["target_error_db"].is_number() ||
        !(q["target_error_db"].get<double>() > 0))
      throw Error("quality.target_error_db: a positive number of dB is needed");
    log.push_back(concat("target_error_db ", q["target_error_db"].get<double>(),
                         ": knobs chosen once the cloud is read (see quality.json)"));
    return log;
  }
  if (!scene["quality"].is_string()) throw Error("quality: expected a preset name or an object");
  const std::string quality = scene["quality"];
  if (quality.empty()) return log;
  int level;
  if (quality == "fast") level = 0;
  else if (quality == "balanced") level = 1;
  else if (quality == "accurate") level = 2;
  else throw Error(concat("quality: '", quality, "' (expected fast, balanced or accurate)"));
  json& sensor = scene["sensor"];
  const double spacing = std::min(sensor.value("azimuth_spacing_m", 1.0), sensor.value("range_spacing_m", 1.0));
  const double theta = sensor.value("incidence_deg", 35.0) * M_PI / 180.0;
  auto set = [&](const std::string& section, const std::string& key, const json& value,
                 const std::string& why) {
    if (userSet(user, section, key)) {
      log.push_back(concat(section, ".", key, " = ", scene[section][key].dump(), ": set by the scene"));
      return;
    }
    scene[section][key] = value;
    log.push_back(concat(section, ".", key, " = ", value.dump(), ": ", why));
  };
  // A height error dz moves a scatterer dz cos(theta) in slant range: keep it to a share of a pixel.
  const double share[] = {1.0, 0.5, 0.25};
  const double maxError = std::clamp(share[level] * spacing / std::cos(theta), 0.05, 2.0);
  set("mesh", "max_error", std::round(maxError * 1000) / 1000,
      concat("slant-range error at most ", share[level], " pixel at ", theta * 180 / M_PI, " deg"));
  const double cellFactor[] = {2.0, 1.0, 0.5};
  const double cell = std::clamp(cellFactor[level] * spacing, 0.5, 4.0);
  set("mesh", "resolution", cell, concat(cellFactor[level], " x the pixel size, at least 0.5 m"));
  set("dtm", "resolution", cell, "as the DSM");
  const int oversampling[] = {1, 2, 4};
  set("sensor", "oversampling", oversampling[level], "sensor-view samples per pixel and axis");
  set("mesh", "walls", level > 0,
      level > 0 ? "vertical walls place layover and double bounce" : "skipped for speed");
  set("sensor", "psf", level == 2,
      level == 2 ? "impulse response around strong scatterers (above psf_threshold only)"
                 : "no impulse response");
  const double planeWavePx[] = {0.5, 0.1, 0.05};
  set("acquisition", "max_plane_wave_error_px", planeWavePx[level],
      "plane wave where its error stays below this share of a range pixel, exact elsewhere");
  if (level == 0) set("sensor", "double_bounce", false, "skipped for speed");
  if (level == 2) set("sensor", "double_bounce", true, "always modelled");
  // Multi-bounce (issue 15; bench_render --bounces, 550k city against its 5-bounce traced
  // render: the mirror 1.38 dB RMSE / 13 % of the energy missing, traced to 2 bounces 0.23 dB,
  // to 4 bounces 0.01 dB, at about 3x the mirror's render time).
  if (level == 2 && scene["sensor"].value("double_bounce", true)) {
    set("sensor", "bounce_method", "traced", "specular paths traced (the mirror: 1.38 dB)");
    set("sensor", "max_bounces", 4, "bounce levels up to 4 (2: 0.23 dB, 4: 0.01 dB)");
  }
  return log;
}

// ---------------------------------------------------------------------------------------------
// Target-error mode. Measured contributions to the RMSE of beta0 (dB) against the high-accuracy
// reference (mesh error 0.05 m with walls, oversampling 8, double bounce on, DTM 0.5 m, 1 m
// pixels, X band, 35 deg), one knob changed at a time: bench_tradeoffs --extent 150 (synthetic
// city, 2026-12-12 12:24 run) and bench_tradeoffs --las autzen_trim.las (previous session),
// docs/TRADEOFFS.md; each entry is the larger of the two scenes. The plane-wave row comes from the same bench's geometry curve (exact against
// plane wave, airborne tracks, synthetic city 100 and 200 m). Contributions combine as a root sum
// square (independent errors).
namespace {
struct Point {
  double x, db;
};
// Mesh error as the slant-range shift of a height error, max_error * cos(theta) / pixel
// (0.05 / 0.1 / 0.25 / 0.5 / 1 / 2 m at 35 deg, 1 m pixels), walls on.
// Remeasured once the local mirror plane gave the synthetic city its dihedral lines (before, its
// double-bounce layer was empty): the chain reference of tests/pipeline/preset_test.cpp
// (synthetic 100 m, 1 m pixels, no impulse response in the reference, as in bench_tradeoffs),
// 2026-12-12 13:10 run; each entry the larger of that and autzen (previous renderer).
constexpr Point kMeshShift[] = {{0.041, 0.0}, {0.082, 0.84}, {0.205, 2.09},
                                {0.41, 3.64}, {0.82, 4.11},  {1.64, 6.19}};
constexpr double kNoWallsDb = 3.95;  // without vertical walls, even at 0.05 m
constexpr Point kOversampling[] = {{1, 2.12}, {2, 0.72}, {4, 0.58}, {8, 0.0}};
// Double bounce off: 1.97 dB (autzen: 0.38). The impulse response is not an accuracy knob: the
// reference has none (as the issue's), and turning it on changes the same scene's image by
// 4.0 dB RMSE (sinc sidelobes of the dihedrals); it stays as the user sets it (default off).
constexpr double kNoDoubleBounceDb = 1.97;
// The DTM also sets the mirror heights (ground_z): 1 px 0.31 dB, 2 px 0.59 dB.
constexpr Point kDtmCellPx[] = {{0.5, 0.0}, {1, 0.31}, {2, 0.59}, {4, 0.59}};
// Plane wave against exact, by the predicted wavefront error d^2/2R in range pixels
// (bench_tradeoffs geometry curve, 100 and 200 m, 1-10 km tracks at 30-60 deg: the upper envelope
// of the measured points; 0 dB at 0.01 px is an assumed anchor, below every measured point).
constexpr Point kPlaneWavePx[] = {{0.01, 0.0},  {0.177, 0.44}, {0.417, 0.64}, {0.707, 0.84},
                                  {1.768, 1.34}, {2.357, 1.50}, {2.887, 1.98}, {7.071, 3.01}};

// Piecewise linear in log(x); flat beyond both ends.
template <std::size_t N>
double interpolate(const Point (&table)[N], double x) {
  if (x <= table[0].x) return table[0].db;
  for (std::size_t i = 1; i < N; ++i)
    if (x <= table[i].x) {
      const double t = std::log(x / table[i - 1].x) / std::log(table[i].x / table[i - 1].x);
      return table[i - 1].db + t * (table[i].db - table[i - 1].db);
    }
  return table[N - 1].db;
}

bool hasWalls(const SceneFacts& f) { return f.tallestM >= f.wallMinHeightM; }

std::string fixed(double v, int digits = 2) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.*f", digits, v);
  return buf;
}
}  // namespace

double predictErrorDb(const KnobChoice& k, const SceneFacts& f,
                      std::vector<ErrorContribution>* parts) {
  std::vector<ErrorContribution> p;
  p.push_back({"mesh error", interpolate(kMeshShift, k.meshShiftPx),
               concat("slant shift ", fixed(k.meshShiftPx, 3), " px")});
  p.push_back({"walls", !k.walls && hasWalls(f) ? kNoWallsDb : 0.0,
               hasWalls(f) ? (k.walls ? "vertical walls" : "steep facets stand in for walls")
                           : concat("nothing taller than ", f.wallMinHeightM, " m")});
  p.push_back({"oversampling", interpolate(kOversampling, k.oversampling),
               concat(k.oversampling, " samples per pixel and axis")});
  p.push_back({"double bounce", !k.doubleBounce && hasWalls(f) ? kNoDoubleBounceDb : 0.0,
               hasWalls(f) ? (k.doubleBounce ? "modelled where smooth ground meets walls"
                                             : "no mirrored ground pass")
                           : "no walls to meet the ground"});
  p.push_back({"impulse response", 0.0,
               k.psf ? "around pixels above psf_threshold (a realism option, not in the reference)"
                     : "off, as in the reference"});
  const double pw = f.orbit && !k.exact ? interpolate(kPlaneWavePx, f.planeWaveErrorPx) : 0.0;
  p.push_back({"geometry", pw,
               !f.orbit ? "plane wave: the sensor is given by its angles"
                        : k.exact ? "exact range-Doppler"
                                  : concat("plane wave, d^2/2R = ", fixed(f.planeWaveErrorPx, 3),
                                           " range px")});
  p.push_back({"DTM cell", interpolate(kDtmCellPx, k.dtmCellPx),
               concat(fixed(k.dtmCellPx, 2), " x the pixel")});
  double sq = 0;
  for (const auto& c : p) sq += c.db * c.db;
  if (parts) *parts = p;
  return std::sqrt(sq);
}

double relativeCost(const KnobChoice& k, const SceneFacts& f) {
  // Rough shares of the reference chain's time (bench_tradeoffs, bench_render, bench_mesh): the
  // sensor view grows with k^2 samples, the TIN's triangles about as 1 / max_error, the mirrored
  // pass adds a second render, the exact vertex warp (one zero-Doppler solve per vertex) took
  // 1.7-6 s more than the plane wave on 100-200 m, about one reference chain.
  double cost = 0.2 * std::min(1.0, 0.041 / std::max(k.meshShiftPx, 1e-3));
  cost += k.walls && hasWalls(f) ? 0.01 : 0.0;
  cost += 0.01 * k.oversampling * k.oversampling * (k.doubleBounce && hasWalls(f) ? 1.3 : 1.0);
  cost += k.psf ? 0.03 : 0.0;
  cost += f.orbit && k.exact ? 1.0 : 0.0;  // measured: the warp costs about one reference chain
  cost += 0.02 / (k.dtmCellPx * k.dtmCellPx);
  return cost;
}

namespace {
// The settings of each knob, cheapest first; a knob the user set has only the user's value.
struct KnobOptions {
  std::vector<double> mesh{1.64, 0.82, 0.41, 0.205, 0.082, 0.041};
  std::vector<int> walls{0, 1}, oversampling{1, 2, 4, 8}, doubleBounce{0, 1}, psf{0}, exact{0, 1};
  std::vector<double> dtm{2.0, 1.0, 0.5};
};

KnobOptions optionsFor(const SceneFacts& f, const json& user) {
  KnobOptions o;
  const double cosT = std::cos(f.incidenceDeg * M_PI / 180.0);
  if (userSet(user, "mesh", "max_error"))
    o.mesh = {user["mesh"]["max_error"].get<double>() * cosT / f.pixelM};
  if (userSet(user, "mesh", "walls")) o.walls = {user["mesh"]["walls"].get<bool>()};
  if (userSet(user, "sensor", "oversampling"))
    o.oversampling = {user["sensor"]["oversampling"].get<int>()};
  if (userSet(user, "sensor", "double_bounce"))
    o.doubleBounce = {user["sensor"]["double_bounce"].get<bool>()};
  if (userSet(user, "sensor", "psf")) o.psf = {user["sensor"]["psf"].get<bool>()};
  if (userSet(user, "acquisition", "geometry") && user["acquisition"]["geometry"] != "auto")
    o.exact = {user["acquisition"]["geometry"] == "exact"};
  if (!f.orbit) o.exact = {0};  // no state vectors: the plane wave is the only geometry
  if (userSet(user, "dtm", "resolution"))
    o.dtm = {user["dtm"]["resolution"].get<double>() / f.pixelM};
  if (!hasWalls(f)) {  // nothing for walls or a dihedral to model: the cheapest setting
    o.walls = {o.walls.back()};
    if (!userSet(user, "sensor", "double_bounce")) o.doubleBounce = {0};
  }
  return o;
}
}  // namespace

TargetPlan planForTargetError(double targetDb, const SceneFacts& f, const json& user) {
  const KnobOptions o = optionsFor(f, user);
  std::size_t at[7] = {0, 0, 0, 0, 0, 0, 0};
  const std::size_t sizes[7] = {o.mesh.size(), o.walls.size(), o.oversampling.size(),
                                o.doubleBounce.size(), o.psf.size(), o.exact.size(),
                                o.dtm.size()};
  auto choiceAt = [&](const std::size_t (&i)[7]) {
    KnobChoice k;
    k.meshShiftPx = o.mesh[i[0]];
    k.walls = o.walls[i[1]];
    k.oversampling = o.oversampling[i[2]];
    k.doubleBounce = o.doubleBounce[i[3]];
    k.psf = o.psf[i[4]];
    k.exact = o.exact[i[5]];
    k.dtmCellPx = o.dtm[i[6]];
    return k;
  };
  TargetPlan plan;
  plan.targetDb = targetDb;
  for (;;) {
    const KnobChoice current = choiceAt(at);
    const double err = predictErrorDb(current, f);
    if (err <= targetDb) break;
    // The upgrade removing the most squared error per unit of cost (first knob on a tie).
    int best = -1;
    double bestGain = 0;
    const double cost = relativeCost(current, f);
    for (int knob = 0; knob < 7; ++knob) {
      if (at[knob] + 1 >= sizes[knob]) continue;
      std::size_t next[7];
      std::copy(std::begin(at), std::end(at), next);
      ++next[knob];
      const KnobChoice k = choiceAt(next);
      const double e = predictErrorDb(k, f);
      const double gain = (err * err - e * e) / std::max(relativeCost(k, f) - cost, 1e-6);
      if (gain > bestGain) bestGain = gain, best = knob;
    }
    if (best < 0) break;  // nothing left that helps
    ++at[best];
  }
  plan.choice = choiceAt(at);
  plan.predictedDb = predictErrorDb(plan.choice, f, &plan.parts);
  plan.cost = relativeCost(plan.choice, f);
  plan.reachable = plan.predictedDb <= targetDb;
  return plan;
}

std::vector<std::string> applyTargetPlan(const TargetPlan& plan, const SceneFacts& f, json& scene,
                                         const json& user) {
  std::vector<std::string> log;
  const KnobChoice& k = plan.choice;
  const double cosT = std::cos(f.incidenceDeg * M_PI / 180.0);
  auto part = [&](const std::string& knob) {
    for (const auto& p : plan.parts)
      if (p.knob == knob) return concat(fixed(p.db), " dB (", p.why, ")");
    return std::string();
  };
  auto set = [&](const std::string& section, const std::string& key, const json& value,
                 const std::string& what) {
    if (userSet(user, section, key)) {
      log.push_back(concat(section, ".", key, " = ", scene[section][key].dump(),
                           ": set by the scene; ", what));
      return;
    }
    scene[section][key] = value;
    log.push_back(concat(section, ".", key, " = ", value.dump(), ": ", what));
  };
  log.push_back(concat("target ", fixed(plan.targetDb), " dB: predicted ", fixed(plan.predictedDb),
                       " dB, root sum square of the measured contributions (bench_tradeoffs)",
                       plan.reachable ? "" : "; NOT reachable: the most accurate settings left"));
  set("mesh", "max_error", std::round(k.meshShiftPx * f.pixelM / cosT * 1000) / 1000,
      concat("modelled, ", part("mesh error")));
  if (hasWalls(f))
    set("mesh", "walls", k.walls,
        concat(k.walls ? "modelled, " : "skipped, ", part("walls")));
  else
    log.push_back(concat("mesh.walls: not needed, ", part("walls")));
  set("sensor", "oversampling", k.oversampling, concat("modelled, ", part("oversampling")));
  if (hasWalls(f))
    set("sensor", "double_bounce", k.doubleBounce,
        concat(k.doubleBounce ? "modelled where walls meet the ground, " : "skipped, ",
               part("double bounce")));
  else
    set("sensor", "double_bounce", false, concat("skipped, ", part("double bounce")));
  // Issue 15: the ground mirror misses 1.38 dB against 5 traced bounces (bench_render
  // --bounces, synthetic city); a tighter target traces the paths (not yet in the prediction).
  if (hasWalls(f) && k.doubleBounce && plan.targetDb < 1.38)
    set("sensor", "bounce_method", "traced",
        "the ground mirror alone: 1.38 dB against 5 traced bounces (bench_render --bounces)");
  set("sensor", "psf", k.psf, concat(k.psf ? "modelled, " : "skipped, ", part("impulse response")));
  if (f.orbit)
    log.push_back(concat("acquisition geometry: ", k.exact ? "exact" : "plane wave", ", ",
                         part("geometry")));
  else
    log.push_back(concat("acquisition geometry: ", part("geometry")));
  set("dtm", "resolution", std::round(k.dtmCellPx * f.pixelM * 1000) / 1000,
      concat("modelled, ", part("DTM cell")));
  log.push_back(concat("not chosen by the target: mesh.resolution (DSM cell, not measured) = ",
                       scene["mesh"]["resolution"].dump(), ", looks and speckle (the user's)"));
  return log;
}

double wallArea(const TriangleMesh& mesh) {
  double area = 0;
  for (const auto& f : mesh.faces) {
    const auto& a = mesh.vertices[f[0]];
    const auto& b = mesh.vertices[f[1]];
    const auto& c = mesh.vertices[f[2]];
    const double u[3] = {b[0] - a[0], b[1] - a[1], b[2] - a[2]};
    const double v[3] = {c[0] - a[0], c[1] - a[1], c[2] - a[2]};
    const double n[3] = {u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2],
                         u[0] * v[1] - u[1] * v[0]};
    const double twice = std::sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2]);
    if (twice > 0 && std::abs(n[2]) < 0.05 * twice) area += 0.5 * twice;
  }
  return area;
}

bool doubleBounceNeeded(const fs::path& classRaster, const TriangleMesh& mesh,
                        double minSmoothShare, std::string* why) {
  std::string smoothWhy;
  const bool smooth = smoothGroundForDoubleBounce(classRaster, minSmoothShare, &smoothWhy);
  const double walls = wallArea(mesh);
  const bool on = smooth && walls >= 1.0;
  if (why) {
    const std::string wallText = concat(std::round(walls), " m^2 of walls in the mesh");
    *why = smooth ? (on ? concat(smoothWhy, "; ", wallText)
                        : concat("double bounce off: no walls for the smooth ground to meet (",
                                 wallText, ")"))
                  : smoothWhy;
  }
  return on;
}

bool smoothGroundForDoubleBounce(const fs::path& classRaster, double minSmoothShare,
                                 std::string* why) {
  const RasterF classes = readRasterF(classRaster);
  std::size_t valid = 0, smooth = 0;
  for (float v : classes.values) {
    if (classes.isNodata(v) || v == 0) continue;
    ++valid;
    smooth += v == 1.0f;
  }
  const double shareSmooth = valid ? double(smooth) / valid : 0.0;
  const bool on = shareSmooth >= minSmoothShare;
  if (why)
    *why = concat("double bounce ", on ? "on" : "off", ": ", std::round(shareSmooth * 1000) / 10,
                  "% of the roughness cells are smooth at the band (threshold ",
                  minSmoothShare * 100, "%)");
  return on;
}

namespace {

// Merges user values into defaults; unknown keys are errors naming their path. The sensor object
// is validated by the simulate module's own parser (it accepts more keys than the defaults show).
void mergeStrict(json& base, const json& user, const std::string& path) {
  if (!user.is_object()) throw Error(concat(path, ": expected a JSON object"));
  for (const auto& [key, value] : user.items()) {
    const std::string where = path.empty() ? key : path + "." + key;
    if (!base.contains(key)) {
      if (path == "sensor" || path == "acquisition.orbit") {
        base[key] = value;
        continue;
      }
      throw Error(concat("unknown key '", where, "'"));
    }
    json& slot = base[key];
    if (where == "quality") {  // a preset name or {"target_error_db": X}
      if (!value.is_string() && !value.is_object())
        throw Error("key 'quality': expected a preset name or an object");
      slot = value;
    } else if (slot.is_object() && where != "sensor") {
      mergeStrict(slot, value, where);
    } else if (slot.is_object()) {
      if (!value.is_object())
        throw Error(concat("key '", where, "': expected a JSON object, got ", value.type_name()));
      // A wavelength of the user's replaces the default band (the two exclude each other).
      if (value.contains("wavelength_m") && !value.contains("band")) slot.erase("band");
      for (const auto& [k, v] : value.items()) slot[k] = v;
    } else {
      const bool numeric = slot.is_number() && value.is_number();
      if (!numeric && slot.type() != value.type() && !slot.is_null())
        throw Error(concat("key '", where, "': expected ", slot.type_name(), ", got ",
                           value.type_name()));
      slot = value;
    }
  }
}

struct Context {
  json scene;
  bool decideDoubleBounce = false;  // balanced preset: from the roughness at the band
  std::string doubleBounceNote;
  fs::path baseDir, out;
  fs::path cloud;  // the input cloud (after synth)
  std::string las = ".las";  // extension of the chain's point clouds (".laz": "compress")
  Acquisition acquisition;
  std::string band;  // the roughness band that gives the renderer its materials
};

class Stage {
 public:
  virtual ~Stage() = default;
  virtual const char* name() const = 0;
  virtual const char* description() const = 0;
  virtual std::vector<fs::path> inputs(const Context& c) const = 0;
  virtual std::vector<fs::path> outputs(const Context& c) const = 0;
  virtual json options(const Context& c) const = 0;
  // Runs the stage; returns a one-line note for the summary.
  virtual std::string run(Context& c) = 0;
};

template <class T>
T opt(const json& object, const char* key) {
  return detail::strictJsonValue<T>(object.at(key), key);  // no silent wrap (validateScene)
}

PointCloud readCloud(const fs::path& path) { return readPointCloud(path); }

class SynthStage final : public Stage {
 public:
  const char* name() const override { return "synth"; }
  const char* description() const override { return "generate the synthetic city and its LiDAR"; }
  std::vector<fs::path> inputs(const Context&) const override { return {}; }
  std::vector<fs::path> outputs(const Context& c) const override {
    return {c.out / "synth" / ("cloud" + c.las)};
  }
  json options(const Context& c) const override { return c.scene["synthetic"]; }
  std::string run(Context& c) override {
    const json& o = c.scene["synthetic"];
    SynthOptions synth;
    synth.seed = opt<std::uint64_t>(o, "seed");
    synth.extent = opt<double>(o, "extent");
    synth.density = opt<double>(o, "density");
    const SyntheticCity city = generateCity(synth);
    const SynthScanStats stats = writeCity(city, c.out / "synth");
    if (c.las == ".laz") {  // "compress": the cloud as LAZ, the same records
      translateLasFile(c.out / "synth" / "cloud.las", c.out / "synth" / "cloud.laz", true);
      fs::remove(c.out / "synth" / "cloud.las");
    }
    return concat(city.buildings().size(), " buildings, ", stats.points, " points");
  }
};

class GroundStage final : public Stage {
 public:
  const char* name() const override { return "ground"; }
  const char* description() const override {
    return "classify ground points (class 2); clouds in feet become metres";
  }
  std::vector<fs::path> inputs(const Context& c) const override { return {c.cloud}; }
  std::vector<fs::path> outputs(const Context& c) const override { return {c.out / ("ground" + c.las)}; }
  json options(const Context& c) const override {
    return {{"ground", c.scene["ground"]}, {"crs", c.scene["crs"]}};
  }
  std::string run(Context& c) override {
    ReadOptions read;
    if (const std::string crs = c.scene["crs"]; !crs.empty()) read.crsOverride = Crs::fromUserString(crs);
    PointCloud cloud = readPointCloud(c.cloud, read);
    if (cloud.empty()) throw Error(concat(c.cloud.string(), ": the cloud has no points"));
    std::string note;
    const double hf = cloud.crs.horizontalToMetre(), vf = cloud.crs.verticalToMetre();
    if (hf != 1.0 || vf != 1.0) {
      for (std::size_t i = 0; i < cloud.size(); ++i) {
        cloud.x[i] *= hf;
        cloud.y[i] *= hf;
        cloud.z[i] *= vf;
      }
      note = concat("converted from ", cloud.crs.horizontalUnits(), " to metres; ");
      cloud.crs = cloud.crs.withMetreUnits();
    }
    const json& g = c.scene["ground"];
    GroundOptions options;
    options.method = groundMethodFromString(opt<std::string>(g, "method"));
    options.allReturns = opt<bool>(g, "all_returns");
    const json& s = g["smrf"];
    options.smrf.cell = opt<double>(s, "cell");
    options.smrf.slope = opt<double>(s, "slope");
    options.smrf.maxWindow = opt<double>(s, "max_window");
    options.smrf.threshold = opt<double>(s, "threshold");
    options.smrf.scalar = opt<double>(s, "scalar");
    options.smrf.lowOutlierDepth = opt<double>(s, "low_outlier_depth");
    options.smrf.growStep = opt<double>(s, "grow_step");
    const GroundResult result = classifyGround(cloud, options);
    applyGroundClasses(cloud, result.isGround);
    writeLas(c.out / ("ground" + c.las), cloud);
    return note + concat(result.groundCount, " of ", cloud.size(), " points ground (",
                         toString(result.methodUsed), ")");
  }
};

class DtmStage final : public Stage {
 public:
  const char* name() const override { return "dtm"; }
  const char* description() const override { return "TIN-filled terrain model from ground"; }
  std::vector<fs::path> inputs(const Context& c) const override { return {c.out / ("ground" + c.las)}; }
  std::vector<fs::path> outputs(const Context& c) const override { return {c.out / "dtm.tif"}; }
  json options(const Context& c) const override { return c.scene["dtm"]; }
  std::string run(Context& c) override {
    const PointCloud cloud = readCloud(c.out / ("ground" + c.las));
    DtmOptions options;
    options.resolution = opt<double>(c.scene["dtm"], "resolution");
    DtmStats stats;
    const RasterF dtm = buildDtm(cloud, options, nullptr, &stats);
    writeDtm(c.out / "dtm.tif", dtm, "metre");
    return concat(dtm.cols, " x ", dtm.rows, " cells, ", stats.cellsFilled, " filled by the TIN",
                  stats.outliers ? concat("; ", stats.outliers, " far outliers left out") : "");
  }
};

class NormalizeStage final : public Stage {
 public:
  const char* name() const override { return "normalize"; }
  const char* description() const override { return "height above ground for every point"; }
  std::vector<fs::path> inputs(const Context& c) const override {
    return {c.out / ("ground" + c.las), c.out / "dtm.tif"};
  }
  std::vector<fs::path> outputs(const Context& c) const override {
    return {c.out / ("normalized" + c.las)};
  }
  json options(const Context&) const override { return json::object(); }
  std::string run(Context& c) override {
    PointCloud cloud = readCloud(c.out / ("ground" + c.las));
    const RasterF dtm = readRasterF(c.out / "dtm.tif");
    const NormalizeResult result = normalizeHeights(cloud, dtm);
    writeLas(c.out / ("normalized" + c.las), cloud);
    return concat(result.points, " points, ", result.withoutGround, " without ground height");
  }
};

class RoughnessStage final : public Stage {
 public:
  const char* name() const override { return "roughness"; }
  const char* description() const override { return "per-region roughness and materials"; }
  std::vector<fs::path> inputs(const Context& c) const override {
    return {c.out / ("normalized" + c.las), c.out / "dtm.tif"};
  }
  std::vector<fs::path> outputs(const Context& c) const override {
    return {c.out / "roughness" / "materials.json",
            c.out / "roughness" / ("material_" + c.band + ".tif")};
  }
  json options(const Context& c) const override {
    return {{"roughness", c.scene["roughness"]},
            {"incidence_deg", c.acquisition.incidenceDeg}};
  }
  std::string run(Context& c) override {
    const PointCloud cloud = readCloud(c.out / ("normalized" + c.las));
    const RasterF dtm = readRasterF(c.out / "dtm.tif");
    const json& r = c.scene["roughness"];
    roughness::EstimateOptions estimate;
    estimate.regions = roughness::RegionSpec::parse(opt<std::string>(r, "regions"));
    if (estimate.regions.kind == roughness::RegionKind::Polygons) {
      if (estimate.regions.file.is_relative()) estimate.regions.file = c.baseDir / estimate.regions.file;
      estimate.polygons = roughness::readPolygonRegions(estimate.regions.file, cloud.crs);
    }
    estimate.minPoints = opt<std::size_t>(r, "min_points");
    estimate.surface = roughness::parseSurfacePoints(opt<std::string>(r, "surface"));
    estimate.rangeNoiseM = opt<double>(r, "range_noise_m");
    const roughness::RoughnessResult result = roughness::estimateRoughness(cloud, &dtm, estimate);
    roughness::OutputOptions output;
    output.incidenceDeg = c.acquisition.incidenceDeg;
    output.noiseFloorM = opt<double>(r, "noise_floor_m");
    roughness::writeRoughnessOutputs(result, estimate, output, c.out / "roughness");
    std::size_t estimated = 0;
    for (const auto& s : result.stats) estimated += s.estimated;
    std::string left;
    if (result.noisePoints + result.outlierPoints)
      left = concat("; left out: ", result.noisePoints, " noise, ", result.outlierPoints,
                    " far outliers");
    return concat(result.regions.size(), " regions, ", estimated, " estimated", left);
  }
};

class MeshStage final : public Stage {
 public:
  const char* name() const override { return "mesh"; }
  const char* description() const override {
    return "first-return DSM, greedy TIN, vertical walls, per-face materials";
  }
  std::vector<fs::path> inputs(const Context& c) const override {
    return {c.out / ("ground" + c.las), c.out / "roughness" / ("material_" + c.band + ".tif"),
            c.out / "roughness" / "sigma_h.tif", c.out / "roughness" / "materials.json",
            c.out / "dtm.tif"};
  }
  std::vector<fs::path> outputs(const Context& c) const override {
    return {c.out / "mesh" / "dsm.tif", c.out / "mesh" / "city.ply"};
  }
  json options(const Context& c) const override {
    return {{"mesh", c.scene["mesh"]}, {"band", c.band}};
  }
  std::string run(Context& c) override {
    const PointCloud cloud = readCloud(c.out / ("ground" + c.las));
    const json& m = c.scene["mesh"];
    DsmOptions dsmOptions;
    dsmOptions.resolution = opt<double>(m, "resolution");
    RasterF dsm = buildDsm(cloud, dsmOptions);
    ensureDirectory(c.out / "mesh");
    writeGeoTiff(c.out / "mesh" / "dsm.tif", dsm);
    const RasterF materials = readRasterF(c.out / "roughness" / ("material_" + c.band + ".tif"));
    RasterMeshOptions options;
    options.tin.maxError = opt<double>(m, "max_error");
    options.tin.maxTriangles = opt<std::size_t>(m, "max_triangles");
    options.walls = opt<bool>(m, "walls");
    options.wall.minHeight = opt<double>(m, "wall_min_height");
    options.wall.minSlopeDeg = opt<double>(m, "wall_min_slope_deg");
    options.material = roughness::kMaterialNoEstimate;
    RasterMeshReport report;
    TriangleMesh mesh = meshFromRaster(dsm, options, &report);
    // Per-face material, roughness and speckle fraction from the roughness stage.
    const RasterF sigma = readRasterF(c.out / "roughness" / "sigma_h.tif");
    FaceAttributeSources sources;
    sources.material = &materials;
    sources.roughness = &sigma;
    sources.fallbackMaterial = roughness::kMaterialNoEstimate;
    const json doc = readJsonFile((c.out / "roughness" / "materials.json").string());
    for (const json& entry : doc.at("materials"))
      sources.dominantByMaterial.push_back(entry.at("dominant"));
    assignFaceAttributes(mesh, sources);
    // Vertical faces (the walls made above) are facades: man-made, smooth at every band, so
    // they take the `smooth` material; the roughness of the ground cell under them says
    // nothing about them, and without a specular term the wall-ground dihedral is lost.
    const json& names = doc.at("material_names");
    for (std::size_t smooth = 0; smooth < names.size(); ++smooth) {
      if (names[smooth] != "smooth") continue;
      for (std::size_t f = 0; f < mesh.faces.size(); ++f) {
        const auto& a = mesh.vertices[mesh.faces[f][0]];
        const auto& b = mesh.vertices[mesh.faces[f][1]];
        const auto& v = mesh.vertices[mesh.faces[f][2]];
        const double nz = (b[0] - a[0]) * (v[1] - a[1]) - (b[1] - a[1]) * (v[0] - a[0]);
        const double ab = std::hypot(b[0] - a[0], b[1] - a[1], b[2] - a[2]);
        const double av = std::hypot(v[0] - a[0], v[1] - a[1], v[2] - a[2]);
        if (!(ab * av > 0) || std::abs(nz) > 1e-9 * ab * av) continue;  // not vertical
        mesh.material[f] = static_cast<std::int32_t>(smooth);
        if (!mesh.dominant.empty() && smooth < sources.dominantByMaterial.size())
          mesh.dominant[f] = static_cast<float>(sources.dominantByMaterial[smooth]);
      }
    }
    // The local ground under each vertex (the DTM, bilinear, in the mesh's own frame: both
    // rasters share the cloud's coordinates and z units): the renderer's double-bounce mirror.
    const RasterF dtm = readRasterF(c.out / "dtm.tif");
    mesh.groundZ.resize(mesh.vertices.size());
    for (std::size_t i = 0; i < mesh.vertices.size(); ++i) {
      const auto z = sampleBilinear(dtm, mesh.vertices[i][0], mesh.vertices[i][1]);
      mesh.groundZ[i] = z ? *z : std::numeric_limits<double>::quiet_NaN();
    }
    writePly(c.out / "mesh" / "city.ply", mesh);
    return concat(report.triangles, " triangles (", report.wallTriangles, " wall), max error ",
                  report.maxError, " m, RMS ", report.rmsError, " m");
  }
};

SensorConfig sceneSensor(const Context& c, const TriangleMesh& mesh, std::string* doubleBounceWhy) {
  json sensor = c.scene["sensor"];
  applyAcquisition(c.acquisition, sensor);
  if (c.decideDoubleBounce)
    sensor["double_bounce"] = doubleBounceNeeded(
        c.out / "roughness" / ("class_" + c.band + ".tif"), mesh, 0.01, doubleBounceWhy);
  // The mesh's ground vertices lie within its max_error of the DSM, itself 0.1-0.5 m above the
  // DTM over rough lawns and low vegetation. A tolerance inside that band leaves few mirror
  // ground faces and makes them follow the TIN (tiles and the whole city disagreed by 22 % in
  // double bounce at 0.1 m), so faces within 0.5 m (or max_error, if larger) of their local
  // ground (ground_z) are ground.
  if (!sensor.contains("ground_tolerance_m") && !mesh.groundZ.empty())
    sensor["ground_tolerance_m"] = std::max(0.5, opt<double>(c.scene["mesh"], "max_error"));
  if (!sensor.contains("materials")) {
    const json materials = readJsonFile((c.out / "roughness" / "materials.json").string());
    sensor["materials"] = materials.at("materials");
  }
  return parseSensor(sensor, "scene sensor");
}

class SimulateStage final : public Stage {
 public:
  const char* name() const override { return "simulate"; }
  const char* description() const override { return "render the SAR image (EGL/OpenGL)"; }
  std::vector<fs::path> inputs(const Context& c) const override {
    std::vector<fs::path> in{c.out / "mesh" / "city.ply", c.out / "roughness" / "materials.json"};
    if (c.decideDoubleBounce) in.push_back(c.out / "roughness" / ("class_" + c.band + ".tif"));
    return in;
  }
  std::vector<fs::path> outputs(const Context& c) const override {
    return {c.out / "sar" / "image.exr", c.out / "sar" / "quicklook.png",
            c.out / "sar" / "metadata.json"};
  }
  json options(const Context& c) const override {
    json sensor = c.scene["sensor"];
    applyAcquisition(c.acquisition, sensor);
    // The geometry (plane wave or exact, and why) is part of the signature: switching
    // acquisition.geometry alone redoes the image.
    return {{"sensor", sensor},
            {"decide_double_bounce", c.decideDoubleBounce},
            {"geometry", c.acquisition.geometryNote}};
  }
  std::string run(Context& c) override {
    const TriangleMesh mesh = readPly(c.out / "mesh" / "city.ply");
    std::string doubleBounce;
    const SensorConfig sensor = sceneSensor(c, mesh, &doubleBounce);
    auto renderer = makeGlSarRenderer();
    RenderStats stats;
    TriangleMesh warped = warpForExactGeometry(c.acquisition, mesh);
    // The warp moves vertices (z too): the ground under each moves with it.
    if (warped.groundZ.size() == mesh.vertices.size())
      for (std::size_t i = 0; i < mesh.vertices.size(); ++i)
        warped.groundZ[i] += warped.vertices[i][2] - mesh.vertices[i][2];
    const SarImage image = simulate(warped, sensor, *renderer, &stats);
    writeSimulationOutputs(c.out / "sar", image, sensor, stats);
    if (!c.decideDoubleBounce)
      doubleBounce = sensor.doubleBounce ? "double bounce on" : "double bounce off";
    std::string psf = "no impulse response";
    if (sensor.psf) {
      // The impulse response spreads only pixels above psf_threshold (noise-free single + double).
      std::size_t strong = 0;
      for (std::size_t i = 0; i < image.single.size(); ++i)
        strong += image.single[i] + image.doubles[i] > sensor.psfThreshold;
      psf = strong ? concat("impulse response around ", strong, " pixels above psf_threshold ",
                            sensor.psfThreshold)
                   : concat("impulse response: no pixel above psf_threshold ",
                            sensor.psfThreshold, ", nothing spread");
    }
    return concat(image.grid.rows, " x ", image.grid.cols, " pixels, ", stats.triangles,
                  " triangles, ", c.acquisition.geometryNote, "; ", doubleBounce, "; ", psf,
                  "; bounces ", stats.bounceMethod, " (", stats.bounceReason, ")");
  }
};

class ProductsStage final : public Stage {
 public:
  const char* name() const override { return "products"; }
  const char* description() const override {
    return "geocoded GeoTIFF in the cloud's CRS, radar axes and corner coordinates";
  }
  std::vector<fs::path> inputs(const Context& c) const override {
    return {c.out / "sar" / "image.exr", c.out / "sar" / "metadata.json", c.out / "dtm.tif",
            c.cloud};
  }
  std::vector<fs::path> outputs(const Context& c) const override {
    return {c.out / "products" / "geocoded.tif", c.out / "products" / "radar.json"};
  }
  json options(const Context& c) const override { return c.scene["products"]; }
  std::string run(Context& c) override {
    return writeProducts(c.out, c.cloud, c.acquisition,
                         opt<double>(c.scene["products"], "geocode_resolution_m"),
                         c.scene["crs"].get<std::string>());
  }
};

// A PNG quicklook beside every map raster (DTM, DSM, roughness, geocoded), for report.html.
class QuicklookStage final : public Stage {
 public:
  const char* name() const override { return "quicklooks"; }
  const char* description() const override { return "PNG quicklook of every map, with legends"; }
  std::vector<fs::path> inputs(const Context& c) const override { return quicklookInputs(c.out); }
  std::vector<fs::path> outputs(const Context& c) const override { return quicklookOutputs(c.out); }
  json options(const Context&) const override { return json::object(); }
  std::string run(Context& c) override { return writeRunQuicklooks(c.out); }
};

// The target-error mode, once the cloud (its extent and heights) and the geometry are known:
// chooses the knobs, logs each decision and writes OUTPUT/quality.json.
void applyTargetMode(Context& c, const json& userScene) {
  const json& sensor = c.scene["sensor"];
  SceneFacts f;
  f.pixelM = std::min(sensor.value("azimuth_spacing_m", 1.0), sensor.value("range_spacing_m", 1.0));
  f.incidenceDeg = c.acquisition.incidenceDeg;
  f.wavelengthM = parseSensor(sensor, "sensor").wavelengthM;
  f.tallestM = c.acquisition.heightRangeM;
  f.wallMinHeightM = c.scene["mesh"]["wall_min_height"].get<double>();
  f.orbit = c.acquisition.orbit.has_value();
  f.planeWaveErrorPx = c.acquisition.planeWaveErrorM / c.acquisition.rangeSpacingM;
  const double target = c.scene["quality"]["target_error_db"].get<double>();
  const TargetPlan plan = planForTargetError(target, f, userScene);
  const std::vector<std::string> log = applyTargetPlan(plan, f, c.scene, userScene);
  for (const std::string& line : log)
    std::fprintf(stderr, "lisar run: quality target %g dB: %s\n", target, line.c_str());
  if (f.orbit) {
    KnobChoice planeWave = plan.choice;
    planeWave.exact = false;
    chooseGeometry(c.acquisition, plan.choice.exact,
                   concat("chosen by quality.target_error_db (with the plane wave the prediction "
                          "is ", std::round(100 * predictErrorDb(planeWave, f)) / 100, " dB)"));
  }
  // Not deferred to the roughness rule of the balanced preset: the error is measured against a
  // reference that models the dihedrals, and the renderer gives them power over intermediate
  // ground too (turning it off there cost the 1.97 dB the plan had removed).
  c.decideDoubleBounce = false;
  json parts = json::array();
  for (const auto& p : plan.parts) parts.push_back({{"knob", p.knob}, {"db", p.db}, {"why", p.why}});
  const json doc = {
      {"target_error_db", target},
      {"predicted_error_db", plan.predictedDb},
      {"reachable", plan.reachable},
      {"relative_cost", plan.cost},
      {"contributions", parts},
      {"scene", {{"pixel_m", f.pixelM}, {"incidence_deg", f.incidenceDeg},
                 {"wavelength_m", f.wavelengthM}, {"height_range_m", f.tallestM},
                 {"orbit", f.orbit}, {"plane_wave_error_px", f.planeWaveErrorPx}}},
      {"chosen", {{"mesh.max_error", c.scene["mesh"]["max_error"]},
                  {"mesh.walls", c.scene["mesh"]["walls"]},
                  {"sensor.oversampling", c.scene["sensor"]["oversampling"]},
                  {"sensor.double_bounce", c.scene["sensor"]["double_bounce"]},
                  {"double_bounce_decided_from_roughness", c.decideDoubleBounce},
                  {"sensor.psf", c.scene["sensor"]["psf"]},
                  {"exact_geometry", c.acquisition.exact},
                  {"dtm.resolution", c.scene["dtm"]["resolution"]}}},
      {"log", log}};
  writeFileAtomic(c.out / "quality.json", doc.dump(2) + "\n");
}

// Signature of a stage run: its options and each input's size and modification time.
json stamp(const Stage& stage, const Context& c) {
  json inputs = json::array();
  for (const fs::path& p : stage.inputs(c)) {
    std::error_code ec;
    const auto size = fs::file_size(p, ec);
    const auto time = fs::last_write_time(p, ec).time_since_epoch().count();
    inputs.push_back({{"path", p.string()}, {"size", ec ? 0 : size}, {"mtime", ec ? 0 : time}});
  }
  return {{"stage", stage.name()}, {"options", stage.options(c)}, {"inputs", inputs}};
}

bool upToDate(const Stage& stage, const Context& c, const json& current) {
  const fs::path stampFile = c.out / ".lisar" / (std::string(stage.name()) + ".json");
  std::error_code ec;
  if (!fs::exists(stampFile, ec)) return false;
  json previous;
  try {
    previous = readJsonFile(stampFile.string());
  } catch (const Error&) {
    return false;
  }
  if (previous != current) return false;
  // file_clock's epoch lies in the future on libstdc++: start from min(), not from zero.
  fs::file_time_type newestInput = fs::file_time_type::min();
  for (const fs::path& p : stage.inputs(c)) newestInput = std::max(newestInput, fs::last_write_time(p, ec));
  for (const fs::path& p : stage.outputs(c)) {
    if (!fs::exists(p, ec) || fs::last_write_time(p, ec) < newestInput) return false;
  }
  return true;
}

}  // namespace

std::vector<StageSummary> runScene(const json& userScene, const fs::path& baseDir,
                                   const RunOptions& runOptions) {
  Context c;
  c.scene = defaultScene();
  mergeStrict(c.scene, userScene, "");
  validateScene(c.scene);  // every value by type and range, before any work
  const std::vector<std::string> qualityLog = applyQualityPreset(c.scene, userScene);
  for (const std::string& line : qualityLog)
    std::fprintf(stderr, "lisar run: quality %s: %s\n",
                 c.scene["quality"].is_string() ? c.scene["quality"].get<std::string>().c_str()
                                                : "target",
                 line.c_str());
  const bool targetMode = c.scene["quality"].is_object();
  c.decideDoubleBounce = c.scene["quality"] == "balanced" && !userSet(userScene, "sensor", "double_bounce");
  c.baseDir = baseDir;
  auto resolve = [&](const std::string& p) {
    const fs::path path(p);
    return (path.is_absolute() ? path : baseDir / path).lexically_normal();
  };
  c.out = resolve(c.scene["output"].get<std::string>());
  const std::string input = c.scene["input"];
  const bool synthetic = input == "synthetic";
  c.las = c.scene["compress"].get<bool>() ? ".laz" : ".las";
  c.cloud = synthetic ? c.out / "synth" / ("cloud" + c.las) : resolve(input);
  if (!synthetic && !fs::exists(c.cloud)) throw Error(concat(c.cloud.string(), ": no such file"));
  c.acquisition = parseAcquisition(c.scene["acquisition"], c.scene["sensor"]);
  parseSensor(c.scene["sensor"], "sensor");  // fail fast: a bad sensor stops before any stage
  ensureDirectory(c.out / ".lisar");  // only once the scene is known to be valid
  const OutputLock lock(c.out);       // one writer per output folder
  if (const StaleTemporaries stale = removeStaleTemporaries(c.out); stale.files)
    std::fprintf(stderr, "lisar run: removed %zu temporary files (%s) of killed runs\n",
                 stale.files, formatBytes(double(stale.bytes)).c_str());
  c.band = roughnessBandFor(c.scene["sensor"]);

  std::vector<std::unique_ptr<Stage>> stages;
  if (synthetic) stages.push_back(std::make_unique<SynthStage>());
  stages.push_back(std::make_unique<GroundStage>());
  stages.push_back(std::make_unique<DtmStage>());
  stages.push_back(std::make_unique<NormalizeStage>());
  stages.push_back(std::make_unique<RoughnessStage>());
  stages.push_back(std::make_unique<MeshStage>());
  stages.push_back(std::make_unique<SimulateStage>());
  stages.push_back(std::make_unique<ProductsStage>());
  stages.push_back(std::make_unique<QuicklookStage>());

  std::vector<StageSummary> summaries;
  Progress chain("run", stages.size());
  for (std::size_t i = 0; i < stages.size(); ++i) {
    Stage& stage = *stages[i];
    // The acquisition geometry needs the scene's position: resolve it once the cloud exists.
    if (std::string(stage.name()) == "ground") {
      resolveAcquisition(c.acquisition, c.cloud, c.scene);
      if (targetMode) applyTargetMode(c, userScene);
    }
    StageSummary summary;
    summary.name = stage.name();
    for (const fs::path& p : stage.outputs(c)) summary.outputs.push_back(p.string());
    const json current = stamp(stage, c);
    const auto start = std::chrono::steady_clock::now();
    if (!runOptions.force && upToDate(stage, c, current)) {
      summary.status = "up to date";
    } else {
      std::fprintf(stderr, "lisar run: %s: %s\n", stage.name(), stage.description());
      // A stage that fails part-way must not be taken for done by the next run.
      std::error_code removeError;
      fs::remove(c.out / ".lisar" / (std::string(stage.name()) + ".json"), removeError);
      try {
        summary.note = stage.run(c);
      } catch (const Error& e) {
        throw Error(concat("stage ", stage.name(), ": ", e.what()));
      } catch (const std::bad_alloc&) {
        throw Error(concat("stage ", stage.name(), ": out of memory"));
      } catch (const std::exception& e) {  // a library's exception, never shown raw
        throw Error(concat("stage ", stage.name(), ": ", jsonErrorText(e)));
      }
      summary.status = "ran";
      writeFileAtomic(c.out / ".lisar" / (std::string(stage.name()) + ".json"),
                      stamp(stage, c).dump(2));
    }
    summary.seconds =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    summaries.push_back(summary);
    chain.update(i + 1);
  }
  chain.finish();
  const auto reportStart = std::chrono::steady_clock::now();
  const fs::path report = writeRunReport(c.out, c.scene, userScene, summaries, qualityLog);
  const std::chrono::duration<double> reportTime = std::chrono::steady_clock::now() - reportStart;
  std::fprintf(stderr, "lisar run: report -> %s (%.2f s)\n", report.c_str(), reportTime.count());
  return summaries;
}

std::vector<StageSummary> runSceneFile(const fs::path& sceneFile, const RunOptions& options) {
  const json scene = readJsonFile(sceneFile.string());
  try {
    return runScene(scene, fs::absolute(sceneFile).parent_path(), options);
  } catch (const Error& e) {
    throw Error(concat(sceneFile.string(), ": ", e.what()));
  }
}

}  // namespace lisar::pipeline
