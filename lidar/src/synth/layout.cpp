// Procedural layout of the synthetic city: terrain, street grid, one land use per block
// (buildings, lawns, fields, trees, forest, ponds), regions with their true roughness.
#include <algorithm>
#include <cmath>
#include <numeric>
#include <string>

#include "lisar/core/error.hpp"
#include "synth_internal.hpp"

namespace lisar {

namespace {

using synth::SceneData;

constexpr double kDeg = M_PI / 180.0;

double smoothstep(double s) {
  s = std::clamp(s, 0.0, 1.0);
  return s * s * (3.0 - 2.0 * s);
}

// Land uses; every run of nine blocks (shuffled by the seed) gets one of each, so a 3x3 city
// (the default 300 m) holds all of them.
enum Use {
  kHouses,
  kHousesMixed,
  kLBlock,
  kCourtyard,
  kTower,
  kPark,
  kForest,
  kMeadowMound,
  kCrop
};
constexpr int kUseCount = 9;

const SynthMaterialInfo kMaterials[kSynthMaterialCount] = {
    {"bare_soil", 2, 0.25}, {"asphalt", 11, 0.08},     {"lawn", 2, 0.45},
    {"meadow", 3, 0.40},    {"forest_floor", 2, 0.20}, {"water", 9, 0.03},
    {"roof_flat", 6, 0.20}, {"roof_tiles", 6, 0.30},   {"wall", 6, 0.35},
    {"foliage", 5, 0.50}};

struct ClassOf {
  const char* name;
  int asprs;
};
ClassOf classOf(SynthMaterial m) {
  switch (m) {
    case SynthMaterial::Asphalt:
      return {"road", 11};
    case SynthMaterial::Meadow:
      return {"low_vegetation", 3};
    case SynthMaterial::Water:
      return {"water", 9};
    case SynthMaterial::RoofFlat:
    case SynthMaterial::RoofTiles:
    case SynthMaterial::Wall:
      return {"building", 6};
    case SynthMaterial::Foliage:
      return {"high_vegetation", 5};
    default:
      return {"ground", 2};
  }
}

// A convex piece of a building in its frame: a rectangle with a roof made of up to four planes.
struct RectPiece {
  double u0, u1, v0, v1;
  int planeCount = 1;
  std::array<synth::RoofPlane, 4> planes{};
};

class Layout {
 public:
  explicit Layout(SceneData& scene)
      : s_(scene), rng_(synth::hashKey(scene.options.seed, 0x1a7047ULL)) {}

  void run() {
    makeTerrain();
    makeStreetsAndBlocks();
    for (int b = 0; b < int(s_.blocks.size()); ++b) fillBlock(b);
  }

 private:
  int addRegion(std::string name, SynthMaterial material, double roughness, double offset = 0) {
    SynthRegion r;
    r.id = int(s_.regions.size()) + 1;
    r.name = std::move(name);
    r.material = material;
    const ClassOf c = classOf(material);
    r.className = c.name;
    r.asprsClass = c.asprs;
    r.roughness = roughness;
    r.floorMaterial = material;
    r.floorClass = c.asprs;
    r.floorRoughness = roughness;
    r.meanOffset = offset;
    s_.regions.push_back(r);
    return r.id;
  }
  // A canopy region (tree group, forest): its roughness (the RMS of the canopy height) is
  // measured once the crowns stand; the ground below has its own material and roughness.
  int addCanopyRegion(std::string name, SynthMaterial floorMaterial, double floorRoughness) {
    const int id = addRegion(std::move(name), SynthMaterial::Foliage, 0.0);
    SynthRegion& r = s_.regions[id - 1];
    r.floorMaterial = floorMaterial;
    r.floorClass = classOf(floorMaterial).asprs;
    r.floorRoughness = floorRoughness;
    return id;
  }
  int lawnRegion(const std::string& name) {
    return addRegion(name, SynthMaterial::Lawn, rng_.uniform(0.10, 0.30));
  }
  int meadowRegion(const std::string& name) {
    const double sigma = rng_.uniform(0.30, 0.80);
    return addRegion(name, SynthMaterial::Meadow, sigma, 2.0 * sigma);  // crop stands above soil
  }
  int pavedRegion(const std::string& name) {
    return addRegion(name, SynthMaterial::Asphalt, rng_.uniform(0.01, 0.05));
  }
  void addPatch(double x0, double x1, double y0, double y1, int region) {
    s_.patches.push_back({x0, x1, y0, y1, region});
  }

