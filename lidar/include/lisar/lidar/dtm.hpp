#pragma once
// Digital terrain model rasters from ground points.
//
// Grid: north-up, cell size `resolution` metres (converted to the cloud's horizontal units with
// Crs::horizontalToMetre(); autzen's feet give a 3.2808-foot cell for 1 m), aligned to multiples
// of the cell size, covering the robust extent of the points (lisar/lidar/extent.hpp: noise
// classes 7 and 18 and far outliers do not stretch it; every other point can be normalized).
// Cell value: ADAPTIVE (default, below), the MEAN z of the ground points in the cell (averages
// the LiDAR noise) or the LOWEST.
//
// Adaptive: a cell takes the least-squares PLANE of the ground points of its (2 smoothRadius +
// 1)^2 neighbourhood at its centre (the MEAN with smoothRadius 0) where they scatter like a
// ground surface, and the LOWEST where they scatter like a vegetation cover (the standard lower
// envelope for vegetated cells). A cover, over the (2 roughRadius + 1)^2 cells around the cell:
// the residual RMS of the ground points about their least-squares plane (so slopes and terrain
// curvature at the neighbourhood's scale do not count) exceeds `roughCover` metres (converted
// with Crs::verticalToMetre()), or more than `coverShare` of the last/only returns (cells with
// ground only; noise, water and road classes not counted) are not ground. 0.30 m: a ground
// surface (asphalt, soil, lawn, forest floor) has at most ~0.3 m RMS roughness at 1-5 m scales,
// while a crop or meadow accepted by the filter (SMRF's elevation threshold grows with the
// window, so a wide raised field passes as terrain) scatters more, or the filter rejects much of
// it; the mean of a cover sits inside it and half its points fall below the DTM, the lowest
// return is the best estimate of the ground under it. Fewer than kDtmRoughMinPoints points in
// the neighbourhood: the cell's mean. Measured in docs/notes/issue-4.md (bench_ground).
// Empty cells inside the convex hull of the cells with ground are filled by linear
// interpolation in a CGAL Delaunay triangulation (TIN) of the cell centres that border the holes
// (lidar/src/ground/tin_fill.cpp), then lowered to their lowest last/only return of another
// class where that lies below (clampFilled: the ground cannot be above a return); cells outside
// the hull stay nodata (-9999 in GeoTIFF, NaN in EXR). Elevations stay in the cloud's NATIVE
// vertical units (as PDAL's writers.gdal does): feet for autzen; the GeoTIFF band description
// says the unit ("elevation (foot)").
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

enum class DtmCellValue { Mean, Lowest, Adaptive };

// Neighbourhoods with fewer ground points than this keep the mean (no stable spread).
constexpr std::size_t kDtmRoughMinPoints = 8;

struct DtmOptions {
  double resolution = 1.0;  // cell size, metres
  DtmCellValue cellValue = DtmCellValue::Adaptive;
  double roughCover = 0.30;  // adaptive: residual RMS (metres) above which a cell is a cover
  // 0.35 and 9 x 9 cells (session 3, measured on seven synthetic cities: 300 m seeds 1-6 and the
  // 953 m city, with the 3 x 3 plane below): 0.30 with 5 x 5 took rough lawns (SMRF rejects
  // their upper tail) for a cover on the default 300 m city (open RMSE 0.19 m); the wider window
  // averages the share.
  double coverShare = 0.35;  // adaptive: share of last/only returns not ground: a cover
  int roughRadius = 4;       // adaptive: neighbourhood of (2r + 1)^2 cells (9 x 9 m at 1 m)
  // adaptive: a cell that is no cover takes the least-squares plane of the ground points over
  // its (2 s + 1)^2 neighbourhood at its centre (0 = the cell's mean): the terrain without the
  // micro-relief a 1 m mean follows (a lawn's 0.1-0.3 m roughness is what `lisar roughness`
  // measures on top of the DTM); slopes are kept exactly.
  int smoothRadius = 1;
  bool fillHoles = true;     // TIN interpolation of empty cells inside the hull
  bool clampFilled = true;   // a filled cell is at most its lowest last/only non-ground return
  int threads = 0;           // adaptive neighbourhood sums (0 = all cores; same result for any)
  // Classes that are ground when no mask is given: ground 2 and the bare-earth surfaces that
  // have their own ASPRS class, water 9 and road surface 11 (as lidR's rasterize_terrain takes
  // 2 and 9; PDAL takes 2 only: {2}).
  std::vector<int> groundClasses = {2, 9, 11};
};

struct DtmStats {
  std::size_t groundPoints = 0;
  std::size_t cellsWithGround = 0;
  std::size_t cellsFilled = 0;  // by the TIN
  std::size_t cellsNodata = 0;
  std::size_t cellsLowest = 0;  // adaptive: cells that took the lowest point (rough cover)
  std::size_t cellsClamped = 0;  // filled cells lowered to a return (clampFilled)
  std::size_t outliers = 0;      // far points left out of the grid (robust extent, extent.hpp)
  std::size_t noisePoints = 0;  // noise points (classes 7, 18), which never stretch the grid
  std::string verticalUnits;  // the cloud's z unit ("metre", "foot", ...)
};

// Ground = `isGround` when given (one per point), else a class in options.groundClasses. Throws
// lisar::Error ("dtm: ...") when there is no ground point or the raster would be too large.
RasterF buildDtm(const PointCloud& cloud, const DtmOptions& options,
                 const std::vector<std::uint8_t>* isGround = nullptr, DtmStats* stats = nullptr);

// Streaming: the same raster as buildDtm(readPointCloud(path), options) (ground by class),
// from a LAS file read in chunks of `chunkPoints` (memory: the raster and one chunk). One pass
// when the header's bounds give the grid of the points' robust extent and are no larger than the
// points justify (lisar's files always); more passes otherwise: a header never sizes a grid.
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
