#pragma once
// Scenes and helpers shared by the renderer's test files (meshes built in memory).
#include <cmath>
#include <memory>

#include "lisar/simulate/renderer.hpp"

namespace lisar {

inline constexpr double kDeg = M_PI / 180.0;

inline SarRenderer& renderer() {
  static std::unique_ptr<SarRenderer> instance = makeGlSarRenderer();
  return *instance;
}

// An axis-aligned rectangle [x0, x1] x [y0, y1] at height z, normal up, as two triangles.
inline void addRectangle(TriangleMesh& mesh, double x0, double y0, double x1, double y1, double z,
                         int material = 0) {
  const auto base = static_cast<std::uint32_t>(mesh.vertices.size());
  mesh.vertices.insert(mesh.vertices.end(), {{x0, y0, z}, {x1, y0, z}, {x1, y1, z}, {x0, y1, z}});
  mesh.faces.push_back({base, base + 1, base + 2});
  mesh.faces.push_back({base, base + 2, base + 3});
  mesh.material.push_back(material);
  mesh.material.push_back(material);
}

// A quad from four corners (counter-clockwise seen from the side its normal points to).
inline void addQuad(TriangleMesh& mesh, const Vec3& a, const Vec3& b, const Vec3& c, const Vec3& d,
                    int material) {
  const auto base = static_cast<std::uint32_t>(mesh.vertices.size());
  mesh.vertices.insert(mesh.vertices.end(), {a, b, c, d});
  mesh.faces.push_back({base, base + 1, base + 2});
  mesh.faces.push_back({base, base + 2, base + 3});
  mesh.material.push_back(material);
  mesh.material.push_back(material);
}

// A closed box (4 walls + roof, outward normals) on [x0, x1] x [y0, y1], height h, on z = 0.
inline void addBox(TriangleMesh& mesh, double x0, double y0, double x1, double y1, double h,
                   int material) {
  addQuad(mesh, {x0, y0, 0}, {x0, y0, h}, {x0, y1, h}, {x0, y1, 0}, material);  // west (-x)
  addQuad(mesh, {x1, y0, 0}, {x1, y1, 0}, {x1, y1, h}, {x1, y0, h}, material);  // east (+x)
  addQuad(mesh, {x0, y0, 0}, {x1, y0, 0}, {x1, y0, h}, {x0, y0, h}, material);  // south (-y)
  addQuad(mesh, {x0, y1, 0}, {x0, y1, h}, {x1, y1, h}, {x1, y1, 0}, material);  // north (+y)
  addQuad(mesh, {x0, y0, h}, {x1, y0, h}, {x1, y1, h}, {x0, y1, h}, material);  // roof
}

inline SensorConfig quietSensor(double incidence, double spacing = 1.0) {
  SensorConfig s;
  s.incidenceDeg = incidence;
  s.azimuthSpacingM = s.rangeSpacingM = spacing;
  s.speckle = false;
  s.doubleBounce = false;
  s.materials = {SarMaterial{0.2, 0.0, 0.0, 1.0, 0.0}};  // sigma0 = 0.2 at every angle
  return s;
}

inline double energy(const SarImage& image, const std::vector<float>& layer) {
  double sum = 0;
  for (float v : layer) sum += v;
  return sum * image.grid.azimuthSpacingM * image.grid.rangeSpacingM;
}

}  // namespace lisar
