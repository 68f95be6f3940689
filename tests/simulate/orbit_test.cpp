#include <gtest/gtest.h>

#include <cmath>

#include "lisar/core/crs.hpp"
#include "lisar/core/error.hpp"
#include "lisar/simulate/orbit.hpp"

namespace lisar {
namespace {

// A circular orbit in a plane inclined by `inc` about the x axis: closed-form state vectors.
constexpr double kRadius = 7.0e6, kOmega = 2 * M_PI / 5800.0;
StateVector circular(double t, double inc) {
  const double c = std::cos(kOmega * t), s = std::sin(kOmega * t);
  const double ci = std::cos(inc), si = std::sin(inc);
  StateVector sv;
  sv.time = t;
  sv.position = {kRadius * c, kRadius * s * ci, kRadius * s * si};
  sv.velocity = {-kRadius * kOmega * s, kRadius * kOmega * c * ci, kRadius * kOmega * c * si};
  return sv;
}

Orbit sampledOrbit(double inc, double spacing) {
  std::vector<StateVector> v;
  for (double t = -300; t <= 300; t += spacing) v.push_back(circular(t, inc));
  return Orbit(v, "2026-01-01T00:00:00Z");
}

TEST(Orbit, HermiteInterpolationMatchesTheCircleToMillimetres) {
  const Orbit orbit = sampledOrbit(1.7, 10.0);
  for (double t : {-295.3, -12.5, 0.0, 3.3, 137.9}) {
    Vec3d p, v;
    orbit.interpolate(t, p, v);
    const StateVector truth = circular(t, 1.7);
    for (int k = 0; k < 3; ++k) {
      EXPECT_NEAR(p[k], truth.position[k], 2e-3) << "t=" << t;
      EXPECT_NEAR(v[k], truth.velocity[k], 1e-3) << "t=" << t;
    }
  }
  Vec3d p, v;
  EXPECT_THROW(orbit.interpolate(301.0, p, v), Error);
}

TEST(Orbit, ZeroDopplerTimeAndRangeAreTheClosedForm) {
  // A target at angle phi in the orbit plane, displaced out of the plane by d: the zero-Doppler
  // point is the orbit point at angle phi, range sqrt((R - rho)^2 + d^2).
  const double inc = 1.7, phi = kOmega * 42.0, rho = 6.37e6, d = 350e3;
  const double ci = std::cos(inc), si = std::sin(inc);
  const Vec3d inPlane = {rho * std::cos(phi), rho * std::sin(phi) * ci, rho * std::sin(phi) * si};
  const Vec3d normal = {0, -si, ci};  // orbit-plane normal
  const Vec3d target = {inPlane[0] + d * normal[0], inPlane[1] + d * normal[1],
                        inPlane[2] + d * normal[2]};
  const Orbit orbit = sampledOrbit(inc, 10.0);
  const ZeroDopplerSolution sol = orbit.zeroDoppler(target, -200.0);
  EXPECT_NEAR(sol.time, 42.0, 1e-5);
  EXPECT_NEAR(sol.slantRange, std::hypot(kRadius - rho, d), 2e-3);
  EXPECT_LE(sol.iterations, 10);
}

TEST(Orbit, StraightFlightLineGivesTheFootOfThePerpendicular) {
  const Orbit line = Orbit::straightLine({0, 0, 3000}, {100, 0, 0}, 60.0);
  const ZeroDopplerSolution sol = line.zeroDoppler({1234.5, 2000, 0});
  EXPECT_NEAR(sol.time, 12.345, 1e-9);
  EXPECT_NEAR(sol.slantRange, std::hypot(2000.0, 3000.0), 1e-6);
  EXPECT_THROW(line.zeroDoppler({9000, 0, 0}), Error);  // beyond the line's span
}

TEST(Orbit, RejectsBadStateVectors) {
  EXPECT_THROW(Orbit({circular(0, 1)}), Error);
  EXPECT_THROW(Orbit({circular(10, 1), circular(0, 1)}), Error);
  StateVector bad = circular(20, 1);
  bad.position[1] = NAN;
  EXPECT_THROW(Orbit({circular(10, 1), bad}), Error);
}

TEST(Orbit, PlaneWaveErrorIsWavefrontCurvature) {
  // 1 km half-width at 600 km slant range: 0.83 m, more than a 0.5 m range pixel.
  EXPECT_NEAR(planeWaveRangeError(1000.0, 600e3), 0.8333, 1e-4);
}

}  // namespace
}  // namespace lisar
