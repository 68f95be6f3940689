#pragma once
// The simulate stage's outputs in DIR: image.exr (channels intensity, single, double, shadow,
// layover, incidence, height, count), quicklook.png (8-bit grey, dB: black at the 2nd, white at
// the 99.5th percentile of the positive pixels' dB, zero pixels black) and metadata.json (sensor,
// grid, axes, units, version, renderer, statistics). Each file is written atomically.
#include <filesystem>
#include <nlohmann/json.hpp>

#include "lisar/simulate/renderer.hpp"

namespace lisar {

struct QuicklookStretch {
  double minDb = 0, maxDb = 0;
};
// dB quicklook of `values` (rows x cols); returns the stretch used.
QuicklookStretch writeQuicklookPng(const std::filesystem::path& path, int rows, int cols,
                                   const std::vector<float>& values);

nlohmann::json simulationMetadata(const SarImage& image, const SensorConfig& sensor,
                                  const RenderStats& stats, const QuicklookStretch& stretch);

void writeSimulationOutputs(const std::filesystem::path& dir, const SarImage& image,
                            const SensorConfig& sensor, const RenderStats& stats);

}  // namespace lisar
