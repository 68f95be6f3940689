// Greedy-insertion TIN on a half-edge triangle structure in flat arrays (no per-sample
// allocation): triangle t owns half-edges 3t, 3t+1, 3t+2 (vertex V[e] -> V[next(e)]), H[e] is
// the opposite half-edge or -1 on the raster border. Candidate search rasterizes each triangle
// row by row with exact integer edge functions; the queue is a binary heap with lazy
// invalidation (a generation counter per triangle slot).
#include "lisar/mesh/greedy_tin.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>

#if defined(__SSE2__)
#include <emmintrin.h>
#endif

#include "lisar/core/error.hpp"

namespace lisar {
namespace {

__extension__ typedef __int128 Int128;

struct Pt {
  std::int32_t x, y;
  bool operator==(const Pt& o) const { return x == o.x && y == o.y; }
};

inline std::int64_t orient(Pt a, Pt b, Pt c) {
  return std::int64_t(b.x - a.x) * (c.y - a.y) - std::int64_t(b.y - a.y) * (c.x - a.x);
}

// True when d lies strictly inside the circumcircle of the positively oriented (a, b, c).
// Exact (128-bit) so that flips never cycle on the cocircular points of a grid.
inline bool inCircle(Pt a, Pt b, Pt c, Pt d) {
  const std::int64_t adx = a.x - d.x, ady = a.y - d.y;
  const std::int64_t bdx = b.x - d.x, bdy = b.y - d.y;
  const std::int64_t cdx = c.x - d.x, cdy = c.y - d.y;
  const Int128 ad = Int128(adx) * adx + Int128(ady) * ady;
  const Int128 bd = Int128(bdx) * bdx + Int128(bdy) * bdy;
  const Int128 cd = Int128(cdx) * cdx + Int128(cdy) * cdy;
  const Int128 det = adx * (bdy * cd - bd * cdy) - ady * (bdx * cd - bd * cdx) +
                     ad * (Int128(bdx) * cdy - Int128(bdy) * cdx);
  return det > 0;
}

inline std::int64_t floorDiv(std::int64_t a, std::int64_t b) {  // b > 0
  return a >= 0 ? a / b : -((-a + b - 1) / b);
}
inline std::int64_t ceilDiv(std::int64_t a, std::int64_t b) { return -floorDiv(-a, b); }

inline std::uint32_t next(std::uint32_t e) { return e % 3 == 2 ? e - 2 : e + 1; }
inline std::uint32_t prev(std::uint32_t e) { return e % 3 == 0 ? e + 2 : e - 1; }

// Errors below this are arithmetic noise (a flat raster gives exactly two triangles at M = 0).
constexpr double kErrorFloor = 1e-9;

// Row spans of the pixels inside the closed triangle (a, b, c) (positively oriented). With
// kOwned, a pixel on an edge belongs to this triangle only if an infinitesimal shift by
// (eps, eps^2) moves it inside: each interior pixel of a tiling is visited exactly once.
// The span ends are exact: integer edge functions stepped row by row (no division per row).
template <bool kOwned, class SpanFn>
inline bool forEachSpan(Pt a, Pt b, Pt c, SpanFn&& fn) {
  const Pt v[3] = {a, b, c};
  const int ymin = std::min({a.y, b.y, c.y}), ymax = std::max({a.y, b.y, c.y});
  const int xmin = std::min({a.x, b.x, c.x}), xmax = std::max({a.x, b.x, c.x});
  // Edge i: w = A x + B y + C >= 0. A > 0: x >= ceil(N/A), N = -(B y + C); A < 0:
  // x <= floor(N/-A), N = B y + C; A == 0: a row test. N/a is tracked as q + r/a, 0 <= r < a.
  std::int64_t q[3], r[3], dq[3], dr[3], den[3], rowB[3], rowC[3];
  int kind[3];  // 0 lower bound, 1 upper bound, 2 row test
  for (int i = 0; i < 3; ++i) {
    const Pt p = v[(i + 1) % 3], s = v[(i + 2) % 3];  // edge opposite vertex i
    const std::int64_t A = std::int64_t(p.y) - s.y, B = std::int64_t(s.x) - p.x;
    std::int64_t C = -(A * p.x + B * p.y);
    if (kOwned && !(A > 0 || (A == 0 && B > 0))) C -= 1;  // needs w >= 1
    rowB[i] = B;
    rowC[i] = C;
    if (A == 0) {
      kind[i] = 2;
      continue;
    }
    kind[i] = A > 0 ? 0 : 1;
    den[i] = A > 0 ? A : -A;
    const std::int64_t n0 = A > 0 ? -(B * ymin + C) : B * ymin + C;
    const std::int64_t dn = A > 0 ? -B : B;
    q[i] = floorDiv(n0, den[i]);
    r[i] = n0 - q[i] * den[i];
    dq[i] = floorDiv(dn, den[i]);
    dr[i] = dn - dq[i] * den[i];
  }
  for (int y = ymin; y <= ymax; ++y) {
    std::int64_t lo = xmin, hi = xmax;
    bool empty = false;
    for (int i = 0; i < 3; ++i) {
      if (kind[i] == 2) {
        empty |= rowB[i] * y + rowC[i] < 0;
        continue;
      }
      if (kind[i] == 0)
        lo = std::max(lo, q[i] + (r[i] != 0 ? 1 : 0));
      else
        hi = std::min(hi, q[i]);
      q[i] += dq[i];
      r[i] += dr[i];
      if (r[i] >= den[i]) {
        r[i] -= den[i];
        ++q[i];
      }
    }
    if (empty || lo > hi) continue;
    if (!fn(y, int(lo), int(hi))) return false;
  }
  return true;
}

// max |z0 + k dzdx - row[k]| over k in [0, n); NaN samples are ignored. The plane value is
// formed as z0 + dzdx * k in every lane and in the scalar tail, so a scalar re-scan of the
// same span reproduces the values bit for bit.
inline double spanMaxError(const float* row, int n, double z0, double dzdx) {
  double best = 0;
  int k = 0;
#if defined(__SSE2__)
  const __m128d sign = _mm_set1_pd(-0.0);
  const __m128d z = _mm_set1_pd(z0), slope = _mm_set1_pd(dzdx), four = _mm_set1_pd(4.0);
  __m128d kA = _mm_set_pd(1.0, 0.0), kB = _mm_set_pd(3.0, 2.0);
  __m128d best0 = _mm_setzero_pd(), best1 = _mm_setzero_pd();
  for (; k + 4 <= n; k += 4) {
    const __m128 h4 = _mm_loadu_ps(row + k);
    const __m128d hA = _mm_cvtps_pd(h4), hB = _mm_cvtps_pd(_mm_movehl_ps(h4, h4));
    const __m128d dA = _mm_andnot_pd(sign, _mm_sub_pd(_mm_add_pd(z, _mm_mul_pd(slope, kA)), hA));
    const __m128d dB = _mm_andnot_pd(sign, _mm_sub_pd(_mm_add_pd(z, _mm_mul_pd(slope, kB)), hB));
    best0 = _mm_max_pd(dA, best0);  // a NaN in dA keeps best0 (MAXPD returns the 2nd operand)
    best1 = _mm_max_pd(dB, best1);
    kA = _mm_add_pd(kA, four);
    kB = _mm_add_pd(kB, four);
  }
  best0 = _mm_max_pd(best0, best1);
  double lanes[2];
  _mm_storeu_pd(lanes, best0);
  best = std::max(lanes[0], lanes[1]);
#endif
  for (; k < n; ++k) {
    const double d = std::fabs(z0 + dzdx * double(k) - double(row[k]));
    if (d > best) best = d;
  }
  return best;
}

// The plane through three samples, evaluated relative to vertex a (exact there).
struct Plane {
  double dzdx = 0, dzdy = 0, z0 = 0;
  Pt a{0, 0};
  Plane(Pt pa, Pt pb, Pt pc, double za, double zb, double zc) : a(pa) {
    const double det = double(orient(pa, pb, pc));
    const double ux = pb.x - pa.x, uy = pb.y - pa.y, vx = pc.x - pa.x, vy = pc.y - pa.y;
    const double du = zb - za, dv = zc - za;
    dzdx = (du * vy - dv * uy) / det;
    dzdy = (dv * ux - du * vx) / det;
    z0 = za;
  }
  double at(int x, int y) const { return z0 + dzdx * (x - a.x) + dzdy * (y - a.y); }
};

struct HeapEntry {
  double error;
  std::uint32_t tri;
  std::uint32_t generation;
  bool operator<(const HeapEntry& o) const { return error < o.error; }
};

class Triangulator {
 public:
  Triangulator(const float* h, int cols, int rows, double target)
      : h_(h), cols_(cols), rows_(rows), target_(target) {}

