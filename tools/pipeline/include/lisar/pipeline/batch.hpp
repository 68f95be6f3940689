#pragma once
// `lisar batch SCENE.json TILES... -o DIR`: a city of LiDAR tiles through `lisar run`, unattended.
//
// Plan (DIR/batch.json, written once): every tile's extent, point count and height range; the
// buffer, in the tiles' units, wide enough for ground filtering (ground.smrf.max_window, the
// largest building's half width) and for the SAR products: h_max·cot θ towards the sensor
// (layover) and h_max·tan θ away from it (shadow), with h_max = the largest per-tile spread of z
// (99.9th minus 1st percentile). Each tile's core is its extent snapped to a lattice (a power
// of ten at most a fifth of the smallest tile side, at least the DTM cell), so adjacent cores
// meet exactly when the tiles were cut on round coordinates.
//
// Per tile (DIR/tiles/<name>/): input.las = the tile's and its neighbours' points inside the core
// grown by the buffer; run/ = runScene on it; core/ = dtm, dsm, sigma_h and geocoded cropped to
// the core; log.txt; DONE (JSON, written last, atomically: a tile with DONE is skipped on rerun,
// a tile killed half-way is redone).
//
// Mosaic (DIR/mosaic/): per product a GDAL VRT over the cores and a merged GeoTIFF.
//
// Slurm: DIR/slurm/array.sh (one array task per tile, each `lisar batch --tile-index I -o DIR`)
// and DIR/slurm/mosaic.sh (`lisar batch --mosaic-only -o DIR`, afterok on the array).
#include <cstdint>
#include <filesystem>
#include <functional>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "lisar/core/raster.hpp"

namespace lisar::pipeline {

struct Extent {
  double minX = 0, minY = 0, maxX = 0, maxY = 0;
  Extent grown(double d) const { return {minX - d, minY - d, maxX + d, maxY + d}; }
  bool intersects(const Extent& o) const {
    return minX <= o.maxX && o.minX <= maxX && minY <= o.maxY && o.minY <= maxY;
  }
  bool contains(double x, double y) const {
    return x >= minX && x <= maxX && y >= minY && y <= maxY;
  }
};

struct BatchTile {
  std::string name;  // unique, from the file name
  std::filesystem::path input;
  Extent bounds;  // of the points (tile units)
  Extent core;    // bounds snapped to the core lattice (tile units)
  // Cut from a larger file (`--tile-size`): the core is this lattice cell of the file, and the
  // tile's points are read from the file by bounding box (a COPC file decodes only the octree
  // nodes that meet it).
  bool cut = false;
  std::uint64_t points = 0;
  double zLow = 0, zHigh = 0;  // 1st and 99.9th percentile of z (metres)
  // This tile's h_max: the largest height spread (zHigh - zLow) of the tiles whose tallest
  // object can reach its core (its own, and each neighbour's whose extent lies within that
  // neighbour's reach, batchBufferM of its spread); and the buffer it gives (metres).
  double hMaxM = 0, bufferM = 0;
  std::string error;  // non-empty: the tile could not be read when planning
};

struct BatchPlan {
  nlohmann::json scene;           // the user's scene (input and output are set per tile)
  std::filesystem::path baseDir;  // relative scene paths resolve here
  std::filesystem::path outDir;
  double unitToMetre = 1;  // horizontal unit of the tiles
  double incidenceDeg = 35;
  double groundWindowM = 30;  // ground.smrf.max_window (SmrfOptions' default)
  double hMaxM = 0;           // from the data: the largest tile h_max
  double bufferM = 0;         // the largest tile buffer, metres
  double gridM = 1;           // DTM cell
  double coreGrid = 1;        // lattice the cores are snapped to (tile units)
  double tileSizeM = 0;       // > 0: each input file cut into square tiles of this side
  std::vector<BatchTile> tiles;

