#pragma once
// The SAR impulse response for strong scatterers: a pixel whose power exceeds the threshold is
// spread over its neighbours with the intensity response sinc^2(dx / res_a) sinc^2(dy / res_r)
// (sinc(x) = sin(pi x) / (pi x), offsets and resolutions in metres), optionally Hamming
// windowed, normalised so the pixel's energy is kept. Weaker pixels stay as they are.
#include <vector>

namespace lisar {

struct PsfOptions {
  double threshold = 1.0;            // linear power
  double azimuthResolutionPx = 1.5;  // resolution / pixel spacing
  double rangeResolutionPx = 1.5;
  int halfWidth = 8;  // pixels on each side
  bool hamming = false;
};

// Applies in place to each layer of `layers` (all rows x cols), deciding strength by `reference`.
void applyPsf(int rows, int cols, const std::vector<float>& reference,
              const std::vector<std::vector<float>*>& layers, const PsfOptions& options);

// The normalised 1-D weights for offsets -halfWidth..halfWidth.
std::vector<double> psfWeights(double resolutionPx, int halfWidth, bool hamming);

}  // namespace lisar
