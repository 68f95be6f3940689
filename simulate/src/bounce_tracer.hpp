#pragma once
// Traced specular bounces (docs/notes/issue-15.md): from a sensor-view first hit, the path is
// followed by specular reflection through the scene with Embree (BVH build and traversal);
// at each further hit the contribution back to the sensor is added when the return direction
// is unoccluded. No OpenGL here: the renderer hands over its first hits, the tests can call it
// on their own.
#include <array>
#include <cstdint>
#include <memory>
#include <vector>

#include "lisar/simulate/sensor.hpp"

namespace lisar::detail {

// The scattering law of one triangle (its material, and `dominant` after a per-face override).
struct BounceSurface {
  std::array<float, 3> normal{};  // unit normal as stored (the tracer orients it per hit)
  float reflect = 0;              // specular reflection coefficient min(1, s)
  float k = 0, b = 1, s = 0, invR = 10, dominant = 0;
};

// One return to the sensor of a traced path.
struct BounceReturn {
  int level = 0;          // 2 = double bounce, 3 = triple, ...
  double azimuth = 0;     // mean of the entry and exit azimuths f.P (relative coordinates)
  double slantRange = 0;  // half the total path length, -u.P units (relative coordinates)
  double power = 0;       // already weighted for the reciprocal order (see followSpecularPath)
  double dominant = 0;    // the dominant (coherent) share of `power`
  std::uint32_t lastPrimitive = 0;
};

// The first reflected segment of a first hit (origin and direction in float, as traced), and
// its hit once BounceTracer::intersectAll has run.
struct FirstSegment {
  std::array<float, 3> origin{}, dir{};
  bool hit = false;
  std::uint32_t primitive = 0;
  float t = 0;
};

class BounceTracer {
 public:
  BounceTracer();
  ~BounceTracer();
  BounceTracer(const BounceTracer&) = delete;
  BounceTracer& operator=(const BounceTracer&) = delete;

  // Triangles (3 indices each into xyz `vertices`), one surface per triangle; primitive i is
  // triangle i. Replaces any earlier scene.
  void build(const std::vector<float>& vertices, const std::vector<std::uint32_t>& indices,
             std::vector<BounceSurface> surfaces);
  bool built() const { return scene_ != nullptr; }
  // Nearest hit along origin + t dir, t in (tNear, tFar): the primitive and t, or false.
  bool intersect(const std::array<float, 3>& origin, const std::array<float, 3>& dir, float tNear,
                 float tFar, std::uint32_t* primitive, float* t) const;
  bool occluded(const std::array<float, 3>& origin, const std::array<float, 3>& dir,
                float tNear) const;
  // The nearest hits of many segments at once (Embree's stream API, coherent: the first
  // segments of neighbouring samples are nearly parallel).
  void intersectAll(std::vector<FirstSegment>& segments) const;
  const BounceSurface& surface(std::uint32_t primitive) const { return surfaces_[primitive]; }

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
  void* scene_ = nullptr;
  std::vector<BounceSurface> surfaces_;
};

// The path from a first hit at `point` (relative coordinates, on `primitive`, reached along -u):
// reflected specularly at every hit while the reflection coefficient product is > 0, up to
// `maxBounces` surfaces. At hit m >= 2 of the path, when the hit surface faces the sensor and
// the ray towards it is unoccluded, one return: power = (product of the reflection coefficients
// of hits 1..m-1) x (the hit's law towards the sensor) x (the lit area of the ray tube on it)
//   specular: s (n.h)^(1/r) sqrt(cos_i cos_o) / cos_i x tube, h the half vector of -w and u;
//   diffuse:  k (cos_i cos_o)^(b/2) / cos_i x tube
// (cos_i, cos_o: incidence of the arriving ray and of the return; at w = -u both laws are the
// single-bounce sigma0). The reciprocal order of a path (the same surfaces backwards, the law at
// the first) has the same length and strength: a specular law returns along the chain, so that
// order is a traced path of its own (from the other end); a diffuse one is not, and is added
// here: weights (specular, diffuse) = (1, 2) incoherent, (2, 4) coherent (the two orders in
// phase). `tube` is the first hit's share of the sensor's beam (projected area / cell area).
// Returns the number of returns written (at most maxBounces - 1).
// `first`, when given, is the path's first segment with its hit already found (firstSegment
// + intersectAll); else the path traces it itself.
int followSpecularPath(const BounceTracer& tracer, const SarGeometry& g,
                       const std::array<double, 3>& point, std::uint32_t primitive,
                       double firstSlantRange, double tube, int maxBounces, bool coherent,
                       BounceReturn* out, const FirstSegment* first = nullptr);
// The first reflected segment of a first hit on `primitive` at `point`; false when the surface
// reflects nothing (R = 0), then there is no path.
bool firstSegment(const BounceTracer& tracer, const SarGeometry& g,
                  const std::array<double, 3>& point, std::uint32_t primitive,
                  FirstSegment* segment);

// The "auto" bounce method's test: the steep faces (|n_z| < 0.5) whose specular reflection of
// the sensor's ray, cast from their centroid, meets another steep face (facade to facade, or a
// street canyon): their count, and the number of steep faces tested.
std::pair<std::size_t, std::size_t> facingSteepFaces(const BounceTracer& tracer,
                                                     const SarGeometry& g,
                                                     const std::vector<float>& vertices,
                                                     const std::vector<std::uint32_t>& indices);

}  // namespace lisar::detail
