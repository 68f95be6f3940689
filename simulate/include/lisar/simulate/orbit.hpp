#pragma once
// Exact acquisition geometry from orbit state vectors (ECEF position and velocity at UTC times,
// as in TerraSAR-X or Sentinel-1 annotations), or a straight flight line for airborne sensors.
// For each target the zero-Doppler time t0 solves (P - S(t)) . V(t) = 0 (range-Doppler with a
// zero-Doppler processor); the slant range is |P - S(t0)|.
#include <array>
#include <string>
#include <vector>

namespace lisar {

using Vec3d = std::array<double, 3>;

struct StateVector {
  double time = 0;  // seconds since the orbit's reference epoch
  Vec3d position{};  // ECEF metres
  Vec3d velocity{};  // ECEF metres per second
};

struct ZeroDopplerSolution {
  double time = 0;        // zero-Doppler time, seconds since the epoch
  double slantRange = 0;  // |P - S(t0)|, metres
  Vec3d sensorPosition{};
  int iterations = 0;
};

class Orbit {
 public:
  // State vectors sorted by time, at least two, strictly increasing times; throws lisar::Error.
  Orbit(std::vector<StateVector> vectors, std::string epochUtc = "");
  // A straight flight line: position at t = 0 and a constant velocity (airborne sensors).
  static Orbit straightLine(const Vec3d& position, const Vec3d& velocity, double halfSpan);

  // Cubic Hermite interpolation on the bracketing pair (position and velocity are both used, so
  // a 10 s spacing keeps LEO positions to millimetres); extrapolation beyond the ends is refused.
  void interpolate(double t, Vec3d& position, Vec3d& velocity, Vec3d* acceleration = nullptr) const;

  // Newton iteration on the Doppler function from tGuess (default: mid-orbit); converges to
  // 1e-9 s. Throws lisar::Error when t0 falls outside the state vectors' time span.
  ZeroDopplerSolution zeroDoppler(const Vec3d& targetEcef, double tGuess) const;
  ZeroDopplerSolution zeroDoppler(const Vec3d& targetEcef) const;

  double startTime() const { return vectors_.front().time; }
  double endTime() const { return vectors_.back().time; }
  const std::string& epochUtc() const { return epochUtc_; }
  const std::vector<StateVector>& vectors() const { return vectors_; }

 private:
  std::vector<StateVector> vectors_;
  std::string epochUtc_;
};

// Range error of the plane-wave model across a scene of half-width halfWidth at range R:
// the wavefront curvature d^2 / (2 R).
inline double planeWaveRangeError(double halfWidth, double slantRange) {
  return halfWidth * halfWidth / (2.0 * slantRange);
}

}  // namespace lisar
