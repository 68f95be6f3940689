// `lisar run` on the synthetic city: the mesh carries the DTM under every vertex (ground_z), so
// the renderer mirrors each building in its own ground and the double-bounce layer holds the
// dihedral lines at the wall feet (with one plane at the lowest vertex it was empty: no ground
// face of the sloping terrain lies there).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>

#include "lisar/core/json_options.hpp"
#include "lisar/core/progress.hpp"
#include "lisar/core/raster.hpp"
#include "lisar/mesh/ply_io.hpp"
#include "lisar/pipeline/pipeline.hpp"
#include "lisar/simulate/renderer.hpp"
#include "lisar/simulate/sensor.hpp"
#include "test_support.hpp"

namespace lisar::pipeline {
namespace {

using nlohmann::json;

TEST(DoubleBounce, TheCitysDihedralsLieAtTheWallFeet) {
  Progress::setQuiet(true);
  test::TempDir dir;
  const json scene = {{"input", "synthetic"},
                      {"output", "db"},
                      {"synthetic", {{"extent", 120.0}, {"density", 6.0}}},
                      {"sensor",
                       {{"azimuth_spacing_m", 1.0},
                        {"range_spacing_m", 1.0},
                        {"speckle", false},
                        {"double_bounce", true}}}};
  runScene(scene, dir.path());
  const auto out = dir.path() / "db";
  const TriangleMesh mesh = readPly(out / "mesh" / "city.ply");
  ASSERT_EQ(mesh.groundZ.size(), mesh.vertices.size());
  const json meta = readJsonFile((out / "sar" / "metadata.json").string());
  const json& grid = meta.at("grid");
  const int rows = grid.at("rows"), cols = grid.at("cols");
  const double a0 = grid.at("azimuth0_m"), r0 = grid.at("range0_m");
  const double da = grid.at("azimuth_spacing_m"), dr = grid.at("range_spacing_m");
  SensorConfig sensor;
  sensor.incidenceDeg = meta.at("sensor").at("incidence_deg");
  sensor.headingDeg = meta.at("sensor").at("heading_deg");
  const SarGeometry g(sensor);
  const std::vector<float> doubles = readExr(out / "sar" / "image.exr").channel("double");
  ASSERT_EQ(doubles.size(), std::size_t(rows) * cols);

  // Wall feet from the mesh: the bottom edge of every steep face (|n_z| < 0.5) whose two lower
  // vertices lie within 1 m of their ground (walls standing on the terrain, not on a lower
  // roof; the DSM's foot cell mixes wall and ground), taken at the ground (x, y, ground_z),
  // sampled every 0.1 m; each marks its pixel and the range neighbours within 1 px.
  std::vector<std::uint8_t> foot(doubles.size(), 0);
  std::size_t walls = 0;
  for (const auto& f : mesh.faces) {
    const Vec3 &a = mesh.vertices[f[0]], &b = mesh.vertices[f[1]], &c = mesh.vertices[f[2]];
    const Vec3 ab{b[0] - a[0], b[1] - a[1], b[2] - a[2]}, ac{c[0] - a[0], c[1] - a[1], c[2] - a[2]};
    const double nx = ab[1] * ac[2] - ab[2] * ac[1], ny = ab[2] * ac[0] - ab[0] * ac[2],
                 nz = ab[0] * ac[1] - ab[1] * ac[0];
    const double len = std::sqrt(nx * nx + ny * ny + nz * nz);
    if (!(len > 0) || std::abs(nz) > 0.5 * len) continue;
    std::vector<std::uint32_t> low;
    for (std::uint32_t v : f)
      if (std::abs(mesh.vertices[v][2] - mesh.groundZ[v]) < 1.0) low.push_back(v);
    if (low.size() < 2) continue;
    ++walls;
    const Vec3 &p = mesh.vertices[low[0]], &q = mesh.vertices[low[1]];
    const double length = std::hypot(q[0] - p[0], q[1] - p[1]);
    const int steps = std::max(1, int(std::ceil(length / 0.1)));
    for (int s = 0; s <= steps; ++s) {
      const double t = double(s) / steps;
      const Vec3 P{p[0] + t * (q[0] - p[0]), p[1] + t * (q[1] - p[1]),
                   mesh.groundZ[low[0]] + t * (mesh.groundZ[low[1]] - mesh.groundZ[low[0]])};
      const long row = std::lround((g.azimuth(P) - a0) / da);
      const long col = std::lround((g.rangeCoord(P) - r0) / dr);
      if (row < 0 || row >= rows) continue;
      for (long cc = col - 1; cc <= col + 1; ++cc)
        if (cc >= 0 && cc < cols) foot[std::size_t(row) * cols + std::size_t(cc)] = 1;
    }
  }
  ASSERT_GT(walls, 0u);
  double total = 0, atFeet = 0;
  std::size_t lit = 0;
  for (std::size_t i = 0; i < doubles.size(); ++i) {
    total += doubles[i];
    lit += doubles[i] > 0;
    if (foot[i]) atFeet += doubles[i];
  }
  std::printf("double bounce: %zu pixels, energy %.4g, %.2f %% within 1 px of a wall foot\n", lit,
              total, total > 0 ? 100 * atFeet / total : 0.0);
  ASSERT_GT(total, 0);
  EXPECT_GE(atFeet, 0.9 * total);
  EXPECT_GT(meta.at("statistics").at("ground_triangles").get<double>(), 0);
  // The same mesh without ground_z (one plane at the lowest vertex): next to nothing.
  TriangleMesh plain = mesh;
  plain.groundZ.clear();
  SensorConfig full = parseSensor(meta.at("sensor"), "metadata sensor");
  full.rows = rows, full.cols = cols, full.azimuth0M = a0, full.range0M = r0;
  const SarImage single = makeGlSarRenderer()->render(plain, full);
  double plainTotal = 0;
  for (float v : single.doubles) plainTotal += v;
  std::printf("without ground_z: double-bounce energy %.4g\n", plainTotal);
  EXPECT_LT(plainTotal, 0.05 * total);
}

}  // namespace
}  // namespace lisar::pipeline