  const float* h_;
  int cols_, rows_;
  double target_;

  std::vector<Pt> pts_;
  std::vector<double> z_;
  std::vector<std::uint32_t> V_;
  std::vector<std::int32_t> H_;
  std::vector<double> err_;
  std::vector<std::uint64_t> cand_;
  std::vector<std::uint32_t> gen_;
  std::vector<std::uint8_t> alive_;
  std::vector<std::uint32_t> free_;
  std::vector<std::uint32_t> stamp_;
  std::uint32_t step_ = 1;
  std::vector<std::uint32_t> dirty_;
  std::vector<HeapEntry> heap_;
  std::vector<std::uint32_t> legalizeStack_;
  std::size_t aliveCount_ = 0;

  std::uint32_t addPoint(Pt p, double z) {
    pts_.push_back(p);
    z_.push_back(z);
    return std::uint32_t(pts_.size() - 1);
  }

  std::uint32_t newTriangle() {
    ++aliveCount_;
    if (!free_.empty()) {
      const std::uint32_t t = free_.back();
      free_.pop_back();
      alive_[t] = 1;
      return t;
    }
    const auto t = std::uint32_t(alive_.size());
    V_.resize(V_.size() + 3);
    H_.resize(H_.size() + 3, -1);
    err_.push_back(0);
    cand_.push_back(0);
    gen_.push_back(0);
    alive_.push_back(1);
    stamp_.push_back(0);
    return t;
  }
  void freeTriangle(std::uint32_t t) {
    alive_[t] = 0;
    ++gen_[t];
    --aliveCount_;
    free_.push_back(t);
  }

  void setTriangle(std::uint32_t t, std::uint32_t a, std::uint32_t b, std::uint32_t c) {
    V_[3 * t] = a;
    V_[3 * t + 1] = b;
    V_[3 * t + 2] = c;
    ++gen_[t];
    if (stamp_[t] != step_) {
      stamp_[t] = step_;
      dirty_.push_back(t);
    }
  }
  void link(std::uint32_t e, std::int32_t f) {
    H_[e] = f;
    if (f >= 0) H_[std::uint32_t(f)] = std::int32_t(e);
  }

