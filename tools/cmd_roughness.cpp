// lisar roughness IN --dtm dtm.tif [--regions grid:SIZE | FILE | classes] -o DIR: per-region
// roughness, first/last-pulse statistics, band classes and materials (see roughness/outputs.hpp).
#include <cstdio>
#include <memory>

#include "command_registry.hpp"
#include "lisar/core/error.hpp"
#include "lisar/lidar/io.hpp"
#include "lisar/roughness/estimate.hpp"
#include "lisar/roughness/outputs.hpp"

namespace {

namespace rough = lisar::roughness;

struct Opts {
  std::string in, dtm, out, crs, regions = "grid:10", bands = "X,C,S,L,P", surface = "first";
  std::string idField, layer, materials;
  rough::EstimateOptions estimate;
  rough::OutputOptions output;
};

lisar::tools::Action setup(CLI::App& sub) {
  auto o = std::make_shared<Opts>();
  sub.add_option("input", o->in, "Point cloud (LAS, PCD, PLY)")->required();
  sub.add_option("--dtm", o->dtm,
                 "DTM raster in the cloud's CRS and z units (lisar dtm); optional when the cloud "
                 "has HeightAboveGround (lisar normalize)");
  sub.add_option("-o,--output", o->out, "Output directory")->required();
  sub.add_option("--regions", o->regions,
                 "grid:SIZE (metres), classes (LAS classes), a polygon file (GeoJSON, GPKG, "
                 "Shapefile), or a raster of region ids (GeoTIFF)")
      ->capture_default_str();
  sub.add_option("--bands", o->bands, "Radar bands (X 3.1 cm, C 5.6, S 9.4, L 23.5, P 69)")
      ->capture_default_str();
  sub.add_option("--incidence", o->output.incidenceDeg, "Incidence angle in degrees (0 < i < 90)")
      ->capture_default_str();
  sub.add_option("--noise-floor", o->output.noiseFloorM,
                 "LiDAR vertical noise floor (m): sigma_h at or below is flagged")
      ->capture_default_str();
  sub.add_option("--range-noise", o->estimate.rangeNoiseM,
                 "Known LiDAR noise (m) removed from sigma_h in quadrature (0: none)")
      ->capture_default_str();
  sub.add_option("--min-points", o->estimate.minPoints,
                 "Regions with fewer surface points are flagged, not estimated (>= 4)")
      ->capture_default_str();
  sub.add_option("--surface", o->surface,
                 "Points for sigma_h: first (the visible surface), last, all")
      ->capture_default_str();
  sub.add_option("--detrend-tile", o->estimate.detrendTileM,
                 "Fit a plane per tile of this size (m) instead of one per region (0: per region)")
      ->capture_default_str();
  sub.add_option("--max-planes", o->estimate.maxPlanes,
                 "Trend per region: a plane, or an envelope of up to this many planes (pitched "
                 "roofs) when it wins by BIC; 1: always one plane")
      ->check(CLI::Range(1, 4))
      ->capture_default_str();
  sub.add_option("--clip", o->estimate.clipSigmas,
                 "Drop plane residuals beyond this many robust sigmas (0: keep all)")
      ->capture_default_str();
  sub.add_option("--canopy-cell", o->estimate.canopyCellM,
                 "Cell (m) of the canopy surface used for sigma_h in vegetated regions (0: about "
                 "5 first returns a cell)")
      ->capture_default_str();
  sub.add_option("--canopy-min-height", o->estimate.canopyMinHeightM,
                 "Canopy cells lower than this (m) beside canopy are left out (pulses through a "
                 "crown's edge); amid low cells they are gaps")
      ->capture_default_str();
  sub.add_option("--canopy-min-gap", o->estimate.canopyMinGapM,
                 "Low patches beside canopy narrower than this (m) are crown edges, not gaps")
      ->capture_default_str();
  sub.add_option("--cell", o->estimate.rasterCellM,
                 "Raster cell (m) for polygon and class regions")
      ->capture_default_str();
  sub.add_option("--max-cells", o->estimate.maxRasterCells, "Largest raster (cells) to allocate")
      ->capture_default_str();
  sub.add_option("--vegetation-share", o->estimate.vegetationShare,
                 "Multi-return share from which a region counts as vegetated")
      ->capture_default_str();
  sub.add_option("--canopy-percentile", o->estimate.canopyPercentile,
                 "Percentile of the canopy-surface cells taken as canopy height")
      ->capture_default_str();
  sub.add_option("--materials", o->materials,
                 "JSON file overriding material parameters, e.g. {\"smooth\": {\"k\": 0.02}}");
  sub.add_option("--id-field", o->idField, "Polygon attribute used as the region id");
  sub.add_option("--layer", o->layer, "Layer of the polygon file (default: the first)");
  sub.add_option("--threads", o->estimate.threads, "Worker threads (0: all cores)")
      ->capture_default_str();
  sub.add_flag("--exr", o->output.exr, "Also write roughness.exr (float32 layers)");
  sub.add_option("--crs", o->crs, "CRS when the file has none (EPSG:n or WKT)");
  return [o] {
    // Options first: a typo must not cost a long read.
    o->output.bands = rough::parseBands(o->bands);
    rough::validateIncidence(o->output.incidenceDeg);
    o->estimate.surface = rough::parseSurfacePoints(o->surface);
    o->estimate.regions = rough::RegionSpec::parse(o->regions);
    if (!o->materials.empty()) o->output.materials = rough::readMaterialOverrides(o->materials);
    lisar::ReadOptions read;
    if (!o->crs.empty()) read.crsOverride = lisar::Crs::fromUserString(o->crs);
    const lisar::PointCloud cloud = lisar::readPointCloud(o->in, read);
    if (o->estimate.regions.kind == rough::RegionKind::Polygons)
      o->estimate.polygons =
          rough::readPolygonRegions(o->estimate.regions.file, cloud.crs, o->idField, o->layer);
    if (o->estimate.regions.kind == rough::RegionKind::Labels)
      o->estimate.labels = rough::readLabelRaster(o->estimate.regions.file, cloud.crs);
    std::unique_ptr<lisar::RasterF> dtm;
    if (!o->dtm.empty()) dtm = std::make_unique<lisar::RasterF>(lisar::readRasterF(o->dtm));
    rough::RoughnessResult result;
    try {
      result = rough::estimateRoughness(cloud, dtm.get(), o->estimate);
    } catch (const lisar::Error& e) {
      throw lisar::Error(lisar::concat(o->in, ": ", e.what()));
    }
    rough::writeRoughnessOutputs(result, o->estimate, o->output, o->out);
    std::size_t estimated = 0;
    for (const auto& s : result.stats) estimated += s.estimated;
    std::printf("roughness: %zu regions (%zu estimated) from %llu points -> %s\n",
                result.regions.size(), estimated, (unsigned long long)result.totalPoints,
                o->out.c_str());
    if (!result.firstLastAvailable)
      std::printf("roughness: first/last-pulse statistics unavailable: %s\n",
                  result.firstLastNote.c_str());
    if (result.noisePoints + result.outlierPoints)
      std::printf("roughness: left out of the regions: %llu noise-class points, %llu far outliers\n",
                  (unsigned long long)result.noisePoints,
                  (unsigned long long)result.outlierPoints);
    if (result.pointsWithoutHeight)
      std::fprintf(stderr, "lisar: warning: %llu points have no height above ground (outside "
                           "the DTM or over its nodata)\n",
                   (unsigned long long)result.pointsWithoutHeight);
    return 0;
  };
}

lisar::tools::Command reg{"roughness",
                          "Per-region roughness, first/last pulse, band classes and materials",
                          setup};

}  // namespace
