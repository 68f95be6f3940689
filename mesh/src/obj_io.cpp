#include "lisar/mesh/obj_io.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>
#include <string>
#include <vector>

#include "lisar/core/atomic_file.hpp"
#include "lisar/core/error.hpp"

namespace lisar {

void writeObj(const std::filesystem::path& path, const TriangleMesh& mesh) {
  if (!mesh.material.empty() && mesh.material.size() != mesh.faces.size())
    throw Error(concat(path.string(), ": material has ", mesh.material.size(), " values for ",
                       mesh.faces.size(), " faces"));
  for (std::size_t f = 0; f < mesh.faces.size(); ++f)
    for (const auto v : mesh.faces[f])
      if (v >= mesh.vertices.size())
        throw Error(concat(path.string(), ": face ", f, " refers to vertex ", v, " of ",
                           mesh.vertices.size()));
  std::filesystem::path mtlPath = path;
  mtlPath.replace_extension(".mtl");
  // Faces by material, in a stable order.
  std::map<std::int32_t, std::vector<std::size_t>> byMaterial;
  for (std::size_t f = 0; f < mesh.faces.size(); ++f)
    byMaterial[mesh.material.empty() ? 0 : mesh.material[f]].push_back(f);

  std::string obj;
  obj.reserve(mesh.vertices.size() * 48 + mesh.faces.size() * 32);
  obj += "# written by lisar\n";
  if (!mesh.crsWkt.empty()) {
    std::string wkt = mesh.crsWkt;
    std::replace(wkt.begin(), wkt.end(), '\n', ' ');
    obj += "# crs " + wkt + "\n";
  }
  obj += "mtllib " + mtlPath.filename().string() + "\n";
  char line[128];
  for (const auto& v : mesh.vertices) {
    std::snprintf(line, sizeof line, "v %.17g %.17g %.17g\n", v[0], v[1], v[2]);
    obj += line;
  }
  std::string mtl = "# written by lisar\n";
  for (const auto& [id, faces] : byMaterial) {
    obj += "usemtl material_" + std::to_string(id) + "\n";
    for (const auto f : faces) {
      const auto& t = mesh.faces[f];
      std::snprintf(line, sizeof line, "f %u %u %u\n", t[0] + 1, t[1] + 1, t[2] + 1);
      obj += line;
    }
    // A distinct, reproducible colour per id (golden-ratio hue steps).
    const double hue = std::fmod(0.618033988749895 * double(id < 0 ? -id : id), 1.0);
    const double r = 0.5 + 0.4 * std::cos(6.283185307179586 * hue);
    const double g = 0.5 + 0.4 * std::cos(6.283185307179586 * (hue - 1.0 / 3));
    const double b = 0.5 + 0.4 * std::cos(6.283185307179586 * (hue - 2.0 / 3));
    std::snprintf(line, sizeof line, "newmtl material_%d\nKd %.4f %.4f %.4f\nKa 0 0 0\nd 1\n\n", id,
                  r, g, b);
    mtl += line;
  }
  writeFileAtomic(mtlPath, mtl);
  writeFileAtomic(path, obj);
}

}  // namespace lisar
