#pragma once
// Wavefront OBJ + MTL output that MeshLab and Blender open: `v x y z` (full double precision,
// not shifted: viewers that read float32 lose centimetres at UTM coordinates), faces grouped by
// material id as `usemtl material_<id>`, and OBJ.mtl beside it with one diffuse colour per id.
// Both files are written atomically.
#include <filesystem>

#include "lisar/mesh/triangle_mesh.hpp"

namespace lisar {

void writeObj(const std::filesystem::path& path, const TriangleMesh& mesh);

}  // namespace lisar
