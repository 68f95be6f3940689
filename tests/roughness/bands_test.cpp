// Band criteria and the roughness -> material mapping.
#include <cmath>
#include <fstream>
#include <numbers>

#include "lisar/core/error.hpp"
#include "lisar/roughness/bands.hpp"
#include "test_support.hpp"

namespace lisar::roughness {
namespace {

TEST(RoughnessBands, ThresholdsAreFraunhoferAndRayleigh) {
  const double cos35 = std::cos(35.0 * std::numbers::pi / 180.0);
  const auto bands = parseBands("X,C,S,L,P");
  ASSERT_EQ(bands.size(), 5u);
  const double lambdas[] = {0.031, 0.056, 0.094, 0.235, 0.69};
  for (std::size_t i = 0; i < 5; ++i) {
    const auto t = bandThresholds(bands[i], 35.0);
    EXPECT_DOUBLE_EQ(t.smoothBelowM, lambdas[i] / (32 * cos35)) << bands[i].name;
    EXPECT_DOUBLE_EQ(t.roughAboveM, lambdas[i] / (8 * cos35)) << bands[i].name;
  }
  // L band at 35 degrees: smooth below 0.8965 cm, rough above 3.586 cm.
  const auto l = bandThresholds(bands[3], 35.0);
  EXPECT_NEAR(l.smoothBelowM, 0.00896506, 1e-7);
  EXPECT_NEAR(l.roughAboveM, 0.0358603, 1e-7);
}

TEST(RoughnessBands, ClassifiesAtTheBoundaries) {
  const BandThresholds t{0.01, 0.04};
  EXPECT_EQ(classifySigma(0.0, t), SurfaceClass::Smooth);
  EXPECT_EQ(classifySigma(0.00999, t), SurfaceClass::Smooth);
  EXPECT_EQ(classifySigma(0.01, t), SurfaceClass::Intermediate);  // not below the criterion
  EXPECT_EQ(classifySigma(0.04, t), SurfaceClass::Intermediate);  // not above it
  EXPECT_EQ(classifySigma(0.04001, t), SurfaceClass::Rough);
  EXPECT_EQ(classifySigma(std::nan(""), t), SurfaceClass::None);
}

TEST(RoughnessBands, ParsesCaseInsensitivelyAndRejectsUnknownOrRepeated) {
  const auto bands = parseBands("l, p");
  ASSERT_EQ(bands.size(), 2u);
  EXPECT_EQ(bands[0].name, "L");
  EXPECT_DOUBLE_EQ(bands[1].wavelengthM, 0.69);
  try {
    parseBands("X,K");
    FAIL();
  } catch (const Error& e) {
    EXPECT_STREQ(e.what(), "--bands: unknown band 'K' (allowed: X, C, S, L, P)");
  }
  EXPECT_THROW(parseBands("X,x"), Error);
  EXPECT_THROW(parseBands(""), Error);
}

TEST(RoughnessBands, IncidenceMustBeStrictlyBetween0And90) {
  EXPECT_NO_THROW(bandThresholds(standardBands()[0], 0.5));
  EXPECT_NO_THROW(bandThresholds(standardBands()[0], 89.5));
  try {
    validateIncidence(90);
    FAIL();
  } catch (const Error& e) {
    EXPECT_STREQ(e.what(),
                 "--incidence: 90 degrees is out of range (must be strictly between 0 and 90)");
  }
  EXPECT_THROW(validateIncidence(0), Error);
  EXPECT_THROW(validateIncidence(std::nan("")), Error);
}

TEST(RoughnessBands, MaterialsFollowTheClassAndVegetation) {
  const auto& m = roughnessMaterials();
  ASSERT_EQ(m.size(), 5u);
  EXPECT_EQ(m[kMaterialSmooth].name, "smooth");
  EXPECT_EQ(m[kMaterialRough].name, "rough");
  // Smooth: specular dominates the diffuse term; rough: diffuse only, Rayleigh speckle.
  EXPECT_GT(m[kMaterialSmooth].s, 10 * m[kMaterialSmooth].k);
  EXPECT_EQ(m[kMaterialRough].s, 0.0);
  EXPECT_EQ(m[kMaterialRough].dominant, 0.0);
  EXPECT_GT(m[kMaterialSmooth].dominant, m[kMaterialIntermediate].dominant);
  for (const auto& mat : m) {
    EXPECT_GT(mat.r, 0.0) << mat.name;  // cos^(1/r) needs r > 0
    EXPECT_GE(mat.dominant, 0.0);
    EXPECT_LE(mat.dominant, 1.0);
  }
  EXPECT_EQ(materialFor(true, false, SurfaceClass::Smooth), kMaterialSmooth);
  EXPECT_EQ(materialFor(true, false, SurfaceClass::Intermediate), kMaterialIntermediate);
  EXPECT_EQ(materialFor(true, false, SurfaceClass::Rough), kMaterialRough);
  EXPECT_EQ(materialFor(true, true, SurfaceClass::Smooth), kMaterialVegetation);
  EXPECT_EQ(materialFor(false, false, SurfaceClass::None), kMaterialNoEstimate);
}


TEST(RoughnessMaterials, OverrideFileReplacesOnlyTheGivenParameters) {
  test::TempDir dir;
  auto write = [&](const std::string& text) {
    std::ofstream(dir / "m.json") << text;
    return (dir / "m.json").string();
  };
  const auto table =
      readMaterialOverrides(write(R"({"smooth": {"k": 0.02}, "vegetation": {"dominant": 0.1}})"));
  ASSERT_EQ(table.size(), roughnessMaterials().size());
  EXPECT_EQ(table[kMaterialSmooth].k, 0.02);
  EXPECT_EQ(table[kMaterialSmooth].s, roughnessMaterials()[kMaterialSmooth].s);
  EXPECT_EQ(table[kMaterialVegetation].dominant, 0.1);
  EXPECT_EQ(table[kMaterialRough].k, roughnessMaterials()[kMaterialRough].k);
  const std::string path = (dir / "m.json").string();
  try {
    readMaterialOverrides(write(R"({"glass": {"k": 1}})"));
    FAIL();
  } catch (const Error& e) {
    EXPECT_EQ(std::string(e.what()), path + ": unknown material 'glass' (allowed: no_estimate, "
                                            "smooth, intermediate, rough, vegetation)");
  }
  try {
    readMaterialOverrides(write(R"({"rough": {"kk": 1}})"));
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find(path + ": rough: unknown key 'kk'"), std::string::npos)
        << e.what();
  }
  try {
    readMaterialOverrides(write(R"({"rough": {"dominant": 1.5}})"));
    FAIL();
  } catch (const Error& e) {
    EXPECT_EQ(std::string(e.what()), path + ": rough: dominant = 1.5 must be in [0, 1]");
  }
}

}  // namespace
}  // namespace lisar::roughness
