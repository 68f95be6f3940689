#pragma once
// Speckle per resolution cell (DESIGN.md, "Radiometry"): a dominant power C and a diffuse power D;
// one look is |sqrt(C) + sqrt(D) (n1 + i n2) / sqrt(2)|^2 with n1, n2 standard normal (Rayleigh
// for C = 0, Rician otherwise); L looks are averaged. The normals come from a counter-based RNG
// (a hash of seed, pixel and look), so one seed gives one image on every machine and any order.
#include <cstdint>
#include <utility>
#include <vector>

namespace lisar {

// Two independent standard normals for (seed, pixel, look): splitmix64 hashing + Box-Muller.
std::pair<double, double> counterNormals(std::uint64_t seed, std::uint64_t pixel,
                                         std::uint32_t look);

// intensity[i] = mean over L looks; total[i] = C + D, dominant[i] = C (clamped to [0, total]).
void applySpeckle(const std::vector<float>& total, const std::vector<float>& dominant, int looks,
                  std::uint64_t seed, std::vector<float>& intensity);

}  // namespace lisar
