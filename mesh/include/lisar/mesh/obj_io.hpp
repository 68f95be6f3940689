#pragma once
// Wavefront OBJ + MTL output that MeshLab and Blender open: `v x y z` (full double precision,
// not shifted: viewers that read float32 lose centimetres at UTM coordinates), faces grouped by
// material id as `usemtl material_<id>`, and OBJ.mtl beside it with one diffuse colour per id.
// Both files are written atomically. The reader takes OBJ city models (triangles or polygons).
#include <filesystem>

#include "lisar/mesh/triangle_mesh.hpp"

namespace lisar {

void writeObj(const std::filesystem::path& path, const TriangleMesh& mesh);

// Reads `v` and `f` lines (v, v/vt, v//vn, v/vt/vn; negative = relative indices; polygons as
// fans); `usemtl NAME` sets the face material: the number in a trailing `_<id>` (as written by
// writeObj), else ids 1, 2, ... in order of first use (0 before any usemtl). A `# crs` comment
// gives the CRS. Errors name the file, the line and the problem.
TriangleMesh readObj(const std::filesystem::path& path);

}  // namespace lisar
