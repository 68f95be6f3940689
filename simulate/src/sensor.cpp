#include "lisar/simulate/sensor.hpp"

#include <cmath>

#include "lisar/core/error.hpp"
#include "lisar/core/json_options.hpp"

namespace lisar {

namespace {

constexpr double kDeg = M_PI / 180.0;

struct Band {
  const char* name;
  double wavelength;
};
// DESIGN.md, "Roughness": X 3.1 cm, C 5.6 cm, S 9.4 cm, L 23.5 cm, P 69 cm.
constexpr Band kBands[] = {{"X", 0.031}, {"C", 0.056}, {"S", 0.094}, {"L", 0.235}, {"P", 0.69}};

[[noreturn]] void outOfRange(const std::string& context, const char* key, double value,
                             const char* rule) {
  throw Error(concat(context, ": key '", key, "': ", value, " is out of range (", rule, ")"));
}

// Reads a finite number in [lo, hi] (open ends when the flags say so).
void readNumber(const nlohmann::json& j, const char* key, double& value, const std::string& context,
                double lo, double hi, bool openLo, bool openHi, const char* rule) {
  if (!readOptional(j, key, value, context)) return;
  const bool ok = std::isfinite(value) && (openLo ? value > lo : value >= lo) &&
                  (openHi ? value < hi : value <= hi);
  if (!ok) outOfRange(context, key, value, rule);
}

void readInt(const nlohmann::json& j, const char* key, int& value, const std::string& context,
             int lo, int hi, const char* rule) {
  auto it = j.find(key);
  if (it == j.end()) return;
  if (!it->is_number_integer())
    throw Error(concat(context, ": key '", key, "': expected an integer (", it->type_name(), ")"));
  const auto v = it->get<long long>();
  if (v < lo || v > hi) outOfRange(context, key, static_cast<double>(v), rule);
  value = static_cast<int>(v);
}

SarMaterial parseMaterial(const nlohmann::json& j, const std::string& context) {
  rejectUnknownKeys(j, {"k", "b", "s", "r", "dominant", "name"}, context);
  SarMaterial m;
  const double inf = INFINITY;
  readNumber(j, "k", m.k, context, 0, inf, false, true, "k >= 0");
  readNumber(j, "b", m.b, context, 0, 1000, false, false, "0 <= b <= 1000");
  readNumber(j, "s", m.s, context, 0, inf, false, true, "s >= 0");
  readNumber(j, "r", m.r, context, 0, 1000, true, false, "0 < r <= 1000");
  readNumber(j, "dominant", m.dominant, context, 0, 1, false, false, "0 <= dominant <= 1");
  std::string name;
  readOptional(j, "name", name, context);
  return m;
}

}  // namespace

double SarMaterial::sigma0(double c) const {
  c = std::clamp(c, 0.0, 1.0);
  return k * std::pow(c, b) + specular(c);
}

double SarMaterial::specular(double c) const {
  if (s == 0) return 0;
  return s * std::pow(std::clamp(c, 0.0, 1.0), 1.0 / r);
}

SensorConfig parseSensor(const nlohmann::json& j, const std::string& context) {
  rejectUnknownKeys(j,
                    {"incidence_deg",
                     "heading_deg",
                     "look",
                     "band",
                     "wavelength_m",
                     "azimuth_spacing_m",
                     "range_spacing_m",
                     "range",
                     "looks",
                     "seed",
                     "oversampling",
                     "double_bounce",
                     "speckle",
                     "psf",
                     "shadow",
                     "materials",
                     "ground_height_m",
                     "ground_tolerance_m",
                     "ground_material",
                     "origin_m",
                     "rows",
                     "cols",
                     "azimuth0_m",
                     "range0_m",
                     "psf_threshold",
                     "azimuth_resolution_m",
                     "range_resolution_m",
                     "psf_half_width",
                     "psf_window",
                     "psf_position",
                     "shadow_method",
                     "max_bounces",
                     "bounce_method",
                     "summation",
                     "comment"},
                    context);
  SensorConfig s;
  if (!j.contains("incidence_deg"))
    throw Error(concat(context, ": key 'incidence_deg' is required"));
  readNumber(j, "incidence_deg", s.incidenceDeg, context, 0, 90, true, true,
             "0 < incidence_deg < 90");
  readNumber(j, "heading_deg", s.headingDeg, context, -360, 360, false, false,
             "-360 <= heading_deg <= 360");
  std::string text;
  if (readOptional(j, "look", text, context)) {
    if (text == "right")
      s.look = LookSide::Right;
    else if (text == "left")
      s.look = LookSide::Left;
    else
      throw Error(concat(context, ": key 'look': '", text, "' is not \"right\" or \"left\""));
  }
  if (j.contains("band") && j.contains("wavelength_m"))
    throw Error(concat(context, ": keys 'band' and 'wavelength_m' exclude each other"));
  if (readOptional(j, "band", text, context)) {
    bool found = false;
    for (const Band& b : kBands)
      if (text == b.name) {
        s.band = b.name;
        s.wavelengthM = b.wavelength;
        found = true;
      }
    if (!found)
      throw Error(concat(context, ": key 'band': '", text, "' is not one of X, C, S, L, P"));
  }
  if (j.contains("wavelength_m")) {
    readNumber(j, "wavelength_m", s.wavelengthM, context, 0, 100, true, false,
               "0 < wavelength_m <= 100");
    s.band = "";
  }
  readNumber(j, "azimuth_spacing_m", s.azimuthSpacingM, context, 0, 1e6, true, false,
             "0 < azimuth_spacing_m <= 1e6");
  readNumber(j, "range_spacing_m", s.rangeSpacingM, context, 0, 1e6, true, false,
             "0 < range_spacing_m <= 1e6");
  if (readOptional(j, "range", text, context)) {
    if (text == "slant")
      s.range = RangeAxis::Slant;
    else if (text == "ground")
      s.range = RangeAxis::Ground;
    else
      throw Error(concat(context, ": key 'range': '", text, "' is not \"slant\" or \"ground\""));
  }
  readInt(j, "looks", s.looks, context, 1, 10000, "1 <= looks <= 10000");
  if (auto it = j.find("seed"); it != j.end()) {
    if (!it->is_number_unsigned() && !(it->is_number_integer() && it->get<long long>() >= 0))
      throw Error(concat(context, ": key 'seed': expected a non-negative integer"));
    s.seed = it->get<std::uint64_t>();
  }
  readInt(j, "oversampling", s.oversampling, context, 1, 64, "1 <= oversampling <= 64");
  readOptional(j, "double_bounce", s.doubleBounce, context);
  readOptional(j, "speckle", s.speckle, context);
  readOptional(j, "psf", s.psf, context);
  readOptional(j, "shadow", s.shadow, context);
  if (auto it = j.find("materials"); it != j.end()) {
    if (!it->is_array() || it->empty())
      throw Error(concat(context, ": key 'materials': expected a non-empty list"));
    s.materials.clear();
    for (std::size_t i = 0; i < it->size(); ++i)
      s.materials.push_back(parseMaterial((*it)[i], concat(context, ": materials[", i, "]")));
  }
  if (j.contains("ground_height_m")) {
    double h = 0;
    readNumber(j, "ground_height_m", h, context, -1e7, 1e7, false, false,
               "|ground_height_m| <= 1e7");
    s.groundHeightM = h;
  }
  readNumber(j, "ground_tolerance_m", s.groundToleranceM, context, 0, 1e4, false, false,
             "0 <= ground_tolerance_m <= 1e4");
  if (auto it = j.find("origin_m"); it != j.end()) {
    if (!it->is_array() || it->size() != 3 || !(*it)[0].is_number() || !(*it)[1].is_number() ||
        !(*it)[2].is_number())
      throw Error(concat(context, ": key 'origin_m': expected a list of 3 numbers"));
    std::array<double, 3> o{};
    for (int k = 0; k < 3; ++k) {
      o[k] = (*it)[k].get<double>();
      if (!(std::abs(o[k]) <= 1e12))
        throw Error(concat(context, ": key 'origin_m': ", o[k], " is out of range (|x| <= 1e12)"));
    }
    s.originM = o;
  }
  readInt(j, "ground_material", s.groundMaterial, context, 0,
          static_cast<int>(s.materials.size()) - 1, "an index into materials");
  const int gridKeys = int(j.contains("rows")) + int(j.contains("cols")) +
                       int(j.contains("azimuth0_m")) + int(j.contains("range0_m"));
  if (gridKeys != 0 && gridKeys != 4)
    throw Error(concat(context, ": keys 'rows', 'cols', 'azimuth0_m', 'range0_m' go together"));
  if (gridKeys == 4) {
    int rows = 0, cols = 0;
    readInt(j, "rows", rows, context, 1, 1 << 20, "1 <= rows <= 1048576");
    readInt(j, "cols", cols, context, 1, 1 << 20, "1 <= cols <= 1048576");
    double a0 = 0, r0 = 0;
    readNumber(j, "azimuth0_m", a0, context, -1e12, 1e12, false, false, "finite");
    readNumber(j, "range0_m", r0, context, -1e12, 1e12, false, false, "finite");
    s.rows = rows;
    s.cols = cols;
    s.azimuth0M = a0;
    s.range0M = r0;
  }
  readNumber(j, "psf_threshold", s.psfThreshold, context, 0, INFINITY, false, true,
             "psf_threshold >= 0");
  if (j.contains("azimuth_resolution_m")) {
    double v = 0;
    readNumber(j, "azimuth_resolution_m", v, context, 0, 1e6, true, false, "> 0");
    s.azimuthResolutionM = v;
  }
  if (j.contains("range_resolution_m")) {
    double v = 0;
    readNumber(j, "range_resolution_m", v, context, 0, 1e6, true, false, "> 0");
    s.rangeResolutionM = v;
  }
  readInt(j, "psf_half_width", s.psfHalfWidth, context, 1, 256, "1 <= psf_half_width <= 256");
  if (readOptional(j, "psf_window", text, context)) {
    if (text != "none" && text != "hamming")
      throw Error(
          concat(context, ": key 'psf_window': '", text, "' is not \"none\" or \"hamming\""));
    s.psfWindow = text;
  }
  if (readOptional(j, "shadow_method", text, context)) {
    if (text != "gaps" && text != "peel")
      throw Error(
          concat(context, ": key 'shadow_method': '", text, "' is not \"gaps\" or \"peel\""));
    s.shadowMethod = text;
  }
  if (readOptional(j, "psf_position", text, context)) {
    if (text != "subpixel" && text != "pixel")
      throw Error(
          concat(context, ": key 'psf_position': '", text, "' is not \"subpixel\" or \"pixel\""));
    s.psfPosition = text;
  }
  readInt(j, "max_bounces", s.maxBounces, context, 1, 5, "1 <= max_bounces <= 5");
  if (j.contains("max_bounces") && !s.doubleBounce && s.maxBounces > 1)
    throw Error(concat(context, ": key 'max_bounces': ", s.maxBounces,
                       " contradicts 'double_bounce': false (use max_bounces 1)"));
  // One switch for the renderer: double_bounce false is max_bounces 1 and the other way round.
  if (!s.doubleBounce) s.maxBounces = 1;
  if (s.maxBounces == 1) s.doubleBounce = false;
  if (readOptional(j, "bounce_method", text, context)) {
    if (text != "mirror" && text != "traced" && text != "auto")
      throw Error(concat(context, ": key 'bounce_method': '", text,
                         "' is not \"mirror\", \"traced\" or \"auto\""));
    s.bounceMethod = text;
  }
  if (s.bounceMethod == "mirror" && s.bounces() > 2)
    throw Error(concat(context, ": key 'bounce_method': \"mirror\" models the double bounce only; ",
                       "max_bounces ", s.maxBounces, " needs \"traced\" or \"auto\""));
  if (readOptional(j, "summation", text, context)) {
    if (text != "incoherent" && text != "coherent")
      throw Error(
          concat(context, ": key 'summation': '", text, "' is not \"incoherent\" or \"coherent\""));
    s.summation = text;
  }
  std::string comment;
  readOptional(j, "comment", comment, context);
  return s;
}

SensorConfig readSensorFile(const std::string& path) {
  return parseSensor(readJsonFile(path), path);
}

nlohmann::json SensorConfig::toJson() const {
  nlohmann::json j;
  j["incidence_deg"] = incidenceDeg;
  j["heading_deg"] = headingDeg;
  j["look"] = look == LookSide::Right ? "right" : "left";
  if (!band.empty())
    j["band"] = band;
  else
    j["wavelength_m"] = wavelengthM;
  j["azimuth_spacing_m"] = azimuthSpacingM;
  j["range_spacing_m"] = rangeSpacingM;
  j["range"] = range == RangeAxis::Slant ? "slant" : "ground";
  j["looks"] = looks;
  j["seed"] = seed;
  j["oversampling"] = oversampling;
  j["double_bounce"] = doubleBounce;
  j["speckle"] = speckle;
  j["psf"] = psf;
  j["shadow"] = shadow;
  j["shadow_method"] = shadowMethod;
  j["max_bounces"] = maxBounces;
  j["bounce_method"] = bounceMethod;
  j["summation"] = summation;
  j["materials"] = nlohmann::json::array();
  for (const auto& m : materials)
    j["materials"].push_back(
        {{"k", m.k}, {"b", m.b}, {"s", m.s}, {"r", m.r}, {"dominant", m.dominant}});
  if (groundHeightM) j["ground_height_m"] = *groundHeightM;
  j["ground_tolerance_m"] = groundToleranceM;
  j["ground_material"] = groundMaterial;
  if (originM) j["origin_m"] = *originM;
  if (rows) {
    j["rows"] = *rows;
    j["cols"] = *cols;
    j["azimuth0_m"] = *azimuth0M;
    j["range0_m"] = *range0M;
  }
  if (psf) {
    j["psf_threshold"] = psfThreshold;
    if (azimuthResolutionM) j["azimuth_resolution_m"] = *azimuthResolutionM;
    if (rangeResolutionM) j["range_resolution_m"] = *rangeResolutionM;
    j["psf_half_width"] = psfHalfWidth;
    j["psf_window"] = psfWindow;
    j["psf_position"] = psfPosition;
  }
  return j;
}

SarGeometry::SarGeometry(const SensorConfig& s) {
  theta = s.incidenceDeg * kDeg;
  const double psi = s.headingDeg * kDeg;
  f = {std::sin(psi), std::cos(psi), 0.0};
  const double side = s.look == LookSide::Right ? 1.0 : -1.0;
  l = {side * std::cos(psi), -side * std::sin(psi), 0.0};
  const double st = std::sin(theta), ct = std::cos(theta);
  u = {-st * l[0], -st * l[1], ct};
  // Elevation: the direction in the view plane (perpendicular to f and u) along which the visible
  // ground's range grows; a facet whose normal has n.e < 0 lies over (its range falls as it rises).
  e = {ct * l[0], ct * l[1], st};
  rangeScale = s.range == RangeAxis::Slant ? 1.0 : 1.0 / st;
}

}  // namespace lisar
