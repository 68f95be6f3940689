// The synthetic city's cloud agrees with its own truth: ground on the DTM, roofs at the
// building heights, multiple returns in the forest and none on roofs, per-region spread equal to
// the true roughness combined with the range noise.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>

#include "lisar/core/error.hpp"
#include "lisar/lidar/synth.hpp"
#include "test_support.hpp"

namespace lisar {
namespace {

struct Scanned {
  SyntheticCity city;
  PointCloud cloud;
  SynthScanStats stats;
};

SynthOptions smallCity() {
  SynthOptions o;
  o.density = 3.0;  // the default 300 m city, sparser: ~270k pulses
  return o;
}

const Scanned& scanned() {
  static const Scanned s = [] {
    SyntheticCity city = generateCity(smallCity());
    SynthScanStats stats;
    PointCloud cloud = scanCityToCloud(city, &stats);
    return Scanned{std::move(city), std::move(cloud), stats};
  }();
  return s;
}

double localX(const SyntheticCity& c, double x) { return x - c.options().originE; }
double localY(const SyntheticCity& c, double y) { return y - c.options().originN; }
int regionOf(const PointCloud& cloud, std::size_t i) {
  return int(cloud.findExtra("region_id")->values[i]);
}
// True when the top surface jumps (a wall, a crown edge) within 0.1 m of (x, y): range noise
// moves a point by up to a centimetre sideways, so there its truth is ambiguous.
bool nearStep(const SyntheticCity& city, double x, double y) {
  const double z = city.surfaceHeight(x, y);
  for (double dx : {-0.1, 0.1})
    for (double dy : {-0.1, 0.1})
      if (std::abs(city.surfaceHeight(x + dx, y + dy) - z) > 0.5) return true;
  return false;
}

TEST(SynthCity, HoldsEveryKindOfSurfaceAndBuilding) {
  const SyntheticCity& city = scanned().city;
  std::map<std::string, int> kinds, roofs;
  double tallest = 0;
  for (const SynthBuilding& b : city.buildings()) {
    ++kinds[b.kind], ++roofs[b.roofType];
    tallest = std::max(tallest, b.height());
  }
  for (const char* k : {"house", "shed", "block", "l_block", "courtyard", "tower"})
    EXPECT_GT(kinds[k], 0) << k;
  for (const char* r : {"flat", "gable", "hip"}) EXPECT_GT(roofs[r], 0) << r;
  EXPECT_GE(tallest, 60.0);
  std::map<std::string, int> classes;
  for (const SynthRegion& r : city.regions()) {
    ++classes[r.className];
    const std::string n = r.name;
    if (n.rfind("street", 0) == 0) {
      EXPECT_TRUE(r.roughness >= 0.01 && r.roughness <= 0.05) << n;
    }
    if (n.rfind("lawn", 0) == 0) {
      EXPECT_TRUE(r.roughness >= 0.1 && r.roughness <= 0.3) << n;
    }
    if (n.rfind("meadow", 0) == 0 || n.rfind("crop", 0) == 0) {
      EXPECT_TRUE(r.roughness >= 0.3 && r.roughness <= 1.0) << n;
    }
    if (n.rfind("forest", 0) == 0) {
      EXPECT_GT(r.roughness, 1.0) << n;
    }
  }
  for (const char* c : {"road", "ground", "low_vegetation", "high_vegetation", "building", "water"})
    EXPECT_GT(classes[c], 0) << c;
  // Region areas tile the scene.
  double area = 0;
  for (const SynthRegion& r : city.regions()) area += r.area;
  EXPECT_NEAR(area, 300.0 * 300.0, 1e-6);
  // One steep slope: somewhere the terrain is steeper than 30 degrees.
  double steepest = 0;
  for (double y = 0.5; y < 300; y += 1.0)
    for (double x = 0.5; x < 300; x += 1.0) {
      const double gx = city.terrainHeight(x + 0.25, y) - city.terrainHeight(x - 0.25, y);
      const double gy = city.terrainHeight(x, y + 0.25) - city.terrainHeight(x, y - 0.25);
      steepest = std::max(steepest, std::hypot(gx, gy) / 0.5);
    }
  EXPECT_GT(std::atan(steepest) * 180 / M_PI, 30.0);
}

TEST(SynthCity, CloudHasPulseStructure) {
  const auto& [city, cloud, stats] = scanned();
  ASSERT_EQ(cloud.size(), stats.points);
  EXPECT_EQ(stats.flightLines, 2);
  // ~ density x area pulses; every pulse's returns are consecutive, share the GPS time and are
  // numbered 1..n.
  EXPECT_NEAR(double(stats.pulses), 3.0 * 300 * 300, 0.05 * 3.0 * 300 * 300);
  std::uint64_t pulses = 0;
  for (std::size_t i = 0; i < cloud.size();) {
    const int n = cloud.numberOfReturns[i];
    ASSERT_GE(n, 1);
    ASSERT_LE(i + n, cloud.size());
    for (int r = 0; r < n; ++r) {
      ASSERT_EQ(cloud.returnNumber[i + r], r + 1) << "point " << i + r;
      ASSERT_EQ(cloud.numberOfReturns[i + r], n);
      ASSERT_EQ(cloud.gpsTime[i + r], cloud.gpsTime[i]);
      if (r > 0) {
        ASSERT_LT(cloud.z[i + r], cloud.z[i + r - 1]);  // later returns lie lower
      }
    }
    if (i > 0) {
      ASSERT_GT(cloud.gpsTime[i], cloud.gpsTime[i - 1]);
    }
    i += n;
    ++pulses;
  }
  EXPECT_LE(pulses, stats.pulses);
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    ASSERT_GE(localX(city, cloud.x[i]), 0.0);
    ASSERT_LT(localX(city, cloud.x[i]), 300.0);
    ASSERT_LE(std::abs(cloud.scanAngleDeg[i]), 20.0f);
    const int c = cloud.classification[i];
    ASSERT_TRUE(c == 2 || c == 3 || c == 4 || c == 5 || c == 6 || c == 9 || c == 11) << c;
  }
}

TEST(SynthCity, GroundPointsLieOnTheDtmWithinRoughnessAndNoise) {
  const auto& [city, cloud, stats] = scanned();
  const double noise = city.options().rangeNoise;
  std::size_t n = 0, outside4 = 0;
  double sumNormalised = 0;
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    if (cloud.classification[i] != 2) continue;
    const double x = localX(city, cloud.x[i]), y = localY(city, cloud.y[i]);
    const double sigma = city.region(regionOf(cloud, i)).floorRoughness;
    const double spread = std::sqrt(sigma * sigma + noise * noise);
    const double r = cloud.z[i] - city.terrainHeight(x, y);
    // The roughness field is bounded by 5.2 sigma; range noise is Gaussian.
    ASSERT_LT(std::abs(r), 5.3 * sigma + 6 * noise) << "point " << i << " at " << x << "," << y;
    outside4 += std::abs(r) > 4 * spread;
    sumNormalised += r / spread;
    ++n;
  }
  ASSERT_GT(n, 50000u);
  EXPECT_LT(double(outside4) / n, 1e-3);
  EXPECT_NEAR(sumNormalised / n, 0.0, 0.05);  // no bias
}

