// Raster morphology and inpainting for the ground filter (see ground_grid.hpp).
#include <algorithm>
#include <cmath>
#include <cstddef>

#include "lisar/core/error.hpp"
#include "../parallel_rows.hpp"
#include "lisar/lidar/ground_grid.hpp"

namespace lisar::grid {
namespace {

// Applies `pick` (min or max) over a 3x3 cross (odd k) or a 3x3 square (even k).
constexpr int kRowBlock = 32;

// fn(r) for every row, by blocks of rows over `threads` threads.
template <class Fn>
void forRows(int rows, int threads, Fn&& fn) {
  const int blocks = (rows + kRowBlock - 1) / kRowBlock;
  if (threads == 1 || blocks <= 1) {
    for (int r = 0; r < rows; ++r) fn(r);
    return;
  }
  synth::parallelRows(blocks, threads, [&](int b) {
    for (int r = b * kRowBlock; r < std::min(rows, (b + 1) * kRowBlock); ++r) fn(r);
  });
}

template <class Pick>
void morphStep(const std::vector<float>& in, std::vector<float>& out, int cols, int rows, int k,
               Pick pick, int threads) {
  LISAR_CHECK(in.size() == std::size_t(cols) * rows);
  out.resize(in.size());
  if (k % 2 == 1) {
    forRows(rows, threads, [&](int r) {
      const float* row = in.data() + std::size_t(r) * cols;
      const float* up = r > 0 ? row - cols : nullptr;
      const float* down = r + 1 < rows ? row + cols : nullptr;
      float* o = out.data() + std::size_t(r) * cols;
      for (int c = 0; c < cols; ++c) {
        float v = row[c];
        if (c > 0) v = pick(v, row[c - 1]);
        if (c + 1 < cols) v = pick(v, row[c + 1]);
        if (up) v = pick(v, up[c]);
        if (down) v = pick(v, down[c]);
        o[c] = v;
      }
    });
    return;
  }
  // Square: separable, rows then columns.
  // One buffer per calling thread; the workers write rows of the caller's (a thread_local
  // named inside the lambdas would be each worker's own).
  static thread_local std::vector<float> buffer;
  std::vector<float>& tmp = buffer;
  tmp.resize(in.size());
  forRows(rows, threads, [&](int r) {
    const float* row = in.data() + std::size_t(r) * cols;
    float* t = tmp.data() + std::size_t(r) * cols;
    for (int c = 0; c < cols; ++c) {
      float v = row[c];
      if (c > 0) v = pick(v, row[c - 1]);
      if (c + 1 < cols) v = pick(v, row[c + 1]);
      t[c] = v;
    }
  });
  forRows(rows, threads, [&](int r) {
    const float* t = tmp.data() + std::size_t(r) * cols;
    const float* up = r > 0 ? t - cols : nullptr;
    const float* down = r + 1 < rows ? t + cols : nullptr;
    float* o = out.data() + std::size_t(r) * cols;
    for (int c = 0; c < cols; ++c) {
      float v = t[c];
      if (up) v = pick(v, up[c]);
      if (down) v = pick(v, down[c]);
      o[c] = v;
    }
  });
}

// Running min/max over a window of 2r+1 samples of one line (van Herk / Gil-Werman): the line is
// padded with `identity`, cut into blocks of the window length, and each window is the union
// of a block suffix and the next block's prefix.
template <class Pick>
void runningLine(const float* in, std::size_t stride, float* out, int n, int r, float identity,
                 Pick pick, std::vector<float>& p, std::vector<float>& g, std::vector<float>& h) {
  const int w = 2 * r + 1;
  const int m = ((n + 2 * r + w - 1) / w) * w;
  p.assign(std::size_t(m), identity);
  for (int i = 0; i < n; ++i) p[std::size_t(r + i)] = in[std::size_t(i) * stride];
  g.resize(std::size_t(m));
  h.resize(std::size_t(m));
  for (int k = 0; k < m; ++k) g[k] = (k % w == 0) ? p[k] : pick(g[k - 1], p[k]);
  for (int k = m - 1; k >= 0; --k) h[k] = (k % w == w - 1) ? p[k] : pick(h[k + 1], p[k]);
  for (int i = 0; i < n; ++i) out[std::size_t(i) * stride] = pick(h[i], g[i + 2 * r]);
}

template <class Pick>
void squareFilter(const std::vector<float>& in, std::vector<float>& out, int cols, int rows,
                  int radius, float identity, Pick pick) {
  LISAR_CHECK(in.size() == std::size_t(cols) * rows);
  out.resize(in.size());
  if (radius <= 0) {
    out = in;
    return;
  }
  std::vector<float> p, g, h, tmp(in.size());
  for (int r = 0; r < rows; ++r)
    runningLine(in.data() + std::size_t(r) * cols, 1, tmp.data() + std::size_t(r) * cols, cols,
                radius, identity, pick, p, g, h);
  for (int c = 0; c < cols; ++c)
    runningLine(tmp.data() + c, std::size_t(cols), out.data() + c, rows, radius, identity, pick,
                p, g, h);
}

}  // namespace

void erodeSquare(const std::vector<float>& in, std::vector<float>& out, int cols, int rows,
                 int radius) {
  squareFilter(in, out, cols, rows, radius, INFINITY,
               [](float a, float b) { return std::min(a, b); });
}

void dilateSquare(const std::vector<float>& in, std::vector<float>& out, int cols, int rows,
                  int radius) {
  squareFilter(in, out, cols, rows, radius, -INFINITY,
               [](float a, float b) { return std::max(a, b); });
}

void erodeStep(const std::vector<float>& in, std::vector<float>& out, int cols, int rows, int k,
               int threads) {
  morphStep(in, out, cols, rows, k, [](float a, float b) { return std::min(a, b); }, threads);
}

void dilateStep(const std::vector<float>& in, std::vector<float>& out, int cols, int rows, int k,
                int threads) {
  morphStep(in, out, cols, rows, k, [](float a, float b) { return std::max(a, b); }, threads);
}

namespace {

// out(r, c) = max over t in [-k, k] of in(r + t, c + t * dc), dc in {-1, 0, 1}, on a pc x pr
// grid, by van Herk / Gil-Werman along the lines with blocks of w = 2k + 1 ROWS: g is the
// running max from each block's first row, h from its last row, and a window is one block's
// suffix and the next one's prefix. Rows of a block depend only on that block, so blocks run
// in parallel; every sweep is along rows (contiguous). Values within k of the grid's border
// may come out low (the line leaves the grid): callers pad the grid so those never matter.
void lineMaxDown(const std::vector<float>& in, std::vector<float>& out, int pc, int pr, int dc,
                 int k, int threads, std::vector<float>& g, std::vector<float>& h) {
  const int w = 2 * k + 1;
  const std::size_t cells = std::size_t(pc) * pr;
  g.resize(cells);
  h.resize(cells);
  out.resize(cells);
  const int blocks = (pr + w - 1) / w;
  auto blockBody = [&](int b) {
    const int r0 = b * w, r1 = std::min(pr, r0 + w);
    std::copy_n(in.data() + std::size_t(r0) * pc, pc, g.data() + std::size_t(r0) * pc);
    for (int r = r0 + 1; r < r1; ++r) {
      const float* src = in.data() + std::size_t(r) * pc;
      const float* prev = g.data() + std::size_t(r - 1) * pc;
      float* dst = g.data() + std::size_t(r) * pc;
      for (int c = 0; c < pc; ++c) {
        const int pcCol = c - dc;
        dst[c] = (pcCol >= 0 && pcCol < pc) ? std::max(prev[pcCol], src[c]) : src[c];
      }
    }
    std::copy_n(in.data() + std::size_t(r1 - 1) * pc, pc, h.data() + std::size_t(r1 - 1) * pc);
    for (int r = r1 - 2; r >= r0; --r) {
      const float* src = in.data() + std::size_t(r) * pc;
      const float* next = h.data() + std::size_t(r + 1) * pc;
      float* dst = h.data() + std::size_t(r) * pc;
      for (int c = 0; c < pc; ++c) {
        const int ncCol = c + dc;
        dst[c] = (ncCol >= 0 && ncCol < pc) ? std::max(next[ncCol], src[c]) : src[c];
      }
    }
  };
  if (threads == 1 || blocks <= 1)
    for (int b = 0; b < blocks; ++b) blockBody(b);
  else
    synth::parallelRows(blocks, threads, blockBody);
  forRows(pr, threads, [&](int r) {
    float* dst = out.data() + std::size_t(r) * pc;
    const int ra = r - k, rb = r + k;
    for (int c = 0; c < pc; ++c) {
      float v = -INFINITY;
      const int ca = c - k * dc, cb = c + k * dc;
      if (ra >= 0 && ca >= 0 && ca < pc) v = h[std::size_t(ra) * pc + ca];
      if (rb < pr && cb >= 0 && cb < pc) v = std::max(v, g[std::size_t(rb) * pc + cb]);
      dst[c] = v;
    }
  });
}

}  // namespace

// The octagon of radius r is the Minkowski sum of floor(r/2) 3x3 squares (the even steps) and
// ceil(r/2) crosses (the odd steps): a (2a+1) square and a diamond of radius b. The square is
// two van Herk line passes (rows, columns); a diamond of radius 2k+1 is the two diagonal lines
// of half-length k (the same-parity cells) plus one cross (2k+2: two crosses). Each pass is
// O(1) per cell whatever the radius, so a dilation costs ~6 passes instead of r. On a grid
// padded by 2r cells of -inf (the sequence then equals the one-shot dilation exactly, and the
// padding ignores cells outside the grid as dilateStep does), min/max only: bit-identical.
void dilateOctagon(const std::vector<float>& in, std::vector<float>& out, int cols, int rows,
                   int radius, int threads) {
  LISAR_CHECK(in.size() == std::size_t(cols) * rows);
  if (radius <= 0) {
    out = in;
    return;
  }
  const int a = radius / 2, b = radius - a, k = (b - 1) / 2;
  const int m = 2 * radius, pc = cols + 2 * m, pr = rows + 2 * m;
  // Buffers reused from call to call (one set per calling thread): a fresh multi-megabyte
  // vector per radius is a fresh mmap, and its page faults cost more than the passes.
  // (Named through references: a thread_local named inside the worker lambdas below would be
  // each worker's own.)
  static thread_local std::vector<float> bufP, bufQ, bufG, bufH;
  std::vector<float>&p = bufP, &q = bufQ, &g = bufG, &h = bufH;
  p.assign(std::size_t(pc) * pr, -INFINITY);
  for (int r = 0; r < rows; ++r)
    std::copy_n(in.data() + std::size_t(r) * cols, cols,
                p.data() + std::size_t(r + m) * pc + m);
  auto maxOf = [](float x, float y) { return std::max(x, y); };
  if (a > 0) {
    q.resize(p.size());
    forRows(pr, threads, [&](int r) {
      thread_local std::vector<float> lp, lg, lh;
      runningLine(p.data() + std::size_t(r) * pc, 1, q.data() + std::size_t(r) * pc, pc, a,
                  -INFINITY, maxOf, lp, lg, lh);
    });
    lineMaxDown(q, p, pc, pr, 0, a, threads, g, h);
  }
  if (k > 0) {
    lineMaxDown(p, q, pc, pr, 1, k, threads, g, h);
    lineMaxDown(q, p, pc, pr, -1, k, threads, g, h);
  }
  for (int cross = 0; cross < (b % 2 == 0 ? 2 : 1); ++cross) {
    dilateStep(p, q, pc, pr, 1, threads);
    p.swap(q);
  }
  out.resize(in.size());
  for (int r = 0; r < rows; ++r)
    std::copy_n(p.data() + std::size_t(r + m) * pc + m, cols,
                out.data() + std::size_t(r) * cols);
}

std::vector<float> open(const std::vector<float>& in, int cols, int rows, int radius) {
  std::vector<float> a = in, b;
  for (int k = 1; k <= radius; ++k) {
    erodeStep(a, b, cols, rows, k);
    a.swap(b);
  }
  for (int k = 1; k <= radius; ++k) {
    dilateStep(a, b, cols, rows, k);
    a.swap(b);
  }
  return a;
}

bool inpaint(std::vector<float>& values, int cols, int rows, int relaxIterations) {
  LISAR_CHECK(values.size() == std::size_t(cols) * rows);
  std::size_t empty = 0;
  for (float v : values) empty += std::isnan(v);
  if (empty == values.size()) return false;
  if (empty == 0) return true;

  // Push: a pyramid of averages of the non-empty children, down to 1x1.
  struct Level {
    int cols, rows;
    std::vector<float> v;
  };
  std::vector<Level> levels;
  levels.push_back({cols, rows, values});
  while (levels.back().cols > 1 || levels.back().rows > 1) {
    const Level& fine = levels.back();
    Level coarse{(fine.cols + 1) / 2, (fine.rows + 1) / 2, {}};
    coarse.v.assign(std::size_t(coarse.cols) * coarse.rows, NAN);
    for (int r = 0; r < coarse.rows; ++r)
      for (int c = 0; c < coarse.cols; ++c) {
        double sum = 0;
        int n = 0;
        for (int dr = 0; dr < 2; ++dr)
          for (int dc = 0; dc < 2; ++dc) {
            const int fc = 2 * c + dc, fr = 2 * r + dr;
            if (fc >= fine.cols || fr >= fine.rows) continue;
            const float v = fine.v[std::size_t(fr) * fine.cols + fc];
            if (!std::isnan(v)) sum += v, ++n;
          }
        if (n) coarse.v[std::size_t(r) * coarse.cols + c] = float(sum / n);
      }
    levels.push_back(std::move(coarse));
  }
  // Pull: fill each level's empty cells bilinearly from the (complete) coarser level.
  for (int l = int(levels.size()) - 2; l >= 0; --l) {
    Level& fine = levels[l];
    const Level& coarse = levels[l + 1];
    for (int r = 0; r < fine.rows; ++r)
      for (int c = 0; c < fine.cols; ++c) {
        float& v = fine.v[std::size_t(r) * fine.cols + c];
        if (!std::isnan(v)) continue;
        const double fc = std::clamp((c + 0.5) / 2 - 0.5, 0.0, double(coarse.cols - 1));
        const double fr = std::clamp((r + 0.5) / 2 - 0.5, 0.0, double(coarse.rows - 1));
        const int c0 = int(fc), r0 = int(fr);
        const int c1 = std::min(c0 + 1, coarse.cols - 1), r1 = std::min(r0 + 1, coarse.rows - 1);
        const double wc = fc - c0, wr = fr - r0;
        auto at = [&](int cc, int rr) { return coarse.v[std::size_t(rr) * coarse.cols + cc]; };
        v = float((1 - wr) * ((1 - wc) * at(c0, r0) + wc * at(c1, r0)) +
                  wr * ((1 - wc) * at(c0, r1) + wc * at(c1, r1)));
      }
  }
  // Relax the filled cells toward a harmonic surface (removes the pyramid's blockiness).
  std::vector<std::size_t> filled;
  filled.reserve(empty);
  for (std::size_t i = 0; i < values.size(); ++i)
    if (std::isnan(values[i])) filled.push_back(i);
  std::vector<float>& out = levels[0].v;
  for (int it = 0; it < relaxIterations; ++it)
    for (std::size_t i : filled) {
      const int r = int(i / cols), c = int(i % cols);
      double sum = 0;
      int n = 0;
      if (c > 0) sum += out[i - 1], ++n;
      if (c + 1 < cols) sum += out[i + 1], ++n;
      if (r > 0) sum += out[i - cols], ++n;
      if (r + 1 < rows) sum += out[i + cols], ++n;
      if (n) out[i] = float(sum / n);
    }
  values.swap(out);
  return true;
}

std::vector<float> slope(const std::vector<float>& values, int cols, int rows, double cell) {
  LISAR_CHECK(values.size() == std::size_t(cols) * rows);
  std::vector<float> s(values.size(), 0.0f);
  auto at = [&](int c, int r) { return double(values[std::size_t(r) * cols + c]); };
  for (int r = 0; r < rows; ++r)
    for (int c = 0; c < cols; ++c) {
      double gx = 0, gy = 0;
      if (cols > 1) {
        const int c0 = std::max(c - 1, 0), c1 = std::min(c + 1, cols - 1);
        gx = (at(c1, r) - at(c0, r)) / ((c1 - c0) * cell);
      }
      if (rows > 1) {
        const int r0 = std::max(r - 1, 0), r1 = std::min(r + 1, rows - 1);
        gy = (at(c, r1) - at(c, r0)) / ((r1 - r0) * cell);
      }
      s[std::size_t(r) * cols + c] = float(std::hypot(gx, gy));
    }
  return s;
}

}  // namespace lisar::grid
