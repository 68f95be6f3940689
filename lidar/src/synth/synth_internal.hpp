#pragma once
// Internal representation of the synthetic city: analytic terrain, convex building pieces, crown
// ellipsoids, ponds, rectangular patches and a 2-D bin grid over them. Private to lidar/src/synth.
#include <array>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <memory>
#include <vector>

#include "lisar/lidar/synth.hpp"

namespace lisar::synth {

// ---- Counter-based randomness (splitmix64): the same key gives the same numbers everywhere.
inline std::uint64_t mix64(std::uint64_t z) {
  z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
  z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
  return z ^ (z >> 31);
}
inline std::uint64_t hashKey(std::uint64_t a, std::uint64_t b) {
  return mix64(a * 0x9e3779b97f4a7c15ULL + mix64(b + 0x632be59bd9b4e019ULL));
}
inline std::uint64_t hashKey(std::uint64_t a, std::uint64_t b, std::uint64_t c) {
  return hashKey(hashKey(a, b), c);
}
inline std::uint64_t hashKey(std::uint64_t a, std::uint64_t b, std::uint64_t c, std::uint64_t d) {
  return hashKey(hashKey(hashKey(a, b), c), d);
}

class Rng {
 public:
  explicit Rng(std::uint64_t key) : state_(key) {}
  std::uint64_t next() {
    state_ += 0x9e3779b97f4a7c15ULL;
    return mix64(state_);
  }
  double uniform() { return double(next() >> 11) * 0x1.0p-53; }  // [0, 1)
  double uniform(double lo, double hi) { return lo + (hi - lo) * uniform(); }
  int integer(int lo, int hi) { return lo + int(next() % std::uint64_t(hi - lo + 1)); }  // [lo,hi]
  double normal() {
    const double u1 = 1.0 - uniform(), u2 = uniform();
    return std::sqrt(-2.0 * std::log(u1)) * std::cos(2.0 * M_PI * u2);
  }
  double exponential(double rate) { return -std::log(1.0 - uniform()) / rate; }

 private:
  std::uint64_t state_;
};

// Unit-variance value noise: approximately Gaussian lattice values (Irwin-Hall of four uniforms)
// on a rotated 0.5 m lattice, bilinearly interpolated. Bilinear interpolation of i.i.d. values
// has mean variance (2/3)^2 = 4/9 over the cell, hence the factor 1.5: the variance averaged over
// any area much larger than a cell is exactly 1.
inline double latticeValue(std::uint64_t seed, std::int64_t i, std::int64_t j) {
  const std::uint64_t h = hashKey(seed, std::uint64_t(i), std::uint64_t(j));
  const double sum = double(h & 0xffff) + double((h >> 16) & 0xffff) + double((h >> 32) & 0xffff) +
                     double(h >> 48);
  return (sum / 65535.0 - 2.0) * 1.7320508075688772;  // variance 4 * (1/12) * 3 = 1
}
inline constexpr double kNoiseLattice = 0.5;  // correlation length of the roughness field (m)
inline double roughnessNoise(std::uint64_t seed, double x, double y) {
  constexpr double c = 0.9171523356672744, s = 0.3986093279844229;  // rotation by 0.41 rad
  const double u = (c * x - s * y) / kNoiseLattice + 0.123, v = (s * x + c * y) / kNoiseLattice;
  const double fu = std::floor(u), fv = std::floor(v);
  const auto i = std::int64_t(fu), j = std::int64_t(fv);
  const double a = u - fu, b = v - fv;
  const double n00 = latticeValue(seed, i, j), n10 = latticeValue(seed, i + 1, j);
  const double n01 = latticeValue(seed, i, j + 1), n11 = latticeValue(seed, i + 1, j + 1);
  return 1.5 * ((1 - b) * ((1 - a) * n00 + a * n10) + b * ((1 - a) * n01 + a * n11));
}

// ---- Scene pieces
struct Wave {
  double kx, ky, amplitude, phase;
};

// A building frame: world = origin + R(angle) * (u, v).
struct Frame {
  double ox = 0, oy = 0, cosA = 1, sinA = 0;
  std::array<double, 2> world(double u, double v) const {
    return {ox + cosA * u - sinA * v, oy + sinA * u + cosA * v};
  }
  std::array<double, 2> local(double x, double y) const {
    const double dx = x - ox, dy = y - oy;
    return {cosA * dx + sinA * dy, -sinA * dx + cosA * dy};
  }
};

// Roof plane in the building frame: z = z0 + gu * u + gv * v. A piece's roof is the minimum of
// its planes (flat: one, gable: two, hip: four), so each piece is a convex polyhedron.
struct RoofPlane {
  double z0, gu, gv;
};
struct Piece {
  int building = 0;  // index into SceneData::buildings
  double u0, u1, v0, v1;
  int planeCount = 1;
  std::array<RoofPlane, 4> planes{};
  double zBottom = 0;
  double xmin, xmax, ymin, ymax;  // world bounding box
  double roofAt(double u, double v) const {
    double z = 1e300;
    for (int p = 0; p < planeCount; ++p)
      z = std::min(z, planes[p].z0 + planes[p].gu * u + planes[p].gv * v);
    return z;
  }
};

struct Crown {
  double cx, cy, cz, a, c;  // centre, horizontal radius, vertical semi-axis
  double extinction;        // partial-hit rate per metre of path inside the crown
  int region;
};

struct Pond {
  double cx, cy, rx, ry;  // axis-aligned ellipse
  double bankZ;           // flattened bank height around the pond
  double depth;           // basin depth below the bank at the centre
  double level;           // water surface height
  int region;
  double ellipseR2(double x, double y) const {
    const double dx = (x - cx) / rx, dy = (y - cy) / ry;
    return dx * dx + dy * dy;
  }
  // Water where the bowl lies below the level: r^2 < 1 - (bank - level) / depth.
  double waterR2() const { return 1.0 - (bankZ - level) / depth; }
  bool isWater(double x, double y) const { return ellipseR2(x, y) < waterR2(); }
};

struct Patch {
  double x0, x1, y0, y1;
  int region;
};

struct Mound {
  double cx, cy, r0, width, height;
};

struct Block {
  double x0, x1, y0, y1;  // usable area inside the streets
  int use = 0;
  int baseRegion = 0;
  int pond = -1;
  int mound = -1;
};

struct Street {
  bool vertical;  // true: x = centre (runs north-south)
  double centre, halfWidth;
  int region;
};

struct BuildingGeometry {
  Frame frame;
  std::vector<int> pieces;
  // Footprint rings in the building frame (outer CCW, holes CW).
  std::vector<std::vector<std::array<double, 2>>> localRings;
};

// Ray-object item tags in the bin lists.
enum ItemKind : std::uint32_t { kPieceItem = 0, kCrownItem = 1, kPondItem = 2, kPatchItem = 3 };
inline std::uint32_t makeItem(ItemKind kind, std::uint32_t index) { return (index << 2) | kind; }
inline ItemKind itemKind(std::uint32_t item) { return ItemKind(item & 3u); }
inline std::uint32_t itemIndex(std::uint32_t item) { return item >> 2; }

struct SceneData {
  SynthOptions options;
  Crs crs;
  std::uint64_t noiseSeed = 0;
  double pitch = 100;  // block pitch (m)
  int blocksPerSide = 1;
  std::array<Wave, 4> waves{};
  std::vector<Block> blocks;
  std::vector<Street> streets;
  std::vector<Mound> mounds;
  std::vector<Pond> ponds;
  std::vector<Patch> patches;
  std::vector<Crown> crowns;
  std::vector<Piece> pieces;
  std::vector<BuildingGeometry> geometry;  // parallel to buildings
  std::vector<SynthBuilding> buildings;
  std::vector<SynthRegion> regions;  // regions[id - 1]