TEST(SynthCity, RoofPointsLieAtTheBuildingHeight) {
  const auto& [city, cloud, stats] = scanned();
  const double noise = city.options().rangeNoise;
  std::map<int, const SynthBuilding*> byRegion;
  for (const SynthBuilding& b : city.buildings()) byRegion[b.regionId] = &b;
  std::map<int, std::pair<double, int>> flatSum;  // building region -> sum of z, count
  std::size_t checked = 0;
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    if (cloud.classification[i] != 6 || cloud.userData[i] == int(SynthMaterial::Wall)) continue;
    const int region = regionOf(cloud, i);
    const SynthBuilding& b = *byRegion.at(region);
    const double x = localX(city, cloud.x[i]), y = localY(city, cloud.y[i]);
    if (nearStep(city, x, y)) continue;
    ASSERT_EQ(city.regionAt(x, y), region) << "roof point " << i << " outside its footprint";
    const double sigma = city.region(region).roughness;
    const double roof = b.roofType == "flat" ? b.eaveZ : city.surfaceHeight(x, y);
    ASSERT_NEAR(cloud.z[i], roof, 5.3 * sigma + 6 * noise) << b.kind << " " << b.id;
    ASSERT_LE(cloud.z[i], b.topZ + 5.3 * sigma + 6 * noise);
    if (b.roofType == "flat") {
      flatSum[region].first += cloud.z[i] - b.eaveZ;
      ++flatSum[region].second;
    }
    ++checked;
  }
  EXPECT_GT(checked, 20000u);
  for (const auto& [region, sum] : flatSum)
    if (sum.second >= 100) {
      EXPECT_NEAR(sum.first / sum.second, 0.0, 0.01) << region;
    }
  // The tower's roof is seen, more than 60 m above its ground.
  for (const SynthBuilding& b : city.buildings())
    if (b.kind == "tower") {
      EXPECT_GE(b.eaveZ - b.groundZ, 60.0);
      EXPECT_GT(flatSum[b.regionId].second, 300);
    }
}

TEST(SynthCity, MultipleReturnsInTheForestNoneOnRoofs) {
  const auto& [city, cloud, stats] = scanned();
  std::size_t forest = 0, forestMulti = 0, forestLastGround = 0, roof = 0, roofMulti = 0;
  for (std::size_t i = 0; i < cloud.size(); i += cloud.numberOfReturns[i]) {
    const int n = cloud.numberOfReturns[i];
    const SynthRegion& first = city.region(regionOf(cloud, i));
    if (first.name.rfind("forest", 0) == 0) {
      ++forest;
      forestMulti += n > 1;
      forestLastGround += n > 1 && cloud.classification[i + n - 1] == 2;
    }
    if (first.className == "building") {
      ++roof;
      roofMulti += n > 1;
    }
  }
  std::printf("forest: %zu pulses, %.1f%% multi-return; roofs: %zu pulses, %.2f%% multi-return\n",
              forest, 100.0 * forestMulti / forest, roof, 100.0 * roofMulti / roof);
  ASSERT_GT(forest, 5000u);
  ASSERT_GT(roof, 20000u);
  EXPECT_GT(double(forestMulti) / forest, 0.5);
  EXPECT_GT(double(forestLastGround) / forestMulti, 0.5);  // last returns reach the ground
  EXPECT_LT(double(roofMulti) / roof, 0.01);
  // Crown returns are vegetation classes by height above ground.
  for (std::size_t i = 0; i < cloud.size(); ++i)
    if (cloud.userData[i] == int(SynthMaterial::Foliage)) {
      const int c = cloud.classification[i];
      ASSERT_TRUE(c == 3 || c == 4 || c == 5);
    }
}

