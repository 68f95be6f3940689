#pragma once
// The synthetic city: a seeded procedural scene that knows its own truth, scanned by a simulated
// airborne LiDAR. It is the test bed every later stage measures against and the README's default
// input (`lisar synth -o DIR`).
//
// Scene (local metres: x east, y north from the scene's south-west corner; z absolute height):
//   - terrain: rolling relief (four seeded sine waves, about +-3 m around baseElevation) plus, in
//     every "meadow with mound" block, a mound 6 m high whose flanks reach 37 degrees;
//   - a street grid (blocks of about 100 m), and per block one land use: houses (gable, hip,
//     flat roofs, sheds), an L-shaped block, a courtyard block, a tower of 60-90 m on a plaza, a
//     park with a pond and tree groups, a forest patch, a meadow with the mound, crop fields;
//   - every region has a true RMS height roughness (streets 0.01-0.05 m, lawns 0.1-0.3 m, meadow
//     and crop 0.3-0.8 m, flat roofs 0.01-0.03 m, tiled roofs 0.02-0.05 m, water 0.01 m; canopy
//     regions: the RMS of their canopy height, > 1 m), realised as a deterministic value-noise
//     field (0.5 m lattice, hash-based) scaled to the region's RMS, applied vertically;
//   - tree crowns are porous ellipsoids: along a ray inside a crown, partial hits occur as a
//     Poisson process (rate `extinction` per metre), each returning a share of the pulse energy,
//     so pulses give first returns on crowns, intermediate ones, and last returns on the ground.
// Scanning: parallel north-south flight lines (alternating heading) at `altitude` above
// baseElevation, a rotating-mirror scan across track over +-scanHalfAngleDeg, side overlap
// `overlap`; each pulse is a ray with its own direction cast into the scene (a 2-D bin grid
// traversed by DDA over buildings, crowns and ponds; the terrain height field by fixed-point
// iteration along the ray). Range noise: Gaussian, 1 sigma = rangeNoise along the ray.
// Per point: GPS time (adjusted standard GPS seconds, shared by the returns of one pulse),
// return number / number of returns, scan angle (positive right of the flight direction), ASPRS
// class (2 ground, 3/4/5 low/medium/high vegetation by height above ground, 6 building, 9 water,
// 11 road), intensity, point source id = flight line (1-based), user data = material id, and an
// extra dimension `region_id` (the true region of the surface hit).
//
// Deterministic: every random choice comes from a counter-based hash of the seed, so the same
// options give byte-identical files whatever the thread count.
#include <array>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "lisar/core/raster.hpp"
#include "lisar/lidar/point_cloud.hpp"
#include "lisar/mesh/triangle_mesh.hpp"

namespace lisar {

// Options of `lisar synth`; defaults documented beside each.
struct SynthOptions {
  std::uint64_t seed = 1;
  double extent = 300.0;           // side of the square scene (m); 100..3000
  double density = 10.0;           // mean pulses per m^2 over the scene, all flight lines together
  std::string crs = "EPSG:32632";  // projected CRS in metres (WGS 84 / UTM 32N)
  double originE = 513000.0;       // real easting of the scene's south-west corner
  double originN = 5403000.0;      // real northing of the scene's south-west corner
  double baseElevation = 250.0;    // mean terrain height (m), Stuttgart-like
  double altitude = 300.0;         // flight height above baseElevation (m)
  double scanHalfAngleDeg = 20.0;  // scan angle range +-this (degrees)
  double overlap = 0.3;            // side overlap of adjacent swaths (share of width)
  double speed = 60.0;             // aircraft ground speed (m/s)
  double rangeNoise = 0.02;        // 1-sigma Gaussian range noise (m)
  double minReturnSeparation = 1.5;  // range dead zone after a return (m)
  int maxReturns = 5;                // returns per pulse, 1..15
  double waterDropout = 0.2;         // share of pulses on water that return nothing
  double truthCell = 0.5;            // cell of dtm/dsm/regions rasters (m)
  double meshCell = 2.0;             // terrain cell of scene.ply (m)
  int threads = 0;                   // 0: all hardware threads

