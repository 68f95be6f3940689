#include "lisar/mesh/triangle_mesh.hpp"

#include <limits>

namespace lisar {

void TriangleMesh::append(const TriangleMesh& other) {
  const auto base = static_cast<std::uint32_t>(vertices.size());
  if (!groundZ.empty() || !other.groundZ.empty()) {  // per vertex; unknown (NaN) where lacking
    const double unknown = std::numeric_limits<double>::quiet_NaN();
    groundZ.resize(vertices.size(), unknown);
    if (other.groundZ.empty())
      groundZ.resize(vertices.size() + other.vertices.size(), unknown);
    else
      groundZ.insert(groundZ.end(), other.groundZ.begin(), other.groundZ.end());
  }
  const std::size_t oldFaces = faces.size();
  vertices.insert(vertices.end(), other.vertices.begin(), other.vertices.end());
  for (const auto& f : other.faces) faces.push_back({f[0] + base, f[1] + base, f[2] + base});
  auto merge = [&](auto& mine, const auto& theirs, auto fill) {
    if (mine.empty() && theirs.empty()) return;
    mine.resize(oldFaces, fill);
    if (theirs.empty())
      mine.resize(faces.size(), fill);
    else
      mine.insert(mine.end(), theirs.begin(), theirs.end());
  };
  merge(material, other.material, std::int32_t{0});
  merge(roughness, other.roughness, 0.0f);
  merge(dominant, other.dominant, 0.0f);
  if (crsWkt.empty()) crsWkt = other.crsWkt;
}

}  // namespace lisar
