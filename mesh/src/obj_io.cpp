#include "lisar/mesh/obj_io.hpp"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <map>
#include <sstream>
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

TriangleMesh readObj(const std::filesystem::path& path) {
  std::ifstream in(path);
  if (!in) throw Error(concat(path.string(), ": cannot open"));
  TriangleMesh mesh;
  std::map<std::string, std::int32_t> materialIds;
  std::int32_t material = 0, nextId = 1;
  bool anyMaterial = false;
  std::string line;
  std::size_t lineNo = 0;
  std::vector<std::uint32_t> polygon;
  while (std::getline(in, line)) {
    ++lineNo;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    std::istringstream s(line);
    std::string key;
    if (!(s >> key)) continue;
    auto fail = [&](const std::string& what) -> void {
      throw Error(concat(path.string(), ": line ", lineNo, ": ", what));
    };
    if (key == "v") {
      double x, y, z;
      if (!(s >> x >> y >> z)) fail("a vertex needs three numbers");
      mesh.vertices.push_back({x, y, z});
    } else if (key == "f") {
      polygon.clear();
      std::string ref;
      while (s >> ref) {
        long long index = 0;
        std::size_t used = 0;
        try {
          index = std::stoll(ref, &used);
        } catch (...) {
          fail("bad face vertex '" + ref + "'");
        }
        if (used < ref.size() && ref[used] != '/') fail("bad face vertex '" + ref + "'");
        const long long n = static_cast<long long>(mesh.vertices.size());
        const long long resolved = index < 0 ? n + index : index - 1;
        if (index == 0 || resolved < 0 || resolved >= n)
          fail(concat("face vertex ", index, " out of range (", n, " vertices so far)"));
        polygon.push_back(static_cast<std::uint32_t>(resolved));
      }
      if (polygon.size() < 3) fail("a face needs at least three vertices");
      for (std::size_t k = 1; k + 1 < polygon.size(); ++k) {
        mesh.faces.push_back({polygon[0], polygon[k], polygon[k + 1]});
        mesh.material.push_back(material);
      }
    } else if (key == "usemtl") {
      std::string name;
      s >> name;
      anyMaterial = true;
      const auto underscore = name.rfind('_');
      bool numeric = underscore != std::string::npos && underscore + 1 < name.size();
      for (std::size_t k = underscore + 1; numeric && k < name.size(); ++k)
        numeric = std::isdigit(static_cast<unsigned char>(name[k])) ||
                  (k == underscore + 1 && name[k] == '-' && k + 1 < name.size());
      if (numeric) {
        material = std::int32_t(std::stol(name.substr(underscore + 1)));
      } else {
        auto [it, inserted] = materialIds.try_emplace(name, nextId);
        if (inserted) ++nextId;
        material = it->second;
      }
    } else if (key == "#") {
      std::string word;
      if (s >> word && word == "crs") {
        std::string rest;
        std::getline(s, rest);
        mesh.crsWkt = rest.empty() ? rest : rest.substr(rest.find_first_not_of(' '));
      }
    }
  }
  if (!anyMaterial) mesh.material.clear();
  return mesh;
}

}  // namespace lisar