  void makeTerrain() {
    // Rolling relief: four waves, wavelengths 420..90 m, amplitudes 1.5..0.3 m (max slope ~0.09).
    const double wavelength[4] = {420, 260, 150, 90}, amplitude[4] = {1.5, 1.0, 0.6, 0.3};
    for (int i = 0; i < 4; ++i) {
      const double dir = rng_.uniform(0, 2 * M_PI), k = 2 * M_PI / wavelength[i];
      s_.waves[i] = {k * std::cos(dir), k * std::sin(dir), amplitude[i], rng_.uniform(0, 2 * M_PI)};
    }
  }

  void makeStreetsAndBlocks() {
    const double L = s_.options.extent;
    const int n = std::max(2, int(std::lround(L / 100.0)));
    s_.blocksPerSide = n;
    s_.pitch = L / n;
    std::vector<double> halfX(n + 1, 0.0), halfY(n + 1, 0.0);
    for (int i = 1; i < n; ++i) {
      halfX[i] = rng_.uniform(5.0, 7.0);
      s_.streets.push_back({true, i * s_.pitch, halfX[i], pavedRegion(concat("street_x", i))});
    }
    for (int j = 1; j < n; ++j) {
      halfY[j] = rng_.uniform(5.0, 7.0);
      s_.streets.push_back({false, j * s_.pitch, halfY[j], pavedRegion(concat("street_y", j))});
    }
    // Uses: each run of nine blocks is a seeded permutation of all nine.
    std::vector<int> uses;
    while (int(uses.size()) < n * n) {
      std::array<int, kUseCount> perm;
      std::iota(perm.begin(), perm.end(), 0);
      for (int i = kUseCount - 1; i > 0; --i) std::swap(perm[i], perm[rng_.integer(0, i)]);
      uses.insert(uses.end(), perm.begin(), perm.end());
    }
    for (int j = 0; j < n; ++j)
      for (int i = 0; i < n; ++i) {
        synth::Block b;
        b.x0 = i * s_.pitch + (i > 0 ? halfX[i] + 1.5 : 2.0);
        b.x1 = (i + 1) * s_.pitch - (i < n - 1 ? halfX[i + 1] + 1.5 : 2.0);
        b.y0 = j * s_.pitch + (j > 0 ? halfY[j] + 1.5 : 2.0);
        b.y1 = (j + 1) * s_.pitch - (j < n - 1 ? halfY[j + 1] + 1.5 : 2.0);
        b.use = uses[std::size_t(j) * n + i];
        s_.blocks.push_back(b);
      }
  }

  double groundAt(double x, double y) const { return s_.terrain(x, y); }

