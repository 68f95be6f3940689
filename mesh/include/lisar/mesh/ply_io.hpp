#pragma once
// PLY meshes that MeshLab and CloudCompare open: binary little-endian by default, vertex x y z
// as double, face `vertex_indices` (uchar count, int indices) plus optional int `material`,
// float `roughness`, float `dominant`; the CRS WKT in a `comment crs ...` header line.
// The reader takes ASCII and binary (both endians), float or double vertices, any list types,
// and triangulates polygons as fans. Errors name the file and the element index.
#include <filesystem>

#include "lisar/mesh/triangle_mesh.hpp"

namespace lisar {

enum class PlyEncoding { Binary, Ascii };

TriangleMesh readPly(const std::filesystem::path& path);
void writePly(const std::filesystem::path& path, const TriangleMesh& mesh,
              PlyEncoding encoding = PlyEncoding::Binary);  // atomic

}  // namespace lisar
