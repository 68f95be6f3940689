#include "lisar/mesh/raster_mesh.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <numbers>
#include <unordered_map>

#include "lisar/core/error.hpp"

namespace lisar {
namespace {

// Heights with every nodata value as NaN (the TIN treats NaN as "no constraint"). Copies the
// raster only when some value needs replacing (a 16k x 16k raster is 1 GiB).
const std::vector<float>& heightsWithNan(const RasterF& raster, std::vector<float>& copy) {
  auto needsNan = [&](float v) {
    return !std::isnan(v) && (raster.isNodata(v) || !std::isfinite(v));
  };
  if (std::none_of(raster.values.begin(), raster.values.end(), needsNan)) return raster.values;
  copy = raster.values;
  for (float& v : copy)
    if (needsNan(v)) v = std::numeric_limits<float>::quiet_NaN();
  return copy;
}

std::int32_t materialAt(const RasterMeshOptions& options, double x, double y) {
  if (!options.classes) return options.material;
  const RasterF& c = *options.classes;
  const int col = int(std::floor(c.transform.colOf(x))),
            row = int(std::floor(c.transform.rowOf(y)));
  if (!c.inside(col, row)) return options.material;
  const float v = c.at(col, row);
  if (c.isNodata(v) || !std::isfinite(v)) return options.material;
  return std::int32_t(std::lround(v));
}

struct TileResult {
  PixelTin tin;
  TinErrorReport error;
  GreedyTinStats stats;
  std::vector<TriangleSamples> samples;
};

// Meshes the window [col0, col0+cols) x [row0, row0+rows) of the full height array.
TileResult meshWindow(const std::vector<float>& h, int fullCols, int col0, int row0, int cols,
                      int rows, const RasterMeshOptions& options, bool seedBorders) {
  std::vector<float> window;
  const float* data = h.data();
  if (cols != fullCols || col0 != 0 || row0 != 0) {
    window.resize(std::size_t(cols) * rows);
    for (int r = 0; r < rows; ++r)
      std::copy_n(h.data() + std::size_t(row0 + r) * fullCols + col0, cols,
                  window.data() + std::size_t(r) * cols);
    data = window.data();
  }
  TileResult result;
  GreedyTinOptions tinOptions = options.tin;
  tinOptions.seedBorders = tinOptions.seedBorders || seedBorders;
  result.tin = greedyTin(data, cols, rows, tinOptions, &result.stats);
  result.error = measureTinError(result.tin, data);
  if (options.holes == Holes::Cut) result.samples = triangleSamples(result.tin, data);
  return result;
}

}  // namespace

TriangleMesh meshFromRaster(const RasterF& raster, const RasterMeshOptions& options,
                            RasterMeshReport* report) {
  const auto start = std::chrono::steady_clock::now();
  if (raster.cols < 2 || raster.rows < 2)
    throw Error(concat("mesh: the raster is ", raster.cols, " x ", raster.rows,
                       " samples; a mesh needs at least 2 x 2"));
  if (options.tileSize != 0 && options.tileSize < 2)
    throw Error(concat("mesh: tile size must be >= 2 samples, got ", options.tileSize));
  std::vector<float> copy;
  const std::vector<float>& h = heightsWithNan(raster, copy);
  const GeoTransform& gt = raster.transform;
  // Pixel-space orientation is positive in (col, row); flip where the geotransform mirrors.
  const double det = gt.t[1] * gt.t[5] - gt.t[2] * gt.t[4];
  const bool flip = det < 0;

  TriangleMesh mesh;
  mesh.crsWkt = raster.crsWkt;
  RasterMeshReport rep;
  std::unordered_map<std::uint64_t, std::uint32_t> vertexOf;  // global pixel -> vertex
  double sumSq = 0;
  const int step = options.tileSize > 0 ? options.tileSize - 1 : 0;
  std::vector<std::pair<int, int>> origins;
  if (step == 0 || (raster.cols <= options.tileSize && raster.rows <= options.tileSize)) {
    origins.push_back({0, 0});
  } else {
    for (int r0 = 0; r0 < raster.rows - 1; r0 += step)
      for (int c0 = 0; c0 < raster.cols - 1; c0 += step) origins.push_back({c0, r0});
  }
  const bool tiled = origins.size() > 1;
  rep.tiles = origins.size();
  for (const auto& [c0, r0] : origins) {
    const int cols = tiled ? std::min(options.tileSize, raster.cols - c0) : raster.cols;
    const int rows = tiled ? std::min(options.tileSize, raster.rows - r0) : raster.rows;
    RasterMeshOptions tileOptions = options;
    if (tiled && options.tin.maxTriangles)
      tileOptions.tin.maxTriangles =
          std::max<std::size_t>(2, std::size_t(double(options.tin.maxTriangles) * double(cols) *
                                               rows / (double(raster.cols) * raster.rows)));
    const TileResult tile = meshWindow(h, raster.cols, c0, r0, cols, rows, tileOptions, tiled);
    rep.maxError = std::max(rep.maxError, tile.error.maxError);
    sumSq += tile.error.rmsError * tile.error.rmsError * double(tile.error.samples);
    rep.samples += tile.error.samples;
    rep.budgetReached = rep.budgetReached || tile.stats.budgetReached;
    rep.errorReached = std::max(rep.errorReached, tile.stats.errorReached);
    std::vector<std::uint32_t> local(tile.tin.points.size());
    for (std::size_t i = 0; i < tile.tin.points.size(); ++i) {
      const int col = tile.tin.points[i][0] + c0, row = tile.tin.points[i][1] + r0;
      const std::uint64_t key =
          std::uint64_t(row) * std::uint64_t(raster.cols) + std::uint64_t(col);
      auto [it, inserted] = vertexOf.try_emplace(key, std::uint32_t(mesh.vertices.size()));
      if (inserted)
        mesh.vertices.push_back({gt.worldX(col + 0.5, row + 0.5), gt.worldY(col + 0.5, row + 0.5),
                                 double(tile.tin.heights[i])});
      local[i] = it->second;
    }
    for (std::size_t f = 0; f < tile.tin.triangles.size(); ++f) {
      if (options.holes == Holes::Cut && 2 * tile.samples[f].valid < tile.samples[f].total) {
        ++rep.cutTriangles;
        continue;
      }
      const auto& t = tile.tin.triangles[f];
      std::array<std::uint32_t, 3> face{local[t[0]], local[t[1]], local[t[2]]};
      if (flip) std::swap(face[1], face[2]);
      mesh.faces.push_back(face);
    }
  }
  rep.rmsError = rep.samples ? std::sqrt(sumSq / double(rep.samples)) : 0.0;
  rep.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  if (options.walls) rep.wallTriangles = makeWalls(mesh, options.wall);
  mesh.material.resize(mesh.faces.size());
  for (std::size_t f = 0; f < mesh.faces.size(); ++f) {
    const auto& face = mesh.faces[f];
    double x = 0, y = 0;
    for (const auto v : face) {
      x += mesh.vertices[v][0] / 3;
      y += mesh.vertices[v][1] / 3;
    }
    mesh.material[f] = materialAt(options, x, y);
  }
  rep.triangles = mesh.faces.size();
  rep.vertices = mesh.vertices.size();
  if (report) *report = rep;
  return mesh;
}

std::size_t makeWalls(TriangleMesh& mesh, const WallOptions& options) {
  const std::size_t faceCount = mesh.faces.size();
  const double tanSlope = std::tan(options.minSlopeDeg * std::numbers::pi / 180.0);
  const auto& V = mesh.vertices;
  std::vector<std::uint8_t> steep(faceCount, 0);
  std::vector<double> faceMid(faceCount, 0);  // upper vertices lie above this
  std::vector<double> groundOf(V.size(), std::numeric_limits<double>::infinity());
  for (std::size_t f = 0; f < faceCount; ++f) {
    const auto& F = mesh.faces[f];
    const auto &a = V[F[0]], &b = V[F[1]], &c = V[F[2]];
    const double zmin = std::min({a[2], b[2], c[2]}), zmax = std::max({a[2], b[2], c[2]});
    faceMid[f] = zmin + 0.5 * (zmax - zmin);
    if (zmax - zmin <= options.minHeight) continue;
    const double ux = b[0] - a[0], uy = b[1] - a[1], uz = b[2] - a[2];
    const double vx = c[0] - a[0], vy = c[1] - a[1], vz = c[2] - a[2];
    const double nx = uy * vz - uz * vy, ny = uz * vx - ux * vz, nz = ux * vy - uy * vx;
    if (std::hypot(nx, ny) <= tanSlope * std::fabs(nz)) continue;
    steep[f] = 1;
    for (const auto v : F)
      if (V[v][2] > zmin + 0.5 * (zmax - zmin)) groundOf[v] = std::min(groundOf[v], zmin);
  }
  // Ground duplicates of the upper vertices of steep facets.
  std::vector<std::uint32_t> duplicate(V.size(), std::numeric_limits<std::uint32_t>::max());
  for (std::size_t v = 0; v < groundOf.size(); ++v) {
    if (!std::isfinite(groundOf[v])) continue;
    duplicate[v] = std::uint32_t(mesh.vertices.size());
    const auto p = mesh.vertices[v];
    mesh.vertices.push_back({p[0], p[1], groundOf[v]});
  }
  // The version of vertex v that face f uses.
  auto version = [&](std::size_t f, std::uint32_t v) {
    if (!steep[f] || duplicate[v] == std::numeric_limits<std::uint32_t>::max()) return v;
    return mesh.vertices[v][2] > faceMid[f] ? duplicate[v] : v;
  };
  // Edge -> the two faces sharing it (key: smaller vertex, larger vertex).
  std::unordered_map<std::uint64_t, std::array<std::int64_t, 2>> edges;
  edges.reserve(faceCount * 2);
  for (std::size_t f = 0; f < faceCount; ++f)
    for (int k = 0; k < 3; ++k) {
      const std::uint32_t a = mesh.faces[f][k], b = mesh.faces[f][(k + 1) % 3];
      const std::uint64_t key = (std::uint64_t(std::min(a, b)) << 32) | std::max(a, b);
      auto [it, inserted] =
          edges.try_emplace(key, std::array<std::int64_t, 2>{std::int64_t(f), -1});
      if (!inserted) it->second[1] = std::int64_t(f);
    }
  std::vector<std::array<std::uint32_t, 3>> walls;
  for (const auto& [key, fs] : edges) {
    if (fs[1] < 0) continue;
    const auto f0 = std::size_t(fs[0]), f1 = std::size_t(fs[1]);
    if (!steep[f0] && !steep[f1]) continue;
    const auto p = std::uint32_t(key >> 32), q = std::uint32_t(key & 0xffffffffu);
    const std::uint32_t p0 = version(f0, p), q0 = version(f0, q);
    const std::uint32_t p1 = version(f1, p), q1 = version(f1, q);
    if (p0 == p1 && q0 == q1) continue;
    // Side "hi" keeps the higher versions; the wall faces the other side.
    const bool zeroHigher =
        mesh.vertices[p0][2] + mesh.vertices[q0][2] > mesh.vertices[p1][2] + mesh.vertices[q1][2];
    const std::uint32_t ph = zeroHigher ? p0 : p1, qh = zeroHigher ? q0 : q1;
    const std::uint32_t pl = zeroHigher ? p1 : p0, ql = zeroHigher ? q1 : q0;
    const std::size_t lowFace = zeroHigher ? f1 : f0;
    std::vector<std::array<std::uint32_t, 3>> piece;
    if (ph != pl && qh != ql) {
      piece.push_back({ph, qh, ql});
      piece.push_back({ph, ql, pl});
    } else if (ph != pl) {
      piece.push_back({ph, qh, pl});
    } else {
      piece.push_back({ph, qh, ql});
    }
    // Outward: the horizontal normal points toward the lower face's centroid.
    double cx = 0, cy = 0;
    for (const auto w : mesh.faces[lowFace]) {
      cx += mesh.vertices[w][0] / 3;
      cy += mesh.vertices[w][1] / 3;
    }
    const auto& P = mesh.vertices[p];
    const auto& Q = mesh.vertices[q];
    for (auto& t : piece) {
      const auto &a = mesh.vertices[t[0]], &b = mesh.vertices[t[1]], &c = mesh.vertices[t[2]];
      const double ux = b[0] - a[0], uy = b[1] - a[1], uz = b[2] - a[2];
      const double vx = c[0] - a[0], vy = c[1] - a[1], vz = c[2] - a[2];
      const double nx = uy * vz - uz * vy, ny = uz * vx - ux * vz;
      const double mx = (P[0] + Q[0]) / 2, my = (P[1] + Q[1]) / 2;
      if (nx * (cx - mx) + ny * (cy - my) < 0) std::swap(t[1], t[2]);
      walls.push_back(t);
    }
  }
  for (std::size_t f = 0; f < faceCount; ++f)
    if (steep[f]) {
      const auto F = mesh.faces[f];
      for (int k = 0; k < 3; ++k) mesh.faces[f][k] = version(f, F[k]);
    }
  // Deterministic order (the edge map's iteration order is not).
  std::sort(walls.begin(), walls.end());
  mesh.faces.insert(mesh.faces.end(), walls.begin(), walls.end());
  auto extend = [&](auto& attribute) {
    if (!attribute.empty()) attribute.resize(mesh.faces.size(), attribute.front());
  };
  extend(mesh.material);
  extend(mesh.roughness);
  extend(mesh.dominant);
  return walls.size();
}

}  // namespace lisar
