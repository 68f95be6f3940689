#include "lisar/report/colour.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "lisar/core/error.hpp"
#include "lisar/roughness/bands.hpp"

namespace lisar::report {

namespace {

Rgb fromHex(unsigned v) {
  return {std::uint8_t(v >> 16), std::uint8_t((v >> 8) & 0xff), std::uint8_t(v & 0xff)};
}
std::vector<Rgb> fromHex(std::initializer_list<unsigned> list) {
  std::vector<Rgb> out;
  for (unsigned v : list) out.push_back(fromHex(v));
  return out;
}

// matplotlib's viridis and magma at 0, 0.1, ..., 1 (perceptually uniform, colour-blind safe).
const std::vector<Rgb> kViridis =
    fromHex({0x440154, 0x482475, 0x414487, 0x355f8d, 0x2a788e, 0x21918c, 0x22a884, 0x44bf70,
             0x7ad151, 0xbddf26, 0xfde725});
const std::vector<Rgb> kMagma = fromHex({0x000004, 0x140e36, 0x3b0f70, 0x641a80, 0x8c2981, 0xb73779,
                                         0xde4968, 0xf7705c, 0xfe9f6d, 0xfecf92, 0xfcfdbf});
// ColorBrewer Greens (9 classes), light to dark.
const std::vector<Rgb> kGreens = fromHex(
    {0xf7fcf5, 0xe5f5e0, 0xc7e9c0, 0xa1d99b, 0x74c476, 0x41ab5d, 0x238b45, 0x006d2c, 0x00441b});
// Hypsometric tint: lowland green, yellow, brown, pale summit (multiplied by the hillshade).
const std::vector<Rgb> kTerrain =
    fromHex({0x3d8b4a, 0x8fbf5a, 0xd8d682, 0xe6c27a, 0xc39160, 0x9c6b4a, 0xf2eee8});
const std::vector<Rgb> kGrey = fromHex({0x000000, 0xffffff});

// The band classes, the same colours in every band (class_<band>.tif values).
const Rgb kSmooth = fromHex(0x2c7bb6), kIntermediate = fromHex(0xfdb863),
          kRough = fromHex(0xd7191c), kBelowNoise = fromHex(0xb0b0b0),
          kVegetation = fromHex(0x1a9641), kNoEstimate = fromHex(0x7f7f7f);

std::vector<ColourScale> makeScales() {
  using roughness::SurfaceClass;
  std::vector<ColourScale> s;
  ColourScale height{"height", "height (m)", ScaleKind::Linear, 0, 1, true, kTerrain, {}, ""};
  height.note =
      "hillshade (sun 315 deg, 45 deg high) tinted by height; limits: the 1st and 99th "
      "percentile of this raster";
  s.push_back(height);
  s.push_back({"sigma_h",
               "sigma_h, RMS height (m)",
               ScaleKind::Log10,
               0.01,
               10,
               false,
               kViridis,
               {},
               "fixed limits 0.01-10 m, log axis (the same in every run)"});
  s.push_back({"first_last",
               "first - last return (m)",
               ScaleKind::Linear,
               0,
               20,
               false,
               kViridis,
               {},
               "fixed limits 0-20 m"});
  s.push_back({"canopy_height",
               "canopy height (m)",
               ScaleKind::Linear,
               0,
               30,
               false,
               kGreens,
               {},
               "fixed limits 0-30 m"});
  s.push_back({"point_count",
               "points per region",
               ScaleKind::Log10,
               1,
               10000,
               false,
               kViridis,
               {},
               "fixed limits 1-10000, log axis"});
  s.push_back({"share",
               "multi-return share",
               ScaleKind::Linear,
               0,
               1,
               false,
               kMagma,
               {},
               "fixed limits 0-1: share of the pulses with more than one return"});
  s.push_back({"backscatter_db",
               "backscatter beta0 (dB)",
               ScaleKind::Linear,
               -25,
               5,
               false,
               kGrey,
               {},
               "fixed limits -25..+5 dB"});
  auto name = [](SurfaceClass c) { return std::string(roughness::surfaceClassName(c)); };
  s.push_back(
      {"classes",
       "roughness class at the band",
       ScaleKind::Categorical,
       0,
       0,
       false,
       {},
       {{int(SurfaceClass::Smooth), name(SurfaceClass::Smooth), kSmooth},
        {int(SurfaceClass::Intermediate), name(SurfaceClass::Intermediate), kIntermediate},
        {int(SurfaceClass::Rough), name(SurfaceClass::Rough), kRough},
        {int(SurfaceClass::BelowNoiseFloor), name(SurfaceClass::BelowNoiseFloor), kBelowNoise}},
       "Fraunhofer (smooth) and Rayleigh (rough) criteria at the band; transparent: no "
       "estimate"});
  // Material ids of material_<band>.tif, named as in the roughness module's table.
  const Rgb materialColour[] = {kNoEstimate, kSmooth, kIntermediate, kRough, kVegetation};
  ColourScale materials{"materials",
                        "renderer material",
                        ScaleKind::Categorical,
                        0,
                        0,
                        false,
                        {},
                        {},
                        "material ids of materials.json; transparent: nodata (255)"};
  const auto& table = roughness::roughnessMaterials();
  for (std::size_t i = 0; i < table.size() && i < std::size(materialColour); ++i)
    materials.categories.push_back({int(i), table[i].name, materialColour[i]});
  s.push_back(materials);
  s.push_back({"stretched",
               "value",
               ScaleKind::Linear,
               0,
               1,
               true,
               kViridis,
               {},
               "limits: the 1st and 99th percentile of this raster"});
  return s;
}

}  // namespace

double ColourScale::position(double value, double lo, double hi) const {
  double t;
  if (kind == ScaleKind::Log10) {
    const double l = std::log10(std::max(lo, 1e-300)), h = std::log10(std::max(hi, 1e-300));
    t = value > 0 ? (std::log10(value) - l) / (h - l) : 0.0;
  } else {
    t = (value - lo) / (hi - lo);
  }
  if (!(hi > lo)) t = 0.5;  // a constant raster: the middle of the scale
  return std::clamp(t, 0.0, 1.0);
}

Rgb ColourScale::at(double t) const {
  LISAR_CHECK(!stops.empty());
  if (stops.size() == 1) return stops[0];
  const double x = std::clamp(t, 0.0, 1.0) * double(stops.size() - 1);
  const std::size_t i = std::min(std::size_t(x), stops.size() - 2);
  const double f = x - double(i);
  auto mix = [f](std::uint8_t a, std::uint8_t b) {
    return std::uint8_t(std::lround(a + f * (double(b) - double(a))));
  };
  const Rgb &a = stops[i], &b = stops[i + 1];
  return {mix(a.r, b.r), mix(a.g, b.g), mix(a.b, b.b)};
}

std::optional<Rgb> ColourScale::colourOf(double value, double lo, double hi) const {
  if (kind == ScaleKind::Categorical) {
    for (const Category& c : categories)
      if (double(c.value) == value) return c.colour;
    return std::nullopt;
  }
  return at(position(value, lo, hi));
}

std::vector<double> ColourScale::ticks(double lo, double hi) const {
  std::vector<double> out;
  if (kind == ScaleKind::Categorical || !(hi > lo)) return out;
  if (kind == ScaleKind::Log10 && lo > 0) {
    for (double d = std::pow(10.0, std::ceil(std::log10(lo) - 1e-9)); d <= hi * (1 + 1e-9); d *= 10)
      out.push_back(d);
    return out;
  }
  // About five ticks on a 1-2-5 step.
  const double raw = (hi - lo) / 5, mag = std::pow(10.0, std::floor(std::log10(raw)));
  const double step = raw / mag < 1.5   ? mag
                      : raw / mag < 3.5 ? 2 * mag
                      : raw / mag < 7.5 ? 5 * mag
                                        : 10 * mag;
  for (double v = std::ceil(lo / step - 1e-9) * step; v <= hi + 1e-9 * step; v += step)
    out.push_back(std::abs(v) < 1e-12 * step ? 0.0 : v);
  return out;
}

const std::vector<ColourScale>& colourScales() {
  static const std::vector<ColourScale> scales = makeScales();
  return scales;
}

const ColourScale& colourScale(const std::string& id) {
  for (const ColourScale& s : colourScales())
    if (s.id == id) return s;
  LISAR_CHECK_MSG(false, "unknown colour scale " + id);
}

const Overlay& layoverOverlay() {
  static const Overlay o{"layover", fromHex(0xff7f00), 0.55};
  return o;
}
const Overlay& shadowOverlay() {
  static const Overlay o{"shadow", fromHex(0x3060ff), 0.55};
  return o;
}

std::string hex(const Rgb& c) {
  char buf[8];
  std::snprintf(buf, sizeof buf, "#%02x%02x%02x", c.r, c.g, c.b);
  return buf;
}

std::string tickLabel(double value) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.6g", value);
  return buf;
}

}  // namespace lisar::report