  // Throws lisar::Error "synth: <option> ..." for an out-of-range option.
  void validate() const;
};

// Material ids: PLY face `material`, LAS user data, regions.csv material_id (materials.csv).
enum class SynthMaterial : std::int32_t {
  BareSoil = 0,
  Asphalt = 1,
  Lawn = 2,
  Meadow = 3,
  ForestFloor = 4,
  Water = 5,
  RoofFlat = 6,
  RoofTiles = 7,
  Wall = 8,
  Foliage = 9,
};
inline constexpr int kSynthMaterialCount = 10;
struct SynthMaterialInfo {
  const char* name;
  int asprsClass;      // class of points on this material (foliage: 5, by height in the cloud)
  double reflectance;  // drives the LAS intensity
};
const SynthMaterialInfo& synthMaterialInfo(SynthMaterial material);

// One region of the region raster (ids from 1).
struct SynthRegion {
  int id = 0;
  std::string name;       // "street_x2", "lawn_b4", "building_17", "forest_b6", ...
  std::string className;  // road, ground, low_vegetation, high_vegetation, building, water
  int asprsClass = 0;
  double roughness = 0;  // true RMS height roughness of the region's top surface (m)
  double area = 0;       // m^2, from the region raster
  SynthMaterial material = SynthMaterial::BareSoil;
  // The ground under a canopy region (equal to the region itself elsewhere).
  SynthMaterial floorMaterial = SynthMaterial::BareSoil;
  int floorClass = 2;
  double floorRoughness = 0;
  double meanOffset = 0;  // mean height of the surface above the terrain (crops), m
};

struct SynthBuilding {
  int id = 0;
  int regionId = 0;
  std::string kind;      // house, shed, block, l_block, courtyard, tower
  std::string roofType;  // flat, gable, hip
  double groundZ = 0;    // terrain height at the footprint centre (m)
  double eaveZ = 0;      // absolute eave height (flat roofs: the roof)
  double topZ = 0;       // absolute highest roof point (ridge)
  double pitchDeg = 0;
  // Footprint in local metres: outer ring counter-clockwise, then holes clockwise (open rings).
  std::vector<std::vector<std::array<double, 2>>> rings;
  double height() const { return topZ - groundZ; }
};

namespace synth {
struct SceneData;
}

// The generated scene. Queries take local metres (see above) and are thread-safe.
class SyntheticCity {
 public:
  explicit SyntheticCity(std::shared_ptr<const synth::SceneData> data);
  const SynthOptions& options() const;
  const Crs& crs() const;
  double terrainHeight(double x, double y) const;  // DTM truth: bare earth, water surface on water
  double surfaceHeight(double x, double y) const;  // DSM truth: roofs, crown tops, water, ground
  int regionAt(double x, double y) const;          // region id (1-based)
  const SynthRegion& region(int id) const;
  const std::vector<SynthRegion>& regions() const;
  const std::vector<SynthBuilding>& buildings() const;
  std::size_t treeCount() const;
  // Truth rasters at options().truthCell in real CRS coordinates.
  RasterF dtm() const;
  RasterF dsm() const;
  Raster<std::int32_t> regionRaster() const;
  // The true scene (terrain grid, buildings with walls, crowns as ellipsoids) in real CRS
  // coordinates, per-face material id and roughness.
  TriangleMesh mesh() const;
  const synth::SceneData& data() const { return *data_; }

 private:
  std::shared_ptr<const synth::SceneData> data_;
};

SyntheticCity generateCity(const SynthOptions& options);

struct SynthScanStats {
  int flightLines = 0;
  std::uint64_t pulses = 0;  // emitted pulses (nominal footprint inside the scene)
  std::uint64_t points = 0;  // returns kept (inside the scene)
  std::uint64_t multiReturnPulses = 0;
  double lineSpacing = 0, swathWidth = 0, pulsesPerLinePerM2 = 0;
};

// Scans the city; `sink` receives the points in chunks (real CRS coordinates, crs set, in GPS
// time order), so memory stays bounded by the chunk size.
SynthScanStats scanCity(const SyntheticCity& city,
                        const std::function<void(const PointCloud& chunk)>& sink);
// All points in one cloud (small scenes, tests).
PointCloud scanCityToCloud(const SyntheticCity& city, SynthScanStats* stats = nullptr);

// Writes DIR/cloud.las and DIR/truth/{dtm.tif, dsm.tif, regions.tif, regions.csv, materials.csv,
// buildings.geojson, scene.ply, synth.json}; every file atomically.
SynthScanStats writeCity(const SyntheticCity& city, const std::filesystem::path& dir);

}  // namespace lisar
