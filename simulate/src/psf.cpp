#include "lisar/simulate/psf.hpp"

#include <cmath>

#include "lisar/core/error.hpp"

namespace lisar {

double psfIntensity(double x, double resolutionPx) {
  if (x == 0) return 1.0;
  const double a = M_PI * x / resolutionPx;
  return std::pow(std::sin(a) / a, 2);
}

std::vector<double> psfWeights(double resolutionPx, int halfWidth, bool hamming, double offset) {
  std::vector<double> w(std::size_t(2 * halfWidth + 1));
  double sum = 0;
  for (int i = -halfWidth; i <= halfWidth; ++i) {
    const double t = i - offset;
    double v = psfIntensity(t, resolutionPx);
    if (hamming) v *= 0.54 + 0.46 * std::cos(M_PI * t / (halfWidth + 1));
    w[std::size_t(i + halfWidth)] = v;
    sum += v;
  }
  for (double& v : w) v /= sum;
  return w;
}

void applyPsf(int rows, int cols, const std::vector<float>& reference,
              const std::vector<std::vector<float>*>& layers, const PsfOptions& o,
              const std::vector<float>* azimuthOffset, const std::vector<float>* rangeOffset) {
  const std::size_t n = std::size_t(rows) * cols;
  LISAR_CHECK(reference.size() == n);
  LISAR_CHECK((azimuthOffset == nullptr) == (rangeOffset == nullptr));
  LISAR_CHECK(!azimuthOffset || (azimuthOffset->size() == n && rangeOffset->size() == n));
  const auto wa0 = psfWeights(o.azimuthResolutionPx, o.halfWidth, o.hamming);
  const auto wr0 = psfWeights(o.rangeResolutionPx, o.halfWidth, o.hamming);
  const int h = o.halfWidth;
  std::vector<std::vector<double>> out;
  for (std::vector<float>* layer : layers) {
    LISAR_CHECK(layer->size() == n);
    out.emplace_back(layer->begin(), layer->end());
  }
  std::vector<double> waShifted, wrShifted;
  for (int r = 0; r < rows; ++r)
    for (int c = 0; c < cols; ++c) {
      const std::size_t i = std::size_t(r) * cols + c;
      if (!(reference[i] > o.threshold)) continue;
      // The pixel's response, once for all layers.
      const std::vector<double>*wa = &wa0, *wr = &wr0;
      if (azimuthOffset) {
        const double fa = (*azimuthOffset)[i], fr = (*rangeOffset)[i];
        if (fa != 0) {
          waShifted = psfWeights(o.azimuthResolutionPx, h, o.hamming, fa);
          wa = &waShifted;
        }
        if (fr != 0) {
          wrShifted = psfWeights(o.rangeResolutionPx, h, o.hamming, fr);
          wr = &wrShifted;
        }
      }
      // Weights falling outside the image are renormalised away: energy stays in the image.
      double inside = 0;
      for (int dy = -h; dy <= h; ++dy)
        for (int dx = -h; dx <= h; ++dx)
          if (r + dy >= 0 && r + dy < rows && c + dx >= 0 && c + dx < cols)
            inside += (*wa)[dy + h] * (*wr)[dx + h];
      for (std::size_t l = 0; l < layers.size(); ++l) {
        const double v = (*layers[l])[i];
        std::vector<double>& spread = out[l];
        spread[i] -= v;
        for (int dy = -h; dy <= h; ++dy)
          for (int dx = -h; dx <= h; ++dx)
            if (r + dy >= 0 && r + dy < rows && c + dx >= 0 && c + dx < cols)
              spread[std::size_t(r + dy) * cols + c + dx] +=
                  v * (*wa)[dy + h] * (*wr)[dx + h] / inside;
      }
    }
  for (std::size_t l = 0; l < layers.size(); ++l)
    for (std::size_t i = 0; i < n; ++i) (*layers[l])[i] = static_cast<float>(out[l][i]);
}

}  // namespace lisar
