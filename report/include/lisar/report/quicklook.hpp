#pragma once
// PNG quicklooks of the map rasters: NAME.png beside NAME.tif, north up, nodata transparent,
// coloured by the scales of colour.hpp. Which scale and style a raster gets is decided by its file
// name (recipeFor), so the run folder, a tile's folder and the batch mosaic share one catalogue.
#include <cstdint>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "lisar/core/raster.hpp"
#include "lisar/report/colour.hpp"

namespace lisar::report {

struct RgbaImage {
  int width = 0, height = 0;
  std::vector<std::uint8_t> rgba;  // row-major, 4 bytes a pixel, row 0 at the top (north)
};

// 8-bit RGBA PNG, written atomically.
void writeRgbaPng(const std::filesystem::path& path, const RgbaImage& image);

enum class QuicklookStyle {
  TintedHillshade,  // DTM, DSM: hillshade times the height colour
  Scalar,           // a continuous scale
  Categorical,      // class and material ids
  Backscatter,      // band 1 dB on the grey scale, bands 2 and 3 layover and shadow overlays
};

struct QuicklookRecipe {
  QuicklookStyle style = QuicklookStyle::Scalar;
  std::string scale;  // colour scale id
  std::string title;  // what the map shows
  int rank = 100;     // place in the report: terrain, backscatter, roughness, the rest
};
// The catalogue: dtm/dsm, sigma_h(_robust), multi_return_share, first_last_*, canopy_height,
// point_count, class_<band>, material_<band>, geocoded; any other raster is "stretched".
QuicklookRecipe recipeFor(const std::filesystem::path& raster);

// Hillshade of a height raster at each cell, n . sun for the sun at 315 deg azimuth and 45 deg
// elevation, from central differences (one-sided at edges and next to nodata); NaN at nodata.
// Cell sizes from the geotransform, heights and cells in the same unit.
std::vector<float> hillshade(const RasterF& heights);

// The 1st and 99th percentile of the valid values (lo == hi for a constant raster).
std::pair<double, double> percentileLimits(const std::vector<float>& values, const RasterF& like);

// Renders bands (band 1 first; Backscatter needs 3) into an image, north up. lo/hi: the limits
// used on return (the scale's fixed limits, or those taken from the data).
RgbaImage renderQuicklook(const std::vector<RasterF>& bands, const QuicklookRecipe& recipe,
                          double* lo = nullptr, double* hi = nullptr);

struct QuicklookEntry {
  std::string raster, png;  // relative to the folder of quicklooks.json
  std::string title, scale;
  double lo = 0, hi = 0;  // limits used
  int cols = 0, rows = 0;
  nlohmann::json toJson() const;
  static QuicklookEntry fromJson(const nlohmann::json& j);
};

// The GeoTIFFs under dir (recursively, skipping hidden folders), sorted.
std::vector<std::filesystem::path> mapRasters(const std::filesystem::path& dir);
// The PNG path of a raster: NAME.png beside NAME.tif.
std::filesystem::path quicklookPath(const std::filesystem::path& raster);
// Writes raster's quicklook; paths in the entry relative to root.
QuicklookEntry writeQuicklook(const std::filesystem::path& raster,
                              const std::filesystem::path& root);
// The quicklook of every map raster under dir and their index, dir/quicklooks.json. Returns
// the entries in the report's order: recipe rank, maps deeper than one subfolder last.
std::vector<QuicklookEntry> writeQuicklooks(const std::filesystem::path& dir);
std::vector<QuicklookEntry> readQuicklookIndex(const std::filesystem::path& dir);

}  // namespace lisar::report
