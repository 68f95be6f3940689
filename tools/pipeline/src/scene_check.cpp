#include "lisar/pipeline/scene_check.hpp"

#include <cmath>
#include <cstdint>
#include <limits>
#include <string>
#include <vector>

#include "lisar/core/error.hpp"
#include "lisar/core/json_options.hpp"
#include "lisar/lidar/ground.hpp"
#include "lisar/roughness/estimate.hpp"
#include "lisar/roughness/regions.hpp"
#include "lisar/simulate/sensor.hpp"

namespace lisar::pipeline {

namespace {

using nlohmann::json;

enum class Kind { Number, Integer, Bool, String };

// One scene key: its type and, for numbers, the closed or open range it must lie in.
struct Rule {
  const char* path;
  Kind kind;
  double lo = -INFINITY, hi = INFINITY;
  bool openLo = false, openHi = false;
};

constexpr double kInf = INFINITY;
// Ranges: what the stages can compute with, not what is typical (docs/PIPELINE.md).
const std::vector<Rule>& rules() {
  static const std::vector<Rule> r = {
      {"input", Kind::String},
      {"output", Kind::String},
      {"crs", Kind::String},
      {"synthetic.seed", Kind::Integer, 0},  // the upper end: strictJsonValue (uint64)
      {"synthetic.extent", Kind::Number, 100, 3000},
      {"synthetic.density", Kind::Number, 0, 100, true},
      {"ground.method", Kind::String},
      {"ground.all_returns", Kind::Bool},
      {"ground.smrf.cell", Kind::Number, 0, 1000, true},
      {"ground.smrf.slope", Kind::Number, 0, 1000},
      {"ground.smrf.max_window", Kind::Number, 0, 1e5},
      {"ground.smrf.threshold", Kind::Number, 0, 1e4},
      {"ground.smrf.scalar", Kind::Number, 0, 1e4},
      {"dtm.resolution", Kind::Number, 0, 1e4, true},
      {"roughness.regions", Kind::String},
      {"roughness.min_points", Kind::Integer, 1},
      {"roughness.surface", Kind::String},
      {"roughness.range_noise_m", Kind::Number, 0, 100},
      {"roughness.noise_floor_m", Kind::Number, 0, 100},
      {"mesh.resolution", Kind::Number, 0, 1e4, true},
      {"mesh.max_error", Kind::Number, 0, 1e4, true},
      {"mesh.max_triangles", Kind::Integer, 0},  // 0: no limit
      {"mesh.walls", Kind::Bool},
      {"mesh.wall_min_height", Kind::Number, 0, 1e4},
      {"mesh.wall_min_slope_deg", Kind::Number, 0, 90, true},
      {"acquisition.geometry", Kind::String},
      {"acquisition.pass", Kind::String},
      {"acquisition.inclination_deg", Kind::Number, 0, 180},
      {"acquisition.max_plane_wave_error_px", Kind::Number, 0, kInf, true},
      {"products.geocode_resolution_m", Kind::Number, 0, 1e4},  // 0: the DTM's resolution
  };
  return r;
}

std::string rangeText(const Rule& r) {
  const bool low = std::isfinite(r.lo), high = std::isfinite(r.hi);
  if (low && high)
    return concat("must be in ", r.openLo ? "(" : "[", r.lo, ", ", r.hi, r.openHi ? ")" : "]");
  if (low) return concat("must be ", r.openLo ? "> " : ">= ", r.lo);
  return concat("must be ", r.openHi ? "< " : "<= ", r.hi);
}

const json* find(const json& scene, const std::string& path) {
  const json* at = &scene;
  std::size_t start = 0;
  for (;;) {
    const std::size_t dot = path.find('.', start);
    const std::string key = path.substr(start, dot - start);
    if (!at->is_object()) return nullptr;
    const auto it = at->find(key);
    if (it == at->end()) return nullptr;
    at = &*it;
    if (dot == std::string::npos) return at;
    start = dot + 1;
  }
}

void check(const Rule& r, const json& v) {
  const std::string got = concat(" (got ", v.dump(), ")");
  switch (r.kind) {
    case Kind::Bool:
      if (!v.is_boolean()) throw Error(concat(r.path, ": expected true or false", got));
      return;
    case Kind::String:
      if (!v.is_string()) throw Error(concat(r.path, ": expected a string", got));
      return;
    case Kind::Integer:
      if (!v.is_number_integer()) throw Error(concat(r.path, ": expected an integer", got));
      break;
    case Kind::Number:
      if (!v.is_number()) throw Error(concat(r.path, ": expected a number", got));
      break;
  }
  const double x = v.get<double>();
  const bool ok =
      std::isfinite(x) && (r.openLo ? x > r.lo : x >= r.lo) && (r.openHi ? x < r.hi : x <= r.hi);
  // Integers: -1 as an unsigned count is caught here, before any conversion.
  if (!ok ||
      (v.is_number_integer() && !v.is_number_unsigned() && r.lo >= 0 && v.get<std::int64_t>() < 0))
    throw Error(concat(r.path, ": ", rangeText(r), got));
}

}  // namespace

void validateScene(const json& scene) {
  if (!scene.is_object()) throw Error("the scene must be a JSON object");
  for (const Rule& r : rules())
    if (const json* v = find(scene, r.path)) check(r, *v);
  // Names and choices, by the parsers the stages use (their message names the value).
  auto named = [](const char* path, auto&& parse) {
    try {
      parse();
    } catch (const Error& e) {
      throw Error(concat(path, ": ", e.what()));
    }
  };
  if (const json* m = find(scene, "ground.method"))
    named("ground.method", [&] { groundMethodFromString(m->get<std::string>()); });
  if (const json* s = find(scene, "roughness.surface"))
    named("roughness.surface", [&] { roughness::parseSurfacePoints(s->get<std::string>()); });
  if (const json* s = find(scene, "roughness.regions"))
    named("roughness.regions", [&] {
      const std::string text = s->get<std::string>();
      // A vector file is resolved against the scene's folder later; only grid specs here.
      if (text.rfind("grid", 0) == 0) roughness::RegionSpec::parse(text);
    });
  if (const json* input = find(scene, "input"); input && input->get<std::string>().empty())
    throw Error("input: must be a file or \"synthetic\" (got \"\")");
  if (const json* output = find(scene, "output"); output && output->get<std::string>().empty())
    throw Error("output: must be a folder (got \"\")");
  if (const json* sensor = find(scene, "sensor")) {
    if (!sensor->is_object())
      throw Error(concat("sensor: expected a JSON object (got ", sensor->dump(), ")"));
    parseSensor(*sensor, "sensor");  // types and ranges of every sensor key
  }
}

}  // namespace lisar::pipeline
