#include "lisar/simulate/psf.hpp"

#include <cmath>

#include "lisar/core/error.hpp"

namespace lisar {

std::vector<double> psfWeights(double resolutionPx, int halfWidth, bool hamming) {
  std::vector<double> w(std::size_t(2 * halfWidth + 1));
  double sum = 0;
  for (int i = -halfWidth; i <= halfWidth; ++i) {
    const double x = M_PI * i / resolutionPx;
    double v = i == 0 ? 1.0 : std::pow(std::sin(x) / x, 2);
    if (hamming) v *= 0.54 + 0.46 * std::cos(M_PI * i / (halfWidth + 1));
    w[std::size_t(i + halfWidth)] = v;
    sum += v;
  }
  for (double& v : w) v /= sum;
  return w;
}

void applyPsf(int rows, int cols, const std::vector<float>& reference,
              const std::vector<std::vector<float>*>& layers, const PsfOptions& o) {
  const std::size_t n = std::size_t(rows) * cols;
  LISAR_CHECK(reference.size() == n);
  const auto wa = psfWeights(o.azimuthResolutionPx, o.halfWidth, o.hamming);
  const auto wr = psfWeights(o.rangeResolutionPx, o.halfWidth, o.hamming);
  const int h = o.halfWidth;
  for (std::vector<float>* layer : layers) {
    LISAR_CHECK(layer->size() == n);
    std::vector<double> out(layer->begin(), layer->end());
    for (int r = 0; r < rows; ++r)
      for (int c = 0; c < cols; ++c) {
        const std::size_t i = std::size_t(r) * cols + c;
        if (!(reference[i] > o.threshold)) continue;
        // Weights falling outside the image are renormalised away: energy stays in the image.
        double inside = 0;
        for (int dy = -h; dy <= h; ++dy)
          for (int dx = -h; dx <= h; ++dx)
            if (r + dy >= 0 && r + dy < rows && c + dx >= 0 && c + dx < cols)
              inside += wa[dy + h] * wr[dx + h];
        const double v = (*layer)[i];
        out[i] -= v;
        for (int dy = -h; dy <= h; ++dy)
          for (int dx = -h; dx <= h; ++dx)
            if (r + dy >= 0 && r + dy < rows && c + dx >= 0 && c + dx < cols)
              out[std::size_t(r + dy) * cols + c + dx] += v * wa[dy + h] * wr[dx + h] / inside;
      }
    for (std::size_t i = 0; i < n; ++i) (*layer)[i] = static_cast<float>(out[i]);
  }
}

}  // namespace lisar