  // Lawson flips from the edges opposite a new vertex (stored at slot prev(e) of each).
  void legalize() {
    while (!legalizeStack_.empty()) {
      const std::uint32_t e = legalizeStack_.back();
      legalizeStack_.pop_back();
      const std::int32_t fs = H_[e];
      if (fs < 0) continue;
      const auto f = std::uint32_t(fs);
      const std::uint32_t a = V_[e], b = V_[next(e)], c = V_[prev(e)], d = V_[prev(f)];
      if (!inCircle(pts_[a], pts_[b], pts_[c], pts_[d])) continue;
      const std::int32_t hca = H_[prev(e)], hbc = H_[next(e)];
      const std::int32_t had = H_[next(f)], hdb = H_[prev(f)];
      const std::uint32_t t = e / 3, u = f / 3;
      setTriangle(t, c, a, d);
      setTriangle(u, c, d, b);
      link(3 * t, hca);
      link(3 * t + 1, had);
      link(3 * u + 1, hdb);
      link(3 * u + 2, hbc);
      link(3 * t + 2, std::int32_t(3 * u));
      legalizeStack_.push_back(3 * t + 1);
      legalizeStack_.push_back(3 * u + 1);
    }
  }

  // Inserts vertex v, lying inside or on the border of triangle t (not on a vertex).
  void insert(std::uint32_t t, std::uint32_t v) {
    const Pt p = pts_[v];
    int onEdge = -1;
    for (int k = 0; k < 3; ++k) {
      const std::uint32_t e = 3 * t + k;
      if (orient(pts_[V_[e]], pts_[V_[next(e)]], p) == 0) onEdge = k;
    }
    if (onEdge < 0) {
      const std::uint32_t a = V_[3 * t], b = V_[3 * t + 1], c = V_[3 * t + 2];
      const std::int32_t h0 = H_[3 * t], h1 = H_[3 * t + 1], h2 = H_[3 * t + 2];
      const std::uint32_t t2 = newTriangle(), t3 = newTriangle();
      setTriangle(t, v, a, b);
      setTriangle(t2, v, b, c);
      setTriangle(t3, v, c, a);
      link(3 * t + 1, h0);
      link(3 * t2 + 1, h1);
      link(3 * t3 + 1, h2);
      link(3 * t + 2, std::int32_t(3 * t2));
      link(3 * t2 + 2, std::int32_t(3 * t3));
      link(3 * t3 + 2, std::int32_t(3 * t));
      legalizeStack_.insert(legalizeStack_.end(), {3 * t + 1, 3 * t2 + 1, 3 * t3 + 1});
    } else {
      const std::uint32_t e = 3 * t + std::uint32_t(onEdge);
      const std::uint32_t a = V_[e], b = V_[next(e)], c = V_[prev(e)];
      const std::int32_t hca = H_[prev(e)], hbc = H_[next(e)], fs = H_[e];
      const std::uint32_t t2 = newTriangle();
      setTriangle(t, v, c, a);
      setTriangle(t2, v, b, c);
      link(3 * t + 1, hca);
      link(3 * t2 + 1, hbc);
      link(3 * t, std::int32_t(3 * t2 + 2));
      legalizeStack_.insert(legalizeStack_.end(), {3 * t + 1, 3 * t2 + 1});
      if (fs < 0) {
        H_[3 * t + 2] = -1;
        H_[3 * t2] = -1;
      } else {
        const auto f = std::uint32_t(fs);
        const std::uint32_t u = f / 3, d = V_[prev(f)];
        const std::int32_t had = H_[next(f)], hdb = H_[prev(f)];
        const std::uint32_t u2 = newTriangle();
        setTriangle(u, v, a, d);
        setTriangle(u2, v, d, b);
        link(3 * u + 1, had);
        link(3 * u2 + 1, hdb);
        link(3 * t + 2, std::int32_t(3 * u));
        link(3 * t2, std::int32_t(3 * u2 + 2));
        link(3 * u + 2, std::int32_t(3 * u2));
        legalizeStack_.insert(legalizeStack_.end(), {3 * u + 1, 3 * u2 + 1});
      }
    }
    legalize();
  }

  // ---- Bounded candidate search ---------------------------------------------------------
  // Every 8 x 8 block of samples keeps a fitted plane Q and the largest residual r = max|h - Q|.
  // For a triangle plane P, |P - h| <= max over the block of |P - Q| (at a block corner, P - Q
  // is linear) + r. Blocks are scanned in decreasing order of that bound and the search stops
  // when the bound falls below the worst error found: smooth terrain and flat roofs cost one
  // bound per block instead of 64 samples. The result is the same maximum as a full scan.
  static constexpr int kBlock = 8;
  static constexpr double kBoundMargin = 1e-7;  // >> rounding of the bound arithmetic
  struct BlockFit {
    float q0, qx, qy, r;  // plane about the block centre; r < 0: no valid sample
  };
  std::vector<BlockFit> blocks_;
  int bcols_ = 0, brows_ = 0;

