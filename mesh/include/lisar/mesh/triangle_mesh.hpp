#pragma once
// The triangle mesh every stage exchanges: vertices in the scene's metric CRS coordinates
// (double, not shifted), faces as vertex indices, optional per-face attributes.
#include <array>
#include <cstdint>
#include <string>
#include <vector>

namespace lisar {

struct TriangleMesh {
  std::vector<std::array<double, 3>> vertices;
  std::vector<std::array<std::uint32_t, 3>> faces;
  // Per-face attributes: empty, or one value per face.
  std::vector<std::int32_t> material;  // index into the sensor's / roughness stage's materials
  std::vector<float> roughness;        // RMS height (m)
  std::vector<float> dominant;         // speckle dominant-scatterer fraction in [0, 1]
  // Per-vertex attribute: empty, or one value per vertex. The height of the local ground under
  // each vertex (same frame and units as z; NaN where unknown). The renderer's double bounce
  // mirrors each vertex in its own ground height when present (PLY vertex property `ground_z`).
  std::vector<double> groundZ;
  std::string crsWkt;                  // "" when unknown

  std::size_t vertexCount() const { return vertices.size(); }
  std::size_t faceCount() const { return faces.size(); }
  // Appends another mesh (indices shifted; attributes filled with defaults where one side lacks them).
  void append(const TriangleMesh& other);
};

}  // namespace lisar
