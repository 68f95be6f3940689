// The traced bounce step on its own (no OpenGL): one path of a dihedral against its closed form.
#include "../../simulate/src/bounce_tracer.hpp"

#include <gtest/gtest.h>

#include <cmath>

namespace lisar::detail {
namespace {

// Ground x in [70, 100], y in [0, 40] (s 0.5) and a wall in x = 100 facing -x, 10 m high (s 1).
struct DihedralTracer {
  BounceTracer tracer;
  DihedralTracer() {
    const std::vector<float> v = {70,  0, 0, 100, 0, 0,  100, 40, 0,  70,  40, 0,
                                  100, 0, 0, 100, 0, 10, 100, 40, 10, 100, 40, 0};
    const std::vector<std::uint32_t> idx = {0, 1, 2, 0, 2, 3, 4, 5, 6, 4, 6, 7};
    BounceSurface ground, wall;
    ground.normal = {0, 0, 1}, ground.reflect = 0.5f, ground.k = 0, ground.s = 0.5f;
    ground.invR = 5;
    wall.normal = {-1, 0, 0}, wall.reflect = 1, wall.k = 0, wall.s = 1, wall.invR = 5;
    tracer.build(v, idx, {ground, ground, wall, wall});
  }
};

TEST(BounceTracer, DihedralPathsReturnAtTheCornerWithTheClosedFormPower) {
  DihedralTracer scene;
  SensorConfig sensor;
  sensor.incidenceDeg = 35;
  const SarGeometry g(sensor);
  const double st = std::sin(35 * M_PI / 180), tube = 0.01;
  BounceReturn out[4];
  // Ground first (3 m before the wall foot: the reflection meets the wall at 3 / tan(theta)).
  const Vec3 ground{97, 20, 0};
  ASSERT_EQ(
      followSpecularPath(scene.tracer, g, ground, 0, g.slantRange(ground), tube, 2, false, out), 1);
  EXPECT_EQ(out[0].level, 2);
  EXPECT_NEAR(out[0].slantRange, 100 * st, 1e-4);  // the corner's range, half the path
  EXPECT_NEAR(out[0].azimuth, 20, 1e-6);
  EXPECT_EQ(out[0].lastPrimitive / 2, 1u);  // the wall
  // R_ground x s_wall (n.h = 1) x sqrt(cos_i cos_o) / cos_i (= 1 at a retro corner) x tube.
  EXPECT_NEAR(out[0].power, 0.5 * tube, 1e-6 * tube);
  // Wall first: the other order, the same power; coherent: the pair in phase, twice each.
  const Vec3 wall{100, 20, 4};
  ASSERT_EQ(followSpecularPath(scene.tracer, g, wall, 2, g.slantRange(wall), tube, 5, true, out),
            1);
  EXPECT_NEAR(out[0].slantRange, 100 * st, 1e-4);
  EXPECT_EQ(out[0].lastPrimitive / 2, 0u);  // the ground
  EXPECT_NEAR(out[0].power, 2 * 0.5 * tube, 1e-6 * tube);
  // Too far from the wall (h tan(theta) = 7 m): the reflection passes over it.
  const Vec3 far{80, 20, 0};
  EXPECT_EQ(followSpecularPath(scene.tracer, g, far, 0, g.slantRange(far), tube, 5, false, out), 0);
  // One bounce only: no path.
  EXPECT_EQ(
      followSpecularPath(scene.tracer, g, ground, 0, g.slantRange(ground), tube, 1, false, out), 0);
  // The stream API gives the same first hit as the single ray.
  std::vector<FirstSegment> segments(1);
  ASSERT_TRUE(firstSegment(scene.tracer, g, ground, 0, &segments[0]));
  scene.tracer.intersectAll(segments);
  ASSERT_TRUE(segments[0].hit);
  BounceReturn viaStream[4];
  ASSERT_EQ(followSpecularPath(scene.tracer, g, ground, 0, g.slantRange(ground), tube, 2, false,
                               viaStream, &segments[0]),
            1);
  ASSERT_EQ(
      followSpecularPath(scene.tracer, g, ground, 0, g.slantRange(ground), tube, 2, false, out), 1);
  EXPECT_EQ(viaStream[0].slantRange, out[0].slantRange);
  EXPECT_EQ(viaStream[0].power, out[0].power);
  // A lone wall and ground: no steep face sees another.
  const auto [facing, tested] = facingSteepFaces(
      scene.tracer, g,
      {70, 0, 0, 100, 0, 0, 100, 40, 0, 70, 40, 0, 100, 0, 0, 100, 0, 10, 100, 40, 10, 100, 40, 0},
      {0, 1, 2, 0, 2, 3, 4, 5, 6, 4, 6, 7});
  EXPECT_EQ(tested, 2u);
  EXPECT_EQ(facing, 0u);
}

}  // namespace
}  // namespace lisar::detail
