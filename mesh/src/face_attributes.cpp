#include "lisar/mesh/face_attributes.hpp"

#include <cmath>
#include <limits>

namespace lisar {

namespace {
// Value of the cell under (x, y), or nullopt for nodata / outside.
std::optional<float> cellValue(const RasterF& r, double x, double y) {
  const int col = int(std::floor(r.transform.colOf(x)));
  const int row = int(std::floor(r.transform.rowOf(y)));
  if (!r.inside(col, row)) return std::nullopt;
  const float v = r.at(col, row);
  if (r.isNodata(v) || !std::isfinite(v)) return std::nullopt;
  return v;
}
}  // namespace

void assignFaceAttributes(TriangleMesh& mesh, const FaceAttributeSources& s) {
  const std::size_t n = mesh.faces.size();
  mesh.material.assign(n, s.fallbackMaterial);
  if (s.roughness) mesh.roughness.assign(n, std::numeric_limits<float>::quiet_NaN());
  for (std::size_t f = 0; f < n; ++f) {
    const auto& t = mesh.faces[f];
    const auto& a = mesh.vertices[t[0]];
    const auto& b = mesh.vertices[t[1]];
    const auto& c = mesh.vertices[t[2]];
    const double x = (a[0] + b[0] + c[0]) / 3.0, y = (a[1] + b[1] + c[1]) / 3.0;
    if (s.material)
      if (const auto v = cellValue(*s.material, x, y)) mesh.material[f] = std::int32_t(std::lround(*v));
    if (s.roughness)
      if (const auto v = cellValue(*s.roughness, x, y)) mesh.roughness[f] = *v;
  }
  if (!s.dominantByMaterial.empty()) {
    mesh.dominant.assign(n, 0.0f);
    for (std::size_t f = 0; f < n; ++f) {
      const std::int32_t m = mesh.material[f];
      if (m >= 0 && std::size_t(m) < s.dominantByMaterial.size())
        mesh.dominant[f] = float(s.dominantByMaterial[m]);
    }
  }
}

}  // namespace lisar