  void buildBlocks() {
    bcols_ = (cols_ + kBlock - 1) / kBlock;
    brows_ = (rows_ + kBlock - 1) / kBlock;
    blocks_.resize(std::size_t(bcols_) * brows_);
    for (int by = 0; by < brows_; ++by)
      for (int bx = 0; bx < bcols_; ++bx) {
        const int x0 = bx * kBlock, y0 = by * kBlock;
        const int x1 = std::min(cols_ - 1, x0 + kBlock - 1),
                  y1 = std::min(rows_ - 1, y0 + kBlock - 1);
        const double cx = 0.5 * (x0 + x1), cy = 0.5 * (y0 + y1);
        double n = 0, sx = 0, sy = 0, sz = 0, sxx = 0, syy = 0, sxy = 0, sxz = 0, syz = 0;
        for (int y = y0; y <= y1; ++y)
          for (int x = x0; x <= x1; ++x) {
            const double z = h_[std::size_t(y) * cols_ + x];
            if (std::isnan(z)) continue;
            const double u = x - cx, v = y - cy;
            n += 1, sx += u, sy += v, sz += z, sxx += u * u, syy += v * v, sxy += u * v;
            sxz += u * z, syz += v * z;
          }
        BlockFit& fit = blocks_[std::size_t(by) * bcols_ + bx];
        if (n == 0) {
          fit = {0, 0, 0, -1};
          continue;
        }
        // Normal equations [n sx sy; sx sxx sxy; sy sxy syy] (q0 qx qy) = (sz sxz syz).
        const double det =
            n * (sxx * syy - sxy * sxy) - sx * (sx * syy - sxy * sy) + sy * (sx * sxy - sxx * sy);
        double q0 = sz / n, qx = 0, qy = 0;
        if (n >= 3 && std::fabs(det) > 1e-9 * n * n * n) {
          q0 = (sz * (sxx * syy - sxy * sxy) - sx * (sxz * syy - sxy * syz) +
                sy * (sxz * sxy - sxx * syz)) /
               det;
          qx = (n * (sxz * syy - sxy * syz) - sz * (sx * syy - sxy * sy) +
                sy * (sx * syz - sxz * sy)) /
               det;
          qy = (n * (sxx * syz - sxz * sxy) - sx * (sx * syz - sxz * sy) +
                sz * (sx * sxy - sxx * sy)) /
               det;
        }
        fit.q0 = float(q0), fit.qx = float(qx), fit.qy = float(qy);
        double r = 0;
        for (int y = y0; y <= y1; ++y)
          for (int x = x0; x <= x1; ++x) {
            const double z = h_[std::size_t(y) * cols_ + x];
            if (std::isnan(z)) continue;
            const double q = double(fit.q0) + double(fit.qx) * (x - cx) + double(fit.qy) * (y - cy);
            r = std::max(r, std::fabs(z - q));
          }
        fit.r = std::nextafter(float(r), std::numeric_limits<float>::infinity());
      }
  }

  struct BlockCandidate {
    double bound;
    int bx, by;
    bool operator<(const BlockCandidate& o) const { return bound < o.bound; }
  };
  std::vector<int> spanLo_, spanHi_;
  std::vector<BlockCandidate> cands_;

  // Worst sample of (a, b, c) above `floor`: returns the error (floor when none exceeds it)
  // and sets index. With firstAbove, returns at the first sample above floor.
  double boundedScan(std::uint32_t ia, std::uint32_t ib, std::uint32_t ic, double floor,
                     bool firstAbove, std::uint64_t& index) {
    const Pt a = pts_[ia], b = pts_[ib], c = pts_[ic];
    const Plane plane(a, b, c, z_[ia], z_[ib], z_[ic]);
    const int ymin = std::min({a.y, b.y, c.y}), ymax = std::max({a.y, b.y, c.y});
    const std::size_t height = std::size_t(ymax - ymin + 1);
    spanLo_.assign(height, 1);
    spanHi_.assign(height, 0);
    forEachSpan<false>(a, b, c, [&](int y, int lo, int hi) {
      spanLo_[std::size_t(y - ymin)] = lo;
      spanHi_[std::size_t(y - ymin)] = hi;
      return true;
    });
    cands_.clear();
    for (int by = ymin / kBlock; by <= ymax / kBlock; ++by) {
      const int y0 = std::max(ymin, by * kBlock), y1 = std::min(ymax, by * kBlock + kBlock - 1);
      int xlo = std::numeric_limits<int>::max(), xhi = -1;
      for (int y = y0; y <= y1; ++y) {
        const std::size_t i = std::size_t(y - ymin);
        if (spanLo_[i] > spanHi_[i]) continue;
        xlo = std::min(xlo, spanLo_[i]);
        xhi = std::max(xhi, spanHi_[i]);
      }
      if (xhi < 0) continue;
      for (int bx = xlo / kBlock; bx <= xhi / kBlock; ++bx) {
        const BlockFit& fit = blocks_[std::size_t(by) * bcols_ + bx];
        if (fit.r < 0) continue;
        const int bx0 = bx * kBlock, by0 = by * kBlock;
        const int bx1 = std::min(cols_ - 1, bx0 + kBlock - 1),
                  by1 = std::min(rows_ - 1, by0 + kBlock - 1);
        const double cx = 0.5 * (bx0 + bx1), cy = 0.5 * (by0 + by1);
        const double dc = plane.z0 + plane.dzdx * (cx - a.x) + plane.dzdy * (cy - a.y) - fit.q0;
        const double bound = std::fabs(dc) + std::fabs(plane.dzdx - fit.qx) * 0.5 * (bx1 - bx0) +
                             std::fabs(plane.dzdy - fit.qy) * 0.5 * (by1 - by0) + fit.r +
                             kBoundMargin;
        if (bound > floor) cands_.push_back({bound, bx, by});
      }
    }
    // A heap, not a sort: most searches stop after a few blocks.
    std::make_heap(cands_.begin(), cands_.end());
    double best = floor;
    const double dzdx = plane.dzdx;
    while (!cands_.empty()) {
      const BlockCandidate cand = cands_.front();
      if (cand.bound <= best) break;
      std::pop_heap(cands_.begin(), cands_.end());
      cands_.pop_back();
      const int x0 = cand.bx * kBlock, x1 = x0 + kBlock - 1;
      const int y0 = std::max(ymin, cand.by * kBlock),
                y1 = std::min(ymax, cand.by * kBlock + kBlock - 1);
      for (int y = y0; y <= y1; ++y) {
        const std::size_t i = std::size_t(y - ymin);
        const int lo = std::max(spanLo_[i], x0), hi = std::min(spanHi_[i], x1);
        if (lo > hi) continue;
        const float* row = h_ + std::size_t(y) * cols_ + lo;
        const double z = plane.at(lo, y);
        const int n = hi - lo + 1;
        if (!(spanMaxError(row, n, z, dzdx) > best)) continue;
        for (int k = 0; k < n; ++k) {  // this row holds a new worst sample
          const double d = std::fabs(z + dzdx * double(k) - double(row[k]));
          if (d > best) {  // false for NaN: nodata puts no constraint
            best = d;
            index = std::uint64_t(y) * cols_ + std::uint64_t(lo + k);
          }
        }
        if (firstAbove) return best;
      }
    }
    return best;
  }

