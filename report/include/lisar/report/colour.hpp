#pragma once
// Colour scales of the quicklooks and of the report's legends, as data in one place: the colours,
// the kind of axis and the limits of every map lisar draws. The PNG writer and the SVG legend read
// the same ColourScale, so a legend always matches its picture.
//
// Limits are fixed where two runs should compare by eye (sigma_h 0.01-10 m on a log axis, shares
// 0-1, backscatter -25..+5 dB); heights take the raster's own 1st-99th percentile, since terrain
// heights differ by hundreds of metres between cities (the legend prints the limits used).
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

namespace lisar::report {

struct Rgb {
  std::uint8_t r = 0, g = 0, b = 0;
  bool operator==(const Rgb&) const = default;
};

enum class ScaleKind { Linear, Log10, Categorical };

struct Category {
  int value;          // raster value
  std::string label;  // legend text
  Rgb colour;
};

struct ColourScale {
  std::string id;
  std::string title;  // legend heading, with the unit
  ScaleKind kind = ScaleKind::Linear;
  double min = 0, max = 1;      // fixed limits (continuous scales)
  bool limitsFromData = false;  // 1st-99th percentile of the raster instead of min/max
  std::vector<Rgb> stops;       // evenly spaced along the axis, first at min, last at max
  std::vector<Category> categories;
  std::string note;  // how the limits were chosen (shown under the legend)

  // Position of a value on the axis in [0, 1] (clamped; log axis for Log10), within [lo, hi].
  double position(double value, double lo, double hi) const;
  // Colour at a position in [0, 1]: linear between neighbouring stops.
  Rgb at(double t) const;
  // Colour of a raster value with limits lo..hi; nullopt for a category the scale lacks.
  std::optional<Rgb> colourOf(double value, double lo, double hi) const;
  // Tick values for a legend between lo and hi: decades on a log axis, 1-2-5 steps otherwise.
  std::vector<double> ticks(double lo, double hi) const;
};

// Every scale by id: height, sigma_h, first_last, canopy_height, point_count, share,
// backscatter_db, classes, materials, stretched. An unknown id is a LISAR_CHECK failure.
const ColourScale& colourScale(const std::string& id);
const std::vector<ColourScale>& colourScales();

// Semi-transparent overlays of the backscatter maps (alpha at a share of 1).
struct Overlay {
  std::string label;
  Rgb colour;
  double alpha;
};
const Overlay& layoverOverlay();
const Overlay& shadowOverlay();

// "#rrggbb".
std::string hex(const Rgb& c);
// A tick label: %g with up to 6 significant digits (10000, not 1e+04).
std::string tickLabel(double value);

}  // namespace lisar::report
