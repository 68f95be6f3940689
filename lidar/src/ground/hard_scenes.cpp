// Hard synthetic ground-filter scenes (ground_hardscenes.hpp): each is a terrain function, a
// list of objects (houses, trees, cars, a bridge deck) and what a pulse at (x, y) hits; the truth
// is known exactly because every point is generated from the surface it lies on.
#include <algorithm>
#include <array>
#include <cmath>
#include <functional>
#include <numbers>
#include <random>

#include "lisar/core/error.hpp"
#include "lisar/lidar/ground_hardscenes.hpp"

namespace lisar {
namespace {

constexpr double kTwoPi = 2 * std::numbers::pi;
constexpr double kOriginX = 512000, kOriginY = 5403000;

struct Hit {
  bool present = true;  // false: no return (water, a gap in coverage)
  double z = 0;
  bool ground = true;
};

// A rectangular building; gable roof (ridge along x when ridgeAlongX) or flat (ridge == eave).
struct House {
  double x0, y0, x1, y1, base, eave, ridge;
  bool ridgeAlongX = true;
  bool inside(double x, double y, double margin = 0) const {
    return x >= x0 - margin && x <= x1 + margin && y >= y0 - margin && y <= y1 + margin;
  }
  double roof(double x, double y) const {
    const double v = ridgeAlongX ? y : x, lo = ridgeAlongX ? y0 : x0, hi = ridgeAlongX ? y1 : x1;
    const double half = 0.5 * (hi - lo), across = std::fabs(v - 0.5 * (lo + hi));
    return base + eave + (ridge - eave) * (1 - across / half);
  }
};

struct Tree {
  double x, y, radius, height;
};

using Rng = std::mt19937;
double uniform(Rng& rng, double a, double b) {
  return std::uniform_real_distribution<double>(a, b)(rng);
}

// A pulse inside a crown hits the canopy (probability `canopy`), the understory 0.3-1.5 m above
// the terrain (`understory`), else the terrain. Returns false when (x, y) is under no crown.
bool treeHit(const std::vector<Tree>& trees, double x, double y, double terrain, double canopy,
             double understory, Rng& rng, Hit& hit) {
  for (const Tree& t : trees) {
    const double d2 = ((x - t.x) * (x - t.x) + (y - t.y) * (y - t.y)) / (t.radius * t.radius);
    if (d2 >= 1) continue;
    const double u = uniform(rng, 0, 1);
    if (u < canopy) {
      // Crown: a half-ellipsoid over the upper 45 % of the tree, points spread 25 % deep into it.
      const double top = t.height * (0.55 + 0.45 * std::sqrt(1 - d2));
      hit = {true, terrain + top - uniform(rng, 0, 0.25 * t.height), false};
    } else if (u < canopy + understory) {
      hit = {true, terrain + uniform(rng, 0.3, 1.5), false};
    } else {
      hit = {true, terrain, true};
    }
    return true;
  }
  return false;
}

// What a pulse at (x, y) over terrain height t hits: a roof, a tree (treeHit) or the terrain.
Hit roofTreeOrTerrain(const std::vector<House>& houses, const std::vector<Tree>& trees, double x,
                      double y, double t, double canopy, double understory, Rng& rng) {
  for (const House& h : houses)
    if (h.inside(x, y)) return Hit{true, h.roof(x, y), false};
  Hit hit;
  if (treeHit(trees, x, y, t, canopy, understory, rng, hit)) return hit;
  return Hit{true, t, true};
}

// Random trees that keep `clearance` metres from every house and from `blocked` (x, y).
std::vector<Tree> plantTrees(int count, double extent, double rMin, double rMax, double hMin,
                             double hMax, const std::vector<House>& houses,
                             const std::function<bool(double, double)>& blocked, Rng& rng) {
  std::vector<Tree> trees;
  for (int attempt = 0; attempt < count * 20 && int(trees.size()) < count; ++attempt) {
    Tree t{uniform(rng, 0, extent), uniform(rng, 0, extent), uniform(rng, rMin, rMax),
           uniform(rng, hMin, hMax)};
    bool ok = !blocked(t.x, t.y);
    for (const House& h : houses) ok = ok && !h.inside(t.x, t.y, t.radius + 2);
    if (ok) trees.push_back(t);
  }
  return trees;
}

struct Builder {
  HardGroundScene scene;
  void add(double x, double y, double z, bool ground) {
    scene.cloud.x.push_back(kOriginX + x);
    scene.cloud.y.push_back(kOriginY + y);
    scene.cloud.z.push_back(z);
    scene.truth.push_back(ground);
  }
  // Jittered grid over the extent; `surface` says what each pulse hits.
  void scan(double spacing, Rng& rng, const std::function<Hit(double, double)>& surface) {
    const int n = int(scene.extent / spacing);
    std::normal_distribution<double> noise(0.0, 0.03);  // ranging noise, m
    for (int j = 0; j < n; ++j)
      for (int i = 0; i < n; ++i) {
        const double x = (i + 0.5 + uniform(rng, -0.4, 0.4)) * spacing;
        const double y = (j + 0.5 + uniform(rng, -0.4, 0.4)) * spacing;
        const Hit h = surface(x, y);
        if (h.present) add(x, y, h.z + noise(rng), h.ground);
      }
  }
};

HardGroundScene steepWoodedSlope(double spacing, Rng& rng) {
  Builder b;
  auto natural = [](double x, double y) {
    return 200 + 0.45 * x + 3.5 * std::sin(kTwoPi * x / 85) * std::cos(kTwoPi * y / 65);
  };
  // Houses on pads cut into the slope: the pad (house + 3 m) is level at the natural height of
  // the house's centre, so its uphill edge is a cut and its downhill edge a fill step.
  std::vector<House> houses;
  const double centres[][2] = {{30, 40}, {40, 150}, {90, 95}, {120, 30}, {150, 160}, {172, 85}};
  for (const auto& c : centres) {
    const double base = natural(c[0], c[1]);
    houses.push_back({c[0] - 6, c[1] - 4.5, c[0] + 6, c[1] + 4.5, base, 5.5, 8.0, true});
  }
  auto terrain = [&](double x, double y) {
    for (const House& h : houses)
      if (h.inside(x, y, 3)) return h.base;
    return natural(x, y);
  };
  const std::vector<Tree> trees = plantTrees(
      130, b.scene.extent, 3, 6, 12, 25, houses, [](double, double) { return false; }, rng);
  b.scene.name = toString(HardGroundSceneKind::SteepWoodedSlope);
  b.scan(spacing, rng, [&](double x, double y) {
    const double t = terrain(x, y);
    return roofTreeOrTerrain(houses, trees, x, y, t, 0.65, 0.08, rng);
  });
  return std::move(b.scene);
}

HardGroundScene rampBridge(double spacing, Rng& rng) {
  Builder b;
  auto natural = [](double x, double y) {
    return 50 + 0.01 * x + 1.0 * std::sin(kTwoPi * y / 120);
  };
  // River channel along y at x = 85..115: banks 5 m wide, bottom 5 m down, water (no returns)
  // where |x - 100| < 8.
  auto channelDepth = [](double x) {
    const double d = std::fabs(x - 100);
    return d < 10 ? 5.0 : d < 15 ? 5.0 * (15 - d) / 5 : 0.0;
  };
  // Road embankment along x at y = 95..105: crest 6 m above the natural terrain at the
  // abutments (x = 85, 115), falling to 0 over 80 m; side slopes 1 : 1.5.
  auto crest = [](double x) {
    if (x <= 85) return 6.0 * std::max(0.0, 1 - (85 - x) / 80);
    if (x >= 115) return 6.0 * std::max(0.0, 1 - (x - 115) / 80);
    return 0.0;
  };
  auto terrain = [&](double x, double y) {
    const double n = natural(x, y);
    if (x > 85 && x < 115) return n - channelDepth(x);
    const double embankment =
        natural(x, 100) + crest(x) - std::max(0.0, std::fabs(y - 100) - 5) / 1.5;
    return std::max(n, embankment);
  };
  auto deck = [&](double x) {
    const double a = natural(85, 100) + 6, c = natural(115, 100) + 6;
    return a + (c - a) * (x - 85) / 30;
  };
  std::vector<House> houses = {{30, 30, 55, 45, natural(42, 37), 9, 9, true},
                               {140, 150, 160, 170, natural(150, 160), 5, 7.5, false}};
  // Cars on the road (embankment and deck): 4.5 x 1.8 m, 1.5 m high.
  std::vector<House> cars;
  const double carX[] = {20, 48, 70, 96, 108, 130, 160, 182};
  for (int k = 0; k < 8; ++k) {
    const double cy = k % 2 ? 102.5 : 97.5, cx = carX[k];
    const double base = (cx > 85 && cx < 115) ? deck(cx) : terrain(cx, cy);
    cars.push_back({cx - 2.25, cy - 0.9, cx + 2.25, cy + 0.9, base, 1.2, 1.5, true});
  }
  std::vector<House> keepOut = houses;
  keepOut.push_back({0, 85, 200, 115, 0, 0, 0, true});  // road corridor
  keepOut.push_back({80, 0, 120, 200, 0, 0, 0, true});  // river
  const std::vector<Tree> trees = plantTrees(
      30, b.scene.extent, 3, 5, 8, 18, keepOut, [](double, double) { return false; }, rng);
  b.scene.name = toString(HardGroundSceneKind::RampBridge);
  b.scan(spacing, rng, [&](double x, double y) {
    for (const House& c : cars)
      if (c.inside(x, y)) return Hit{true, c.roof(x, y), false};
    if (x > 85 && x < 115 && std::fabs(y - 100) <= 5) return Hit{true, deck(x), false};
    if (std::fabs(x - 100) < 8) return Hit{false, 0, false};  // water
    const double t = terrain(x, y);
    return roofTreeOrTerrain(houses, trees, x, y, t, 0.6, 0.1, rng);
  });
  return std::move(b.scene);
}

HardGroundScene terraces(double spacing, Rng& rng) {
  Builder b;
  // Walls wind in plan around y = Y_k (amplitudes 5 and 2 m), so the treads have convex and
  // concave corners; wall heights 2-5 m; treads slope 2 % (y) and 1 % (x).
  const double wallY[] = {20, 45, 65, 95, 120, 150, 175};
  const double wallH[] = {2.0, 3.5, 5.0, 2.5, 4.0, 3.0, 4.5};
  double phase[7], phase2[7];
  for (int k = 0; k < 7; ++k)
    phase[k] = uniform(rng, 0, kTwoPi), phase2[k] = uniform(rng, 0, kTwoPi);
  auto wall = [&](int k, double x) {
    return wallY[k] + 5 * std::sin(kTwoPi * x / 60 + phase[k]) +
           2 * std::sin(kTwoPi * x / 23 + phase2[k]);
  };
  auto terrain = [&](double x, double y) {
    double z = 30 + 0.02 * y + 0.01 * x;
    for (int k = 0; k < 7; ++k)
      if (y > wall(k, x)) z += wallH[k];
    return z;
  };
  std::vector<House> houses;
  const double sites[][2] = {{40, 32.5}, {130, 80}, {60, 135}, {160, 162.5}};
  for (const auto& s : sites)
    houses.push_back({s[0] - 6, s[1] - 4, s[0] + 6, s[1] + 4, terrain(s[0], s[1]), 7, 7, true});
  const std::vector<Tree> bushes = plantTrees(
      35, b.scene.extent, 1.5, 3, 1.5, 3, houses, [](double, double) { return false; }, rng);
  b.scene.name = toString(HardGroundSceneKind::Terraces);
  b.scan(spacing, rng, [&](double x, double y) {
    const double t = terrain(x, y);
    return roofTreeOrTerrain(houses, bushes, x, y, t, 0.8, 0.0, rng);
  });
  return std::move(b.scene);
}

// Buildings of 10-40 m on a terrain; shared by the low-noise and gap scenes.
std::vector<House> townHouses(const std::function<double(double, double)>& terrain,
                              const std::vector<std::array<double, 5>>& boxes) {
  std::vector<House> houses;
  for (const auto& [x0, y0, x1, y1, height] : boxes) {
    const double base = terrain(0.5 * (x0 + x1), 0.5 * (y0 + y1));
    const bool gable = height < 9;
    houses.push_back(
        {x0, y0, x1, y1, base, gable ? height - 2.5 : height, height, (x1 - x0) > (y1 - y0)});
  }
  return houses;
}

HardGroundScene lowNoise(double spacing, Rng& rng) {
  Builder b;
  auto terrain = [](double x, double y) {
    return 100 + 2 * std::sin(kTwoPi * x / 90) * std::sin(kTwoPi * y / 110) + 0.01 * x;
  };
  const std::vector<House> houses = townHouses(terrain, {{{15, 15, 35, 30, 8}},
                                                         {{60, 20, 100, 55, 14}},
                                                         {{130, 15, 142, 27, 6}},
                                                         {{160, 40, 190, 60, 10}},
                                                         {{20, 90, 45, 125, 12}},
                                                         {{90, 100, 105, 112, 5}},
                                                         {{130, 120, 170, 140, 15}},
                                                         {{40, 160, 60, 185, 7}}});
  const std::vector<Tree> trees = plantTrees(
      40, b.scene.extent, 3, 6, 8, 20, houses, [](double, double) { return false; }, rng);
  b.scene.name = toString(HardGroundSceneKind::LowNoise);
  b.scan(spacing, rng, [&](double x, double y) {
    const double t = terrain(x, y);
    return roofTreeOrTerrain(houses, trees, x, y, t, 0.6, 0.08, rng);
  });
  // Outliers, in addition to the scanned points: isolated low points (0.3 % of the pulses, 1-25 m
  // below the terrain), six clusters of 20 low points within 3 m (multipath, 2-8 m below), high
  // points (0.05 %, birds).
  const std::size_t scanned = b.scene.truth.size();
  for (std::size_t i = 0; i < scanned; ++i) {
    const double u = uniform(rng, 0, 1);
    if (u >= 0.0035) continue;
    const double x = b.scene.cloud.x[i] - kOriginX + 0.1, y = b.scene.cloud.y[i] - kOriginY;
    b.add(x, y, terrain(x, y) + (u < 0.003 ? -uniform(rng, 1, 25) : uniform(rng, 30, 80)), false);
  }
  for (int k = 0; k < 6; ++k) {
    const double cx = uniform(rng, 10, 190), cy = uniform(rng, 10, 190), depth = uniform(rng, 2, 8);
    for (int p = 0; p < 20; ++p) {
      const double a = uniform(rng, 0, kTwoPi), r = 3 * std::sqrt(uniform(rng, 0, 1));
      const double x = cx + r * std::cos(a), y = cy + r * std::sin(a);
      b.add(x, y, terrain(x, y) - depth + uniform(rng, -0.3, 0.3), false);
    }
  }
  return std::move(b.scene);
}

HardGroundScene coverageGaps(double spacing, Rng& rng) {
  Builder b;
  auto terrain = [](double x, double y) {
    return 60 + 0.08 * x + 0.05 * y + 1.5 * std::sin(kTwoPi * x / 70) * std::cos(kTwoPi * y / 90);
  };
  auto lake = [](double x, double y) {
    const double a = (x - 60) / 28, c = (y - 145) / 16, d = (x - 150) / 16, e = (y - 50) / 11;
    return a * a + c * c < 1 || d * d + e * e < 1;
  };
  auto strip = [](double, double y) { return y >= 95 && y < 107; };
  // A building beside the lake, one across the strip, the rest in the open.
  const std::vector<House> houses = townHouses(terrain, {{{89, 135, 104, 155, 10}},
                                                         {{30, 88, 55, 114, 8}},
                                                         {{120, 120, 150, 140, 12}},
                                                         {{15, 15, 40, 35, 6}},
                                                         {{160, 150, 185, 185, 16}},
                                                         {{95, 40, 115, 60, 7}}});
  const std::vector<Tree> trees = plantTrees(
      40, b.scene.extent, 3, 6, 8, 20, houses,
      [&](double x, double y) { return lake(x, y) || strip(x, y); }, rng);
  b.scene.name = toString(HardGroundSceneKind::CoverageGaps);
  b.scan(spacing, rng, [&](double x, double y) {
    if (lake(x, y) || strip(x, y)) return Hit{false, 0, false};
    // Quarter density in a 60 m block (a missing flight line's overlap).
    if (x >= 120 && x < 180 && y >= 60 && y < 115 && uniform(rng, 0, 1) > 0.25)
      return Hit{false, 0, false};
    const double t = terrain(x, y);
    return roofTreeOrTerrain(houses, trees, x, y, t, 0.6, 0.08, rng);
  });
  return std::move(b.scene);
}

}  // namespace

std::vector<HardGroundSceneKind> allHardGroundScenes() {
  return {HardGroundSceneKind::SteepWoodedSlope, HardGroundSceneKind::RampBridge,
          HardGroundSceneKind::Terraces, HardGroundSceneKind::LowNoise,
          HardGroundSceneKind::CoverageGaps};
}

std::string toString(HardGroundSceneKind kind) {
  switch (kind) {
    case HardGroundSceneKind::SteepWoodedSlope:
      return "steep-wooded-slope";
    case HardGroundSceneKind::RampBridge:
      return "ramp-bridge";
    case HardGroundSceneKind::Terraces:
      return "terraces";
    case HardGroundSceneKind::LowNoise:
      return "low-noise";
    case HardGroundSceneKind::CoverageGaps:
      return "coverage-gaps";
  }
  return "?";
}

HardGroundScene makeHardGroundScene(HardGroundSceneKind kind, std::uint32_t seed, double spacing) {
  if (!(spacing > 0.05 && spacing < 20))
    throw Error(concat("hard ground scene: spacing must be 0.05..20 m (got ", spacing, ")"));
  Rng rng(seed);
  switch (kind) {
    case HardGroundSceneKind::SteepWoodedSlope:
      return steepWoodedSlope(spacing, rng);
    case HardGroundSceneKind::RampBridge:
      return rampBridge(spacing, rng);
    case HardGroundSceneKind::Terraces:
      return terraces(spacing, rng);
    case HardGroundSceneKind::LowNoise:
      return lowNoise(spacing, rng);
    case HardGroundSceneKind::CoverageGaps:
      return coverageGaps(spacing, rng);
  }
  throw Error("hard ground scene: unknown kind");
}

}  // namespace lisar
