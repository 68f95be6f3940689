#include "lisar/mesh/cityjson.hpp"

#include <CGAL/Constrained_Delaunay_triangulation_2.h>
#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/Triangulation_face_base_with_info_2.h>
#include <CGAL/Triangulation_vertex_base_with_info_2.h>

#include <cctype>
#include <cmath>
#include <fstream>
#include <limits>
#include <nlohmann/json.hpp>
#include <optional>

#include "lisar/core/crs.hpp"
#include "lisar/core/error.hpp"

namespace lisar {
namespace {

using json = nlohmann::json;
using Kernel = CGAL::Exact_predicates_inexact_constructions_kernel;
struct FaceInfo {
  int nesting = -1;  // 0 outside, odd inside the polygon (even: in a hole)
};
using Vb = CGAL::Triangulation_vertex_base_with_info_2<std::uint32_t, Kernel>;
using Fb0 = CGAL::Constrained_triangulation_face_base_2<Kernel>;
using Fb = CGAL::Triangulation_face_base_with_info_2<FaceInfo, Kernel, Fb0>;
using Tds = CGAL::Triangulation_data_structure_2<Vb, Fb>;
using Cdt = CGAL::Constrained_Delaunay_triangulation_2<Kernel, Tds, CGAL::Exact_predicates_tag>;

class Reader {
 public:
  Reader(std::filesystem::path path, TriangleMesh& mesh, CityJsonReport& report)
      : path_(std::move(path)), mesh_(mesh), report_(report) {}

  [[noreturn]] void fail(const std::string& what) const {
    throw Error(concat(path_.string(), ": ",
                       object_.empty() ? "" : "CityObject '" + object_ + "': ", what));
  }

  void setObject(const std::string& id) { object_ = id; }

  std::uint32_t vertexIndex(const json& v) const {
    if (!v.is_number_integer()) fail(concat("vertex index ", v.dump(), " is not an integer"));
    const auto i = v.get<std::int64_t>();
    if (i < 0 || std::uint64_t(i) >= vertexCount_)
      fail(concat("vertex index ", i, " out of range (", vertexCount_, " vertices)"));
    return std::uint32_t(i);
  }

  // One polygon: rings[0] outer, the rest holes; vertex indices into the file's vertices.
  void addPolygon(const json& rings, std::int32_t material) {
    if (!rings.is_array() || rings.empty()) fail("a surface is not an array of rings");
    ++report_.polygons;
    std::vector<std::vector<std::uint32_t>> loops;
    for (const json& ring : rings) {
      if (!ring.is_array()) fail("a ring is not an array of vertex indices");
      std::vector<std::uint32_t> loop;
      for (const json& v : ring) loop.push_back(vertexIndex(v));
      loops.push_back(std::move(loop));
    }
    // Newell normal of the outer ring picks the projection plane.
    const auto& outer = loops[0];
    double nx = 0, ny = 0, nz = 0;
    for (std::size_t i = 0; i < outer.size(); ++i) {
      const auto& p = mesh_.vertices[outer[i]];
      const auto& q = mesh_.vertices[outer[(i + 1) % outer.size()]];
      nx += (p[1] - q[1]) * (p[2] + q[2]);
      ny += (p[2] - q[2]) * (p[0] + q[0]);
      nz += (p[0] - q[0]) * (p[1] + q[1]);
    }
    const double len = std::sqrt(nx * nx + ny * ny + nz * nz);
    if (outer.size() < 3 || !(len > 1e-12)) {
      ++report_.degeneratePolygons;
      return;
    }
    // Project onto the plane dropping the dominant axis, keeping orientation positive.
    const int drop = std::fabs(nx) >= std::fabs(ny) && std::fabs(nx) >= std::fabs(nz)
                         ? 0
                         : (std::fabs(ny) >= std::fabs(nz) ? 1 : 2);
    const double sign = (drop == 0 ? nx : drop == 1 ? ny : nz) > 0 ? 1.0 : -1.0;
    auto project = [&](std::uint32_t v) {
      const auto& p = mesh_.vertices[v];
      // Axes (u, w) so that (u, w, dropped) is right-handed.
      const int u = (drop + 1) % 3, w = (drop + 2) % 3;
      return Kernel::Point_2(p[u], sign * p[w]);
    };
    Cdt cdt;
    for (const auto& loop : loops) {
      if (loop.size() < 2) continue;
      std::vector<Cdt::Vertex_handle> handles;
      for (const auto v : loop) {
        const auto h = cdt.insert(project(v));
        h->info() = v;
        handles.push_back(h);
      }
      for (std::size_t i = 0; i < handles.size(); ++i) {
        const auto a = handles[i], b = handles[(i + 1) % handles.size()];
        if (a != b) cdt.insert_constraint(a, b);
      }
    }
    markDomains(cdt);
    std::size_t added = 0;
    for (auto f = cdt.finite_faces_begin(); f != cdt.finite_faces_end(); ++f) {
      if (f->info().nesting % 2 != 1) continue;
      const std::uint32_t a = f->vertex(0)->info(), b = f->vertex(1)->info(),
                          c = f->vertex(2)->info();
      if (a == b || b == c || a == c) continue;
      // CDT faces are counter-clockwise in the projection = the polygon's orientation.
      mesh_.faces.push_back({a, b, c});
      mesh_.material.push_back(material);
      ++added;
    }
    if (added == 0) ++report_.degeneratePolygons;
  }

