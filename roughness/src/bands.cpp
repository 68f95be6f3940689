#include "lisar/roughness/bands.hpp"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <numbers>
#include <sstream>

#include "lisar/core/error.hpp"
#include "lisar/core/json_options.hpp"

namespace lisar::roughness {

const std::vector<Band>& standardBands() {
  static const std::vector<Band> bands{
      {"X", 0.031}, {"C", 0.056}, {"S", 0.094}, {"L", 0.235}, {"P", 0.69}};
  return bands;
}

std::vector<Band> parseBands(const std::string& list) {
  std::vector<Band> out;
  std::stringstream in(list);
  std::string item;
  while (std::getline(in, item, ',')) {
    std::string name;
    for (char c : item)
      if (!std::isspace(static_cast<unsigned char>(c)))
        name += char(std::toupper(static_cast<unsigned char>(c)));
    const auto& all = standardBands();
    auto it = std::find_if(all.begin(), all.end(), [&](const Band& b) { return b.name == name; });
    if (it == all.end())
      throw Error(concat("--bands: unknown band '", item, "' (allowed: X, C, S, L, P)"));
    if (std::any_of(out.begin(), out.end(), [&](const Band& b) { return b.name == name; }))
      throw Error(concat("--bands: band '", name, "' given twice"));
    out.push_back(*it);
  }
  if (out.empty()) throw Error("--bands: no band given (allowed: X, C, S, L, P)");
  return out;
}

void validateIncidence(double incidenceDeg) {
  if (!(incidenceDeg > 0.0 && incidenceDeg < 90.0))
    throw Error(concat("--incidence: ", incidenceDeg,
                       " degrees is out of range (must be strictly between 0 and 90)"));
}

const char* surfaceClassName(SurfaceClass c) {
  switch (c) {
    case SurfaceClass::Smooth: return "smooth";
    case SurfaceClass::Intermediate: return "intermediate";
    case SurfaceClass::Rough: return "rough";
    case SurfaceClass::BelowNoiseFloor: return "below_noise_floor";
    case SurfaceClass::None: break;
  }
  return "none";
}

BandThresholds bandThresholds(const Band& band, double incidenceDeg) {
  validateIncidence(incidenceDeg);
  const double cosTheta = std::cos(incidenceDeg * std::numbers::pi / 180.0);
  return {band.wavelengthM / (32.0 * cosTheta), band.wavelengthM / (8.0 * cosTheta)};
}

SurfaceClass classifySigma(double sigmaM, const BandThresholds& t) {
  if (!std::isfinite(sigmaM)) return SurfaceClass::None;
  if (sigmaM < t.smoothBelowM) return SurfaceClass::Smooth;
  if (sigmaM > t.roughAboveM) return SurfaceClass::Rough;
  return SurfaceClass::Intermediate;
}

const std::vector<Material>& roughnessMaterials() {
  // name, k, b, s, r, dominant -- see the header for the reasoning.
  static const std::vector<Material> materials{
      {"no_estimate", 0.08, 2.0, 0.3, 0.1, 0.2},
      {"smooth", 0.01, 2.0, 1.0, 0.02, 0.6},
      {"intermediate", 0.08, 2.0, 0.3, 0.1, 0.2},
      {"rough", 0.2, 2.0, 0.0, 1.0, 0.0},
      {"vegetation", 0.12, 1.0, 0.0, 1.0, 0.0},
  };
  return materials;
}

std::vector<Material> readMaterialOverrides(const std::string& path) {
  std::vector<Material> table = roughnessMaterials();
  const nlohmann::json doc = readJsonFile(path);
  if (!doc.is_object())
    throw Error(concat(path, ": materials: expected an object keyed by material name"));
  std::vector<const char*> names;
  for (const Material& m : table) names.push_back(m.name.c_str());
  for (const auto& [name, value] : doc.items()) {
    auto it = std::find_if(table.begin(), table.end(),
                           [&](const Material& m) { return m.name == name; });
    if (it == table.end()) {
      std::string allowed;
      for (const Material& m : table) allowed += (allowed.empty() ? "" : ", ") + m.name;
      throw Error(concat(path, ": unknown material '", name, "' (allowed: ", allowed, ")"));
    }
    const std::string context = concat(path, ": ", name);
    if (!value.is_object()) throw Error(concat(context, ": expected an object"));
    rejectUnknownKeys(value, {"k", "b", "s", "r", "dominant"}, context);
    readOptional(value, "k", it->k, context);
    readOptional(value, "b", it->b, context);
    readOptional(value, "s", it->s, context);
    readOptional(value, "r", it->r, context);
    readOptional(value, "dominant", it->dominant, context);
    auto check = [&](const char* key, double v, bool ok, const char* what) {
      if (!std::isfinite(v) || !ok) throw Error(concat(context, ": ", key, " = ", v, " must be ", what));
    };
    check("k", it->k, it->k >= 0, ">= 0");
    check("s", it->s, it->s >= 0, ">= 0");
    check("b", it->b, it->b > 0, "> 0");
    check("r", it->r, it->r > 0, "> 0");
    check("dominant", it->dominant, it->dominant >= 0 && it->dominant <= 1, "in [0, 1]");
  }
  return table;
}

int materialFor(bool estimated, bool vegetated, SurfaceClass sigmaClass) {
  if (vegetated) return kMaterialVegetation;
  if (!estimated) return kMaterialNoEstimate;
  switch (sigmaClass) {
    case SurfaceClass::Smooth: return kMaterialSmooth;
    case SurfaceClass::Intermediate: return kMaterialIntermediate;
    case SurfaceClass::Rough: return kMaterialRough;
    default: return kMaterialNoEstimate;
  }
}

}  // namespace lisar::roughness
