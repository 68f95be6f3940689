// Spatial bins over the synthetic city, region lookup, and the ray caster: a 2-D DDA through the
// bins (buildings as convex pieces, crowns as ellipsoids, ponds as flat discs) plus the analytic
// terrain height field intersected by fixed-point iteration along the ray.
#include <algorithm>
#include <atomic>
#include <cmath>
#include <limits>
#include <thread>

#include "lisar/core/error.hpp"
#include "synth_internal.hpp"

namespace lisar::synth {

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

bool insidePiece(const SceneData& s, const Piece& p, double x, double y) {
  if (x < p.xmin || x > p.xmax || y < p.ymin || y > p.ymax) return false;
  const auto l = s.geometry[p.building].frame.local(x, y);
  return l[0] >= p.u0 && l[0] < p.u1 && l[1] >= p.v0 && l[1] < p.v1;
}

// Entering t of a ray into a convex piece (slabs in u and v, roof planes, the bottom);
// kInf when missed. `face`: 0..3 walls u0,u1,v0,v1; 4+k roof plane k.
double intersectPiece(const SceneData& s, const Piece& p, const std::array<double, 3>& o,
                      const std::array<double, 3>& d, int& face) {
  const Frame& f = s.geometry[p.building].frame;
  const auto ol = f.local(o[0], o[1]);
  const double du = f.cosA * d[0] + f.sinA * d[1], dv = -f.sinA * d[0] + f.cosA * d[1];
  double tIn = -kInf, tOut = kInf;
  face = -1;
  auto slab = [&](double origin, double dir, double lo, double hi, int faceLo, int faceHi) {
    if (std::abs(dir) < 1e-15) return origin >= lo && origin <= hi;
    double t1 = (lo - origin) / dir, t2 = (hi - origin) / dir;
    int enterFace = faceLo;
    if (t1 > t2) std::swap(t1, t2), enterFace = faceHi;
    if (t1 > tIn) tIn = t1, face = enterFace;
    tOut = std::min(tOut, t2);
    return tIn <= tOut;
  };
  if (!slab(ol[0], du, p.u0, p.u1, 0, 1) || !slab(ol[1], dv, p.v0, p.v1, 2, 3)) return kInf;
  for (int k = 0; k < p.planeCount; ++k) {
    const RoofPlane& r = p.planes[k];
    // Inside when g(t) = A + B t <= 0.
    const double A = o[2] - r.z0 - r.gu * ol[0] - r.gv * ol[1];
    const double B = d[2] - r.gu * du - r.gv * dv;
    if (std::abs(B) < 1e-15) {
      if (A > 0) return kInf;
      continue;
    }
    const double t = -A / B;
    if (B < 0) {
      if (t > tIn) tIn = t, face = 4 + k;
    } else {
      tOut = std::min(tOut, t);
    }
  }
  if (d[2] < 0) tOut = std::min(tOut, (p.zBottom - o[2]) / d[2]);
  if (tIn > tOut || tIn == -kInf) return kInf;
  return tIn;
}

void pieceNormal(const SceneData& s, const Piece& p, int face, SolidHit& hit) {
  const Frame& f = s.geometry[p.building].frame;
  double nu = 0, nv = 0, nz = 0;
  if (face < 4) {
    nu = face == 0 ? -1 : face == 1 ? 1 : 0;
    nv = face == 2 ? -1 : face == 3 ? 1 : 0;
  } else {
    const RoofPlane& r = p.planes[face - 4];
    const double len = std::sqrt(r.gu * r.gu + r.gv * r.gv + 1);
    nu = -r.gu / len, nv = -r.gv / len, nz = 1 / len;
  }
  hit.nx = f.cosA * nu - f.sinA * nv;
  hit.ny = f.sinA * nu + f.cosA * nv;
  hit.nz = nz;
}

bool intersectCrown(const Crown& c, const std::array<double, 3>& o, const std::array<double, 3>& d,
                    double& t0, double& t1) {
  const double qx = (o[0] - c.cx) / c.a, qy = (o[1] - c.cy) / c.a, qz = (o[2] - c.cz) / c.c;
  const double ex = d[0] / c.a, ey = d[1] / c.a, ez = d[2] / c.c;
  const double A = ex * ex + ey * ey + ez * ez, B = 2 * (qx * ex + qy * ey + qz * ez);
  const double C = qx * qx + qy * qy + qz * qz - 1;
  const double disc = B * B - 4 * A * C;
  if (disc <= 0) return false;
  const double root = std::sqrt(disc);
  t0 = (-B - root) / (2 * A);
  t1 = (-B + root) / (2 * A);
  return true;
}

// Terrain hit along the ray from tStart: fixed-point iteration t += f(t) / -dz, which contracts
// while slope * tan(off-nadir angle) < 1; otherwise (pond bowl rims) marching plus bisection.
double terrainHit(const SceneData& s, const std::array<double, 3>& o,
                  const std::array<double, 3>& d, double tStart) {
  auto f = [&](double t) { return o[2] + t * d[2] - s.terrain(o[0] + t * d[0], o[1] + t * d[1]); };
  double t = tStart;
  for (int i = 0; i < 40; ++i) {
    const double v = f(t);
    if (std::abs(v) < 1e-7) return t;
    t += v / -d[2];
  }
  // Fallback: march down in 0.25 m vertical steps to the first sign change, then bisect.
  const double step = 0.25 / -d[2];
  double a = tStart, fa = f(a);
  for (int i = 0; i < 100000 && fa > 0; ++i) {
    const double b = a + step, fb = f(b);
    if (fb <= 0) {
      double lo = a, hi = b;
      for (int k = 0; k < 60; ++k) {
        const double mid = 0.5 * (lo + hi);
        (f(mid) > 0 ? lo : hi) = mid;
      }
      return 0.5 * (lo + hi);
    }
    a = b, fa = fb;
  }
  return a;
}

}  // namespace

