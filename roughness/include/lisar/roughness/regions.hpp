#pragma once
// Regions for roughness estimates: regular grid cells (default), polygons from a vector file
// (GeoJSON, GeoPackage, Shapefile... through GDAL/OGR), or the LAS classes.
#include <array>
#include <filesystem>
#include <string>
#include <vector>

#include "lisar/core/crs.hpp"
#include "lisar/core/raster.hpp"

namespace lisar::roughness {

// Labels: a raster of integer region ids (e.g. a land-use classification, `lisar synth`'s
// truth/regions.tif); cells <= 0 or nodata belong to no region.
enum class RegionKind { Grid, Polygons, Classes, Labels };

// One polygon: rings[0] is the outer ring, the others are holes; rings are not closed (the last
// vertex is not a repeat of the first). Coordinates in the cloud's native CRS units.
struct Polygon {
  std::vector<std::vector<std::array<double, 2>>> rings;
};

struct Region {
  std::string id;    // grid: "<col>_<row>"; polygons: the id attribute or the feature id; classes: the code
  std::string name;  // polygons: the name attribute when there is one; classes: the ASPRS name
  std::vector<Polygon> polygons;  // polygon regions: the (multi)polygon; grid: the cell; classes: none
  int gridCol = -1, gridRow = -1;  // grid regions
  int lasClass = -1;               // class regions
};

// What --regions says: "grid:SIZE" (metres), "classes", a vector file path, or a raster file of
// region ids (a file GDAL opens as a raster: kind Labels).
struct RegionSpec {
  RegionKind kind = RegionKind::Grid;
  double gridSizeM = 10.0;
  std::filesystem::path file;
  std::string idField;  // polygons: attribute to use as id ("" = "id", "fid", "name" or the FID)

  // Throws lisar::Error for "grid:" without a positive finite size or a missing file.
  static RegionSpec parse(const std::string& text);
};

// Reads every polygon feature of the first layer (or the layer named `layer`) of a vector file,
// transformed into targetCrs when the file's CRS differs. Errors (lisar::Error, naming the file
// and the feature): unreadable file, no polygon features, a non-polygon geometry, a file CRS that
// cannot be transformed, a file with a CRS when the cloud has none. A file without a CRS is taken
// to be in the cloud's CRS. Empty geometries are skipped.
std::vector<Region> readPolygonRegions(const std::filesystem::path& file, const Crs& targetCrs,
                                       const std::string& idField = "",
                                       const std::string& layer = "");

// Reads a label raster (band 1) as int32 region ids, -1 for cells <= 0, nodata or non-integer.
// A raster CRS different from targetCrs is an error (the labels are not resampled).
Raster<std::int32_t> readLabelRaster(const std::filesystem::path& file, const Crs& targetCrs);

// Writes polygon regions (fields "id" and "name") as a vector file whose driver follows the
// extension: .geojson/.json GeoJSON, .gpkg GeoPackage, .shp ESRI Shapefile; crsWkt may be "".
void writePolygonFile(const std::filesystem::path& file, const std::vector<Region>& regions,
                      const std::string& crsWkt);

// Even-odd point-in-polygon over all rings (holes excluded); points on an edge may fall either way.
bool polygonContains(const Polygon& polygon, double x, double y);

// ASPRS LAS class names (codes 0-18), "class <n>" beyond.
std::string lasClassName(int code);

}  // namespace lisar::roughness
