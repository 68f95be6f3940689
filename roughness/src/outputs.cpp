#include "lisar/roughness/outputs.hpp"

#include <gdal_alg.h>
#include <gdal_priv.h>
#include <ogr_spatialref.h>
#include <ogrsf_frmts.h>

#include <array>
#include <cmath>
#include <cstdio>
#include <memory>
#include <mutex>
#include <nlohmann/json.hpp>

#include "lisar/core/atomic_file.hpp"
#include "lisar/core/error.hpp"
#include "lisar/core/gdal_close.hpp"
#include "lisar/core/raster.hpp"

namespace lisar::roughness {

namespace {

void registerGdal() {
  static std::once_flag once;
  std::call_once(once, [] {
    GDALAllRegister();
    CPLSetErrorHandler(CPLQuietErrorHandler);
  });
}

// One value per region, as a column of the table and a raster layer.
struct Column {
  std::string name;
  enum Type { Real, Integer, Text } type;
  std::vector<double> real;
  std::vector<std::int64_t> integer;
  std::vector<std::string> text;
};

std::string csvField(const std::string& s) {
  if (s.find_first_of(",\"\n\r") == std::string::npos) return s;
  std::string out = "\"";
  for (char c : s) out += c == '"' ? std::string("\"\"") : std::string(1, c);
  return out + "\"";
}

// Six significant digits for statistics; coordinates (UTM-size) to the millimetre.
std::string formatReal(double v, bool coordinate) {
  if (!std::isfinite(v)) return "";
  char buffer[48];
  std::snprintf(buffer, sizeof buffer, coordinate ? "%.3f" : "%.6g", v);
  return buffer;
}

// Centre of a region for the table: the grid cell centre or the polygons' bounding-box centre.
std::array<double, 2> regionCentre(const Region& region, const RoughnessResult& result) {
  if (region.gridCol >= 0) {
    const auto& t = result.regionRaster.transform;
    return {t.worldX(region.gridCol + 0.5, region.gridRow + 0.5),
            t.worldY(region.gridCol + 0.5, region.gridRow + 0.5)};
  }
  double minX = INFINITY, minY = INFINITY, maxX = -INFINITY, maxY = -INFINITY;
  for (const auto& p : region.polygons)
    for (const auto& v : p.rings.front()) {
      minX = std::min(minX, v[0]), maxX = std::max(maxX, v[0]);
      minY = std::min(minY, v[1]), maxY = std::max(maxY, v[1]);
    }
  if (!std::isfinite(minX)) return {NAN, NAN};
  return {0.5 * (minX + maxX), 0.5 * (minY + maxY)};
}

std::vector<Polygon> regionGeometry(const Region& region, const RoughnessResult& result) {
  if (region.gridCol < 0) return region.polygons;
  const auto& t = result.regionRaster.transform;
  const double c = region.gridCol, r = region.gridRow;
  Polygon cell;
  cell.rings.push_back({{t.worldX(c, r), t.worldY(c, r)},
                        {t.worldX(c, r + 1), t.worldY(c, r + 1)},
                        {t.worldX(c + 1, r + 1), t.worldY(c + 1, r + 1)},
                        {t.worldX(c + 1, r), t.worldY(c + 1, r)}});
  return {cell};
}

struct DatasetCloser {
  void operator()(GDALDataset* d) const { GDALClose(d); }
};

// Label-raster and class regions: their cells of the region raster, polygonized
// (GDALPolygonize, 4-connected cells), one multipolygon per region (null: no cell).
std::vector<std::unique_ptr<OGRMultiPolygon>> rasterRegionGeometry(const RoughnessResult& result) {
  std::vector<std::unique_ptr<OGRMultiPolygon>> out(result.regions.size());
  const Raster<std::int32_t>& grid = result.regionRaster;
  if (grid.values.empty()) return out;
  GDALDriver* mem = GetGDALDriverManager()->GetDriverByName("MEM");
  GDALDriver* vmem = GetGDALDriverManager()->GetDriverByName("Memory");
  if (!mem || !vmem) throw Error("GDAL has no MEM / Memory driver");
  std::unique_ptr<GDALDataset, DatasetCloser> ds(
      mem->Create("", grid.cols, grid.rows, 1, GDT_Int32, nullptr));
  std::unique_ptr<GDALDataset, DatasetCloser> vds(vmem->Create("", 0, 0, 0, GDT_Unknown, nullptr));
  if (!ds || !vds) throw Error(concat("cannot polygonize the region raster: ", CPLGetLastErrorMsg()));
  std::array<double, 6> gt = grid.transform.t;
  ds->SetGeoTransform(gt.data());
  GDALRasterBand* band = ds->GetRasterBand(1);
  if (band->RasterIO(GF_Write, 0, 0, grid.cols, grid.rows,
                     const_cast<std::int32_t*>(grid.values.data()), grid.cols, grid.rows,
                     GDT_Int32, 0, 0, nullptr) != CE_None)
    throw Error(concat("cannot polygonize the region raster: ", CPLGetLastErrorMsg()));
  band->SetNoDataValue(-1);
  OGRLayer* layer = vds->CreateLayer("cells", nullptr, wkbPolygon, nullptr);
  OGRFieldDefn field("region", OFTInteger);
  if (!layer || layer->CreateField(&field) != OGRERR_NONE ||
      GDALPolygonize(band, band->GetMaskBand(), layer, 0, nullptr, nullptr, nullptr) != CE_None)
    throw Error(concat("cannot polygonize the region raster: ", CPLGetLastErrorMsg()));
  layer->ResetReading();
  for (auto& feature : *layer) {
    const int r = feature->GetFieldAsInteger(0);
    const OGRGeometry* g = feature->GetGeometryRef();
    if (r < 0 || std::size_t(r) >= out.size() || !g) continue;
    if (!out[std::size_t(r)]) out[std::size_t(r)] = std::make_unique<OGRMultiPolygon>();
    out[std::size_t(r)]->addGeometry(g);
  }
  return out;
}

void writeGeoJson(const std::filesystem::path& path, const RoughnessResult& result,
                  const std::vector<Column>& columns) {
  registerGdal();
  GDALDriver* driver = GetGDALDriverManager()->GetDriverByName("GeoJSON");
  if (!driver) throw Error("GDAL has no GeoJSON driver");
  AtomicOutput out(path);
  {
    struct Closer {
      void operator()(GDALDataset* d) const { GDALClose(d); }
    };
    std::unique_ptr<GDALDataset, Closer> ds(
        driver->Create(out.tempPath().c_str(), 0, 0, 0, GDT_Unknown, nullptr));
    if (!ds) throw Error(concat(path.string(), ": cannot create: ", CPLGetLastErrorMsg()));
    OGRSpatialReference srs;
    const bool hasSrs =
        !result.crsWkt.empty() && srs.importFromWkt(result.crsWkt.c_str()) == OGRERR_NONE;
    srs.SetAxisMappingStrategy(OAMS_TRADITIONAL_GIS_ORDER);
    OGRLayer* layer =
        ds->CreateLayer("regions", hasSrs ? &srs : nullptr, wkbMultiPolygon, nullptr);
    if (!layer) throw Error(concat(path.string(), ": cannot create layer"));
    for (const Column& c : columns) {
      OGRFieldDefn defn(c.name.c_str(), c.type == Column::Real      ? OFTReal
                                        : c.type == Column::Integer ? OFTInteger64
                                                                    : OFTString);
      if (layer->CreateField(&defn) != OGRERR_NONE)
        throw Error(concat(path.string(), ": cannot create field ", c.name));
    }
    const auto cellGeometry =
        result.kind == RegionKind::Labels || result.kind == RegionKind::Classes
            ? rasterRegionGeometry(result)
            : std::vector<std::unique_ptr<OGRMultiPolygon>>{};
    for (std::size_t r = 0; r < result.regions.size(); ++r) {
      std::unique_ptr<OGRFeature, void (*)(OGRFeature*)> f(
          OGRFeature::CreateFeature(layer->GetLayerDefn()), OGRFeature::DestroyFeature);
      for (std::size_t k = 0; k < columns.size(); ++k) {
        const Column& c = columns[k];
        const int field = int(k);
        if (c.type == Column::Real) {
          if (std::isfinite(c.real[r]))
            f->SetField(field, c.real[r]);
          else
            f->SetFieldNull(field);
        } else if (c.type == Column::Integer) {
          f->SetField(field, GIntBig(c.integer[r]));
        } else {
          f->SetField(field, c.text[r].c_str());
        }
      }
      const auto polygons = regionGeometry(result.regions[r], result);
      if (!cellGeometry.empty()) {
        if (cellGeometry[r]) f->SetGeometry(cellGeometry[r].get());
      } else if (!polygons.empty()) {
        OGRMultiPolygon multi;
        for (const Polygon& p : polygons) {
          OGRPolygon poly;
          for (const auto& ring : p.rings) {
            OGRLinearRing lr;
            for (const auto& v : ring) lr.addPoint(v[0], v[1]);
            lr.closeRings();
            poly.addRing(&lr);
          }
          multi.addGeometry(&poly);
        }
        f->SetGeometry(&multi);
      }
      if (layer->CreateFeature(f.get()) != OGRERR_NONE)
        throw Error(concat(path.string(), ": cannot write feature ", r, ": ",
                           CPLGetLastErrorMsg()));
    }
    closeGdalDataset(ds.release(), path);  // GeoJSON is written on close: checked
  }
  checkVectorFile(out.tempPath(), path, static_cast<long long>(result.regions.size()));
  out.commit();
}

}  // namespace

SurfaceClass regionClass(const RegionStats& stats, const BandThresholds& thresholds,
                         double noiseFloorM) {
  if (!stats.estimated || !std::isfinite(stats.sigmaH)) return SurfaceClass::None;
  if (stats.sigmaH <= noiseFloorM) return SurfaceClass::BelowNoiseFloor;
  return classifySigma(stats.sigmaH, thresholds);
}

std::string regionFlags(const RegionStats& stats, const RoughnessResult& result,
                        double noiseFloorM) {
  std::string flags;
  auto add = [&](const char* f) { flags += (flags.empty() ? "" : ";") + std::string(f); };
  if (stats.points == 0)
    add("no_points");
  else if (!stats.estimated)
    add("insufficient_points");
  if (stats.estimated && stats.sigmaH <= noiseFloorM) add("below_noise_floor");
  // More than a quarter of the surface dropped as outliers: not a homogeneous region (several
  // surfaces: roofs and trees in one LAS class); sigma_h is that of its main surface only.
  if (stats.estimated && !stats.canopySurface && 4 * stats.clippedPoints > stats.surfacePoints)
    add("mixed_surfaces");
  if (!result.returnsAvailable) add("pulses_unavailable");
  if (!result.firstLastAvailable) add("first_last_unavailable");
  return flags;
}

std::vector<std::filesystem::path> writeRoughnessOutputs(const RoughnessResult& result,
                                                         const EstimateOptions& estimate,
                                                         const OutputOptions& options,
                                                         const std::filesystem::path& dir) {
  validateIncidence(options.incidenceDeg);
  if (!(options.noiseFloorM >= 0 && std::isfinite(options.noiseFloorM)))
    throw Error(concat("--noise-floor ", options.noiseFloorM, " must be >= 0"));
  ensureDirectory(dir);
  std::vector<std::filesystem::path> written;
  const std::size_t regionCount = result.regions.size();
  const auto& stats = result.stats;

  // Per band: thresholds, classes and materials of every region.
  std::vector<BandThresholds> thresholds;
  std::vector<std::vector<SurfaceClass>> classes(options.bands.size());
  std::vector<std::vector<int>> materials(options.bands.size());
  for (std::size_t b = 0; b < options.bands.size(); ++b) {
    thresholds.push_back(bandThresholds(options.bands[b], options.incidenceDeg));
    for (std::size_t r = 0; r < regionCount; ++r) {
      classes[b].push_back(regionClass(stats[r], thresholds[b], options.noiseFloorM));
      materials[b].push_back(materialFor(stats[r].estimated, stats[r].vegetated,
                                         classifySigma(stats[r].sigmaH, thresholds[b])));
    }
  }

  // The region table.
  std::vector<Column> columns;
  auto real = [&](const char* name, auto get) {
    Column c{name, Column::Real, {}, {}, {}};
    for (std::size_t r = 0; r < regionCount; ++r) c.real.push_back(get(r));
    columns.push_back(std::move(c));
  };
  auto integer = [&](const char* name, auto get) {
    Column c{name, Column::Integer, {}, {}, {}};
    for (std::size_t r = 0; r < regionCount; ++r) c.integer.push_back(std::int64_t(get(r)));
    columns.push_back(std::move(c));
  };
  auto text = [&](const std::string& name, auto get) {
    Column c{name, Column::Text, {}, {}, {}};
    for (std::size_t r = 0; r < regionCount; ++r) c.text.push_back(get(r));
    columns.push_back(std::move(c));
  };
  text("id", [&](std::size_t r) { return result.regions[r].id; });
  text("name", [&](std::size_t r) { return result.regions[r].name; });
  real("centre_x", [&](std::size_t r) { return regionCentre(result.regions[r], result)[0]; });
  real("centre_y", [&](std::size_t r) { return regionCentre(result.regions[r], result)[1]; });
  integer("points", [&](std::size_t r) { return stats[r].points; });
  integer("height_points", [&](std::size_t r) { return stats[r].heightPoints; });
  integer("surface_points", [&](std::size_t r) { return stats[r].surfacePoints; });
  integer("estimated", [&](std::size_t r) { return stats[r].estimated ? 1 : 0; });
  real("sigma_h", [&](std::size_t r) { return stats[r].sigmaH; });
  real("sigma_h_raw", [&](std::size_t r) { return stats[r].sigmaHRaw; });
  real("sigma_h_robust", [&](std::size_t r) { return stats[r].sigmaHRobust; });
  real("slope_deg", [&](std::size_t r) { return stats[r].slopeDeg; });
  integer("clipped_points", [&](std::size_t r) { return stats[r].clippedPoints; });
  text("detrend", [&](std::size_t r) {
    const RegionStats& st = stats[r];
    if (!st.estimated) return std::string();
    if (st.canopySurface) return std::string("canopy_mean");
    if (st.envelope != 0)
      return concat(st.envelope > 0 ? "min" : "max", "_of_", st.detrendPlanes, "_planes");
    return std::string(st.detrendPlanes > 1 || estimate.detrendTileM > 0 ? "tiles" : "plane");
  });
  text("sigma_source", [&](std::size_t r) {
    return std::string(!stats[r].estimated      ? ""
                       : stats[r].canopySurface ? "canopy_surface"
                                                : "points");
  });
  real("mean_height", [&](std::size_t r) { return stats[r].meanHeight; });
  integer("pulses", [&](std::size_t r) { return stats[r].pulses; });
  integer("multi_pulses", [&](std::size_t r) { return stats[r].multiPulses; });
  integer("matched_pulses", [&](std::size_t r) { return stats[r].matchedPulses; });
  real("multi_return_share", [&](std::size_t r) { return stats[r].multiReturnShare; });
  real("first_last_mean", [&](std::size_t r) { return stats[r].firstLastMean; });
  real("first_last_max", [&](std::size_t r) { return stats[r].firstLastMax; });
  integer("vegetated", [&](std::size_t r) { return stats[r].vegetated ? 1 : 0; });
  real("canopy_height", [&](std::size_t r) { return stats[r].canopyHeight; });
  for (std::size_t b = 0; b < options.bands.size(); ++b) {
    text("class_" + options.bands[b].name,
         [&](std::size_t r) { return std::string(surfaceClassName(classes[b][r])); });
    Column c{"material_" + options.bands[b].name, Column::Integer, {}, {}, {}};
    for (int m : materials[b]) c.integer.push_back(m);
    columns.push_back(std::move(c));
  }
  text("flags", [&](std::size_t r) { return regionFlags(stats[r], result, options.noiseFloorM); });

  {
    std::string csv;
    for (std::size_t k = 0; k < columns.size(); ++k) csv += (k ? "," : "") + columns[k].name;
    csv += "\n";
    for (std::size_t r = 0; r < regionCount; ++r) {
      for (std::size_t k = 0; k < columns.size(); ++k) {
        const Column& c = columns[k];
        if (k) csv += ",";
        if (c.type == Column::Real)
          csv += formatReal(c.real[r], c.name == "centre_x" || c.name == "centre_y");
        else if (c.type == Column::Integer)
          csv += std::to_string(c.integer[r]);
        else
          csv += csvField(c.text[r]);
      }
      csv += "\n";
    }
    writeFileAtomic(dir / "regions.csv", csv);
    written.push_back(dir / "regions.csv");
  }
  writeGeoJson(dir / "regions.geojson", result, columns);
  written.push_back(dir / "regions.geojson");

  // Rasters: each cell takes its region's value.
  const Raster<std::int32_t>& map = result.regionRaster;
  auto floatRaster = [&](auto get) {
    RasterF raster(map.cols, map.rows, std::numeric_limits<float>::quiet_NaN());
    raster.transform = map.transform;
    raster.crsWkt = result.crsWkt;
    raster.nodata = std::numeric_limits<double>::quiet_NaN();
    for (std::size_t c = 0; c < map.values.size(); ++c)
      if (map.values[c] >= 0) raster.values[c] = float(get(std::size_t(map.values[c])));
    return raster;
  };
  struct Layer {
    std::string name;
    RasterF raster;
  };
  std::vector<Layer> layers;
  layers.push_back({"sigma_h", floatRaster([&](std::size_t r) { return stats[r].sigmaH; })});
  layers.push_back(
      {"sigma_h_robust", floatRaster([&](std::size_t r) { return stats[r].sigmaHRobust; })});
  layers.push_back({"multi_return_share",
                    floatRaster([&](std::size_t r) { return stats[r].multiReturnShare; })});
  layers.push_back(
      {"first_last_mean", floatRaster([&](std::size_t r) { return stats[r].firstLastMean; })});
  layers.push_back(
      {"first_last_max", floatRaster([&](std::size_t r) { return stats[r].firstLastMax; })});
  layers.push_back(
      {"canopy_height", floatRaster([&](std::size_t r) { return stats[r].canopyHeight; })});
  for (const Layer& layer : layers) {
    const auto path = dir / (layer.name + ".tif");
    writeGeoTiff(path, layer.raster);
    written.push_back(path);
  }
  {
    Raster<std::int32_t> count(map.cols, map.rows, 0);
    count.transform = map.transform;
    count.crsWkt = result.crsWkt;
    for (std::size_t c = 0; c < map.values.size(); ++c)
      if (map.values[c] >= 0) count.values[c] = std::int32_t(stats[std::size_t(map.values[c])].points);
    writeGeoTiff(dir / "point_count.tif", count);
    written.push_back(dir / "point_count.tif");
  }
  std::vector<std::vector<float>> exrBandLayers;
  for (std::size_t b = 0; b < options.bands.size(); ++b) {
    Raster<std::uint8_t> cls(map.cols, map.rows, 0), mat(map.cols, map.rows, 255);
    cls.transform = mat.transform = map.transform;
    cls.crsWkt = mat.crsWkt = result.crsWkt;
    cls.nodata = 0;
    mat.nodata = 255;
    for (std::size_t c = 0; c < map.values.size(); ++c) {
      if (map.values[c] < 0) continue;
      const std::size_t r = std::size_t(map.values[c]);
      cls.values[c] = std::uint8_t(classes[b][r]);
      mat.values[c] = std::uint8_t(materials[b][r]);
    }
    const std::string& name = options.bands[b].name;
    writeGeoTiff(dir / ("class_" + name + ".tif"), cls);
    writeGeoTiff(dir / ("material_" + name + ".tif"), mat);
    written.push_back(dir / ("class_" + name + ".tif"));
    written.push_back(dir / ("material_" + name + ".tif"));
    if (options.exr) exrBandLayers.emplace_back(cls.values.begin(), cls.values.end());
  }
  if (options.exr) {
    std::vector<ExrLayer> exr;
    for (const Layer& layer : layers) exr.push_back({layer.name, layer.raster.values.data()});
    for (std::size_t b = 0; b < options.bands.size(); ++b)
      exr.push_back({"class_" + options.bands[b].name, exrBandLayers[b].data()});
    writeExr(dir / "roughness.exr", map.cols, map.rows, exr);
    written.push_back(dir / "roughness.exr");
  }

  // materials.json: the renderer's `materials` list plus region -> material per band.
  {
    nlohmann::json doc;
    doc["description"] =
        "lisar roughness materials: sigma0 = k cos^b(theta_l) + s cos^(1/r)(theta_l); "
        "dominant = speckle dominant-scatterer fraction. material_<band>.tif holds the material "
        "index per cell; bands[].region_material the index per region (order of regions).";
    doc["incidence_deg"] = options.incidenceDeg;
    doc["noise_floor_m"] = options.noiseFloorM;
    nlohmann::json list = nlohmann::json::array(), names = nlohmann::json::array();
    if (options.materials.size() != roughnessMaterials().size())
      throw Error(concat("materials: ", options.materials.size(), " entries, expected ",
                         roughnessMaterials().size()));
    for (const Material& m : options.materials) {
      list.push_back({{"k", m.k}, {"b", m.b}, {"s", m.s}, {"r", m.r}, {"dominant", m.dominant}});
      names.push_back(m.name);
    }
    doc["materials"] = list;
    doc["material_names"] = names;
    nlohmann::json ids = nlohmann::json::array();
    for (const Region& region : result.regions) ids.push_back(region.id);
    doc["regions"] = ids;
    nlohmann::json bands = nlohmann::json::array();
    for (std::size_t b = 0; b < options.bands.size(); ++b) {
      bands.push_back({{"band", options.bands[b].name},
                       {"wavelength_m", options.bands[b].wavelengthM},
                       {"smooth_below_m", thresholds[b].smoothBelowM},
                       {"rough_above_m", thresholds[b].roughAboveM},
                       {"raster", "material_" + options.bands[b].name + ".tif"},
                       {"region_material", materials[b]}});
    }
    doc["bands"] = bands;
    writeFileAtomic(dir / "materials.json", doc.dump(2) + "\n");
    written.push_back(dir / "materials.json");
  }

  // summary.json: what was computed, and why something was not.
  {
    std::uint64_t estimated = 0, insufficient = 0, empty = 0, vegetated = 0;
    for (const RegionStats& s : stats) {
      if (s.estimated) ++estimated;
      else if (s.points == 0) ++empty;
      else ++insufficient;
      if (s.vegetated) ++vegetated;
    }
    nlohmann::json doc;
    doc["regions"] = {{"kind", result.kind == RegionKind::Grid       ? "grid"
                               : result.kind == RegionKind::Classes ? "classes"
                               : result.kind == RegionKind::Labels  ? "labels"
                                                                    : "polygons"},
                      {"count", regionCount},
                      {"estimated", estimated},
                      {"insufficient_points", insufficient},
                      {"no_points", empty},
                      {"vegetated", vegetated}};
    if (result.kind == RegionKind::Grid) doc["regions"]["cell_m"] = estimate.regions.gridSizeM;
    doc["points"] = {{"total", result.totalPoints},
                     {"without_height", result.pointsWithoutHeight},
                     {"bad_return_numbers", result.badReturnNumbers},
                     {"noise_points", result.noisePoints},
                     {"outlier_points", result.outlierPoints}};
    doc["height_source"] = result.heightSource;
    doc["surface_points"] = surfacePointsName(estimate.surface);
    doc["min_points"] = estimate.minPoints;
    doc["range_noise_m"] = estimate.rangeNoiseM;
    doc["vegetation_share"] = estimate.vegetationShare;
    doc["canopy_percentile"] = estimate.canopyPercentile;
    doc["canopy_cell_m"] = estimate.canopyCellM;
    doc["detrend_tile_m"] = estimate.detrendTileM;
    doc["max_planes"] = estimate.maxPlanes;
    doc["clip_sigmas"] = estimate.clipSigmas;
    doc["clip_sigmas"] = estimate.clipSigmas;
    doc["pulses_available"] = result.returnsAvailable;
    doc["first_last_available"] = result.firstLastAvailable;
    if (!result.firstLastNote.empty()) doc["first_last_note"] = result.firstLastNote;
    doc["unmatched_pulses"] = result.unmatchedPulses;
    doc["raster"] = {{"cols", map.cols}, {"rows", map.rows},
                     {"geotransform", map.transform.t}};
    writeFileAtomic(dir / "summary.json", doc.dump(2) + "\n");
    written.push_back(dir / "summary.json");
  }
  return written;
}

}  // namespace lisar::roughness