  // Tile i's buffer in tile units.
  double buffer(std::size_t i) const { return tiles.at(i).bufferM / unitToMetre; }
  std::filesystem::path tileDir(std::size_t i) const { return outDir / "tiles" / tiles.at(i).name; }
};

// The buffer (metres) for a ground window, a height range and an incidence angle: the largest of
// the window, h·cot θ (layover reach) and h·tan θ (shadow reach), plus two DTM cells of margin.
double batchBufferM(double groundWindowM, double hMaxM, double incidenceDeg, double gridM);

// Per-tile h_max and buffer (BatchTile::hMaxM, bufferM) from the tiles' bounds, cores and z
// spreads: a tile's tall object matters to another tile when the Chebyshev distance from its
// extent to that tile's core is below its reach. Also sets the plan's maxima.
void assignTileBuffers(BatchPlan& plan);

// Reads every tile once (header, z percentiles) and builds the plan. Unreadable tiles are kept
// with their error (reported as failed when run; their neighbours go on without them). With
// tileSizeM > 0 every input is cut into the cells of a square lattice of that side (metres,
// anchored at multiples of it) that hold points, without writing the cut tiles: each is read
// from its file by bounding box when it runs (COPC: only the nodes that meet the box).
BatchPlan planBatch(const nlohmann::json& scene, const std::filesystem::path& baseDir,
                    const std::vector<std::filesystem::path>& tiles,
                    const std::filesystem::path& outDir, double tileSizeM = 0);
void writePlan(const BatchPlan& plan);  // DIR/batch.json, atomically
BatchPlan readPlan(const std::filesystem::path& outDir);

struct TileResult {
  std::string name;
  std::string status;  // "done", "skipped" (DONE found), "failed"
  double seconds = 0;
  std::uint64_t points = 0;  // points in the buffered input
  long peakRssKb = 0;        // worker's peak memory (subprocess runs only)
  std::string error;
};

bool tileDone(const BatchPlan& plan, std::size_t index);

// One tile in this process: buffered input, runScene, crops, DONE. Throws lisar::Error naming
// the tile on failure. Returns "skipped" when DONE exists.
TileResult processTile(const BatchPlan& plan, std::size_t index);

// How a worker runs one tile (in-process by default; the CLI runs `lisar batch --tile-index`).
using TileRunner = std::function<TileResult(const BatchPlan&, std::size_t)>;

// Runs `executable batch --tile-index I -o DIR` with stdout and stderr into the tile's log.txt;
// the error is the log's last "lisar:" line.
TileResult runTileSubprocess(const BatchPlan& plan, std::size_t index,
                             const std::filesystem::path& executable);

struct BatchRunOptions {
  int jobs = 1;
  TileRunner runner;  // empty: processTile
};

// All tiles on `jobs` worker threads with a progress bar; failures are collected, never thrown.
std::vector<TileResult> runTiles(const BatchPlan& plan, const BatchRunOptions& options);

// VRT + merged GeoTIFF per product over the cores of the finished tiles, then the radar-geometry
// mosaic (mosaicRadar). Returns the files.
std::vector<std::filesystem::path> mosaicTiles(const BatchPlan& plan);

// Radar-geometry mosaic for a plane-wave sensor whose tiles share the radar lattice:
// DIR/mosaic/sar/{image.exr, quicklook.png, metadata.json}, the conventions of a single run's
// sar/ (float32 layers, dB quicklook, grid in metadata). Each tile's run/sar/image.exr is placed
// at its row/col offset on the lattice ((azimuth0 - A0)/da, (range0 - R0)/dr); a mosaic pixel
// belongs to the tile whose core holds its ground point (the pixel's iso-range-azimuth line
// intersected with the mosaic DTM, the same for every tile), so each tile is cropped to its
// core's radar footprint and footprints neither overlap nor leave gaps. Pixels of no finished
// core are NaN in every layer. Needs DIR/mosaic/dtm.tif. Returns the files written; none (and
// *note says why) when no finished tile has a radar image or the grids are not on one lattice.
std::vector<std::filesystem::path> mosaicRadar(const BatchPlan& plan, std::string* note = nullptr);

// Summary table (one line per tile, totals); also written to DIR/summary.json by the CLI.
std::string formatSummary(const std::vector<TileResult>& results, double seconds);
nlohmann::json summaryJson(const std::vector<TileResult>& results, double seconds);

// Splits a LAS file into n×n tiles of equal extent by x/y (tests, benchmarks):
// dir/<stem>_<i>_<j>.las (i column, j row); cells are aligned to multiples of `align` (tile units)
// when align > 0.
std::vector<std::filesystem::path> splitLasIntoTiles(const std::filesystem::path& las, int n,
                                                     const std::filesystem::path& dir,
                                                     double align = 0);

// The cells of r whose centres lie in e (min inclusive, max exclusive), on r's own grid; cells of
// e outside r are nodata (NaN unless r has a nodata value).
RasterF cropToExtent(const RasterF& r, const Extent& e);

// ---- Slurm ----
struct SlurmOptions {
  std::filesystem::path executable;  // the lisar binary the tasks run
  std::string partition;             // empty: the cluster's default
  std::string timeLimit = "02:00:00";
  int cpusPerTask = 1;
  std::string memory;  // e.g. "4G"; empty: the default
};
struct SlurmScripts {
  std::filesystem::path array, mosaic;
};
SlurmScripts writeSlurmScripts(const BatchPlan& plan, const SlurmOptions& options);
// The job id from `sbatch --parsable` output ("123" or "123;cluster"); nullopt when none.
std::optional<std::string> parseSbatchJobId(const std::string& output);
struct SlurmSubmission {
  std::string arrayJob, mosaicJob;
};
// Submits array.sh, then mosaic.sh with --dependency=afterok:<array>. Throws lisar::Error with
// sbatch's message when a submission fails.
SlurmSubmission submitSlurm(const SlurmScripts& scripts);

}  // namespace lisar::pipeline
