#include "lisar/report/quicklook.hpp"

#include <algorithm>
#include <cmath>
#include <iterator>
#include <tuple>

#include "lisar/core/atomic_file.hpp"
#include "lisar/core/error.hpp"
#include "lisar/core/json_options.hpp"

namespace lisar::report {

namespace fs = std::filesystem;

namespace {
constexpr double kSunAzimuthDeg = 315, kSunElevationDeg = 45;

bool startsWith(const std::string& s, const std::string& prefix) {
  return s.compare(0, prefix.size(), prefix) == 0;
}
}  // namespace

QuicklookRecipe recipeFor(const fs::path& raster) {
  const std::string stem = raster.stem().string();
  // Band maps follow the bands' order (X, C, S, L, P), each band's classes before its materials.
  auto bandRank = [](const std::string& band) {
    const auto at = std::string("XCSLP").find(band);
    return band.size() == 1 && at != std::string::npos ? int(at) : 5;
  };
  using S = QuicklookStyle;
  if (stem == "dtm") return {S::TintedHillshade, "height", "terrain model (DTM)", 0};
  if (stem == "dsm") return {S::TintedHillshade, "height", "surface model (DSM)", 1};
  if (stem == "geocoded")
    return {S::Backscatter, "backscatter_db", "geocoded backscatter with layover and shadow", 2};
  if (stem == "sigma_h") return {S::Scalar, "sigma_h", "RMS height sigma_h", 3};
  if (stem == "sigma_h_robust") return {S::Scalar, "sigma_h", "robust RMS height (MAD)", 4};
  if (startsWith(stem, "class_"))
    return {S::Categorical, "classes", "roughness classes, " + stem.substr(6) + " band",
            10 + 2 * bandRank(stem.substr(6))};
  if (startsWith(stem, "material_"))
    return {S::Categorical, "materials", "materials, " + stem.substr(9) + " band",
            11 + 2 * bandRank(stem.substr(9))};
  if (stem == "multi_return_share") return {S::Scalar, "share", "multi-return share", 30};
  if (stem == "first_last_mean") return {S::Scalar, "first_last", "first - last return, mean", 31};
  if (stem == "first_last_max") return {S::Scalar, "first_last", "first - last return, max", 32};
  if (stem == "canopy_height") return {S::Scalar, "canopy_height", "canopy height", 33};
  if (stem == "point_count") return {S::Scalar, "point_count", "points per region", 34};
  return {S::Scalar, "stretched", stem, 100};
}

std::vector<float> hillshade(const RasterF& h) {
  const float nan = std::numeric_limits<float>::quiet_NaN();
  std::vector<float> shade(h.values.size(), nan);
  const double az = kSunAzimuthDeg * M_PI / 180, el = kSunElevationDeg * M_PI / 180;
  const double sx = std::sin(az) * std::cos(el), sy = std::cos(az) * std::cos(el),
               sz = std::sin(el);
  auto valid = [&](int c, int r) { return h.inside(c, r) && !h.isNodata(h.at(c, r)); };
  // d z / d index along one axis: central where both neighbours exist, one-sided otherwise.
  auto derivative = [&](int c, int r, int dc, int dr) {
    const bool before = valid(c - dc, r - dr), after = valid(c + dc, r + dr);
    if (before && after) return (h.at(c + dc, r + dr) - h.at(c - dc, r - dr)) / 2.0;
    if (after) return double(h.at(c + dc, r + dr) - h.at(c, r));
    if (before) return double(h.at(c, r) - h.at(c - dc, r - dr));
    return 0.0;
  };
  for (int r = 0; r < h.rows; ++r)
    for (int c = 0; c < h.cols; ++c) {
      if (!valid(c, r)) continue;
      // World gradient from index derivatives (a south-up or east-left raster works too).
      const double p = derivative(c, r, 1, 0) / h.transform.t[1];
      const double q = derivative(c, r, 0, 1) / h.transform.t[5];
      const double n = std::sqrt(1 + p * p + q * q);
      shade[std::size_t(r) * h.cols + c] = float(std::max(0.0, (-p * sx - q * sy + sz) / n));
    }
  return shade;
}

std::pair<double, double> percentileLimits(const std::vector<float>& values, const RasterF& like) {
  std::vector<float> v;
  v.reserve(values.size());
  for (float x : values)
    if (!like.isNodata(x) && std::isfinite(x)) v.push_back(x);
  if (v.empty()) return {0.0, 1.0};
  auto at = [&](double q) {
    const auto k = static_cast<std::ptrdiff_t>(std::lround(q * double(v.size() - 1)));
    std::nth_element(v.begin(), v.begin() + k, v.end());
    return double(v[std::size_t(k)]);
  };
  return {at(0.01), at(0.99)};
}

RgbaImage renderQuicklook(const std::vector<RasterF>& bands, const QuicklookRecipe& recipe,
                          double* loOut, double* hiOut) {
  LISAR_CHECK(!bands.empty());
  const RasterF& r = bands[0];
  const ColourScale& scale = colourScale(recipe.scale);
  double lo = scale.min, hi = scale.max;
  if (scale.limitsFromData) std::tie(lo, hi) = percentileLimits(r.values, r);
  if (loOut) *loOut = lo;
  if (hiOut) *hiOut = hi;
  std::vector<float> shade;
  if (recipe.style == QuicklookStyle::TintedHillshade) shade = hillshade(r);
  const bool backscatter = recipe.style == QuicklookStyle::Backscatter;
  LISAR_CHECK(!backscatter || bands.size() >= 3);
  RgbaImage img;
  img.width = r.cols;
  img.height = r.rows;
  img.rgba.assign(std::size_t(r.cols) * r.rows * 4, 0);
  // North up: a raster stored south-up (or east-left) is flipped on output.
  const bool flipRows = r.transform.t[5] > 0, flipCols = r.transform.t[1] < 0;
  for (int row = 0; row < r.rows; ++row)
    for (int col = 0; col < r.cols; ++col) {
      const std::size_t i = std::size_t(row) * r.cols + col;
      const int outRow = flipRows ? r.rows - 1 - row : row;
      const int outCol = flipCols ? r.cols - 1 - col : col;
      std::uint8_t* px = &img.rgba[(std::size_t(outRow) * r.cols + outCol) * 4];
      const float v = r.values[i];
      const bool valid = !r.isNodata(v) && std::isfinite(v);
      double rgb[3] = {0, 0, 0};
      double alpha = 0;
      if (backscatter) {
        // Zero power (no dB) under a layover or shadow share is black beneath the overlay.
        const float layover = bands[1].values[i], shadow = bands[2].values[i];
        const bool overlays = std::isfinite(layover) || std::isfinite(shadow);
        if (!valid && !overlays) continue;
        if (valid) {
          const Rgb g = scale.at(scale.position(v, lo, hi));
          rgb[0] = g.r, rgb[1] = g.g, rgb[2] = g.b;
        }
        alpha = 1;
        for (const auto& [share, overlay] :
             {std::pair{layover, &layoverOverlay()}, std::pair{shadow, &shadowOverlay()}}) {
          if (!(share > 0)) continue;
          const double a = overlay->alpha * std::min(1.0f, share);
          const Rgb& o = overlay->colour;
          rgb[0] += a * (o.r - rgb[0]), rgb[1] += a * (o.g - rgb[1]), rgb[2] += a * (o.b - rgb[2]);
        }
      } else {
        if (!valid) continue;
        const auto colour = scale.colourOf(v, lo, hi);
        if (!colour) continue;  // a value the categorical scale does not know: transparent
        rgb[0] = colour->r, rgb[1] = colour->g, rgb[2] = colour->b;
        alpha = 1;
        if (!shade.empty()) {
          // Flat ground keeps the height colour; slopes facing the sun brighten, others darken.
          const double f = std::clamp(
              0.25 + 0.75 * shade[i] / std::sin(kSunElevationDeg * M_PI / 180), 0.0, 1.3);
          for (double& c : rgb) c *= f;
        }
      }
      for (int k = 0; k < 3; ++k) px[k] = std::uint8_t(std::lround(std::clamp(rgb[k], 0.0, 255.0)));
      px[3] = std::uint8_t(std::lround(255 * alpha));
    }
  return img;
}

nlohmann::json QuicklookEntry::toJson() const {
  return {{"raster", raster}, {"png", png}, {"title", title}, {"scale", scale},
          {"lo", lo},         {"hi", hi},   {"cols", cols},   {"rows", rows}};
}

QuicklookEntry QuicklookEntry::fromJson(const nlohmann::json& j) {
  QuicklookEntry e;
  e.raster = j.at("raster");
  e.png = j.at("png");
  e.title = j.at("title");
  e.scale = j.at("scale");
  e.lo = j.at("lo");
  e.hi = j.at("hi");
  e.cols = j.at("cols");
  e.rows = j.at("rows");
  return e;
}

std::vector<fs::path> mapRasters(const fs::path& dir) {
  std::vector<fs::path> out;
  std::error_code ec;
  for (auto it = fs::recursive_directory_iterator(dir, ec); !ec && it != fs::end(it);
       it.increment(ec)) {
    const std::string name = it->path().filename().string();
    if (it->is_directory() && !name.empty() && name[0] == '.') {
      it.disable_recursion_pending();
      continue;
    }
    // Temporary files of an atomic output in flight are not maps.
    if (it->is_regular_file() && it->path().extension() == ".tif" &&
        name.find(".tmp") == std::string::npos)
      out.push_back(it->path());
  }
  std::sort(out.begin(), out.end());
  return out;
}

fs::path quicklookPath(const fs::path& raster) {
  return fs::path(raster).replace_extension(".png");
}

QuicklookEntry writeQuicklook(const fs::path& raster, const fs::path& root) {
  const QuicklookRecipe recipe = recipeFor(raster);
  std::vector<RasterF> bands{readRasterF(raster, 1, false)};
  if (recipe.style == QuicklookStyle::Backscatter) {
    bands.push_back(readRasterF(raster, 2, false));
    bands.push_back(readRasterF(raster, 3, false));
  }
  QuicklookEntry e;
  const RgbaImage image = renderQuicklook(bands, recipe, &e.lo, &e.hi);
  const fs::path png = quicklookPath(raster);
  writeRgbaPng(png, image);
  e.raster = raster.lexically_relative(root).generic_string();
  e.png = png.lexically_relative(root).generic_string();
  e.title = recipe.title;
  e.scale = recipe.scale;
  e.cols = image.width;
  e.rows = image.height;
  return e;
}

std::vector<QuicklookEntry> writeQuicklooks(const fs::path& dir) {
  std::vector<QuicklookEntry> entries;
  nlohmann::json index = nlohmann::json::array();
  std::vector<fs::path> rasters = mapRasters(dir);
  // Report order: the run's own maps by recipe rank, those of subfolders such as synth/truth/
  // after them (a map two folders deep is reference material, not a product).
  auto key = [&](const fs::path& p) {
    const fs::path relative = p.lexically_relative(dir);
    const auto depth = std::distance(relative.begin(), relative.end());
    return std::tuple(depth > 2, recipeFor(p).rank, p);
  };
  std::stable_sort(rasters.begin(), rasters.end(),
                   [&](const fs::path& a, const fs::path& b) { return key(a) < key(b); });
  for (const fs::path& raster : rasters) {
    entries.push_back(writeQuicklook(raster, dir));
    index.push_back(entries.back().toJson());
  }
  writeFileAtomic(dir / "quicklooks.json", nlohmann::json{{"quicklooks", index}}.dump(2) + "\n");
  return entries;
}

std::vector<QuicklookEntry> readQuicklookIndex(const fs::path& dir) {
  std::vector<QuicklookEntry> entries;
  const fs::path file = dir / "quicklooks.json";
  if (!fs::exists(file)) return entries;
  const nlohmann::json doc = readJsonFile(file.string());
  try {
    for (const nlohmann::json& j : doc.at("quicklooks"))
      entries.push_back(QuicklookEntry::fromJson(j));
  } catch (const nlohmann::json::exception& e) {
    throw Error(concat(file.string(), ": ", e.what()));
  }
  return entries;
}

}  // namespace lisar::report
