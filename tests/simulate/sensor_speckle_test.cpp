// Sensor file parsing (keys, defaults, errors naming the key), speckle statistics (mean, ENL,
// Rician moments, determinism of the counter-based RNG) and the impulse response.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <fstream>

#include "lisar/core/error.hpp"
#include "lisar/simulate/psf.hpp"
#include "lisar/simulate/sensor.hpp"
#include "lisar/simulate/speckle.hpp"
#include "test_support.hpp"

namespace lisar {
namespace {

std::string parseError(const std::string& text) {
  try {
    parseSensor(nlohmann::json::parse(text), "s.json");
  } catch (const Error& e) {
    return e.what();
  }
  return "no error";
}

TEST(Sensor, ParsesEveryContractKey) {
  const SensorConfig s = parseSensor(nlohmann::json::parse(R"({
    "incidence_deg": 42.5, "heading_deg": 190, "look": "left", "band": "C",
    "azimuth_spacing_m": 0.5, "range_spacing_m": 0.75, "range": "ground", "looks": 4,
    "seed": 12345678901, "oversampling": 3, "double_bounce": false, "speckle": true,
    "psf": true, "shadow": false, "materials": [{"k": 0.1, "b": 2, "s": 0.5, "r": 0.05, "dominant": 0.3},
                               {"k": 0.01}]})"),
                                     "s.json");
  EXPECT_EQ(s.incidenceDeg, 42.5);
  EXPECT_EQ(s.headingDeg, 190);
  EXPECT_EQ(s.look, LookSide::Left);
  EXPECT_EQ(s.band, "C");
  EXPECT_EQ(s.wavelengthM, 0.056);
  EXPECT_EQ(s.azimuthSpacingM, 0.5);
  EXPECT_EQ(s.rangeSpacingM, 0.75);
  EXPECT_EQ(s.range, RangeAxis::Ground);
  EXPECT_EQ(s.looks, 4);
  EXPECT_EQ(s.seed, 12345678901u);
  EXPECT_EQ(s.oversampling, 3);
  EXPECT_FALSE(s.doubleBounce);
  EXPECT_TRUE(s.speckle);
  EXPECT_TRUE(s.psf);
  EXPECT_FALSE(s.shadow);
  ASSERT_EQ(s.materials.size(), 2u);
  EXPECT_EQ(s.materials[0].b, 2);
  EXPECT_EQ(s.materials[0].dominant, 0.3);
  EXPECT_EQ(s.materials[1].k, 0.01);
  EXPECT_EQ(s.materials[1].b, 1.0);  // defaults fill the rest
  // sigma0 = k cos^b + s cos^(1/r)
  EXPECT_NEAR(s.materials[0].sigma0(0.5), 0.1 * 0.25 + 0.5 * std::pow(0.5, 20), 1e-15);
  // Round trip through the metadata form.
  const SensorConfig back = parseSensor(s.toJson(), "meta");
  EXPECT_EQ(back.toJson(), s.toJson());
  EXPECT_EQ(parseSensor(nlohmann::json::parse(R"({"incidence_deg": 30, "wavelength_m": 0.2})"), "s")
                .wavelengthM,
            0.2);
}

TEST(Sensor, ErrorsNameTheKey) {
  EXPECT_EQ(parseError(R"({"incidence_deg": 0})"),
            "s.json: key 'incidence_deg': 0 is out of range (0 < incidence_deg < 90)");
  EXPECT_EQ(parseError(R"({"incidence_deg": 90})"),
            "s.json: key 'incidence_deg': 90 is out of range (0 < incidence_deg < 90)");
  EXPECT_EQ(parseError(R"({})"), "s.json: key 'incidence_deg' is required");
  EXPECT_EQ(parseError(R"({"incidence_deg": 30, "incidence": 3})")
                .rfind("s.json: unknown key 'incidence' (allowed: incidence_deg, heading_deg", 0),
            0u);
  EXPECT_EQ(parseError(R"({"incidence_deg": 30, "look": "up"})"),
            "s.json: key 'look': 'up' is not \"right\" or \"left\"");
  EXPECT_EQ(parseError(R"({"incidence_deg": 30, "band": "K"})"),
            "s.json: key 'band': 'K' is not one of X, C, S, L, P");
  EXPECT_EQ(parseError(R"({"incidence_deg": 30, "band": "X", "wavelength_m": 0.03})"),
            "s.json: keys 'band' and 'wavelength_m' exclude each other");
  EXPECT_EQ(parseError(R"({"incidence_deg": 30, "range_spacing_m": -1})"),
            "s.json: key 'range_spacing_m': -1 is out of range (0 < range_spacing_m <= 1e6)");
  EXPECT_EQ(parseError(R"({"incidence_deg": 30, "looks": 0})"),
            "s.json: key 'looks': 0 is out of range (1 <= looks <= 10000)");
  EXPECT_EQ(parseError(R"({"incidence_deg": 30, "oversampling": 2.5})"),
            "s.json: key 'oversampling': expected an integer (number)");
  EXPECT_EQ(parseError(R"({"incidence_deg": 30, "speckle": 1})"),
            "s.json: key 'speckle': wrong type (number)");
  EXPECT_EQ(parseError(R"({"incidence_deg": 30, "range": "diagonal"})"),
            "s.json: key 'range': 'diagonal' is not \"slant\" or \"ground\"");
  EXPECT_EQ(parseError(R"({"incidence_deg": 30, "materials": [{"k": 1}, {"r": 0}]})"),
            "s.json: materials[1]: key 'r': 0 is out of range (0 < r <= 1000)");
  EXPECT_EQ(parseError(R"({"incidence_deg": 30, "materials": [{"k": 1, "kd": 2}]})"),
            "s.json: materials[0]: unknown key 'kd' (allowed: k, b, s, r, dominant, name)");
  EXPECT_EQ(parseError(R"({"incidence_deg": 30, "materials": [{"dominant": 1.5}]})"),
            "s.json: materials[0]: key 'dominant': 1.5 is out of range (0 <= dominant <= 1)");
  EXPECT_EQ(parseError(R"({"incidence_deg": 30, "materials": []})"),
            "s.json: key 'materials': expected a non-empty list");
  EXPECT_EQ(parseError(R"({"incidence_deg": 30, "rows": 3})"),
            "s.json: keys 'rows', 'cols', 'azimuth0_m', 'range0_m' go together");
  EXPECT_EQ(parseError(R"({"incidence_deg": 30, "seed": -4})"),
            "s.json: key 'seed': expected a non-negative integer");
  EXPECT_EQ(parseError(R"({"incidence_deg": 30, "origin_m": [1, 2]})"),
            "s.json: key 'origin_m': expected a list of 3 numbers");
  EXPECT_EQ(parseError(R"({"incidence_deg": 30, "origin_m": [1, 2, 1e13]})"),
            "s.json: key 'origin_m': 1e+13 is out of range (|x| <= 1e12)");
  const SensorConfig origin = parseSensor(
      nlohmann::json::parse(R"({"incidence_deg": 30, "origin_m": [513000.5, 5403000.25, -3]})"),
      "s.json");
  ASSERT_TRUE(origin.originM);
  EXPECT_EQ(*origin.originM, (std::array<double, 3>{513000.5, 5403000.25, -3}));
  EXPECT_EQ(parseSensor(origin.toJson(), "meta").originM, origin.originM);
}

TEST(Sensor, GeometryFollowsTheDesignConventions) {
  SensorConfig s;
  s.incidenceDeg = 30;
  s.headingDeg = 90;  // flying east, looking right = south
  const SarGeometry g(s);
  EXPECT_NEAR(g.f[0], 1, 1e-15);
  EXPECT_NEAR(g.l[1], -1, 1e-15);
  EXPECT_NEAR(g.u[1], 0.5, 1e-15);  // -sin(theta) l
  EXPECT_NEAR(g.u[2], std::cos(M_PI / 6), 1e-15);
  // A point 10 m high is h cos(theta) nearer in slant range.
  EXPECT_NEAR(g.slantRange({0, 0, 10}) - g.slantRange({0, 0, 0}), -10 * std::cos(M_PI / 6), 1e-12);
  s.look = LookSide::Left;
  EXPECT_NEAR(SarGeometry(s).l[1], 1, 1e-15);
}

double mean(const std::vector<float>& v) {
  double s = 0;
  for (float x : v) s += x;
  return s / double(v.size());
}
double variance(const std::vector<float>& v) {
  const double m = mean(v);
  double s = 0;
  for (float x : v) s += (x - m) * (x - m);
  return s / double(v.size() - 1);
}

TEST(Speckle, RayleighMeanAndEquivalentNumberOfLooks) {
  const std::size_t n = 200000;
  const std::vector<float> total(n, 2.5f), dominant(n, 0.f);
  for (int looks : {1, 4, 16}) {
    std::vector<float> out;
    applySpeckle(total, dominant, looks, 7, out);
    const double m = mean(out), enl = m * m / variance(out);
    EXPECT_NEAR(m, 2.5, 0.02 * 2.5) << looks;
    EXPECT_NEAR(enl, looks, 0.05 * looks) << looks;
  }
}

TEST(Speckle, RicianMomentsForADominantScatterer) {
  // One look of |sqrt(C) + sqrt(D) n|^2 (complex n): mean C + D, variance D^2 + 2 C D.
  const std::size_t n = 200000;
  const double c = 3.0, d = 1.0;
  const std::vector<float> total(n, float(c + d)), dominant(n, float(c));
  std::vector<float> out;
  applySpeckle(total, dominant, 1, 99, out);
  EXPECT_NEAR(mean(out), c + d, 0.02 * (c + d));
  EXPECT_NEAR(variance(out), d * d + 2 * c * d, 0.05 * (d * d + 2 * c * d));
  // Unlike Rayleigh, almost no pixel is near zero: P(I < 0.1) for Rician(C=3, D=1) is ~0.5 %.
  std::size_t dark = 0;
  for (float v : out) dark += v < 0.1f;
  EXPECT_LT(double(dark) / n, 0.01);
  // A purely dominant pixel has no speckle at all.
  std::vector<float> pure;
  applySpeckle({5.f}, {5.f}, 3, 1, pure);
  EXPECT_FLOAT_EQ(pure[0], 5.f);
}

TEST(Speckle, CounterBasedRngIsReproducibleAndSeedDependent) {
  const std::vector<float> total(1000, 1.f), dominant(1000, 0.f);
  std::vector<float> a, b, c;
  applySpeckle(total, dominant, 2, 42, a);
  applySpeckle(total, dominant, 2, 42, b);
  applySpeckle(total, dominant, 2, 43, c);
  EXPECT_EQ(a, b);
  EXPECT_NE(a, c);
  // The same (seed, pixel, look) gives the same normals regardless of the image size.
  std::vector<float> small;
  applySpeckle({1.f, 1.f}, {0.f, 0.f}, 2, 42, small);
  EXPECT_EQ(small[1], a[1]);
  // Normals are standard.
  double s = 0, s2 = 0;
  const int n = 100000;
  for (int i = 0; i < n; ++i) {
    const auto [x, y] = counterNormals(5, std::uint64_t(i), 0);
    s += x + y;
    s2 += x * x + y * y;
  }
  EXPECT_NEAR(s / (2 * n), 0.0, 0.01);
  EXPECT_NEAR(s2 / (2 * n), 1.0, 0.01);
}

TEST(Psf, SpreadsStrongPixelsWithSincSquaredAndKeepsEnergy) {
  const int rows = 21, cols = 21;
  std::vector<float> image(rows * cols, 0.01f);
  image[10 * cols + 10] = 100.f;
  PsfOptions o;
  o.threshold = 1.0;
  o.azimuthResolutionPx = 2.0;
  o.rangeResolutionPx = 1.5;
  o.halfWidth = 6;
  const std::vector<float> reference = image;
  std::vector<float> out = image;
  applyPsf(rows, cols, reference, {&out}, o);
  double before = 0, after = 0;
  for (int i = 0; i < rows * cols; ++i) before += image[i], after += out[i];
  EXPECT_NEAR(after, before, 1e-4);
  // Along range (columns), the ratio of neighbours follows sinc^2(x / 1.5).
  auto sinc2 = [](double x) { return std::pow(std::sin(M_PI * x) / (M_PI * x), 2); };
  const double centre = out[10 * cols + 10] - 0.01, right = out[10 * cols + 11] - 0.01;
  EXPECT_NEAR(right / centre, sinc2(1 / 1.5), 1e-4);
  // Along azimuth (rows) with resolution 2 pixels the second neighbour is a null of the sinc.
  EXPECT_NEAR(out[12 * cols + 10], 0.01, 1e-6);
  // Weak pixels are not spread.
  EXPECT_NEAR(out[0], 0.01, 1e-7);
  const auto w = psfWeights(1.5, 6, true);
  double sum = 0;
  for (double v : w) sum += v;
  EXPECT_NEAR(sum, 1.0, 1e-12);
}

// Sub-pixel response (closed form): a strong pixel whose returns sit at (0.3, -0.37) pixels from
// its centre spreads as sinc^2((i - 0.3) / 2) sinc^2((j + 0.37) / 1.5), each factor normalised
// over its 2 x 6 + 1 samples; the energy is kept.
TEST(Psf, SubPixelPositionShiftsTheSincSquared) {
  const int rows = 21, cols = 21;
  std::vector<float> image(rows * cols, 0.f), az(rows * cols, 0.f), rg(rows * cols, 0.f);
  image[10 * cols + 10] = 100.f;
  az[10 * cols + 10] = 0.3f;
  rg[10 * cols + 10] = -0.37f;
  PsfOptions o;
  o.azimuthResolutionPx = 2.0;
  o.rangeResolutionPx = 1.5;
  o.halfWidth = 6;
  std::vector<float> out = image;
  applyPsf(rows, cols, image, {&out}, o, &az, &rg);
  double sum = 0, worst = 0;
  for (int r = 0; r < rows; ++r)
    for (int c = 0; c < cols; ++c) {
      const int i = r - 10, j = c - 10;
      double expected = 0;
      if (std::abs(i) <= 6 && std::abs(j) <= 6) {
        double na = 0, nr = 0;
        for (int t = -6; t <= 6; ++t)
          na += psfIntensity(t - 0.3f, 2.0), nr += psfIntensity(t + 0.37f, 1.5);
        expected = 100 * psfIntensity(i - 0.3f, 2.0) / na * psfIntensity(j + 0.37f, 1.5) / nr;
      }
      sum += out[r * cols + c];
      worst = std::max(worst, std::abs(out[r * cols + c] - expected));
    }
  EXPECT_LT(worst, 1e-5 * 100);
  EXPECT_NEAR(sum, 100.0, 1e-4);
  // sinc^2 itself: 1 at 0, nulls at whole multiples of the resolution, (2/pi)^2 half way.
  EXPECT_EQ(psfIntensity(0, 1.5), 1.0);
  EXPECT_NEAR(psfIntensity(3.0, 1.5), 0.0, 1e-30);
  EXPECT_NEAR(psfIntensity(0.75, 1.5), 4 / (M_PI * M_PI), 1e-15);
  // The sampled response keeps its energy at any offset (Poisson summation: the sum over all
  // integers of sinc^2((i - f) / res) is res for res >= 1); the +-h samples miss at most the
  // tails, sum over |i| > h of res^2 / (pi (i - f))^2 <= 2 res^2 / (pi^2 (h - 1)).
  const int h = 256;
  for (double res : {1.0, 1.5, 2.7})
    for (double f : {0.0, 0.25, 0.3, 0.5, -0.37}) {
      double total = 0;
      for (int i = -h; i <= h; ++i) total += psfIntensity(i - f, res);
      const double tail = 2 * res * res / (M_PI * M_PI * (h - 1));
      EXPECT_LE(total, res + 1e-12) << res << " " << f;
      EXPECT_GE(total, res - tail) << res << " " << f;
    }
  // Zero offsets are the whole-pixel response, bit for bit (with the window too).
  for (bool hamming : {false, true}) {
    std::vector<float> noisy(rows * cols);
    for (int i = 0; i < rows * cols; ++i) noisy[i] = float(0.5 + 3 * ((i * 7919) % 13) / 13.0);
    std::vector<float> zeros(rows * cols, 0.f), a = noisy, b = noisy;
    o.hamming = hamming;
    applyPsf(rows, cols, noisy, {&a}, o);
    applyPsf(rows, cols, noisy, {&b}, o, &zeros, &zeros);
    EXPECT_EQ(std::memcmp(a.data(), b.data(), a.size() * sizeof(float)), 0) << hamming;
    EXPECT_NE(a, noisy);
  }
}

TEST(Sensor, PsfPositionKey) {
  const auto parse = [](const std::string& text) {
    return parseSensor(nlohmann::json::parse(text), "s.json");
  };
  EXPECT_EQ(parse(R"({"incidence_deg": 30})").psfPosition, "subpixel");
  const SensorConfig pixel =
      parse(R"({"incidence_deg": 30, "psf": true, "psf_position": "pixel"})");
  EXPECT_EQ(pixel.psfPosition, "pixel");
  EXPECT_EQ(pixel.toJson()["psf_position"], "pixel");
  EXPECT_EQ(parseSensor(pixel.toJson(), "meta").psfPosition, "pixel");
  EXPECT_EQ(parseError(R"({"incidence_deg": 30, "psf_position": "exact"})"),
            "s.json: key 'psf_position': 'exact' is not \"subpixel\" or \"pixel\"");
  EXPECT_EQ(parseError(R"({"incidence_deg": 30, "psf_position": 1})"),
            "s.json: key 'psf_position': wrong type (number)");
}

}  // namespace
}  // namespace lisar