  // Worst sample of triangle t; queued when it exceeds the target.
  void scan(std::uint32_t t) {
    std::uint64_t index = 0;
    const double best = boundedScan(V_[3 * t], V_[3 * t + 1], V_[3 * t + 2], target_, false, index);
    err_[t] = best;
    cand_[t] = index;
    if (best > target_) {
      heap_.push_back({best, t, gen_[t]});
      std::push_heap(heap_.begin(), heap_.end());
    }
  }

  void rescanDirty() {
    for (const std::uint32_t t : dirty_)
      if (alive_[t]) scan(t);
    dirty_.clear();
    ++step_;
  }

  void initialize(double z00, double z10, double z01, double z11) {
    const std::uint32_t p0 = addPoint({0, 0}, z00);
    const std::uint32_t p1 = addPoint({cols_ - 1, 0}, z10);
    const std::uint32_t p2 = addPoint({0, rows_ - 1}, z01);
    const std::uint32_t p3 = addPoint({cols_ - 1, rows_ - 1}, z11);
    const std::uint32_t t0 = newTriangle(), t1 = newTriangle();
    setTriangle(t0, p0, p1, p3);
    setTriangle(t1, p0, p3, p2);
    for (int k = 0; k < 6; ++k) H_[k] = -1;
    link(3 * t0 + 2, std::int32_t(3 * t1));
  }

  // Brute-force point location (for the few seed points before refinement).
  std::int64_t locate(Pt p) const {
    for (std::uint32_t t = 0; t < alive_.size(); ++t) {
      if (!alive_[t]) continue;
      const Pt a = pts_[V_[3 * t]], b = pts_[V_[3 * t + 1]], c = pts_[V_[3 * t + 2]];
      if (orient(a, b, p) >= 0 && orient(b, c, p) >= 0 && orient(c, a, p) >= 0) return t;
    }
    return -1;
  }
  bool isVertexOf(std::uint32_t t, Pt p) const {
    return pts_[V_[3 * t]] == p || pts_[V_[3 * t + 1]] == p || pts_[V_[3 * t + 2]] == p;
  }

  // Greedy refinement; returns true when the budget stopped it.
  bool refine(std::size_t maxTriangles, std::size_t& inserted) {
    while (!heap_.empty()) {
      const HeapEntry top = heap_.front();
      if (!alive_[top.tri] || gen_[top.tri] != top.generation) {
        std::pop_heap(heap_.begin(), heap_.end());
        heap_.pop_back();
        continue;
      }
      if (maxTriangles && aliveCount_ + 2 > maxTriangles) return true;
      std::pop_heap(heap_.begin(), heap_.end());
      heap_.pop_back();
      const std::uint32_t t = top.tri;
      const std::uint64_t index = cand_[t];
      const Pt p{std::int32_t(index % cols_), std::int32_t(index / cols_)};
      if (isVertexOf(t, p)) continue;  // only arithmetic noise left in this triangle
      const std::uint32_t v = addPoint(p, h_[index]);
      insert(t, v);
      ++inserted;
      rescanDirty();
    }
    return false;
  }

  double worstQueued() {
    while (!heap_.empty()) {
      const HeapEntry top = heap_.front();
      if (alive_[top.tri] && gen_[top.tri] == top.generation) return top.error;
      std::pop_heap(heap_.begin(), heap_.end());
      heap_.pop_back();
    }
    return 0;
  }

  // ---- Vertex removal -------------------------------------------------------------------

  // True when every sample of (a, b, c) is within the target.
  bool withinTarget(std::uint32_t ia, std::uint32_t ib, std::uint32_t ic) {
    std::uint64_t index = 0;
    return !(boundedScan(ia, ib, ic, target_, true, index) > target_);
  }