void buildBins(SceneData& s) {
  const double L = s.options.extent;
  s.binCols = s.binRows = std::max(1, int(std::ceil(L / s.binSize)));
  const int nb = s.binCols * s.binRows;
  std::vector<std::vector<std::uint32_t>> ray(nb), area(nb);
  s.binTopZ.assign(nb, -1e30f);
  auto addBox = [&](double x0, double x1, double y0, double y1, std::uint32_t item, double top,
                    bool rayItem) {
    const int c0 = std::clamp(int(std::floor(x0 / s.binSize)), 0, s.binCols - 1);
    const int c1 = std::clamp(int(std::floor(x1 / s.binSize)), 0, s.binCols - 1);
    const int r0 = std::clamp(int(std::floor(y0 / s.binSize)), 0, s.binRows - 1);
    const int r1 = std::clamp(int(std::floor(y1 / s.binSize)), 0, s.binRows - 1);
    for (int r = r0; r <= r1; ++r)
      for (int c = c0; c <= c1; ++c) {
        const int bin = r * s.binCols + c;
        area[bin].push_back(item);
        if (rayItem) {
          ray[bin].push_back(item);
          s.binTopZ[bin] = std::max(s.binTopZ[bin], float(top + 0.01));
        }
      }
  };
  double top = s.options.baseElevation + 8.0;  // relief amplitude sum 3.4 m + mound 6 m, bound
  for (const Wave& w : s.waves) top += w.amplitude;
  for (std::size_t i = 0; i < s.pieces.size(); ++i) {
    const Piece& p = s.pieces[i];
    const double z = s.buildings[p.building].topZ;
    addBox(p.xmin, p.xmax, p.ymin, p.ymax, makeItem(kPieceItem, std::uint32_t(i)), z, true);
    top = std::max(top, z);
  }
  for (std::size_t i = 0; i < s.crowns.size(); ++i) {
    const Crown& c = s.crowns[i];
    addBox(c.cx - c.a, c.cx + c.a, c.cy - c.a, c.cy + c.a, makeItem(kCrownItem, std::uint32_t(i)),
           c.cz + c.c, true);
    top = std::max(top, c.cz + c.c);
  }
  for (std::size_t i = 0; i < s.ponds.size(); ++i) {
    const Pond& p = s.ponds[i];
    addBox(p.cx - p.rx, p.cx + p.rx, p.cy - p.ry, p.cy + p.ry,
           makeItem(kPondItem, std::uint32_t(i)), p.level, true);
  }
  for (std::size_t i = s.patches.size(); i-- > 0;) {  // later patches take priority
    const Patch& p = s.patches[i];
    addBox(p.x0, p.x1, p.y0, p.y1, makeItem(kPatchItem, std::uint32_t(i)), 0, false);
  }
  s.maxObjectZ = top + 1.0;
  auto flatten = [nb](const std::vector<std::vector<std::uint32_t>>& lists,
                      std::vector<std::uint32_t>& start, std::vector<std::uint32_t>& items) {
    start.assign(nb + 1, 0);
    items.clear();
    for (int b = 0; b < nb; ++b) {
      start[b] = std::uint32_t(items.size());
      items.insert(items.end(), lists[b].begin(), lists[b].end());
    }
    start[nb] = std::uint32_t(items.size());
  };
  flatten(ray, s.rayStart, s.rayItems);
  flatten(area, s.areaStart, s.areaItems);
}

