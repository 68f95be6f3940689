// Issue 17: the default ground filter on the hard scenes (ground_hardscenes.hpp) with exact truth
// (steep wooded slope with houses, ramp onto a bridge, terraces, low noise, gaps), its two
// steps (low-outlier removal, region growing) on closed-form cases, and kappa.
#include <cmath>
#include <string>

#include "lisar/core/error.hpp"
#include "lisar/lidar/ground.hpp"
#include "lisar/lidar/ground_hardscenes.hpp"
#include "lisar/lidar/ground_testscene.hpp"
#include "test_support.hpp"

namespace lisar {
namespace {

GroundErrors runSmrf(const PointCloud& cloud, const std::vector<std::uint8_t>& truth,
                     const SmrfOptions& options = {}) {
  const std::vector<std::uint8_t> all(cloud.size(), 1);
  return compareGround(truth, smrfGround(cloud, all, options));
}

SmrfOptions issue4Smrf() {
  SmrfOptions o;
  o.lowOutlierDepth = 0;
  o.growStep = 0;
  return o;
}

TEST(GroundErrors, KappaByItsDefinition) {
  // 60 reference ground (6 rejected), 40 objects (4 accepted): observed agreement 0.9, chance
  // (60 * 58 + 40 * 42) / 100^2 = 0.516, kappa = (0.9 - 0.516) / (1 - 0.516).
  GroundErrors e;
  e.referenceGround = 60, e.referenceObject = 40, e.groundRejected = 6, e.objectAccepted = 4;
  EXPECT_NEAR(e.kappa(), (0.9 - 0.516) / 0.484, 1e-12);
  GroundErrors perfect;
  perfect.referenceGround = 5, perfect.referenceObject = 5;
  EXPECT_DOUBLE_EQ(perfect.kappa(), 1.0);
  GroundErrors inverted = perfect;
  inverted.groundRejected = 5, inverted.objectAccepted = 5;
  EXPECT_DOUBLE_EQ(inverted.kappa(), -1.0);
}

TEST(HardScenes, AreDeterministicAndCarryTruthForEveryPoint) {
  for (const HardGroundSceneKind kind : allHardGroundScenes()) {
    const HardGroundScene a = makeHardGroundScene(kind, 3), b = makeHardGroundScene(kind, 3);
    SCOPED_TRACE(a.name);
    ASSERT_EQ(a.cloud.size(), a.truth.size());
    EXPECT_GT(a.cloud.size(), 30000u);
    EXPECT_EQ(a.cloud.z, b.cloud.z);
    EXPECT_FALSE(a.cloud.hasReturns());  // x y z only, as the ISPRS samples
    EXPECT_FALSE(a.cloud.hasClassification());
    std::size_t ground = 0;
    for (const auto t : a.truth) ground += t;
    EXPECT_GT(ground, a.truth.size() / 2);
    EXPECT_LT(ground, a.truth.size());
    EXPECT_GT(a.cloud.x.front(), 5.1e5);  // UTM-sized coordinates
  }
  EXPECT_THROW(makeHardGroundScene(HardGroundSceneKind::Terraces, 1, 0.0), Error);
}

// The figures measured with the default filter (bench_ground --scenes, seed 1, 1 m spacing;
// docs/notes/issue-17.md); tolerance 0.3 points on each error.
struct Measured {
  HardGroundSceneKind kind;
  double typeI, typeII, total;
};

TEST(HardScenes, DefaultFilterKeepsTheMeasuredFigures) {
  const Measured table[] = {
      {HardGroundSceneKind::SteepWoodedSlope, 0.53, 6.78, 1.48},
      {HardGroundSceneKind::RampBridge, 0.15, 1.90, 0.25},
      {HardGroundSceneKind::Terraces, 0.18, 2.28, 0.22},
      {HardGroundSceneKind::LowNoise, 0.01, 0.88, 0.15},
      {HardGroundSceneKind::CoverageGaps, 0.00, 3.52, 0.46},
  };
  double meanTotal = 0;
  for (const Measured& m : table) {
    const HardGroundScene s = makeHardGroundScene(m.kind);
    SCOPED_TRACE(s.name);
    const GroundErrors e = runSmrf(s.cloud, s.truth);
    EXPECT_NEAR(100 * e.typeI(), m.typeI, 0.3);
    EXPECT_NEAR(100 * e.typeII(), m.typeII, 0.3);
    EXPECT_NEAR(100 * e.total(), m.total, 0.3);
    meanTotal += e.total() / 5;
  }
  EXPECT_NEAR(100 * meanTotal, 0.51, 0.1);
}

TEST(HardScenes, IssueFourSmrfFailsWhereTheNewStepsHelp) {
  // Low outliers: the progressive opening sinks everywhere, every ground point is rejected.
  const HardGroundScene noise = makeHardGroundScene(HardGroundSceneKind::LowNoise);
  EXPECT_GT(runSmrf(noise.cloud, noise.truth, issue4Smrf()).typeI(), 0.99);
  SmrfOptions lowOnly = issue4Smrf();
  lowOnly.lowOutlierDepth = 1.0;
  EXPECT_LT(runSmrf(noise.cloud, noise.truth, lowOnly).typeI(), 0.001);
  // Terraces: the opening cuts the lobes of the winding walls (Type I 13.9 %); growing gives
  // nearly all of them back.
  const HardGroundScene terraces = makeHardGroundScene(HardGroundSceneKind::Terraces);
  EXPECT_NEAR(100 * runSmrf(terraces.cloud, terraces.truth, issue4Smrf()).typeI(), 13.92, 0.3);
  SmrfOptions growOnly = issue4Smrf();
  growOnly.growStep = 0.2;
  EXPECT_LT(runSmrf(terraces.cloud, terraces.truth, growOnly).typeI(), 0.003);
  // At 2 m spacing most 1 m cells are empty: the growth walks over them (measured totals:
  // 1.33 % with it, 3.15 % without).
  const HardGroundScene sparse = makeHardGroundScene(HardGroundSceneKind::Terraces, 1, 2.0);
  SmrfOptions noGrow;
  noGrow.growStep = 0;
  EXPECT_NEAR(100 * runSmrf(sparse.cloud, sparse.truth).total(), 1.33, 0.3);
  EXPECT_NEAR(100 * runSmrf(sparse.cloud, sparse.truth, noGrow).total(), 3.15, 0.3);
}

// A flat plane (0.5 m spacing) with the given extra points.
struct Plane {
  PointCloud cloud;
  std::vector<std::uint8_t> truth;
  explicit Plane(double side) {
    GroundTestScene s;
    s.width = s.depth = side;
    s.noise = 0.02;
    cloud = makeGroundTestScene(s);
    truth = groundTruthOf(cloud);
  }
  void add(double x, double y, double z) {
    cloud.x.push_back(x), cloud.y.push_back(y), cloud.z.push_back(z);
    cloud.classification.push_back(1), cloud.returnNumber.push_back(1);
    cloud.numberOfReturns.push_back(1), truth.push_back(0);
  }
};

TEST(SmrfLowOutliers, IsolatedPointsAndAClusterLeaveTheGroundWhole) {
  Plane p(120);
  for (int k = 0; k < 40; ++k) p.add(5.3 + 2.9 * k, 7.1 + 2.7 * k, 100 - 3 - 0.5 * k);  // 3-22 m
  for (int k = 0; k < 20; ++k)  // a multipath cluster, 2.5 m across, 6 m down
    p.add(60 + 0.5 * (k % 5), 80 + 0.5 * (k / 5), 94 + 0.01 * k);
  const GroundErrors with = runSmrf(p.cloud, p.truth);
  EXPECT_EQ(with.groundRejected, 0u);
  EXPECT_EQ(with.objectAccepted, 0u);
  EXPECT_GT(runSmrf(p.cloud, p.truth, issue4Smrf()).groundRejected, 100u);
}

TEST(SmrfLowOutliers, ADitchAndATerraceStepAreNotOutliers) {
  // A 2 m deep, 2 m wide ditch along x and a 3 m step down at y > 80: terrain everywhere.
  GroundTestScene s;
  s.width = s.depth = 120;
  PointCloud cloud = makeGroundTestScene(s);
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    if (std::fabs(cloud.y[i] - 40) < 1) cloud.z[i] -= 2;
    if (cloud.y[i] > 80) cloud.z[i] -= 3;
  }
  const std::vector<std::uint8_t> all(cloud.size(), 1);
  SmrfOptions growOff;
  growOff.growStep = 0;  // the outlier step alone changes nothing here
  EXPECT_EQ(smrfGround(cloud, all, growOff), smrfGround(cloud, all, issue4Smrf()));
}

TEST(SmrfGrow, ALobeOverAWallComesBackAndRoofsStayObjects) {
  // Upper level 3 m above the lower one for y > 60, with a half-disk lobe of radius 12 m
  // reaching down to y = 48; a 20 m x 20 m x 8 m building on the lower level.
  GroundTestScene s;
  s.width = s.depth = 140;
  s.boxes = {{90, 10, 110, 30, 8}};
  PointCloud cloud = makeGroundTestScene(s);
  const std::vector<std::uint8_t> truth = groundTruthOf(cloud), all(cloud.size(), 1);
  std::vector<std::uint8_t> lobe(cloud.size(), 0);
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    const double dx = cloud.x[i] - 50, dy = cloud.y[i] - 60;
    lobe[i] = cloud.y[i] <= 60 && dx * dx + dy * dy < 144;
    if (cloud.y[i] > 60 || lobe[i]) cloud.z[i] += 3;
  }
  const std::vector<std::uint8_t> cut = smrfGround(cloud, all, issue4Smrf());
  std::size_t lobeCut = 0;
  for (std::size_t i = 0; i < cloud.size(); ++i) lobeCut += lobe[i] && !cut[i];
  EXPECT_GT(lobeCut, 100u);  // the opening takes the lobe for an object
  const std::vector<std::uint8_t> grown = smrfGround(cloud, all, SmrfOptions{});
  const GroundErrors e = compareGround(truth, grown);
  EXPECT_LE(e.groundRejected, 5u);  // of 78,400 (measured: 3, at the wall's foot)
  EXPECT_EQ(e.objectAccepted, 0u);  // the roof stands 8 m above its neighbours
}

TEST(SmrfGrow, ResultDoesNotDependOnThreadsAndOptionsAreChecked) {
  const HardGroundScene s = makeHardGroundScene(HardGroundSceneKind::SteepWoodedSlope);
  const std::vector<std::uint8_t> all(s.cloud.size(), 1);
  SmrfOptions one, two;
  one.threads = 1, two.threads = 2;
  EXPECT_EQ(smrfGround(s.cloud, all, one), smrfGround(s.cloud, all, two));
  auto message = [&](const SmrfOptions& o) {
    try {
      smrfGround(s.cloud, all, o);
    } catch (const Error& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  SmrfOptions bad;
  bad.growStep = -1;
  EXPECT_EQ(message(bad), "smrf: grow step must be >= 0 (got -1)");
  bad = {};
  bad.lowOutlierRing = 0;
  EXPECT_EQ(message(bad), "smrf: low outlier ring must be > 0 (got 0)");
  bad = {};
  bad.lowOutlierDepth = NAN;
  EXPECT_EQ(message(bad), "smrf: low outlier depth must be >= 0 (got nan)");
}

}  // namespace
}  // namespace lisar