  // Tries to remove interior vertex v with one outgoing half-edge e0; keeps the TIN when the
  // re-triangulated star would exceed the target anywhere.
  bool tryRemove(std::uint32_t v, std::uint32_t e0, std::vector<std::uint32_t>& vertexEdge) {
    ring_.clear();
    ringEdges_.clear();
    std::uint32_t e = e0;
    do {
      ringEdges_.push_back(e);
      ring_.push_back(V_[next(e)]);
      const std::int32_t o = H_[prev(e)];
      if (o < 0 || ring_.size() > 64) return false;  // border vertex (or a pathological star)
      e = std::uint32_t(o);
    } while (e != e0);
    const std::size_t n = ring_.size();
    if (n < 3) return false;
    // Ear clipping of the star polygon; Delaunay ears first (empty circumcircle).
    poly_.resize(n);
    for (std::size_t i = 0; i < n; ++i) poly_[i] = std::uint32_t(i);
    newTris_.clear();
    while (poly_.size() > 3) {
      const std::size_t m = poly_.size();
      std::int64_t chosen = -1;
      for (int pass = 0; pass < 2 && chosen < 0; ++pass) {
        for (std::size_t i = 0; i < m; ++i) {
          const std::uint32_t i0 = poly_[(i + m - 1) % m], i1 = poly_[i], i2 = poly_[(i + 1) % m];
          const Pt a = pts_[ring_[i0]], b = pts_[ring_[i1]], c = pts_[ring_[i2]];
          if (orient(a, b, c) <= 0) continue;
          bool ok = true;
          for (std::size_t j = 0; j < m && ok; ++j) {
            const std::uint32_t k = poly_[j];
            if (k == i0 || k == i1 || k == i2) continue;
            const Pt q = pts_[ring_[k]];
            if (orient(a, b, q) >= 0 && orient(b, c, q) >= 0 && orient(c, a, q) >= 0) ok = false;
            if (pass == 0 && ok && inCircle(a, b, c, q)) ok = false;
          }
          if (ok) {
            chosen = std::int64_t(i);
            break;
          }
        }
      }
      if (chosen < 0) return false;
      const std::size_t i = std::size_t(chosen);
      newTris_.push_back({poly_[(i + m - 1) % m], poly_[i], poly_[(i + 1) % m]});
      poly_.erase(poly_.begin() + std::ptrdiff_t(i));
    }
    if (orient(pts_[ring_[poly_[0]]], pts_[ring_[poly_[1]]], pts_[ring_[poly_[2]]]) <= 0)
      return false;
    newTris_.push_back({poly_[0], poly_[1], poly_[2]});
    for (const auto& tri : newTris_)
      if (!withinTarget(ring_[tri[0]], ring_[tri[1]], ring_[tri[2]])) return false;
    // Commit: reuse n-2 of the n star triangles, free two.
    std::vector<std::int32_t>& outer = outer_;
    outer.resize(n);
    for (std::size_t k = 0; k < n; ++k) outer[k] = H_[next(ringEdges_[k])];  // ring k -> k+1
    slots_.clear();
    for (std::size_t k = 0; k < n; ++k) slots_.push_back(ringEdges_[k] / 3);
    for (std::size_t k = n - 2; k < n; ++k) freeTriangle(slots_[k]);
    edgeOwner_.clear();  // (from ring idx, to ring idx) -> half-edge, for internal pairing
    for (std::size_t s = 0; s < newTris_.size(); ++s) {
      const std::uint32_t t = slots_[s];
      const auto& tri = newTris_[s];
      setTriangle(t, ring_[tri[0]], ring_[tri[1]], ring_[tri[2]]);
      for (int k = 0; k < 3; ++k) {
        const std::uint32_t from = tri[k], to = tri[(k + 1) % 3], he = 3 * t + k;
        vertexEdge[ring_[from]] = he;
        if ((from + 1) % n == to) {
          link(he, outer[from]);
        } else {
          bool paired = false;
          for (auto& [f2, t2, h2] : edgeOwner_)
            if (f2 == to && t2 == from) {
              link(he, std::int32_t(h2));
              paired = true;
            }
          if (!paired) edgeOwner_.push_back({from, to, he});
        }
      }
    }
    (void)v;
    return true;
  }

  std::size_t removeRedundant(std::size_t firstRemovable, const std::vector<std::uint8_t>& locked) {
    std::vector<std::uint32_t> vertexEdge(pts_.size(), std::numeric_limits<std::uint32_t>::max());
    for (std::uint32_t t = 0; t < alive_.size(); ++t)
      if (alive_[t])
        for (int k = 0; k < 3; ++k) vertexEdge[V_[3 * t + k]] = 3 * t + k;
    std::size_t removed = 0;
    removed_.assign(pts_.size(), 0);
    for (std::size_t v = firstRemovable; v < pts_.size(); ++v) {
      if (locked[v] || vertexEdge[v] == std::numeric_limits<std::uint32_t>::max()) continue;
      if (tryRemove(std::uint32_t(v), vertexEdge[v], vertexEdge)) {
        removed_[v] = 1;
        vertexEdge[v] = std::numeric_limits<std::uint32_t>::max();
        ++removed;
      }
      dirty_.clear();
    }
    return removed;
  }

