#pragma once
// Writes a roughness result: rasters (GeoTIFF with the cloud's CRS, EXR on request), the region
// table (regions.csv, regions.geojson) and the materials file the mesh and simulate stages read.
//
// Files in DIR: sigma_h.tif, sigma_h_robust.tif, multi_return_share.tif, first_last_mean.tif,
// first_last_max.tif, canopy_height.tif (float32, NaN = no estimate), point_count.tif (int32),
// class_<band>.tif (uint8: 1 smooth, 2 intermediate, 3 rough, 4 below noise floor, 0 nodata),
// material_<band>.tif (uint8 material id, 255 nodata), regions.csv, regions.geojson,
// materials.json, summary.json, and roughness.exr with --exr.
#include <filesystem>
#include <string>
#include <vector>

#include "lisar/roughness/bands.hpp"
#include "lisar/roughness/estimate.hpp"

namespace lisar::roughness {

struct OutputOptions {
  std::vector<Band> bands = standardBands();
  double incidenceDeg = 35.0;  // scene incidence for the band criteria
  double noiseFloorM = 0.05;   // sigma_h at or below: "below noise floor"
  bool exr = false;            // also roughness.exr (float32 layers)
  std::vector<Material> materials = roughnessMaterials();  // written to materials.json
};

// Class of a region at a band, with the noise-floor test: None when not estimated,
// BelowNoiseFloor when sigma_h <= noiseFloorM, else the class of sigma_h.
SurfaceClass regionClass(const RegionStats& stats, const BandThresholds& thresholds,
                         double noiseFloorM);

// Semicolon-separated flags of a region: no_points, insufficient_points, below_noise_floor,
// mixed_surfaces (more than a quarter of the surface points clipped as outliers: sigma_h is that
// of the main surface only; --clip 0 for the whole mixture), pulses_unavailable,
// first_last_unavailable ("" when none).
std::string regionFlags(const RegionStats& stats, const RoughnessResult& result,
                        double noiseFloorM);

// Writes everything into dir (created when missing); each file is written atomically. Returns the
// paths written.
std::vector<std::filesystem::path> writeRoughnessOutputs(const RoughnessResult& result,
                                                         const EstimateOptions& estimate,
                                                         const OutputOptions& options,
                                                         const std::filesystem::path& dir);

}  // namespace lisar::roughness