  // Registers a building from its pieces (frame coordinates) and footprint rings.
  int addBuilding(const std::string& kind, const std::string& roof, const synth::Frame& frame,
                  const std::vector<RectPiece>& rects,
                  const std::vector<std::vector<std::array<double, 2>>>& localRings, double groundZ,
                  double eaveZ, double topZ, double pitchDeg) {
    const bool tiles = roof != "flat";
    const double sigma = tiles ? rng_.uniform(0.02, 0.05) : rng_.uniform(0.01, 0.03);
    const int bIndex = int(s_.buildings.size());
    const int region = addRegion(concat("building_", bIndex + 1),
                                 tiles ? SynthMaterial::RoofTiles : SynthMaterial::RoofFlat, sigma);
    SynthBuilding b;
    b.id = bIndex + 1;
    b.regionId = region;
    b.kind = kind;
    b.roofType = roof;
    b.groundZ = groundZ;
    b.eaveZ = eaveZ;
    b.topZ = topZ;
    b.pitchDeg = pitchDeg;
    synth::BuildingGeometry g;
    g.frame = frame;
    g.localRings = localRings;
    for (const auto& ring : localRings) {
      std::vector<std::array<double, 2>> world;
      for (const auto& p : ring) world.push_back(frame.world(p[0], p[1]));
      b.rings.push_back(world);
    }
    for (const RectPiece& r : rects) {
      synth::Piece p;
      p.building = bIndex;
      p.u0 = r.u0, p.u1 = r.u1, p.v0 = r.v0, p.v1 = r.v1;
      p.planeCount = r.planeCount;
      p.planes = r.planes;
      p.xmin = p.ymin = 1e300;
      p.xmax = p.ymax = -1e300;
      double zMin = 1e300;
      for (int a = 0; a <= 4; ++a)
        for (int c = 0; c <= 4; ++c) {
          const auto w = frame.world(r.u0 + (r.u1 - r.u0) * a / 4, r.v0 + (r.v1 - r.v0) * c / 4);
          if ((a == 0 || a == 4) && (c == 0 || c == 4)) {
            p.xmin = std::min(p.xmin, w[0]), p.xmax = std::max(p.xmax, w[0]);
            p.ymin = std::min(p.ymin, w[1]), p.ymax = std::max(p.ymax, w[1]);
          }
          zMin = std::min(zMin, groundAt(w[0], w[1]));
        }
      p.zBottom = zMin - 1.0;  // walls reach below the ground: no gap under a wall on a slope
      g.pieces.push_back(int(s_.pieces.size()));
      s_.pieces.push_back(p);
    }
    s_.buildings.push_back(std::move(b));
    s_.geometry.push_back(std::move(g));
    return bIndex;
  }

  // A rectangular building centred at (cx, cy), length along the frame's u axis >= width.
  void addRectBuilding(const std::string& kind, const std::string& roof, double cx, double cy,
                       double angle, double length, double width, double eaveHeight,
                       double pitchDeg) {
    synth::Frame f{cx, cy, std::cos(angle), std::sin(angle)};
    const double hu = length / 2, hv = width / 2;
    const double groundZ = groundAt(cx, cy), eaveZ = groundZ + eaveHeight;
    const double t = std::tan(pitchDeg * kDeg);
    RectPiece p{-hu, hu, -hv, hv};
    double topZ = eaveZ;
    if (roof == "flat") {
      p.planes[0] = {eaveZ, 0, 0};
      pitchDeg = 0;
    } else {
      p.planeCount = 2;
      p.planes[0] = {eaveZ + hv * t, 0, -t};
      p.planes[1] = {eaveZ + hv * t, 0, t};
      topZ = eaveZ + hv * t;
      if (roof == "hip") {
        p.planeCount = 4;
        p.planes[2] = {eaveZ + hu * t, -t, 0};
        p.planes[3] = {eaveZ + hu * t, t, 0};
        topZ = eaveZ + std::min(hu, hv) * t;
      }
    }
    addBuilding(kind, roof, f, {p}, {{{-hu, -hv}, {hu, -hv}, {hu, hv}, {-hu, hv}}}, groundZ, eaveZ,
                topZ, pitchDeg);
  }

  // A flat-roofed building of several rectangles sharing one roof height.
  void addFlatMultiPiece(const std::string& kind, const synth::Frame& frame,
                         const std::vector<std::array<double, 4>>& rects,
                         const std::vector<std::vector<std::array<double, 2>>>& rings,
                         double centreU, double centreV, double eaveHeight) {
    const auto c = frame.world(centreU, centreV);
    const double groundZ = groundAt(c[0], c[1]), eaveZ = groundZ + eaveHeight;
    std::vector<RectPiece> pieces;
    for (const auto& r : rects) {
      RectPiece p{r[0], r[1], r[2], r[3]};
      p.planes[0] = {eaveZ, 0, 0};
      pieces.push_back(p);
    }
    addBuilding(kind, "flat", frame, pieces, rings, groundZ, eaveZ, eaveZ, 0);
  }

  void addTree(int region, double x, double y, double crownRadius, double crownHalfHeight,
               double crownBaseHeight) {
    const double z = groundAt(x, y) + crownBaseHeight + crownHalfHeight;
    s_.crowns.push_back({x, y, z, crownRadius, crownHalfHeight, rng_.uniform(0.35, 0.5), region});
  }

