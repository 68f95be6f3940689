#include "bounce_tracer.hpp"

#include <embree3/rtcore.h>

#include <algorithm>
#include <cmath>
#include <limits>

#include "lisar/core/error.hpp"
#include "parallel.hpp"

namespace lisar::detail {

namespace {

using Vec3f = std::array<float, 3>;

// Ray origins leave a surface by this much along its normal (relative coordinates, metres):
// well above float rounding of scene coordinates of a few km, far below a sample's size.
constexpr double kLeave = 2e-3;

double dot3(const Vec3& a, const Vec3& b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }

Vec3f toFloat(const Vec3& v) { return {float(v[0]), float(v[1]), float(v[2])}; }

Vec3 normalOf(const BounceSurface& s) { return {s.normal[0], s.normal[1], s.normal[2]}; }

}  // namespace

struct BounceTracer::Impl {
  RTCDevice device = nullptr;
};

BounceTracer::BounceTracer() : impl_(std::make_unique<Impl>()) {
  impl_->device = rtcNewDevice(nullptr);
  if (!impl_->device)
    throw Error(concat("Embree: no device (error ", int(rtcGetDeviceError(nullptr)), ")"));
}

BounceTracer::~BounceTracer() {
  if (scene_) rtcReleaseScene(static_cast<RTCScene>(scene_));
  if (impl_->device) rtcReleaseDevice(impl_->device);
}

void BounceTracer::build(const std::vector<float>& vertices,
                         const std::vector<std::uint32_t>& indices,
                         std::vector<BounceSurface> surfaces) {
  if (scene_) rtcReleaseScene(static_cast<RTCScene>(scene_));
  scene_ = nullptr;
  surfaces_ = std::move(surfaces);
  RTCScene scene = rtcNewScene(impl_->device);
  // Robust: rays through a shared edge (a dihedral's corner line) are not lost between faces.
  rtcSetSceneFlags(scene, RTC_SCENE_FLAG_ROBUST);
  const std::size_t nv = vertices.size() / 3, nt = indices.size() / 3;
  if (nt > 0) {
    RTCGeometry geometry = rtcNewGeometry(impl_->device, RTC_GEOMETRY_TYPE_TRIANGLE);
    auto* v = static_cast<float*>(rtcSetNewGeometryBuffer(
        geometry, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3, 3 * sizeof(float), nv));
    auto* ix = static_cast<unsigned*>(rtcSetNewGeometryBuffer(
        geometry, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3, 3 * sizeof(unsigned), nt));
    if (!v || !ix) throw Error("Embree: cannot allocate the geometry buffers");
    std::copy(vertices.begin(), vertices.begin() + std::ptrdiff_t(3 * nv), v);
    std::copy(indices.begin(), indices.end(), ix);
    rtcCommitGeometry(geometry);
    rtcAttachGeometry(scene, geometry);
    rtcReleaseGeometry(geometry);
  }
  rtcCommitScene(scene);
  if (rtcGetDeviceError(impl_->device) != RTC_ERROR_NONE)
    throw Error("Embree: the scene could not be built");
  scene_ = scene;
}

bool BounceTracer::intersect(const Vec3f& o, const Vec3f& d, float tNear, float tFar,
                             std::uint32_t* primitive, float* t) const {
  if (surfaces_.empty()) return false;
  RTCIntersectContext context;
  rtcInitIntersectContext(&context);
  RTCRayHit rh{};
  rh.ray.org_x = o[0], rh.ray.org_y = o[1], rh.ray.org_z = o[2];
  rh.ray.dir_x = d[0], rh.ray.dir_y = d[1], rh.ray.dir_z = d[2];
  rh.ray.tnear = tNear;
  rh.ray.tfar = tFar;
  rh.ray.mask = ~0u;
  rh.hit.geomID = RTC_INVALID_GEOMETRY_ID;
  rh.hit.instID[0] = RTC_INVALID_GEOMETRY_ID;
  rtcIntersect1(static_cast<RTCScene>(scene_), &context, &rh);
  if (rh.hit.geomID == RTC_INVALID_GEOMETRY_ID) return false;
  *primitive = rh.hit.primID;
  *t = rh.ray.tfar;
  return true;
}

bool BounceTracer::occluded(const Vec3f& o, const Vec3f& d, float tNear) const {
  if (surfaces_.empty()) return false;
  RTCIntersectContext context;
  rtcInitIntersectContext(&context);
  RTCRay ray{};
  ray.org_x = o[0], ray.org_y = o[1], ray.org_z = o[2];
  ray.dir_x = d[0], ray.dir_y = d[1], ray.dir_z = d[2];
  ray.tnear = tNear;
  ray.tfar = std::numeric_limits<float>::infinity();
  ray.mask = ~0u;
  rtcOccluded1(static_cast<RTCScene>(scene_), &context, &ray);
  return ray.tfar < 0;  // Embree sets tfar to -inf on a hit
}

void BounceTracer::intersectAll(std::vector<FirstSegment>& segments) const {
  if (segments.empty()) return;
  if (surfaces_.empty()) {
    for (auto& s : segments) s.hit = false;
    return;
  }
  std::vector<RTCRayHit> rays(segments.size());
  for (std::size_t i = 0; i < segments.size(); ++i) {
    RTCRayHit& rh = rays[i];
    rh = RTCRayHit{};
    const FirstSegment& s = segments[i];
    rh.ray.org_x = s.origin[0], rh.ray.org_y = s.origin[1], rh.ray.org_z = s.origin[2];
    rh.ray.dir_x = s.dir[0], rh.ray.dir_y = s.dir[1], rh.ray.dir_z = s.dir[2];
    rh.ray.tnear = 0.f;
    rh.ray.tfar = std::numeric_limits<float>::infinity();
    rh.ray.mask = ~0u;
    rh.hit.geomID = RTC_INVALID_GEOMETRY_ID;
    rh.hit.instID[0] = RTC_INVALID_GEOMETRY_ID;
  }
  RTCIntersectContext context;
  rtcInitIntersectContext(&context);
  context.flags = RTC_INTERSECT_CONTEXT_FLAG_COHERENT;
  rtcIntersect1M(static_cast<RTCScene>(scene_), &context, rays.data(), unsigned(rays.size()),
                 sizeof(RTCRayHit));
  for (std::size_t i = 0; i < segments.size(); ++i) {
    segments[i].hit = rays[i].hit.geomID != RTC_INVALID_GEOMETRY_ID;
    segments[i].primitive = rays[i].hit.primID;
    segments[i].t = rays[i].ray.tfar;
  }
}

namespace {
// The sensor's side of a first hit's surface and the specular reflection of -u in it.
void firstReflection(const BounceSurface& surface, const Vec3& u, Vec3& n, Vec3& w) {
  n = normalOf(surface);
  if (dot3(n, u) < 0) n = {-n[0], -n[1], -n[2]};
  w = {-u[0], -u[1], -u[2]};
  const double wn = dot3(w, n);
  for (int i = 0; i < 3; ++i) w[i] -= 2 * wn * n[i];
}
}  // namespace

bool firstSegment(const BounceTracer& tracer, const SarGeometry& g, const Vec3& point,
                  std::uint32_t primitive, FirstSegment* segment) {
  const BounceSurface& first = tracer.surface(primitive);
  if (!(first.reflect > 0)) return false;
  Vec3 n, w;
  firstReflection(first, g.u, n, w);
  segment->origin =
      toFloat({point[0] + kLeave * n[0], point[1] + kLeave * n[1], point[2] + kLeave * n[2]});
  segment->dir = toFloat(w);
  return true;
}

int followSpecularPath(const BounceTracer& tracer, const SarGeometry& g, const Vec3& point,
                       std::uint32_t primitive, double firstSlantRange, double tube, int maxBounces,
                       bool coherent, BounceReturn* out, const FirstSegment* known) {
  const BounceSurface& first = tracer.surface(primitive);
  double weight = first.reflect;
  if (!(weight > 0) || maxBounces < 2) return 0;
  const double specularWeight = coherent ? 2 : 1, diffuseWeight = coherent ? 4 : 2;
  const Vec3& u = g.u;
  Vec3 n, w, p = point;
  firstReflection(first, u, n, w);  // the side the sensor sees, and the first reflection
  const double entryAzimuth = g.azimuth(point);
  double path = firstSlantRange;
  int written = 0;
  for (int level = 2; level <= maxBounces; ++level) {
    if (level > 2) {
      const double wn = dot3(w, n);
      for (int i = 0; i < 3; ++i) w[i] -= 2 * wn * n[i];  // specular reflection
    }
    const Vec3 origin{p[0] + kLeave * n[0], p[1] + kLeave * n[1], p[2] + kLeave * n[2]};
    std::uint32_t hit = 0;
    float t = 0;
    if (level == 2 && known) {
      if (!known->hit) break;
      hit = known->primitive, t = known->t;
    } else if (!tracer.intersect(toFloat(origin), toFloat(w), 0.f,
                                 std::numeric_limits<float>::infinity(), &hit, &t)) {
      break;
    }
    const Vec3 q{origin[0] + t * w[0], origin[1] + t * w[1], origin[2] + t * w[2]};
    path += std::sqrt((q[0] - p[0]) * (q[0] - p[0]) + (q[1] - p[1]) * (q[1] - p[1]) +
                      (q[2] - p[2]) * (q[2] - p[2]));
    const BounceSurface& surface = tracer.surface(hit);
    n = normalOf(surface);
    if (dot3(n, w) > 0) n = {-n[0], -n[1], -n[2]};  // the side the ray arrives on
    const double cosIn = -dot3(n, w), cosOut = dot3(n, u);
    if (cosIn > 1e-9 && cosOut > 0) {
      const Vec3 leave{q[0] + kLeave * n[0], q[1] + kLeave * n[1], q[2] + kLeave * n[2]};
      if (!tracer.occluded(toFloat(leave), toFloat(u), 0.f)) {
        Vec3 h{u[0] - w[0], u[1] - w[1], u[2] - w[2]};
        const double hl = std::sqrt(dot3(h, h));
        const double nh = hl > 0 ? std::clamp(dot3(n, h) / hl, 0.0, 1.0) : 0.0;
        const double specular = surface.s > 0 ? surface.s * std::pow(nh, double(surface.invR)) *
                                                    std::sqrt(cosIn * cosOut) / cosIn
                                              : 0.0;
        const double diffuse =
            surface.k > 0 ? surface.k * std::pow(cosIn * cosOut, 0.5 * surface.b) / cosIn : 0.0;
        const double power = weight * (specularWeight * specular + diffuseWeight * diffuse) * tube;
        if (power > 0) {
          BounceReturn& r = out[written++];
          r.level = level;
          r.azimuth = 0.5 * (entryAzimuth + g.azimuth(q));
          r.slantRange = 0.5 * (path + g.slantRange(q));
          r.power = power;
          r.dominant = power * surface.dominant;
          r.lastPrimitive = hit;
        }
      }
    }
    weight *= surface.reflect;
    if (!(weight > 0)) break;
    p = q;
  }
  return written;
}

std::pair<std::size_t, std::size_t> facingSteepFaces(const BounceTracer& tracer,
                                                     const SarGeometry& g,
                                                     const std::vector<float>& vertices,
                                                     const std::vector<std::uint32_t>& indices) {
  const std::size_t nt = indices.size() / 3;
  auto steep = [&](std::uint32_t prim) { return std::abs(tracer.surface(prim).normal[2]) < 0.5f; };
  std::size_t tested = 0, facing = 0;
  for (std::size_t i = 0; i < nt; ++i) {
    if (!steep(std::uint32_t(i))) continue;
    Vec3 n = normalOf(tracer.surface(std::uint32_t(i)));
    const double nu = dot3(n, g.u);
    if (std::abs(nu) < 1e-6) continue;  // edge-on: the sensor does not see it
    if (nu < 0) n = {-n[0], -n[1], -n[2]};
    ++tested;
    Vec3 c{0, 0, 0};
    for (int k = 0; k < 3; ++k)
      for (int a = 0; a < 3; ++a) c[a] += vertices[3 * indices[3 * i + k] + a] / 3.0;
    const double un = std::abs(nu);
    const Vec3 w{-g.u[0] + 2 * un * n[0], -g.u[1] + 2 * un * n[1], -g.u[2] + 2 * un * n[2]};
    const Vec3 o{c[0] + kLeave * n[0], c[1] + kLeave * n[1], c[2] + kLeave * n[2]};
    std::uint32_t hit = 0;
    float t = 0;
    if (tracer.intersect(toFloat(o), toFloat(w), 0.f, std::numeric_limits<float>::infinity(), &hit,
                         &t) &&
        steep(hit))
      ++facing;
  }
  return {facing, tested};
}

}  // namespace lisar::detail