  // Nesting levels from the infinite face inward, crossing constraints (CGAL's polygon example).
  static void markDomains(Cdt& cdt) {
    for (auto f = cdt.all_faces_begin(); f != cdt.all_faces_end(); ++f) f->info().nesting = -1;
    std::vector<Cdt::Face_handle> border{cdt.infinite_face()};
    int level = 0;
    while (!border.empty()) {
      std::vector<Cdt::Face_handle> next;
      for (const auto start : border) {
        if (start->info().nesting != -1) continue;
        std::vector<Cdt::Face_handle> stack{start};
        start->info().nesting = level;
        while (!stack.empty()) {
          const auto f = stack.back();
          stack.pop_back();
          for (int i = 0; i < 3; ++i) {
            const auto n = f->neighbor(i);
            if (n->info().nesting != -1) continue;
            if (cdt.is_constrained({f, i})) {
              next.push_back(n);
            } else {
              n->info().nesting = level;
              stack.push_back(n);
            }
          }
        }
      }
      border = std::move(next);
      ++level;
    }
  }

  std::int32_t materialOf(const json* semantics, const json* value) const {
    if (!semantics || !value || value->is_null()) return kCityUnknown;
    if (!value->is_number_integer()) fail("a semantics value is not an integer");
    const auto i = value->get<std::int64_t>();
    const json& surfaces = (*semantics)["surfaces"];
    if (!surfaces.is_array() || i < 0 || std::size_t(i) >= surfaces.size())
      fail(concat("semantics value ", i, " out of range (", surfaces.size(), " surfaces)"));
    const json& s = surfaces[std::size_t(i)];
    const std::string type =
        s.contains("type") && s["type"].is_string() ? s["type"].get<std::string>() : "";
    if (type == "RoofSurface") return kCityRoof;
    if (type == "WallSurface") return kCityWall;
    if (type == "GroundSurface") return kCityGround;
    return kCityOther;
  }

  static const json* child(const json* values, std::size_t i) {
    if (!values || !values->is_array() || i >= values->size()) return nullptr;
    return &(*values)[i];
  }

  // surfaces: array of polygons; values: parallel semantics values (or null).
  void addSurfaces(const json& surfaces, const json* semantics, const json* values) {
    if (!surfaces.is_array()) fail("geometry boundaries are not an array of surfaces");
    for (std::size_t i = 0; i < surfaces.size(); ++i)
      addPolygon(surfaces[i], materialOf(semantics, child(values, i)));
  }

  void addGeometry(const json& g) {
    const std::string type = g.value("type", "");
    if (!g.contains("boundaries")) fail("geometry without boundaries");
    const json& b = g["boundaries"];
    const json* semantics = g.contains("semantics") ? &g["semantics"] : nullptr;
    const json* values =
        semantics && semantics->contains("values") ? &(*semantics)["values"] : nullptr;
    if (type == "MultiSurface" || type == "CompositeSurface") {
      addSurfaces(b, semantics, values);
    } else if (type == "Solid") {
      if (!b.is_array()) fail("Solid boundaries are not an array of shells");
      for (std::size_t s = 0; s < b.size(); ++s) addSurfaces(b[s], semantics, child(values, s));
    } else if (type == "MultiSolid" || type == "CompositeSolid") {
      if (!b.is_array()) fail(type + " boundaries are not an array of solids");
      for (std::size_t k = 0; k < b.size(); ++k) {
        if (!b[k].is_array()) fail(type + " solid is not an array of shells");
        for (std::size_t s = 0; s < b[k].size(); ++s)
          addSurfaces(b[k][s], semantics, child(child(values, k), s));
      }
    } else {
      fail("unsupported geometry type '" + type + "'");
    }
  }

  std::size_t vertexCount_ = 0;