  // A group of `count` trees around (cx, cy) within `radius` (crowns stay inside radius + 3.5).
  void addTreeGroup(int block, int group, double cx, double cy, double radius, int count) {
    const SynthRegion& base = s_.regions[s_.blocks[block].baseRegion - 1];
    const int region =
        addCanopyRegion(concat("trees_b", block + 1, "_", group), base.material, base.roughness);
    for (int k = 0; k < count; ++k) {
      const double r = radius * std::sqrt(rng_.uniform()), a = rng_.uniform(0, 2 * M_PI);
      addTree(region, cx + r * std::cos(a), cy + r * std::sin(a), rng_.uniform(2.2, 3.5),
              rng_.uniform(2.5, 4.5), rng_.uniform(2.5, 5.0));
    }
  }

  std::string roofFor(int use) {
    const double u = rng_.uniform();
    if (use == kHouses) return u < 0.7 ? "gable" : "hip";
    return u < 0.35 ? "flat" : (u < 0.7 ? "hip" : "gable");
  }

  void fillBlock(int index);

  SceneData& s_;
  synth::Rng rng_;
};

void Layout::fillBlock(int index) {
  synth::Block& b = s_.blocks[index];
  const double w = b.x1 - b.x0, h = b.y1 - b.y0, cx = (b.x0 + b.x1) / 2, cy = (b.y0 + b.y1) / 2;
  const double m = std::min(w, h);
  const std::string tag = concat("_b", index + 1);
  const int quarter = rng_.integer(0, 3);  // orientation of asymmetric layouts
  switch (b.use) {
    case kHouses:
    case kHousesMixed: {
      b.baseRegion = lawnRegion("lawn" + tag);
      const int nx = std::max(1, int(w / 21.5)), ny = std::max(1, int(h / 21.5));
      const double lw = w / nx, lh = h / ny;
      const int garden = rng_.integer(0, nx * ny - 1);
      for (int j = 0; j < ny; ++j)
        for (int i = 0; i < nx; ++i) {
          const double lx = b.x0 + (i + 0.5) * lw, ly = b.y0 + (j + 0.5) * lh;
          if (j * nx + i == garden) {
            addTreeGroup(index, 1, lx, ly, std::max(1.0, std::min(lw, lh) / 2 - 6.0),
                         rng_.integer(3, 5));
            continue;
          }
          const double length = rng_.uniform(10, 13) * std::min(1.0, lw / 20),
                       width = rng_.uniform(8, 10) * std::min(1.0, lh / 20);
          const double angle = (rng_.integer(0, 1) ? 0.0 : M_PI / 2) + rng_.uniform(-3, 3) * kDeg;
          const std::string roof = roofFor(b.use);
          const double eave = roof == "flat" ? rng_.uniform(6, 10) : rng_.uniform(5, 7);
          addRectBuilding("house", roof, lx + rng_.uniform(-0.5, 0.5), ly + rng_.uniform(-0.5, 0.5),
                          angle, std::max(length, width), std::min(length, width), eave,
                          rng_.uniform(30, 45));
          if (lw >= 20 && lh >= 20 && rng_.uniform() < 0.5) {
            const double sx = rng_.integer(0, 1) ? 1 : -1, sy = rng_.integer(0, 1) ? 1 : -1;
            addRectBuilding("shed", "flat", lx + sx * (lw / 2 - 3.2), ly + sy * (lh / 2 - 3.2), 0.0,
                            rng_.uniform(3, 4), rng_.uniform(2.5, 3.5), rng_.uniform(2.3, 3.2), 0);
          }
        }
      break;
    }
    case kLBlock: {
      b.baseRegion = lawnRegion("lawn" + tag);
      // Frame at one of the four corners, arms running into the block.
      const double ox[4] = {b.x0 + 3, b.x1 - 3, b.x1 - 3, b.x0 + 3};
      const double oy[4] = {b.y0 + 3, b.y0 + 3, b.y1 - 3, b.y1 - 3};
      const double angle = quarter * M_PI / 2;
      synth::Frame f{ox[quarter], oy[quarter], std::cos(angle), std::sin(angle)};
      f.cosA = std::round(f.cosA), f.sinA = std::round(f.sinA);  // exact quarter turns
      const double L1 = 0.75 * m, L2 = 0.75 * m;
      const double W1 = rng_.uniform(12, 15) * m / 86, W2 = rng_.uniform(12, 15) * m / 86;
      // The free quadrant is paved (a yard) and holds a low flat building.
      const auto q0 = f.world(W2 + 4, W1 + 4), q1 = f.world(L1, L2);
      addPatch(std::min(q0[0], q1[0]), std::max(q0[0], q1[0]), std::min(q0[1], q1[1]),
               std::max(q0[1], q1[1]), pavedRegion("yard" + tag));
      addFlatMultiPiece("l_block", f, {{0, L1, 0, W1}, {0, W2, W1, L2}},
                        {{{0, 0}, {L1, 0}, {L1, W1}, {W2, W1}, {W2, L2}, {0, L2}}}, W2 / 2, W1 / 2,
                        rng_.uniform(12, 18));
      const auto c = f.world((W2 + 4 + L1) / 2, (W1 + 4 + L2) / 2);
      addRectBuilding("block", "flat", c[0], c[1], angle, 0.35 * (L1 - W2), 0.3 * (L2 - W1),
                      rng_.uniform(8, 12), 0);
      break;
    }
    case kCourtyard: {
      b.baseRegion = lawnRegion("lawn" + tag);
      const double A = w - 8, B = h - 8, t = rng_.uniform(12, 14) * m / 86;
      synth::Frame f{b.x0 + 4, b.y0 + 4, 1, 0};
      addFlatMultiPiece(
          "courtyard", f, {{0, A, 0, t}, {0, A, B - t, B}, {0, t, t, B - t}, {A - t, A, t, B - t}},
          {{{0, 0}, {A, 0}, {A, B}, {0, B}}, {{t, t}, {t, B - t}, {A - t, B - t}, {A - t, t}}},
          A / 2, B / 2, rng_.uniform(15, 21));
      const double yard = std::min(A, B) - 2 * t;
      if (yard >= 24) addTreeGroup(index, 1, cx, cy, yard / 2 - 8, rng_.integer(3, 5));
      break;
    }
    case kTower: {
      b.baseRegion = lawnRegion("lawn" + tag);
      addPatch(cx - 0.35 * w, cx + 0.35 * w, cy - 0.35 * h, cy + 0.35 * h,
               pavedRegion("plaza" + tag));
      const double side = rng_.uniform(20, 26) * std::min(1.0, m / 86);
      addRectBuilding("tower", "flat", cx, cy, 0.0, side, side, rng_.uniform(60, 90), 0);
      const double sx = quarter % 2 ? 1 : -1;
      addRectBuilding("block", "flat", cx + sx * (side / 2 + 3 + 6 * m / 86), cy, M_PI / 2,
                      20 * m / 86, 12 * m / 86, rng_.uniform(6, 9), 0);
      const double gx = quarter < 2 ? b.x0 + 7 : b.x1 - 7;
      addTreeGroup(index, 1, gx, b.y0 + 7, 2.5, rng_.integer(2, 4));
      break;
    }
    case kPark: {
      b.baseRegion = lawnRegion("lawn" + tag);
      synth::Pond p;
      p.cx = cx + rng_.uniform(-0.04, 0.04) * w;
      p.cy = cy + rng_.uniform(-0.04, 0.04) * h;
      p.rx = 0.18 * w, p.ry = 0.14 * h;
      p.bankZ = 0;  // set below from the terrain without the pond
      p.depth = 2.0;
      p.region = addRegion("pond" + tag, SynthMaterial::Water, 0.01);
      b.pond = int(s_.ponds.size());
      s_.ponds.push_back(p);
      synth::Pond& pond = s_.ponds.back();
      b.pond = -1;  // terrain without the pond at its centre
      pond.bankZ = groundAt(pond.cx, pond.cy);
      pond.level = pond.bankZ - 0.3;
      b.pond = int(s_.ponds.size()) - 1;
      const double gx[4] = {-1, 1, 1, -1}, gy[4] = {-1, -1, 1, 1};
      for (int g = 0; g < 3; ++g) {
        const int corner = (quarter + g) % 4;
        addTreeGroup(index, g + 1, cx + gx[corner] * 0.33 * w, cy + gy[corner] * 0.33 * h, 0.08 * m,
                     rng_.integer(3, 6));
      }
      break;
    }
    case kForest: {
      b.baseRegion = lawnRegion("lawn" + tag);
      const int region =
          addCanopyRegion("forest" + tag, SynthMaterial::ForestFloor, rng_.uniform(0.05, 0.15));
      const double x0 = b.x0 + 2, x1 = b.x1 - 2, y0 = b.y0 + 2, y1 = b.y1 - 2;
      addPatch(x0, x1, y0, y1, region);
      const double spacing = 6.5;
      const int nx = std::max(1, int((x1 - x0 - 6) / spacing)),
                ny = std::max(1, int((y1 - y0 - 6) / spacing));
      for (int j = 0; j <= ny; ++j)
        for (int i = 0; i <= nx; ++i) {
          if (rng_.uniform() < 0.08) continue;  // gaps in the canopy
          const double x = x0 + 3 + i * (x1 - x0 - 6) / nx + rng_.uniform(-1.5, 1.5);
          const double y = y0 + 3 + j * (y1 - y0 - 6) / ny + rng_.uniform(-1.5, 1.5);
          addTree(region, std::clamp(x, x0 + 2.5, x1 - 2.5), std::clamp(y, y0 + 2.5, y1 - 2.5),
                  rng_.uniform(3.0, 4.2), rng_.uniform(3.0, 6.0), rng_.uniform(4.0, 10.0));
        }
      break;
    }
    case kMeadowMound: {
      b.baseRegion = meadowRegion("meadow" + tag);
      // The steep slope: a 6 m mound whose flanks (12 m wide, smoothstep) reach 37 degrees.
      const double r0 = std::max(2.0, 0.12 * m), width = std::min(12.0, 0.5 * m - r0 - 6);
      b.mound = int(s_.mounds.size());
      s_.mounds.push_back({cx, cy, r0, width, 6.0 * width / 12.0});
      const double sx = quarter % 2 ? b.x1 - 6 : b.x0 + 6, dir = quarter % 2 ? -1 : 1;
      addRectBuilding("shed", "flat", sx, b.y0 + 5, 0.0, rng_.uniform(5, 7), rng_.uniform(3.5, 5),
                      rng_.uniform(2.5, 3.5), 0);
      addRectBuilding("shed", "flat", sx + dir * 9, b.y0 + 5, 0.0, rng_.uniform(3, 4),
                      rng_.uniform(2.5, 3.5), rng_.uniform(2.3, 3.0), 0);
      break;
    }
    case kCrop:
    default: {
      b.baseRegion = addRegion("soil" + tag, SynthMaterial::BareSoil, rng_.uniform(0.05, 0.10));
      addPatch(b.x0 + 2, cx - 2, b.y0 + 2, b.y1 - 12, meadowRegion("crop" + tag + "_1"));
      addPatch(cx + 2, b.x1 - 2, b.y0 + 2, b.y1 - 12, meadowRegion("crop" + tag + "_2"));
      addRectBuilding("shed", "flat", cx, b.y1 - 6, 0.0, 6, 4, rng_.uniform(3.0, 4.0), 0);
      // A row of trees along the track.
      const SynthRegion base = s_.regions[b.baseRegion - 1];
      const int region = addCanopyRegion("trees" + tag + "_1", base.material, base.roughness);
      for (double x = b.x0 + 6; x < cx - 9; x += 6)
        addTree(region, x + rng_.uniform(-0.5, 0.5), b.y1 - 6, rng_.uniform(2.0, 2.5),
                rng_.uniform(2.5, 4.0), rng_.uniform(2.5, 4.0));
      break;
    }
  }
}

}  // namespace

const SynthMaterialInfo& synthMaterialInfo(SynthMaterial material) {
  const int i = static_cast<int>(material);
  LISAR_CHECK(i >= 0 && i < kSynthMaterialCount);
  return kMaterials[i];
}

void SynthOptions::validate() const {
  auto range = [](const char* name, double v, double lo, double hi, const char* unit) {
    if (!(v >= lo && v <= hi))
      throw Error(
          concat("synth: ", name, " must be in [", lo, ", ", hi, "] ", unit, " (got ", v, ")"));
  };
  range("--extent", extent, 100, 3000, "m");
  if (!(density > 0 && density <= 100))
    throw Error(concat("synth: --density must be in (0, 100] pulses/m^2 (got ", density, ")"));
  range("--origin easting", originE, -1e7, 1e7, "m");
  range("--origin northing", originN, -1e7, 2e7, "m");
  range("baseElevation", baseElevation, -500, 9000, "m");
  range("--altitude", altitude, 150, 5000, "m");
  range("--scan-angle", scanHalfAngleDeg, 1, 40, "degrees");
  range("--overlap", overlap, 0, 0.9, "");
  range("speed", speed, 1, 500, "m/s");
  range("--range-noise", rangeNoise, 0, 1, "m");
  range("minReturnSeparation", minReturnSeparation, 0, 20, "m");
  range("maxReturns", maxReturns, 1, 15, "");
  range("waterDropout", waterDropout, 0, 1, "");
  range("truthCell", truthCell, 0.1, 10, "m");
  range("meshCell", meshCell, 0.5, 50, "m");
  range("--threads", threads, 0, 256, "");
  const double pulses = density * extent * extent;
  if (pulses > 2e8)
    throw Error(concat("synth: ", pulses,
                       " pulses (density x extent^2) is more than 2e8; split "
                       "the area into tiles with --origin"));
}

SyntheticCity generateCity(const SynthOptions& options) {
  options.validate();
  auto scene = std::make_shared<SceneData>();
  scene->options = options;
  scene->crs = Crs::fromUserString(options.crs);
  if (!scene->crs.isProjected() || std::abs(scene->crs.horizontalToMetre() - 1.0) > 1e-12)
    throw Error(concat("synth: --crs ", options.crs,
                       ": the synthetic city needs a projected CRS in metres"));
  scene->noiseSeed = synth::hashKey(options.seed, 0x7e55e11aULL);
  Layout(*scene).run();
  synth::buildBins(*scene);
  synth::finishScene(*scene);
  return SyntheticCity(scene);
}

// ---- Terrain and region queries

int synth::SceneData::blockIndexAt(double x, double y) const {
  const int n = blocksPerSide;
  const int i = std::clamp(int(std::floor(x / pitch)), 0, n - 1);
  const int j = std::clamp(int(std::floor(y / pitch)), 0, n - 1);
  return j * n + i;
}

double synth::SceneData::terrain(double x, double y) const {
  double z = options.baseElevation;
  for (const Wave& w : waves) z += w.amplitude * std::sin(w.kx * x + w.ky * y + w.phase);
  if (blocks.empty()) return z;
  const Block& b = blocks[blockIndexAt(x, y)];
  if (b.mound >= 0) {
    const Mound& m = mounds[b.mound];
    const double r = std::hypot(x - m.cx, y - m.cy);
    z += m.height * smoothstep((m.r0 + m.width - r) / m.width);
  }
  if (b.pond >= 0) {
    // A flat bank (radius 1.2) blending into the relief by radius 1.8, and a bowl inside.
    const Pond& p = ponds[b.pond];
    const double r2 = p.ellipseR2(x, y), r = std::sqrt(r2);
    const double blend = smoothstep((1.8 - r) / 0.6);
    z += (p.bankZ - z) * blend;
    if (r2 < 1) z -= p.depth * (1 - r2);
  }
  return z;
}

int synth::SceneData::streetRegionAt(double x, double y) const {
  for (const Street& s : streets)
    if (std::abs((s.vertical ? x : y) - s.centre) < s.halfWidth) return s.region;
  return 0;
}

double synth::SceneData::dtm(double x, double y) const {
  const double z = terrain(x, y);
  if (blocks.empty()) return z;
  const Block& b = blocks[blockIndexAt(x, y)];
  if (b.pond >= 0 && ponds[b.pond].isWater(x, y)) return ponds[b.pond].level;  // hydro-flattened
  return z;
}

}  // namespace lisar
