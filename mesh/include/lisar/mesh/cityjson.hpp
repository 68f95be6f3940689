#pragma once
// Stage "mesh.cityjson": CityJSON 1.0-2.0 city models to a TriangleMesh. Reads MultiSurface,
// CompositeSurface, Solid, MultiSolid and CompositeSolid geometries (LoD1 and LoD2), applies
// the `transform` block (vertex = integer * scale + translate), takes the CRS from
// metadata.referenceSystem (an EPSG URN/URL; WKT through PROJ), and triangulates every
// (planar, possibly holed) polygon with a constrained Delaunay triangulation in its plane.
// Semantic surfaces become the face material (see the ids below).
// Errors name the file, the CityObject and the problem (a vertex index out of range...).
#include <cstdint>
#include <filesystem>
#include <string>

#include "lisar/mesh/triangle_mesh.hpp"

namespace lisar {

// Face material ids from CityJSON semantics.
enum CityMaterial : std::int32_t {
  kCityUnknown = 0,  // no semantics on the surface
  kCityRoof = 1,     // RoofSurface
  kCityWall = 2,     // WallSurface
  kCityGround = 3,   // GroundSurface
  kCityOther = 4,    // any other semantic type (ClosureSurface, OuterFloor, Window...)
};

struct CityJsonOptions {
  // "" (default): per CityObject, the geometries of its highest LoD; else only geometries whose
  // lod equals this string ("1.2", "2"...), objects without it are skipped.
  std::string lod;
};

struct CityJsonReport {
  std::string version;
  std::size_t objects = 0;         // CityObjects with geometry used
  std::size_t skippedObjects = 0;  // without a usable geometry (or without the chosen LoD)
  std::size_t polygons = 0;
  std::size_t degeneratePolygons = 0;  // zero-area polygons left out
};

TriangleMesh readCityJson(const std::filesystem::path& path, const CityJsonOptions& options = {},
                          CityJsonReport* report = nullptr);

}  // namespace lisar