  // Bins over [0, extent]^2: ray items (pieces, crowns, ponds) and area items (everything that
  // owns a region, in priority order: pieces, crowns, ponds, patches (later patches first)).
  double binSize = 8;
  int binCols = 0, binRows = 0;
  std::vector<std::uint32_t> rayStart, rayItems, areaStart, areaItems;
  std::vector<float> binTopZ;  // highest object point per bin
  double maxObjectZ = 0;

  // Bare-earth terrain (without ponds' water, without roughness).
  double terrain(double x, double y) const;
  int blockIndexAt(double x, double y) const;
  int regionAt(double x, double y) const;
  int streetRegionAt(double x, double y) const;  // 0 when not on a street
  double dtm(double x, double y) const;
  // Region grid at options.truthCell (cell centres), filled by finishScene.
  int gridCols = 0, gridRows = 0;
  std::vector<std::int32_t> regionGrid;
};

// Region raster, region areas and canopy roughness (needs the bins).
void finishScene(SceneData& scene);
// Runs fn(row) for rows [0, rows) on the option's thread count (static interleaved split).
void parallelRows(int rows, int threads, const std::function<void(int row)>& fn);
int threadCount(int requested);

// ---- Ray casting
struct SolidHit {
  enum Kind { Terrain, Roof, Wall, Water } kind = Terrain;
  double t = 0;
  int index = -1;                 // building (roof, wall) or pond (water)
  double nx = 0, ny = 0, nz = 1;  // surface normal (unit, facing up/out)
};
struct CrownSpan {
  double t0, t1;
  int crown;
};
// Casts a ray (origin o, unit direction d pointing down, d[2] < 0) starting at the height
// maxObjectZ; returns the first solid surface and the crown spans before it (t0 sorted). The
// crown spans vector is cleared first. Returns false when the ray leaves the terrain's domain.
bool castRay(const SceneData& scene, const std::array<double, 3>& o, const std::array<double, 3>& d,
             SolidHit& hit, std::vector<CrownSpan>& spans);

void buildBins(SceneData& scene);

}  // namespace lisar::synth
