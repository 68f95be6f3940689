#pragma once
// Building blocks of the self-contained report pages: escaping, the page frame (inline CSS, no
// scripts, no fonts, no network), inline-SVG legends with real text, the radar figure with its
// axes, the roughness class table and the list of files. Every page is well-formed XML (void
// elements closed, attributes quoted) so a plain XML parser can check it.
#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "lisar/report/colour.hpp"
#include "lisar/report/quicklook.hpp"

namespace lisar::report {

// &, <, >, " and ' as entities.
std::string escapeHtml(const std::string& text);
// A relative href: each path segment percent-encoded where it is not [A-Za-z0-9._~-].
std::string hrefFor(const std::string& relativePath);

// The whole page: <!DOCTYPE html>, inline style sheet, the title as <h1>.
std::string htmlPage(const std::string& title, const std::string& body);

// Legend of a scale with the limits used: a colour bar with tick labels (continuous), one swatch
// per category (categorical); the backscatter scale adds the layover and shadow swatches.
std::string legendSvg(const ColourScale& scale, double lo, double hi);

// Figures of the quicklooks: the image (hrefs relative to the page: prefix + entry.png), its
// legend, the scale's note and a link to the raster.
std::string quicklookGallery(const std::vector<QuicklookEntry>& entries, const std::string& prefix);

// The radar image (rows azimuth, columns range) with its axes in metres from metadata.json (the
// grid and the quicklook stretch), drawn at its metric aspect ratio. Empty when no metadata.
std::string radarFigure(const std::string& pngHref, const nlohmann::json& metadata);

// Per band of materials.json: its thresholds and the share of the raster's cells in each class
// of class_<band>.tif (no estimate included, so a row sums to 100 %). Empty without the files.
std::string classShareTable(const std::filesystem::path& roughnessDir);

// Every file under dir (recursively, hidden folders skipped) as a link relative to the page's
// folder, with its size.
std::string fileTable(const std::filesystem::path& dir, const std::filesystem::path& pageDir);

// Shares of each class value (0..4) of a class raster's cells, summing to 1.
std::vector<double> classShares(const std::filesystem::path& classRaster);

}  // namespace lisar::report