int SceneData::regionAt(double x, double y) const {
  const int c = std::clamp(int(std::floor(x / binSize)), 0, binCols - 1);
  const int r = std::clamp(int(std::floor(y / binSize)), 0, binRows - 1);
  const int bin = r * binCols + c;
  for (std::uint32_t k = areaStart[bin]; k < areaStart[bin + 1]; ++k) {
    const std::uint32_t item = areaItems[k];
    const std::uint32_t i = itemIndex(item);
    switch (itemKind(item)) {
      case kPieceItem:
        if (insidePiece(*this, pieces[i], x, y)) return buildings[pieces[i].building].regionId;
        break;
      case kCrownItem: {
        const Crown& cr = crowns[i];
        if ((x - cr.cx) * (x - cr.cx) + (y - cr.cy) * (y - cr.cy) < cr.a * cr.a) return cr.region;
        break;
      }
      case kPondItem:
        if (ponds[i].isWater(x, y)) return ponds[i].region;
        break;
      case kPatchItem: {
        const Patch& p = patches[i];
        if (x >= p.x0 && x < p.x1 && y >= p.y0 && y < p.y1) return p.region;
        break;
      }
    }
  }
  if (const int street = streetRegionAt(x, y)) return street;
  return blocks[blockIndexAt(x, y)].baseRegion;
}

