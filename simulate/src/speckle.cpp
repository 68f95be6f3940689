#include "lisar/simulate/speckle.hpp"

#include <algorithm>
#include <cmath>

#include "lisar/core/error.hpp"

namespace lisar {

namespace {
std::uint64_t splitmix64(std::uint64_t x) {
  x += 0x9E3779B97F4A7C15ull;
  x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ull;
  x = (x ^ (x >> 27)) * 0x94D049BB133111EBull;
  return x ^ (x >> 31);
}
}  // namespace

std::pair<double, double> counterNormals(std::uint64_t seed, std::uint64_t pixel,
                                         std::uint32_t look) {
  // Chained hashing keeps (seed, pixel, look) triples apart: no linear combination collides.
  const std::uint64_t h = splitmix64(splitmix64(splitmix64(seed) ^ pixel) ^ look);
  // Two 32-bit uniforms in (0, 1] and [0, 1).
  const double u1 = (static_cast<double>(h >> 32) + 1.0) / 4294967296.0;
  const double u2 = static_cast<double>(h & 0xFFFFFFFFull) / 4294967296.0;
  const double radius = std::sqrt(-2.0 * std::log(u1));
  return {radius * std::cos(2 * M_PI * u2), radius * std::sin(2 * M_PI * u2)};
}

void applySpeckle(const std::vector<float>& total, const std::vector<float>& dominant, int looks,
                  std::uint64_t seed, std::vector<float>& intensity) {
  LISAR_CHECK(total.size() == dominant.size() && looks >= 1);
  intensity.resize(total.size());
  for (std::size_t i = 0; i < total.size(); ++i) {
    const double all = std::max(0.0, double(total[i]));
    const double c = std::clamp(double(dominant[i]), 0.0, all), d = all - c;
    const double sc = std::sqrt(c), sd = std::sqrt(d / 2);
    double sum = 0;
    for (int look = 0; look < looks; ++look) {
      const auto [n1, n2] = counterNormals(seed, i, static_cast<std::uint32_t>(look));
      const double re = sc + sd * n1, im = sd * n2;
      sum += re * re + im * im;
    }
    intensity[i] = static_cast<float>(sum / looks);
  }
}

}  // namespace lisar