TEST(SynthCity, RegionSpreadMatchesRoughnessAndNoise) {
  const auto& [city, cloud, stats] = scanned();
  const double noise = city.options().rangeNoise;
  struct Acc {
    double s = 0, s2 = 0, cos2 = 0;
    int n = 0;
  };
  std::map<int, Acc> acc;
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    const int id = regionOf(cloud, i);
    const SynthRegion& r = city.region(id);
    if (r.material == SynthMaterial::Foliage || cloud.userData[i] == int(SynthMaterial::Wall))
      continue;
    const bool tiles = r.material == SynthMaterial::RoofTiles;
    if (tiles) continue;  // sloped: the vertical spread also carries the slope times the xy noise
    const double x = localX(city, cloud.x[i]), y = localY(city, cloud.y[i]);
    if (nearStep(city, x, y)) continue;
    const double d = cloud.z[i] - city.surfaceHeight(x, y);  // detrended by the true surface
    Acc& a = acc[id];
    a.s += d, a.s2 += d * d, ++a.n;
    const double c = std::cos(cloud.scanAngleDeg[i] * M_PI / 180);
    a.cos2 += c * c;  // range noise projects on the vertical by cos(scan angle)
  }
  int tested = 0;
  double worst = 0;
  for (const auto& [id, a] : acc) {
    if (a.n < 400) continue;
    const SynthRegion& r = city.region(id);
    const double mean = a.s / a.n, sd = std::sqrt(a.s2 / a.n - mean * mean);
    const double expected = std::sqrt(r.roughness * r.roughness + noise * noise * a.cos2 / a.n);
    EXPECT_NEAR(sd / expected, 1.0, 0.1) << r.name << ": sd " << sd << " expected " << expected;
    worst = std::max(worst, std::abs(sd / expected - 1.0));
    EXPECT_NEAR(mean, 0.0, 0.1 * expected) << r.name;  // crops: the surface includes the offset
    ++tested;
  }
  std::printf("%d regions: measured / expected spread within %.1f%%\n", tested, 100 * worst);
  EXPECT_GE(tested, 15);
}

TEST(SynthCity, ThreadCountDoesNotChangeTheCloud) {
  SynthOptions o = smallCity();
  o.density = 0.5;
  o.threads = 1;
  const PointCloud one = scanCityToCloud(generateCity(o));
  o.threads = 3;
  const PointCloud three = scanCityToCloud(generateCity(o));
  ASSERT_EQ(one.size(), three.size());
  EXPECT_EQ(one.x, three.x);
  EXPECT_EQ(one.z, three.z);
  EXPECT_EQ(one.gpsTime, three.gpsTime);
  EXPECT_EQ(one.classification, three.classification);
  o.seed = 2;
  const PointCloud other = scanCityToCloud(generateCity(o));
  EXPECT_NE(one.z, other.z);
}

TEST(SynthCity, BadOptionsAreErrorsNamingTheOption) {
  auto message = [](SynthOptions o) {
    try {
      generateCity(o);
    } catch (const Error& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  SynthOptions o;
  o.extent = 99;
  EXPECT_EQ(message(o), "synth: --extent must be in [100, 3000] m (got 99)");
  o = {};
  o.density = 0;
  EXPECT_EQ(message(o), "synth: --density must be in (0, 100] pulses/m^2 (got 0)");
  o = {};
  o.density = std::nan("");
  EXPECT_EQ(message(o), "synth: --density must be in (0, 100] pulses/m^2 (got nan)");
  o = {};
  o.crs = "EPSG:4326";
  EXPECT_EQ(message(o),
            "synth: --crs EPSG:4326: the synthetic city needs a projected CRS in metres");
  o = {};
  o.extent = 3000;
  o.density = 30;
  EXPECT_EQ(message(o),
            "synth: 2.7e+08 pulses (density x extent^2) is more than 2e8; split the area into "
            "tiles with --origin");
}

TEST(SynthCity, SmallestExtentStillWorks) {
  SynthOptions o;
  o.extent = 100;
  o.density = 1;
  const SyntheticCity city = generateCity(o);
  SynthScanStats stats;
  const PointCloud cloud = scanCityToCloud(city, &stats);
  EXPECT_GT(cloud.size(), 8000u);
  double area = 0;
  for (const SynthRegion& r : city.regions()) area += r.area;
  EXPECT_NEAR(area, 100.0 * 100.0, 1e-6);
}

}  // namespace
}  // namespace lisar