bool castRay(const SceneData& s, const std::array<double, 3>& o, const std::array<double, 3>& d,
             SolidHit& hit, std::vector<CrownSpan>& spans) {
  spans.clear();
  const double tStart = o[2] > s.maxObjectZ ? (o[2] - s.maxObjectZ) / -d[2] : 0.0;
  hit = SolidHit{};
  hit.kind = SolidHit::Terrain;
  hit.t = terrainHit(s, o, d, tStart);
  // 2-D DDA over the bins crossed by the ray between tStart and the current nearest hit.
  const double bs = s.binSize;
  double x = o[0] + tStart * d[0], y = o[1] + tStart * d[1];
  int col = int(std::floor(x / bs)), row = int(std::floor(y / bs));
  const int stepC = d[0] > 0 ? 1 : -1, stepR = d[1] > 0 ? 1 : -1;
  double tMaxC = std::abs(d[0]) > 1e-15 ? ((col + (d[0] > 0)) * bs - o[0]) / d[0] : kInf;
  double tMaxR = std::abs(d[1]) > 1e-15 ? ((row + (d[1] > 0)) * bs - o[1]) / d[1] : kInf;
  const double tDeltaC = std::abs(d[0]) > 1e-15 ? bs / std::abs(d[0]) : kInf;
  const double tDeltaR = std::abs(d[1]) > 1e-15 ? bs / std::abs(d[1]) : kInf;
  double tBin = tStart;
  while (tBin < hit.t) {
    const double tBinEnd = std::min({tMaxC, tMaxR, hit.t});
    if (col >= 0 && row >= 0 && col < s.binCols && row < s.binRows) {
      const int bin = row * s.binCols + col;
      // Lowest point of the ray within this bin above every object here: nothing to hit.
      if (o[2] + tBinEnd * d[2] <= s.binTopZ[bin]) {
        for (std::uint32_t k = s.rayStart[bin]; k < s.rayStart[bin + 1]; ++k) {
          const std::uint32_t item = s.rayItems[k];
          const std::uint32_t i = itemIndex(item);
          switch (itemKind(item)) {
            case kPieceItem: {
              int face = -1;
              const double t = intersectPiece(s, s.pieces[i], o, d, face);
              if (t >= tStart && t < hit.t) {
                hit.t = t;
                hit.kind = face >= 4 ? SolidHit::Roof : SolidHit::Wall;
                hit.index = s.pieces[i].building;
                pieceNormal(s, s.pieces[i], face, hit);
              }
              break;
            }
            case kCrownItem: {
              double t0, t1;
              if (!intersectCrown(s.crowns[i], o, d, t0, t1) || t1 < tStart) break;
              bool seen = false;
              for (const CrownSpan& sp : spans) seen = seen || sp.crown == int(i);
              if (!seen) spans.push_back({std::max(t0, tStart), t1, int(i)});
              break;
            }
            case kPondItem: {
              const Pond& p = s.ponds[i];
              const double t = (p.level - o[2]) / d[2];
              if (t >= tStart && t < hit.t && p.isWater(o[0] + t * d[0], o[1] + t * d[1])) {
                hit.t = t;
                hit.kind = SolidHit::Water;
                hit.index = int(i);
                hit.nx = hit.ny = 0, hit.nz = 1;
              }
              break;
            }
            default:
              break;
          }
        }
      }
    }
    if (tMaxC >= kInf && tMaxR >= kInf) break;  // vertical ray: one bin
    if (tMaxC < tMaxR) {
      tBin = tMaxC, tMaxC += tDeltaC, col += stepC;
    } else {
      tBin = tMaxR, tMaxR += tDeltaR, row += stepR;
    }
  }
  // Keep the crown spans in front of the solid hit, nearest first.
  std::size_t kept = 0;
  for (const CrownSpan& sp : spans)
    if (sp.t0 < hit.t) spans[kept++] = {sp.t0, std::min(sp.t1, hit.t), sp.crown};
  spans.resize(kept);
  std::sort(spans.begin(), spans.end(), [](const CrownSpan& a, const CrownSpan& b) {
    return a.t0 < b.t0 || (a.t0 == b.t0 && a.crown < b.crown);
  });
  return true;
}

int threadCount(int requested) {
  if (requested > 0) return requested;
  return std::max(1u, std::thread::hardware_concurrency());
}

void parallelRows(int rows, int threads, const std::function<void(int row)>& fn) {
  const int n = std::min(threadCount(threads), std::max(1, rows));
  if (n <= 1) {
    for (int r = 0; r < rows; ++r) fn(r);
    return;
  }
  std::atomic<int> next{0};
  std::exception_ptr failure;
  std::atomic<bool> failed{false};
  auto work = [&] {
    try {
      for (int r = next++; r < rows && !failed; r = next++) fn(r);
    } catch (...) {
      if (!failed.exchange(true)) failure = std::current_exception();
    }
  };
  std::vector<std::thread> pool;
  for (int i = 1; i < n; ++i) pool.emplace_back(work);
  work();
  for (auto& t : pool) t.join();
  if (failure) std::rethrow_exception(failure);
}

