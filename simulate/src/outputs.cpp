#include "lisar/simulate/outputs.hpp"

#include <png.h>

#include <algorithm>
#include <cmath>
#include <fstream>

#include "lisar/core/atomic_file.hpp"
#include "lisar/core/error.hpp"
#include "lisar/core/raster.hpp"

namespace lisar {

QuicklookStretch writeQuicklookPng(const std::filesystem::path& path, int rows, int cols,
                                   const std::vector<float>& values) {
  std::vector<float> db;
  db.reserve(values.size());
  for (float v : values)
    if (v > 0 && std::isfinite(v)) db.push_back(10.f * std::log10(v));
  QuicklookStretch stretch;
  if (!db.empty()) {
    // Black at the 2nd percentile, white at the 99.5th: robust to a few very bright scatterers.
    auto at = [&](double q) {
      const auto k = static_cast<std::size_t>(q * double(db.size() - 1));
      std::nth_element(db.begin(), db.begin() + static_cast<std::ptrdiff_t>(k), db.end());
      return double(db[k]);
    };
    stretch.minDb = at(0.02);
    stretch.maxDb = at(0.995);
  }
  if (stretch.maxDb <= stretch.minDb) stretch.maxDb = stretch.minDb + 1.0;
  std::vector<unsigned char> pixels(values.size(), 0);
  for (std::size_t i = 0; i < values.size(); ++i) {
    const float v = values[i];
    if (!(v > 0) || !std::isfinite(v)) continue;
    const double t = (10.0 * std::log10(v) - stretch.minDb) / (stretch.maxDb - stretch.minDb);
    pixels[i] = static_cast<unsigned char>(std::lround(255.0 * std::clamp(t, 0.0, 1.0)));
  }
  AtomicOutput out(path);
  png_image image{};
  image.version = PNG_IMAGE_VERSION;
  image.width = static_cast<png_uint_32>(cols);
  image.height = static_cast<png_uint_32>(rows);
  image.format = PNG_FORMAT_GRAY;
  if (!png_image_write_to_file(&image, out.tempPath().c_str(), 0, pixels.data(), cols, nullptr))
    throw Error(concat(path.string(), ": cannot write PNG: ", image.message));
  out.commit();
  return stretch;
}

nlohmann::json simulationMetadata(const SarImage& image, const SensorConfig& sensor,
                                  const RenderStats& stats, const QuicklookStretch& stretch) {
  const SarGeometry g(sensor);
  const bool slant = sensor.range == RangeAxis::Slant;
  nlohmann::json j;
  j["version"] = LISAR_VERSION;
  j["renderer"] = stats.renderer;
  j["sensor"] = sensor.toJson();
  j["grid"] = image.grid.toJson();
  j["axes"] = {
      {"rows", "azimuth: a = f.P, increasing with the row; f = (sin heading, cos heading, 0)"},
      {"cols", slant ? "slant range: -u.P, increasing with the column"
                     : "ground range: -u.P / sin(incidence), increasing with the column"},
      {"f", g.f},
      {"u", g.u},
      {"l", g.l},
      {"P", "mesh coordinates (x east, y north, z up, metres)"}};
  j["units"] = {
      {"intensity", slant ? "radar brightness beta0 (linear power / slant-range cell area)"
                          : "linear power / ground-range cell area (sigma0 for flat ground)"},
      {"single", "as intensity, single bounce, without speckle"},
      {"double", "as intensity, double bounce (both reciprocal orders), without speckle"},
      {"triple", "as intensity, traced bounce level 3 (only when max_bounces >= 3)"},
      {"bounce4", "as intensity, traced bounce level 4 (only when max_bounces >= 4)"},
      {"bounce5", "as intensity, traced bounce level 5 (only when max_bounces = 5)"},
      {"shadow", "share of the cell [0, 1]"},
      {"layover", "share of the cell [0, 1]"},
      {"incidence", "degrees (NaN: no visible surface)"},
      {"height", "metres, mesh z (NaN: no visible surface)"},
      {"count", "sensor-view samples"}};
  j["quicklook"] = {{"file", "quicklook.png"},
                    {"stretch",
                     "10 log10(intensity), linear from black at the 2nd to white at "
                     "the 99.5th percentile of the positive pixels; zero pixels black"},
                    {"min_db", stretch.minDb},
                    {"max_db", stretch.maxDb}};
  j["statistics"] = stats.toJson();
  // The multi-bounce summary at the top level (also in statistics): power x cell area per
  // bounce level, index 0 = single bounce, and the method that produced them.
  j["energy_per_bounce"] = stats.energyPerBounce;
  j["bounce_method"] = {{"method", stats.bounceMethod},
                        {"reason", stats.bounceReason},
                        {"summation", sensor.summation},
                        {"max_bounces", sensor.bounces()}};
  return j;
}

void writeSimulationOutputs(const std::filesystem::path& dir, const SarImage& image,
                            const SensorConfig& sensor, const RenderStats& stats) {
  ensureDirectory(dir);
  const int rows = image.grid.rows, cols = image.grid.cols;
  // `double` is always written (zero without double bounce: tiles of one batch share their
  // channels); the traced levels only when max_bounces reaches them.
  std::vector<ExrLayer> channels = {{"intensity", image.intensity.data()},
                                    {"single", image.single.data()},
                                    {"double", image.doubles.data()}};
  const char* traced[] = {"triple", "bounce4", "bounce5"};
  for (int level = 3; level <= 5; ++level)
    if (image.bounceLayer(level)->size() == image.grid.cells() && image.grid.cells() > 0)
      channels.push_back({traced[level - 3], image.bounceLayer(level)->data()});
  for (auto [name, data] : std::initializer_list<std::pair<const char*, const float*>>{
           {"shadow", image.shadow.data()},
           {"layover", image.layover.data()},
           {"incidence", image.incidence.data()},
           {"height", image.height.data()},
           {"count", image.count.data()}})
    channels.push_back({name, data});
  writeExr(dir / "image.exr", cols, rows, channels);
  const QuicklookStretch stretch =
      writeQuicklookPng(dir / "quicklook.png", rows, cols, image.intensity);
  writeFileAtomic(dir / "metadata.json",
                  simulationMetadata(image, sensor, stats, stretch).dump(2) + "\n");
}

}  // namespace lisar
