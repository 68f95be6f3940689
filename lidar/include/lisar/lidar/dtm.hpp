#pragma once
// Digital terrain model rasters from ground points.
//
// Grid: north-up, cell size `resolution` metres (converted to the cloud's horizontal units with
// Crs::horizontalToMetre(); autzen's feet give a 3.2808-foot cell for 1 m), aligned to multiples
// of the cell size, covering the bounding box of ALL points (so every point can be normalized).
// Cell value: the MEAN z of the ground points in the cell (default; averages the LiDAR noise) or
// the LOWEST. Empty cells inside the convex hull of the cells with ground are filled by linear
// interpolation in a CGAL Delaunay triangulation (TIN) of the cell centres that border the holes
// (lidar/src/ground/tin_fill.cpp); cells outside the hull stay nodata (-9999 in GeoTIFF, NaN
// in EXR). Elevations stay in the cloud's NATIVE vertical units (as PDAL's writers.gdal does):
// feet for autzen; the GeoTIFF band description says the unit ("elevation (foot)").
#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "lisar/core/raster.hpp"
#include "lisar/lidar/io.hpp"
#include "lisar/lidar/point_cloud.hpp"

namespace lisar {

constexpr float kDtmNodata = -9999.0f;

enum class DtmCellValue { Mean, Lowest };

struct DtmOptions {
  double resolution = 1.0;  // cell size, metres
  DtmCellValue cellValue = DtmCellValue::Mean;
  bool fillHoles = true;    // TIN interpolation of empty cells inside the hull
};

struct DtmStats {
  std::size_t groundPoints = 0;
  std::size_t cellsWithGround = 0;
  std::size_t cellsFilled = 0;  // by the TIN
  std::size_t cellsNodata = 0;
  std::string verticalUnits;  // the cloud's z unit ("metre", "foot", ...)
};

// Ground = `isGround` when given (one per point), else classification == 2. Throws
// lisar::Error ("dtm: ...") when there is no ground point or the raster would be too large.
RasterF buildDtm(const PointCloud& cloud, const DtmOptions& options,
                 const std::vector<std::uint8_t>* isGround = nullptr, DtmStats* stats = nullptr);

// Streaming: the same raster as buildDtm(readPointCloud(path), options) with ground = class 2,
// from a LAS file read in chunks of `chunkPoints` (memory: the raster and one chunk). One pass
// when the header's bounds give the grid of the points' true bounds (lisar's files always),
// a second pass otherwise.
RasterF buildDtmFromLas(const std::filesystem::path& path, const DtmOptions& options,
                        const ReadOptions& read = {}, DtmStats* stats = nullptr,
                        std::size_t chunkPoints = std::size_t(1) << 20);

// Fills nodata cells inside the convex hull of the data cells by linear interpolation in the
// Delaunay triangulation of the data cells that border nodata cells (or the raster edge);
// returns the number of cells filled. Collinear data (fewer than 3 non-collinear cells) fills
// nothing.
std::size_t fillHolesTin(RasterF& raster);

// Writes a DTM: GeoTIFF (float32, CRS, nodata -9999) or, for a ".exr" path, one float32 channel
// "Z" with NaN as nodata (EXR carries no georeference). `verticalUnits` goes into the band name.
void writeDtm(const std::filesystem::path& path, const RasterF& dtm,
              const std::string& verticalUnits);

}  // namespace lisar
