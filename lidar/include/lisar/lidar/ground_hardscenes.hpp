#pragma once
// Hard synthetic scenes for ground filtering, with exact ground truth: the difficulties where
// morphological filters lose real terrain (the ISPRS filter test's hard samples), built so the
// filters are tuned on our own data. Every scene is x y z only (no returns, no classes: every
// point is a candidate, as in the ISPRS PCD samples), at UTM-sized coordinates (x + 512000,
// y + 5403000), `spacing` metres between points (jittered grid), deterministic for a seed.
//
//   steep-wooded-slope : 40-65 % hillside with ridges and gullies, tree crowns (canopy and
//                        understory points), gable-roofed houses on pads cut into the slope
//                        (3-4 m cut on the uphill side, a fill step on the downhill side)
//   ramp-bridge        : a road embankment rising 6 m over 80 m on each side of a river channel
//                        (water: no returns) onto a bridge deck (object), cars, two buildings
//   terraces           : a hillside of flat terraces behind 2-5 m vertical walls that wind in
//                        plan (convex and concave corners), buildings and bushes on them
//   low-noise          : rolling terrain with buildings and trees; 0.3 % isolated low outliers
//                        1-25 m below the terrain, clusters of low points (multipath) 2-8 m
//                        below, a few high outliers (birds)
//   coverage-gaps      : rolling slope with buildings and trees; two lakes and a 12 m strip
//                        without returns, a quarter-density block, a building beside a lake
// Truth: 1 = a point on the terrain (bare earth: ground, embankments, terrace treads); 0 =
// objects (roofs, canopy, cars, bridge deck), outliers.
#include <cstdint>
#include <string>
#include <vector>

#include "lisar/lidar/point_cloud.hpp"

namespace lisar {

enum class HardGroundSceneKind { SteepWoodedSlope, RampBridge, Terraces, LowNoise, CoverageGaps };

struct HardGroundScene {
  std::string name;
  PointCloud cloud;                 // x y z only, metres (Crs default: metre units)
  std::vector<std::uint8_t> truth;  // one per point, 1 = terrain
  double extent = 200;              // square side, m
};

std::vector<HardGroundSceneKind> allHardGroundScenes();
std::string toString(HardGroundSceneKind kind);
HardGroundScene makeHardGroundScene(HardGroundSceneKind kind, std::uint32_t seed = 1,
                                    double spacing = 1.0);

}  // namespace lisar
