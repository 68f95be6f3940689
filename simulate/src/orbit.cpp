#include "lisar/simulate/orbit.hpp"

#include <algorithm>
#include <cmath>

#include "lisar/core/error.hpp"

namespace lisar {

namespace {
double dot(const Vec3d& a, const Vec3d& b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }
Vec3d sub(const Vec3d& a, const Vec3d& b) { return {a[0] - b[0], a[1] - b[1], a[2] - b[2]}; }
}  // namespace

Orbit::Orbit(std::vector<StateVector> vectors, std::string epochUtc)
    : vectors_(std::move(vectors)), epochUtc_(std::move(epochUtc)) {
  if (vectors_.size() < 2) throw Error("orbit: at least two state vectors are needed");
  for (std::size_t i = 0; i < vectors_.size(); ++i) {
    for (double v : vectors_[i].position)
      if (!std::isfinite(v)) throw Error(concat("orbit: state vector ", i, ": position not finite"));
    for (double v : vectors_[i].velocity)
      if (!std::isfinite(v)) throw Error(concat("orbit: state vector ", i, ": velocity not finite"));
    if (i > 0 && !(vectors_[i].time > vectors_[i - 1].time))
      throw Error(concat("orbit: state vector ", i, ": times must increase strictly"));
  }
}

Orbit Orbit::straightLine(const Vec3d& position, const Vec3d& velocity, double halfSpan) {
  StateVector a{-halfSpan, {}, velocity}, b{halfSpan, {}, velocity};
  for (int k = 0; k < 3; ++k) {
    a.position[k] = position[k] - halfSpan * velocity[k];
    b.position[k] = position[k] + halfSpan * velocity[k];
  }
  return Orbit({a, b});
}

void Orbit::interpolate(double t, Vec3d& position, Vec3d& velocity, Vec3d* acceleration) const {
  if (t < startTime() - 1e-9 || t > endTime() + 1e-9)
    throw Error(concat("orbit: time ", t, " s is outside the state vectors (", startTime(), " to ",
                       endTime(), " s)"));
  auto upper = std::upper_bound(vectors_.begin(), vectors_.end(), t,
                                [](double value, const StateVector& sv) { return value < sv.time; });
  std::size_t i1 = std::clamp<std::size_t>(upper - vectors_.begin(), 1, vectors_.size() - 1);
  const StateVector& a = vectors_[i1 - 1];
  const StateVector& b = vectors_[i1];
  const double h = b.time - a.time;
  const double s = (t - a.time) / h;
  // Cubic Hermite basis and its derivatives with respect to s.
  const double h00 = 2 * s * s * s - 3 * s * s + 1, h10 = s * s * s - 2 * s * s + s;
  const double h01 = -2 * s * s * s + 3 * s * s, h11 = s * s * s - s * s;
  const double d00 = 6 * s * s - 6 * s, d10 = 3 * s * s - 4 * s + 1;
  const double d01 = -6 * s * s + 6 * s, d11 = 3 * s * s - 2 * s;
  const double e00 = 12 * s - 6, e10 = 6 * s - 4, e01 = -12 * s + 6, e11 = 6 * s - 2;
  for (int k = 0; k < 3; ++k) {
    const double p0 = a.position[k], p1 = b.position[k];
    const double m0 = a.velocity[k] * h, m1 = b.velocity[k] * h;
    position[k] = h00 * p0 + h10 * m0 + h01 * p1 + h11 * m1;
    velocity[k] = (d00 * p0 + d10 * m0 + d01 * p1 + d11 * m1) / h;
    if (acceleration) (*acceleration)[k] = (e00 * p0 + e10 * m0 + e01 * p1 + e11 * m1) / (h * h);
  }
}

ZeroDopplerSolution Orbit::zeroDoppler(const Vec3d& target) const {
  return zeroDoppler(target, 0.5 * (startTime() + endTime()));
}

ZeroDopplerSolution Orbit::zeroDoppler(const Vec3d& target, double tGuess) const {
  ZeroDopplerSolution solution;
  double t = std::clamp(tGuess, startTime(), endTime());
  Vec3d pos, vel, acc;
  for (int iteration = 1; iteration <= 50; ++iteration) {
    interpolate(t, pos, vel, &acc);
    const Vec3d los = sub(target, pos);
    const double doppler = dot(los, vel);
    const double slope = -dot(vel, vel) + dot(los, acc);
    if (slope == 0.0) break;
    double step = doppler / slope;
    double next = t - step;
    // Keep Newton inside the orbit: a step outside means t0 is beyond the vectors' span.
    if (next < startTime() || next > endTime()) {
      if ((t == startTime() && next < startTime()) || (t == endTime() && next > endTime()))
        throw Error(concat("orbit: the zero-Doppler time of target (", target[0], ", ", target[1],
                           ", ", target[2], ") lies outside the state vectors' time span"));
      next = std::clamp(next, startTime(), endTime());
    }
    t = next;
    solution.iterations = iteration;
    if (std::abs(step) < 1e-9) break;
  }
  interpolate(t, pos, vel);
  const Vec3d los = sub(target, pos);
  solution.time = t;
  solution.sensorPosition = pos;
  solution.slantRange = std::sqrt(dot(los, los));
  return solution;
}

}  // namespace lisar
