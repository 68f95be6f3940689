#pragma once
// The SAR impulse response for strong scatterers: a pixel whose power exceeds the threshold is
// spread over its neighbours with the intensity response sinc^2(dx / res_a) sinc^2(dy / res_r)
// (sinc(x) = sin(pi x) / (pi x), offsets and resolutions in pixels), optionally Hamming
// windowed, normalised so the pixel's energy is kept. Weaker pixels stay as they are.
//
// Sub-pixel position: given the power-weighted mean position of the pixel's returns within its
// cell (azimuth offset fa in rows, range offset fr in columns, from the cell centre), the
// response is centred there: pixel (r + i, c + j) receives sinc^2((i - fa) / res_a) sinc^2((j -
// fr) / res_r), each factor normalised over its +-halfWidth samples. The sampled sinc^2 keeps its
// energy at any offset (Poisson summation: sum over all integers i of sinc^2((i - f) / res) is
// exactly res for res >= 1), so the normalisation only removes the truncated tails. Zero offsets
// give the whole-pixel response exactly (the same bits).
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
// With `azimuthOffset` and `rangeOffset` (rows x cols, pixels from the cell centre; both or
// neither) the response of each strong pixel is centred at its sub-pixel position.
void applyPsf(int rows, int cols, const std::vector<float>& reference,
              const std::vector<std::vector<float>*>& layers, const PsfOptions& options,
              const std::vector<float>* azimuthOffset = nullptr,
              const std::vector<float>* rangeOffset = nullptr);

// The normalised 1-D weights for pixels -halfWidth..halfWidth of a response centred at `offset`
// (pixels; window and sinc both taken at i - offset).
std::vector<double> psfWeights(double resolutionPx, int halfWidth, bool hamming,
                               double offset = 0.0);

// The unwindowed, unnormalised intensity response sinc^2(x / resolutionPx), x in pixels.
double psfIntensity(double x, double resolutionPx);

}  // namespace lisar
