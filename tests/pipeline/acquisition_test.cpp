#include <gtest/gtest.h>

#include <cmath>

#include "lisar/core/crs.hpp"
#include "lisar/core/error.hpp"
#include "lisar/lidar/io.hpp"
#include "lisar/pipeline/acquisition.hpp"
#include "lisar/pipeline/pipeline.hpp"
#include "test_support_impl.hpp"

namespace lisar::pipeline {
namespace {

using nlohmann::json;
constexpr double kDeg = M_PI / 180.0;

// A 120 m square cloud in UTM 32N near Stuttgart.
std::filesystem::path writeSquareCloud(const test::TempDir& dir) {
  PointCloud cloud;
  for (double x = 0; x <= 120; x += 10)
    for (double y = 0; y <= 120; y += 10) {
      cloud.x.push_back(513000 + x);
      cloud.y.push_back(5403000 + y);
      cloud.z.push_back(250.0);
    }
  cloud.crs = Crs::fromEpsg(32632);
  const auto path = dir / "square.las";
  writeLas(path, cloud);
  return path;
}

struct Track {
  json orbit;
  Vec3d target;  // map (UTM) coordinates of the scene centre
  double gridHeadingDeg;
};

// A straight track whose zero-Doppler point for the scene centre sees it at `incidence` from a
// height H, flying along true heading psi, right-looking: built in the target's ENU frame.
Track straightTrack(double incidenceDeg, double psiDeg, double height) {
  const Crs utm = Crs::fromEpsg(32632);
  const Vec3d target{513060, 5403060, 250};
  const auto ll = utm.geodeticFromNative(target[0], target[1]);
  const LocalFrame enu(ll[0], ll[1], target[2]);
  const double psi = psiDeg * kDeg, d = height * std::tan(incidenceDeg * kDeg);
  const Vec3d f{std::sin(psi), std::cos(psi), 0}, l{std::cos(psi), -std::sin(psi), 0};
  auto ecefAt = [&](double s) {
    const Vec3d p{-d * l[0] + s * f[0], -d * l[1] + s * f[1], height};
    const auto g = enu.geodeticFromEnu(p[0], p[1], p[2]);
    return LocalFrame::ecefFromGeodetic(g[0], g[1], g[2]);
  };
  const double speed = 200.0, span = 60.0;  // seconds either side
  json vectors = json::array();
  for (double t : {-span, span}) {
    const Vec3d a = ecefAt(speed * t), b = ecefAt(speed * (t + 1e-3));
    vectors.push_back({{"time", t},
                       {"position", a},
                       {"velocity", {(b[0] - a[0]) / 1e-3, (b[1] - a[1]) / 1e-3, (b[2] - a[2]) / 1e-3}}});
  }
  // The flight direction in the map grid (meridian convergence included).
  const auto g2 = enu.geodeticFromEnu(10 * f[0], 10 * f[1], 0);
  const auto m2 = utm.nativeFromGeodetic(g2[0], g2[1]);
  const double gridHeading = std::atan2(m2[0] - target[0], m2[1] - target[1]) / kDeg;
  return {{{"epoch", "2026-12-12T10:00:00Z"}, {"state_vectors", vectors}}, target,
          std::fmod(gridHeading + 360, 360)};
}

json sceneWith(const json& acquisition) {
  json scene = defaultScene();
  for (const auto& [k, v] : acquisition.items()) scene["acquisition"][k] = v;
  return scene;
}

TEST(Acquisition, StateVectorsGiveIncidenceHeadingAndLookOfTheSceneCentre) {
  test::TempDir dir;
  const auto cloud = writeSquareCloud(dir);
  const Track track = straightTrack(41.0, 350.0, 600e3);
  const json scene = sceneWith({{"orbit", track.orbit}});
  Acquisition a = parseAcquisition(scene["acquisition"], scene["sensor"]);
  resolveAcquisition(a, cloud, scene);
  // The map frame's incidence: UTM's scale factor (0.9996 here) tilts it by 0.011 degrees.
  EXPECT_NEAR(a.incidenceDeg, 41.0, 0.02);
  EXPECT_NEAR(a.headingDeg, track.gridHeadingDeg, 0.01);
  EXPECT_TRUE(a.rightLooking);
  EXPECT_NEAR(a.centreRange, 600e3 / std::cos(41 * kDeg), 1.0);
  EXPECT_FALSE(a.exact) << a.geometryNote;  // 85 m half-width at 800 km: 4.5 mm error
  EXPECT_NE(a.geometryNote.find("plane wave"), std::string::npos);
}

TEST(Acquisition, AirborneTrackNeedsExactGeometryAndTheWarpReproducesExactRanges) {
  test::TempDir dir;
  const auto cloud = writeSquareCloud(dir);
  const Track track = straightTrack(45.0, 90.0, 3000.0);
  const json scene = sceneWith({{"orbit", track.orbit}});
  Acquisition a = parseAcquisition(scene["acquisition"], scene["sensor"]);
  resolveAcquisition(a, cloud, scene);
  ASSERT_TRUE(a.exact) << a.geometryNote;  // 85^2 / (2 * 4243) = 0.85 m > 0.1 m
  EXPECT_NEAR(a.planeWaveErrorM, 84.85 * 84.85 / (2 * 3000 * std::sqrt(2.0)), 0.01);
  TriangleMesh mesh;
  mesh.vertices = {{513000, 5403000, 250}, {513120, 5403120, 270}, {513060, 5403060, 250}};
  mesh.faces = {{0, 1, 2}};
  mesh.crsWkt = Crs::fromEpsg(32632).wkt();
  const TriangleMesh warped = warpForExactGeometry(a, mesh);
  // Plane-wave range differences of the warped vertices equal the exact slant-range differences.
  const double c = std::cos(a.incidenceDeg * kDeg), s = std::sin(a.incidenceDeg * kDeg);
  const double h = a.headingDeg * kDeg;
  const Vec3d u{-s * std::cos(h), s * std::sin(h), c};  // right-looking
  auto planeRange = [&](const Vec3d& p) { return -(u[0] * p[0] + u[1] * p[1] + u[2] * p[2]); };
  const Orbit orbit = [&] {
    std::vector<StateVector> v;
    for (const auto& sv : track.orbit["state_vectors"])
      v.push_back({sv["time"], sv["position"].get<Vec3d>(), sv["velocity"].get<Vec3d>()});
    return Orbit(v);
  }();
  const Crs utm = Crs::fromEpsg(32632);
  auto exactRange = [&](const Vec3d& p) {
    const auto ll = utm.geodeticFromNative(p[0], p[1]);
    return orbit.zeroDoppler(LocalFrame::ecefFromGeodetic(ll[0], ll[1], p[2])).slantRange;
  };
  const double planeDelta = planeRange(warped.vertices[1]) - planeRange(warped.vertices[2]);
  const double exactDelta = exactRange(mesh.vertices[1]) - exactRange(mesh.vertices[2]);
  EXPECT_NEAR(planeDelta, exactDelta, 1e-3);
  // Without the warp the plane wave is off by the wavefront curvature (8 cm) at the corner.
  const double unwarped = planeRange(mesh.vertices[1]) - planeRange(mesh.vertices[2]);
  EXPECT_GT(std::abs(unwarped - exactDelta), 0.05);
}

TEST(Acquisition, PresetsKeepThePlaneWaveOnlyWhereItIsAccurateEnough) {
  test::TempDir dir;
  const auto cloud = writeSquareCloud(dir);
  // R = 18 km: d^2/2R = 84.85^2 / 36000 = 0.2 m, 0.4 of the default 0.5 m range pixel.
  const Track track = straightTrack(45.0, 90.0, 18000 * std::cos(45 * kDeg));
  for (const std::string quality : {"fast", "balanced", "accurate"}) {
    json scene = sceneWith({{"orbit", track.orbit}});
    scene["quality"] = quality;
    applyQualityPreset(scene, json{{"acquisition", {{"orbit", track.orbit}}}});
    Acquisition a = parseAcquisition(scene["acquisition"], scene["sensor"]);
    resolveAcquisition(a, cloud, scene);
    EXPECT_NEAR(a.planeWaveErrorM, 0.2, 0.005) << quality;
    // Limits 0.5 / 0.1 / 0.05 range pixel: only fast keeps the plane wave.
    EXPECT_EQ(a.exact, quality != "fast") << quality << ": " << a.geometryNote;
    EXPECT_EQ(a.geometryNote.find(quality == "fast" ? "plane wave" : "exact range-Doppler"), 0u)
        << a.geometryNote;
  }
}

TEST(Acquisition, TheTargetModeCanOverrideTheGeometryDecision) {
  test::TempDir dir;
  const auto cloud = writeSquareCloud(dir);
  const Track track = straightTrack(45.0, 90.0, 3000.0);
  const json scene = sceneWith({{"orbit", track.orbit}});
  Acquisition a = parseAcquisition(scene["acquisition"], scene["sensor"]);
  resolveAcquisition(a, cloud, scene);
  ASSERT_TRUE(a.exact);
  EXPECT_NEAR(a.halfWidthM, 0.5 * std::hypot(120.0, 120.0), 1e-6);
  EXPECT_NEAR(a.heightRangeM, 0.0, 1e-6);
  chooseGeometry(a, false, "chosen by the target");
  EXPECT_FALSE(a.exact);
  EXPECT_EQ(a.geometryNote.find("plane wave: incidence"), 0u) << a.geometryNote;
  EXPECT_NE(a.geometryNote.find("; chosen by the target"), std::string::npos) << a.geometryNote;
}

TEST(Acquisition, PassDirectionGivesTheSunSynchronousHeading) {
  test::TempDir dir;
  const auto cloud = writeSquareCloud(dir);
  for (const char* pass : {"ascending", "descending"}) {
    const json scene = sceneWith({{"pass", pass}});
    Acquisition a = parseAcquisition(scene["acquisition"], scene["sensor"]);
    resolveAcquisition(a, cloud, scene);
    // sin(psi) = cos(98.2 deg) / cos(48.78 deg): -10.9 deg (ascending), 190.9 deg (descending).
    const double psi = std::asin(std::cos(98.2 * kDeg) / std::cos(48.78 * kDeg)) / kDeg;
    EXPECT_NEAR(a.headingDeg, std::string(pass) == "ascending" ? 360 + psi : 180 - psi, 0.05);
  }
}

TEST(Acquisition, BadAcquisitionsAreErrorsNamingTheKey) {
  const json sensor = defaultScene()["sensor"];
  auto expectError = [&](const json& acq, const std::string& text) {
    json full = defaultScene()["acquisition"];
    for (const auto& [k, v] : acq.items()) full[k] = v;
    try {
      parseAcquisition(full, sensor);
      ADD_FAILURE() << "no error for " << acq.dump();
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find(text), std::string::npos) << e.what();
    }
  };
  expectError({{"geometry", "curved"}}, "acquisition.geometry");
  expectError({{"geometry", "exact"}}, "needs orbit state vectors");
  expectError({{"pass", "sideways"}}, "acquisition.pass");
  expectError({{"orbit", {{"state_vectors", {{{"time", 0}}}}}}}, "state_vectors[0]");
  expectError({{"orbit", {{"vectors", 1}}}}, "unknown key 'vectors'");
}

}  // namespace
}  // namespace lisar::pipeline