 private:
  std::filesystem::path path_;
  TriangleMesh& mesh_;
  CityJsonReport& report_;
  std::string object_;
};

double lodValue(const json& g) {
  if (!g.contains("lod")) return -1;
  const json& l = g["lod"];
  if (l.is_number()) return l.get<double>();
  if (l.is_string()) {
    try {
      return std::stod(l.get<std::string>());
    } catch (...) {
      return -1;
    }
  }
  return -1;
}

std::string lodString(const json& g) {
  if (!g.contains("lod")) return "";
  const json& l = g["lod"];
  if (l.is_string()) return l.get<std::string>();
  if (l.is_number_integer()) return std::to_string(l.get<int>());
  if (l.is_number()) {
    std::string s = std::to_string(l.get<double>());
    while (!s.empty() && s.back() == '0') s.pop_back();
    if (!s.empty() && s.back() == '.') s.pop_back();
    return s;
  }
  return "";
}

std::string crsFromReference(const std::string& ref) {
  // "urn:ogc:def:crs:EPSG::7415", "https://www.opengis.net/def/crs/EPSG/0/7415", "EPSG:7415".
  const auto pos = ref.find("EPSG");
  if (pos == std::string::npos) return ref;
  std::size_t end = ref.size();
  std::size_t start = end;
  while (start > pos && std::isdigit(static_cast<unsigned char>(ref[start - 1]))) --start;
  if (start == end) return ref;
  return "EPSG:" + ref.substr(start, end - start);
}

}  // namespace

TriangleMesh readCityJson(const std::filesystem::path& path, const CityJsonOptions& options,
                          CityJsonReport* reportOut) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw Error(concat(path.string(), ": cannot open"));
  json doc;
  try {
    doc = json::parse(in);
  } catch (const json::exception& e) {
    throw Error(concat(path.string(), ": not valid JSON (", e.what(), ")"));
  }
  if (!doc.is_object() || doc.value("type", "") != "CityJSON")
    throw Error(concat(path.string(), ": not a CityJSON file (\"type\" is not \"CityJSON\")"));
  CityJsonReport report;
  report.version = doc.contains("version") && doc["version"].is_string()
                       ? doc["version"].get<std::string>()
                       : "";
  if (report.version.rfind("1.", 0) != 0 && report.version.rfind("2.", 0) != 0)
    throw Error(concat(path.string(), ": unsupported CityJSON version '", report.version,
                       "' (1.0 to 2.0 are read)"));
  if (!doc.contains("vertices") || !doc["vertices"].is_array())
    throw Error(concat(path.string(), ": no \"vertices\" array"));
  if (!doc.contains("CityObjects") || !doc["CityObjects"].is_object())
    throw Error(concat(path.string(), ": no \"CityObjects\" object"));

  std::array<double, 3> scale{1, 1, 1}, translate{0, 0, 0};
  if (doc.contains("transform")) {
    const json& t = doc["transform"];
    try {
      for (int k = 0; k < 3; ++k) {
        scale[k] = t.at("scale").at(k).get<double>();
        translate[k] = t.at("translate").at(k).get<double>();
      }
    } catch (const json::exception&) {
      throw Error(concat(path.string(), ": \"transform\" needs scale and translate of 3 numbers"));
    }
  }
  TriangleMesh mesh;
  const json& vertices = doc["vertices"];
  mesh.vertices.reserve(vertices.size());
  for (std::size_t i = 0; i < vertices.size(); ++i) {
    const json& v = vertices[i];
    if (!v.is_array() || v.size() != 3 || !v[0].is_number() || !v[1].is_number() ||
        !v[2].is_number())
      throw Error(concat(path.string(), ": vertex ", i, " is not 3 numbers"));
    mesh.vertices.push_back({v[0].get<double>() * scale[0] + translate[0],
                             v[1].get<double>() * scale[1] + translate[1],
                             v[2].get<double>() * scale[2] + translate[2]});
  }
  if (doc.contains("metadata") && doc["metadata"].contains("referenceSystem") &&
      doc["metadata"]["referenceSystem"].is_string()) {
    const std::string crs = crsFromReference(doc["metadata"]["referenceSystem"].get<std::string>());
    try {
      mesh.crsWkt = Crs::fromUserString(crs).wkt();
    } catch (const Error& e) {
      throw Error(concat(path.string(), ": metadata.referenceSystem: ", e.what()));
    }
  }

  Reader reader(path, mesh, report);
  reader.vertexCount_ = vertices.size();
  for (const auto& [id, object] : doc["CityObjects"].items()) {
    reader.setObject(id);
    if (!object.is_object()) reader.fail("not a JSON object");
    if (!object.contains("geometry") || !object["geometry"].is_array() ||
        object["geometry"].empty()) {
      ++report.skippedObjects;
      continue;
    }
    const json& geometries = object["geometry"];
    std::vector<const json*> chosen;
    if (options.lod.empty()) {
      double best = -2;
      for (const json& g : geometries)
        if (g.value("type", "") != "GeometryInstance") best = std::max(best, lodValue(g));
      for (const json& g : geometries)
        if (g.value("type", "") != "GeometryInstance" && lodValue(g) == best) chosen.push_back(&g);
    } else {
      for (const json& g : geometries)
        if (lodString(g) == options.lod) chosen.push_back(&g);
    }
    if (chosen.empty()) {
      ++report.skippedObjects;
      continue;
    }
    ++report.objects;
    for (const json* g : chosen) reader.addGeometry(*g);
  }
  // Keep only the vertices the chosen geometries use (other LoDs share the vertex list).
  std::vector<std::uint32_t> remap(mesh.vertices.size(), std::numeric_limits<std::uint32_t>::max());
  std::vector<std::array<double, 3>> used;
  for (auto& f : mesh.faces)
    for (auto& v : f) {
      if (remap[v] == std::numeric_limits<std::uint32_t>::max()) {
        remap[v] = std::uint32_t(used.size());
        used.push_back(mesh.vertices[v]);
      }
      v = remap[v];
    }
  mesh.vertices = std::move(used);
  if (reportOut) *reportOut = report;
  return mesh;
}

}  // namespace lisar