// Highest surface at (x, y): a vertical ray with crowns counted as solid at their entry.
static double topSurface(const SceneData& s, double x, double y) {
  SolidHit hit;
  std::vector<CrownSpan> spans;
  const std::array<double, 3> o{x, y, s.maxObjectZ + 1}, d{0, 0, -1};
  castRay(s, o, d, hit, spans);
  if (!spans.empty() && spans.front().t0 < hit.t) return o[2] - spans.front().t0;
  double z = o[2] - hit.t;
  if (hit.kind == SolidHit::Terrain) {  // crops stand meanOffset above the soil
    const SynthRegion& r = s.regions[s.regionAt(x, y) - 1];
    if (r.material == r.floorMaterial) z += r.meanOffset;
  }
  return z;
}

void finishScene(SceneData& s) {
  const double cell = s.options.truthCell, L = s.options.extent;
  s.gridCols = s.gridRows = std::max(1, int(std::ceil(L / cell - 1e-9)));
  s.regionGrid.assign(std::size_t(s.gridCols) * s.gridRows, 0);
  // Row 0 is the north edge (north-up raster).
  parallelRows(s.gridRows, s.options.threads, [&](int r) {
    const double y = L - (r + 0.5) * cell;
    for (int c = 0; c < s.gridCols; ++c)
      s.regionGrid[std::size_t(r) * s.gridCols + c] = s.regionAt((c + 0.5) * cell, y);
  });
  std::vector<double> count(s.regions.size(), 0), sum(s.regions.size(), 0),
      sum2(s.regions.size(), 0);
  std::vector<char> canopy(s.regions.size(), 0);
  for (const SynthRegion& r : s.regions) canopy[r.id - 1] = r.material == SynthMaterial::Foliage;
  for (int r = 0; r < s.gridRows; ++r)
    for (int c = 0; c < s.gridCols; ++c) {
      const int id = s.regionGrid[std::size_t(r) * s.gridCols + c];
      count[id - 1] += 1;
      if (canopy[id - 1]) {
        const double x = (c + 0.5) * cell, y = L - (r + 0.5) * cell;
        const double h = topSurface(s, x, y) - s.terrain(x, y);
        sum[id - 1] += h, sum2[id - 1] += h * h;
      }
    }
  for (SynthRegion& r : s.regions) {
    const double n = count[r.id - 1];
    r.area = n * cell * cell;
    if (canopy[r.id - 1] && n > 1) {
      const double mean = sum[r.id - 1] / n;
      r.roughness = std::sqrt(std::max(0.0, sum2[r.id - 1] / n - mean * mean));
    }
  }
}

}  // namespace lisar::synth

namespace lisar {

SyntheticCity::SyntheticCity(std::shared_ptr<const synth::SceneData> data)
    : data_(std::move(data)) {}
const SynthOptions& SyntheticCity::options() const { return data_->options; }
const Crs& SyntheticCity::crs() const { return data_->crs; }
double SyntheticCity::terrainHeight(double x, double y) const { return data_->dtm(x, y); }
double SyntheticCity::surfaceHeight(double x, double y) const {
  return synth::topSurface(*data_, x, y);
}
int SyntheticCity::regionAt(double x, double y) const { return data_->regionAt(x, y); }
const SynthRegion& SyntheticCity::region(int id) const {
  if (id < 1 || id > int(data_->regions.size()))
    throw Error(concat("synth: no region with id ", id));
  return data_->regions[id - 1];
}
const std::vector<SynthRegion>& SyntheticCity::regions() const { return data_->regions; }
const std::vector<SynthBuilding>& SyntheticCity::buildings() const { return data_->buildings; }
std::size_t SyntheticCity::treeCount() const { return data_->crowns.size(); }

}  // namespace lisar
