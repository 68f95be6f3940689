#pragma once
// Height above ground: z - DTM(x, y) for every point, in METRES (native z difference times
// Crs::verticalToMetre(); the DTM must carry the cloud's native z units, as `lisar dtm` writes).
// DTM(x, y) is bilinear between cell centres (core sampleBilinear); where one of the four cells
// is nodata but the point's own cell has a value, that cell's value is used (the DTM's own value
// there, not an extrapolation). Points outside the DTM or over nodata get no value: the
// HeightAboveGround dimension holds its noData (-9999) and the count is reported.
#include <cstddef>
#include <optional>

#include "lisar/core/raster.hpp"
#include "lisar/lidar/io.hpp"
#include "lisar/lidar/point_cloud.hpp"

namespace lisar {

constexpr double kHeightAboveGroundNodata = -9999.0;

struct NormalizeOptions {
  // Also replace z by the height above ground (in native z units, so the file stays coherent).
  // LAS has no nodata for z, so points without a ground height are then REMOVED (and counted).
  bool replaceZ = false;
  // Threads over point blocks (0: all cores); the result does not depend on it.
  int threads = 0;
};

struct NormalizeResult {
  std::size_t points = 0;
  std::size_t withoutGround = 0;  // outside the DTM or over nodata
  std::size_t removed = 0;        // only with replaceZ
};

// Adds (or overwrites) the float32 extra dimension "HeightAboveGround" (metres, noData -9999).
NormalizeResult normalizeHeights(PointCloud& cloud, const RasterF& dtm,
                                 const NormalizeOptions& options = {});

// Streaming: reads the LAS file `in` in chunks of `chunkPoints`, normalizes each and appends
// it to the LAS 1.4 file `out` (scale and offset of the input, so coordinates are kept
// exactly). Memory: the DTM and about two chunks, whatever the file's size. The points, their
// order and HeightAboveGround are the same as normalizeHeights on the whole cloud.
NormalizeResult normalizeLasFile(const std::filesystem::path& in, const RasterF& dtm,
                                 const std::filesystem::path& out,
                                 const NormalizeOptions& options = {},
                                 const ReadOptions& read = {},
                                 std::size_t chunkPoints = std::size_t(1) << 20);

// Writer options that keep a LAS file's scale and offset (positive scales only; else the
// defaults), so a file rewritten chunk by chunk keeps every coordinate exactly.
LasWriteOptions sameQuantisation(const LasHeaderInfo& header);

// The DTM height at (x, y) per the rule above; nullopt where there is none.
std::optional<double> groundHeightAt(const RasterF& dtm, double x, double y);

}  // namespace lisar
