#pragma once
// Per-face attributes from rasters on the map: each face takes the value of the cell under its
// centroid (nearest cell, the raster's own geotransform; the mesh and rasters share a CRS).
// Faces over nodata or outside a raster keep a fallback. Used by `lisar mesh --materials DIR`
// and the mesh stage of `lisar run` with the roughness stage's outputs.
#include <vector>

#include "lisar/core/raster.hpp"
#include "lisar/mesh/triangle_mesh.hpp"

namespace lisar {

struct FaceAttributeSources {
  const RasterF* material = nullptr;   // material id per cell (e.g. material_X.tif)
  std::int32_t fallbackMaterial = 0;
  const RasterF* roughness = nullptr;  // RMS height (m) per cell (e.g. sigma_h.tif); NaN: none
  // Speckle dominant-scatterer fraction of each material id (materials.json); a face's
  // `dominant` is that of its material (0 beyond the list).
  std::vector<double> dominantByMaterial;
};

// Fills mesh.material, mesh.roughness (when a roughness raster is given; NaN where none) and
// mesh.dominant (when dominantByMaterial is not empty), one value per face.
void assignFaceAttributes(TriangleMesh& mesh, const FaceAttributeSources& sources);

}  // namespace lisar