  std::vector<std::uint32_t> ring_, ringEdges_, poly_, slots_;
  std::vector<std::array<std::uint32_t, 3>> newTris_;
  std::vector<std::int32_t> outer_;
  std::vector<std::array<std::uint32_t, 3>> edgeOwner_;
  std::vector<std::uint8_t> removed_;
};

// Douglas-Peucker style 1-D greedy on a border profile: indices kept so that linear
// interpolation between them is within target at every valid sample. Deterministic for a given
// profile, so two tiles sharing a border agree.
void borderSeeds(const std::vector<double>& profile, double target, std::size_t lo, std::size_t hi,
                 std::vector<std::size_t>& out) {
  if (hi <= lo + 1) return;
  double best = target;
  std::size_t bestIndex = 0;
  const double zl = profile[lo], zh = profile[hi];
  for (std::size_t i = lo + 1; i < hi; ++i) {
    const double z = zl + (zh - zl) * double(i - lo) / double(hi - lo);
    const double d = std::fabs(z - profile[i]);
    if (d > best) {
      best = d;
      bestIndex = i;
    }
  }
  if (bestIndex == 0) return;
  borderSeeds(profile, target, lo, bestIndex, out);
  out.push_back(bestIndex);
  borderSeeds(profile, target, bestIndex, hi, out);
}

// Nearest valid sample to (col, row) by growing square rings; NaN when there is none.
double nearestValid(const float* h, int cols, int rows, int col, int row) {
  const int maxRadius = std::max(cols, rows);
  for (int r = 0; r <= maxRadius; ++r) {
    double best = std::numeric_limits<double>::quiet_NaN();
    double bestDist = std::numeric_limits<double>::infinity();
    for (int y = row - r; y <= row + r; ++y) {
      if (y < 0 || y >= rows) continue;
      const int step = (y == row - r || y == row + r) ? 1 : 2 * r;
      for (int x = col - r; x <= col + r; x += std::max(step, 1)) {
        if (x < 0 || x >= cols) continue;
        const float v = h[std::size_t(y) * cols + x];
        const double d = double(x - col) * (x - col) + double(y - row) * (y - row);
        if (!std::isnan(v) && d < bestDist) {
          bestDist = d;
          best = v;
        }
      }
    }
    if (!std::isnan(best)) return best;
  }
  return std::numeric_limits<double>::quiet_NaN();
}

}  // namespace

PixelTin greedyTin(const float* heights, int cols, int rows, const GreedyTinOptions& options,
                   GreedyTinStats* stats) {
  const auto start = std::chrono::steady_clock::now();
  if (cols < 2 || rows < 2)
    throw Error(concat("greedy TIN: the raster is ", cols, " x ", rows,
                       " samples; a TIN needs at least 2 x 2"));
  if (!(options.maxError >= 0))
    throw Error(concat("greedy TIN: max error must be >= 0, got ", options.maxError));
  if (std::int64_t(cols) * rows > (std::int64_t(1) << 31))
    throw Error(concat("greedy TIN: the raster of ", cols, " x ", rows,
                       " samples is too large for one tile; mesh it in tiles"));
  const double target = std::max(options.maxError, kErrorFloor);
  Triangulator tin(heights, cols, rows, target);
  double corner[4];
  const int cx[4] = {0, cols - 1, 0, cols - 1}, cy[4] = {0, 0, rows - 1, rows - 1};
  for (int k = 0; k < 4; ++k) {
    corner[k] = nearestValid(heights, cols, rows, cx[k], cy[k]);
    if (std::isnan(corner[k])) throw Error("greedy TIN: the raster has no valid sample");
  }
  tin.buildBlocks();
  tin.initialize(corner[0], corner[1], corner[2], corner[3]);
  std::size_t inserted = 0;
  if (options.seedBorders) {
    auto seedEdge = [&](int x0, int y0, int dx, int dy, int n) {
      std::vector<double> profile(static_cast<std::size_t>(n));
      for (int i = 0; i < n; ++i) {
        const int x = x0 + dx * i, y = y0 + dy * i;
        profile[std::size_t(i)] = heights[std::size_t(y) * cols + x];
      }
      // The corner values may be filled from a neighbour: use the TIN's.
      auto cornerValue = [&](int x, int y) {
        for (int k = 0; k < 4; ++k)
          if (cx[k] == x && cy[k] == y) return corner[k];
        return 0.0;
      };
      profile.front() = cornerValue(x0, y0);
      profile.back() = cornerValue(x0 + dx * (n - 1), y0 + dy * (n - 1));
      std::vector<std::size_t> keep;
      borderSeeds(profile, target, 0, std::size_t(n - 1), keep);
      for (const std::size_t i : keep) {
        const Pt p{x0 + dx * int(i), y0 + dy * int(i)};
        const std::int64_t t = tin.locate(p);
        LISAR_CHECK(t >= 0);
        if (tin.isVertexOf(std::uint32_t(t), p)) continue;
        tin.insert(std::uint32_t(t), tin.addPoint(p, profile[i]));
        ++inserted;
      }
    };
    seedEdge(0, 0, 1, 0, cols);
    seedEdge(0, rows - 1, 1, 0, cols);
    seedEdge(0, 0, 0, 1, rows);
    seedEdge(cols - 1, 0, 0, 1, rows);
  }
  const std::size_t firstRemovable = tin.pts_.size();
  tin.rescanDirty();
  const bool budget = tin.refine(options.maxTriangles, inserted);
  const double reached = budget ? tin.worstQueued() : 0.0;
  std::size_t removed = 0;
  if (options.removeRedundant && !budget) {
    std::vector<std::uint8_t> locked(tin.pts_.size(), 0);
    removed = tin.removeRedundant(firstRemovable, locked);
  }

  PixelTin out;
  out.cols = cols;
  out.rows = rows;
  std::vector<std::uint32_t> remap(tin.pts_.size(), std::numeric_limits<std::uint32_t>::max());
  for (std::uint32_t t = 0; t < tin.alive_.size(); ++t) {
    if (!tin.alive_[t]) continue;
    std::array<std::uint32_t, 3> f{};
    for (int k = 0; k < 3; ++k) {
      const std::uint32_t v = tin.V_[3 * t + k];
      if (remap[v] == std::numeric_limits<std::uint32_t>::max()) {
        remap[v] = std::uint32_t(out.points.size());
        out.points.push_back({tin.pts_[v].x, tin.pts_[v].y});
        out.heights.push_back(float(tin.z_[v]));
      }
      f[k] = remap[v];
    }
    out.triangles.push_back(f);
  }
  if (stats) {
    stats->insertedVertices = inserted;
    stats->removedVertices = removed;
    stats->budgetReached = budget;
    stats->errorReached = budget ? reached : 0.0;
    stats->seconds =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  }
  return out;
}

TinErrorReport measureTinError(const PixelTin& tin, const float* heights) {
  TinErrorReport report;
  const int cols = tin.cols;
  double sumSq = 0;
  auto visit = [&](std::size_t index, double z) {
    ++report.covered;
    const float h = heights[index];
    if (std::isnan(h)) return;
    const double d = std::fabs(z - double(h));
    ++report.samples;
    sumSq += d * d;
    if (d > report.maxError) {
      report.maxError = d;
      report.worstIndex = index;
    }
  };
  for (const auto& f : tin.triangles) {
    const Pt a{tin.points[f[0]][0], tin.points[f[0]][1]};
    const Pt b{tin.points[f[1]][0], tin.points[f[1]][1]};
    const Pt c{tin.points[f[2]][0], tin.points[f[2]][1]};
    const Plane plane(a, b, c, tin.heights[f[0]], tin.heights[f[1]], tin.heights[f[2]]);
    forEachSpan<true>(a, b, c, [&](int y, int lo, int hi) {
      for (int x = lo; x <= hi; ++x) visit(std::size_t(y) * cols + x, plane.at(x, y));
      return true;
    });
  }
  // The ownership rule shifts right-column and bottom-row samples out of the domain: measure
  // those along the border polylines of the TIN.
  auto border = [&](bool column) {
    std::vector<std::pair<int, double>> line;  // position along the edge, height
    for (std::size_t i = 0; i < tin.points.size(); ++i) {
      const auto& p = tin.points[i];
      if (column ? p[0] == tin.cols - 1 : p[1] == tin.rows - 1)
        line.push_back({column ? p[1] : p[0], tin.heights[i]});
    }
    std::sort(line.begin(), line.end());
    const int n = column ? tin.rows : tin.cols - 1;  // the corner is counted with the column
    for (std::size_t s = 0; s + 1 < line.size(); ++s) {
      const auto [p0, z0] = line[s];
      const auto [p1, z1] = line[s + 1];
      for (int q = p0; q < p1 + (s + 2 == line.size() ? 1 : 0); ++q) {
        if (q >= n) break;
        const double z = z0 + (z1 - z0) * double(q - p0) / double(p1 - p0);
        visit(
            column ? std::size_t(q) * cols + (tin.cols - 1) : std::size_t(tin.rows - 1) * cols + q,
            z);
      }
    }
  };
  if (!tin.triangles.empty()) {
    border(true);
    border(false);
  }
  report.rmsError = report.samples ? std::sqrt(sumSq / double(report.samples)) : 0.0;
  return report;
}

std::vector<TriangleSamples> triangleSamples(const PixelTin& tin, const float* heights) {
  std::vector<TriangleSamples> out(tin.triangles.size());
  for (std::size_t i = 0; i < tin.triangles.size(); ++i) {
    const auto& f = tin.triangles[i];
    const Pt a{tin.points[f[0]][0], tin.points[f[0]][1]};
    const Pt b{tin.points[f[1]][0], tin.points[f[1]][1]};
    const Pt c{tin.points[f[2]][0], tin.points[f[2]][1]};
    forEachSpan<true>(a, b, c, [&](int y, int lo, int hi) {
      const float* row = heights + std::size_t(y) * tin.cols;
      for (int x = lo; x <= hi; ++x) {
        ++out[i].total;
        out[i].valid += std::isnan(row[x]) ? 0 : 1;
      }
      return true;
    });
  }
  return out;
}

double interpolateTin(const PixelTin& tin, double col, double row) {
  for (const auto& f : tin.triangles) {
    const double ax = tin.points[f[0]][0], ay = tin.points[f[0]][1];
    const double bx = tin.points[f[1]][0], by = tin.points[f[1]][1];
    const double cx = tin.points[f[2]][0], cy = tin.points[f[2]][1];
    const double det = (bx - ax) * (cy - ay) - (by - ay) * (cx - ax);
    const double l1 = ((bx - col) * (cy - row) - (by - row) * (cx - col)) / det;
    const double l2 = ((cx - col) * (ay - row) - (cy - row) * (ax - col)) / det;
    const double l3 = 1.0 - l1 - l2;
    const double eps = -1e-12;
    if (l1 >= eps && l2 >= eps && l3 >= eps)
      return l1 * tin.heights[f[0]] + l2 * tin.heights[f[1]] + l3 * tin.heights[f[2]];
  }
  return std::numeric_limits<double>::quiet_NaN();
}

}  // namespace lisar
