#include "lisar/roughness/regions.hpp"

#include <gdal_priv.h>
#include <ogr_spatialref.h>
#include <ogrsf_frmts.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <memory>
#include <mutex>

#include "lisar/core/atomic_file.hpp"
#include "lisar/core/error.hpp"
#include "lisar/core/gdal_close.hpp"

namespace lisar::roughness {

namespace {

void registerGdal() {
  static std::once_flag once;
  std::call_once(once, [] {
    GDALAllRegister();
    CPLSetErrorHandler(CPLQuietErrorHandler);
  });
}

std::string lower(std::string s) {
  for (char& c : s) c = char(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

struct DatasetCloser {
  void operator()(GDALDataset* d) const { GDALClose(d); }
};
using DatasetPtr = std::unique_ptr<GDALDataset, DatasetCloser>;

Polygon toPolygon(const OGRPolygon& poly) {
  Polygon out;
  auto addRing = [&](const OGRLinearRing* ring) {
    if (!ring || ring->getNumPoints() < 3) return;
    std::vector<std::array<double, 2>> pts;
    for (int i = 0; i < ring->getNumPoints(); ++i) pts.push_back({ring->getX(i), ring->getY(i)});
    if (pts.size() > 1 && pts.front() == pts.back()) pts.pop_back();
    if (pts.size() >= 3) out.rings.push_back(std::move(pts));
  };
  addRing(poly.getExteriorRing());
  if (out.rings.empty()) return out;
  for (int i = 0; i < poly.getNumInteriorRings(); ++i) addRing(poly.getInteriorRing(i));
  return out;
}

}  // namespace

RegionSpec RegionSpec::parse(const std::string& text) {
  RegionSpec spec;
  if (text == "classes") {
    spec.kind = RegionKind::Classes;
    return spec;
  }
  if (text.rfind("grid:", 0) == 0 || text == "grid") {
    spec.kind = RegionKind::Grid;
    if (text == "grid") return spec;
    const std::string size = text.substr(5);
    std::size_t used = 0;
    double value = 0;
    try {
      value = std::stod(size, &used);
    } catch (const std::exception&) {
      used = 0;
    }
    if (used != size.size() || size.empty() || !std::isfinite(value) || value <= 0)
      throw Error(concat("--regions: '", text,
                         "': the grid size must be a positive number of metres (e.g. grid:10)"));
    spec.gridSizeM = value;
    return spec;
  }
  spec.kind = RegionKind::Polygons;
  spec.file = text;
  if (!std::filesystem::exists(spec.file))
    throw Error(concat("--regions: '", text,
                       "' is neither grid:SIZE, classes, nor an existing vector file"));
  registerGdal();
  if (GDALDatasetH raster = GDALOpenEx(spec.file.c_str(), GDAL_OF_RASTER | GDAL_OF_READONLY,
                                       nullptr, nullptr, nullptr)) {
    const bool hasBands = GDALGetRasterCount(raster) > 0;
    GDALClose(raster);
    if (hasBands) spec.kind = RegionKind::Labels;
  }
  return spec;
}

std::vector<Region> readPolygonRegions(const std::filesystem::path& file, const Crs& targetCrs,
                                       const std::string& idField, const std::string& layerName) {
  registerGdal();
  const std::string where = file.string();
  DatasetPtr ds(static_cast<GDALDataset*>(
      GDALOpenEx(file.c_str(), GDAL_OF_VECTOR | GDAL_OF_READONLY, nullptr, nullptr, nullptr)));
  if (!ds) throw Error(concat(where, ": cannot open as a vector file: ", CPLGetLastErrorMsg()));
  if (ds->GetLayerCount() == 0) throw Error(concat(where, ": has no layers"));
  OGRLayer* layer = layerName.empty() ? ds->GetLayer(0) : ds->GetLayerByName(layerName.c_str());
  if (!layer) throw Error(concat(where, ": has no layer '", layerName, "'"));

  // Attribute fields: the id (explicit or a conventional name) and an optional name.
  OGRFeatureDefn* defn = layer->GetLayerDefn();
  int idIndex = -1, nameIndex = -1;
  std::string fieldList;
  for (int i = 0; i < defn->GetFieldCount(); ++i) {
    const std::string name = defn->GetFieldDefn(i)->GetNameRef();
    fieldList += (i ? ", " : "") + name;
    const std::string low = lower(name);
    if (!idField.empty()) {
      if (name == idField) idIndex = i;
    } else if (idIndex < 0 && (low == "id" || low == "fid" || low == "region_id")) {
      idIndex = i;
    }
    if (nameIndex < 0 && low == "name") nameIndex = i;
  }
  if (!idField.empty() && idIndex < 0)
    throw Error(concat(where, ": has no attribute '", idField, "' (attributes: ",
                       fieldList.empty() ? "none" : fieldList, ")"));
  if (idIndex < 0) idIndex = nameIndex;  // a name is the next best id

  // CRS: transform into the cloud's CRS when they differ.
  std::unique_ptr<OGRCoordinateTransformation> transform;
  const OGRSpatialReference* fileSrs = layer->GetSpatialRef();
  if (fileSrs && !fileSrs->IsEmpty()) {
    if (targetCrs.empty())
      throw Error(concat(where, ": the file's CRS is '", fileSrs->GetName(),
                         "' but the point cloud has none (give it one with --crs)"));
    OGRSpatialReference source(*fileSrs), target;
    if (target.importFromWkt(targetCrs.wkt().c_str()) != OGRERR_NONE)
      throw Error(concat(where, ": cannot parse the point cloud's CRS"));
    source.SetAxisMappingStrategy(OAMS_TRADITIONAL_GIS_ORDER);
    target.SetAxisMappingStrategy(OAMS_TRADITIONAL_GIS_ORDER);
    if (source.IsGeographic()) {
      // GeoJSON without a "crs" member is read as WGS 84: catch projected coordinates there.
      OGREnvelope env;
      if (layer->GetExtent(&env, TRUE) == OGRERR_NONE &&
          (std::abs(env.MinX) > 360 || std::abs(env.MaxX) > 360 || std::abs(env.MinY) > 90 ||
           std::abs(env.MaxY) > 90))
        throw Error(concat(where, ": the file's CRS is geographic (", source.GetName(),
                           ") but its coordinates are not degrees (x ", env.MinX, " to ",
                           env.MaxX, "); give the file its CRS (a GeoJSON \"crs\" member or a"
                           " .prj file)"));
    }
    if (!source.IsSame(&target)) {
      transform.reset(OGRCreateCoordinateTransformation(&source, &target));
      if (!transform)
        throw Error(concat(where, ": cannot transform from the file's CRS '", source.GetName(),
                           "' to the point cloud's CRS '", targetCrs.name(), "': ",
                           CPLGetLastErrorMsg()));
    }
  }

  std::vector<Region> regions;
  layer->ResetReading();
  std::unique_ptr<OGRFeature, void (*)(OGRFeature*)> feature(nullptr, OGRFeature::DestroyFeature);
  while (feature.reset(layer->GetNextFeature()), feature) {
    const GIntBig fid = feature->GetFID();
    OGRGeometry* geometry = feature->GetGeometryRef();
    if (!geometry || geometry->IsEmpty()) continue;
    std::unique_ptr<OGRGeometry> linear;
    if (geometry->hasCurveGeometry()) {
      linear.reset(geometry->getLinearGeometry());
      geometry = linear.get();
    }
    const auto type = wkbFlatten(geometry->getGeometryType());
    if (type != wkbPolygon && type != wkbMultiPolygon)
      throw Error(concat(where, ": feature ", fid, ": geometry type ",
                         OGRGeometryTypeToName(geometry->getGeometryType()),
                         " is not a polygon"));
    if (transform && geometry->transform(transform.get()) != OGRERR_NONE)
      throw Error(concat(where, ": feature ", fid,
                         ": cannot transform its coordinates into the point cloud's CRS"));
    Region region;
    region.id = idIndex >= 0 && feature->IsFieldSetAndNotNull(idIndex)
                    ? feature->GetFieldAsString(idIndex)
                    : std::to_string(fid);
    if (nameIndex >= 0 && feature->IsFieldSetAndNotNull(nameIndex))
      region.name = feature->GetFieldAsString(nameIndex);
    if (type == wkbPolygon) {
      Polygon p = toPolygon(*geometry->toPolygon());
      if (!p.rings.empty()) region.polygons.push_back(std::move(p));
    } else {
      for (const OGRPolygon* part : *geometry->toMultiPolygon()) {
        Polygon p = toPolygon(*part);
        if (!p.rings.empty()) region.polygons.push_back(std::move(p));
      }
    }
    if (region.polygons.empty()) continue;
    regions.push_back(std::move(region));
  }
  if (regions.empty()) throw Error(concat(where, ": has no polygon features"));
  return regions;
}

Raster<std::int32_t> readLabelRaster(const std::filesystem::path& file, const Crs& targetCrs) {
  const RasterF raw = readRasterF(file);
  if (!raw.crsWkt.empty() && !targetCrs.empty()) {
    if (!sameHorizontalCrs(raw.crsWkt, targetCrs.wkt()))
      throw Error(concat(file.string(), ": the label raster's CRS differs from the point cloud's (",
                         targetCrs.name(), "); resample it into the cloud's CRS"));
  }
  if (raw.transform.t[2] != 0 || raw.transform.t[4] != 0 || raw.transform.t[5] >= 0)
    throw Error(concat(file.string(), ": only north-up label rasters are supported"));
  Raster<std::int32_t> labels(raw.cols, raw.rows, -1);
  labels.transform = raw.transform;
  labels.crsWkt = raw.crsWkt;
  labels.nodata = -1;
  for (std::size_t i = 0; i < raw.values.size(); ++i) {
    const float v = raw.values[i];
    if (!raw.isNodata(v) && v > 0 && v < 2.1e9f && v == std::floor(v))
      labels.values[i] = std::int32_t(v);
  }
  return labels;
}

void writePolygonFile(const std::filesystem::path& file, const std::vector<Region>& regions,
                      const std::string& crsWkt) {
  registerGdal();
  const std::string ext = lower(file.extension().string());
  const char* driverName = ext == ".gpkg"                    ? "GPKG"
                           : ext == ".shp"                   ? "ESRI Shapefile"
                           : (ext == ".geojson" || ext == ".json") ? "GeoJSON"
                                                             : nullptr;
  if (!driverName) throw Error(concat(file.string(), ": unknown vector format (extension)"));
  GDALDriver* driver = GetGDALDriverManager()->GetDriverByName(driverName);
  if (!driver) throw Error(concat("GDAL has no ", driverName, " driver"));
  // Shapefiles are several files: written in place; the single-file formats atomically.
  const bool atomic = ext != ".shp";
  std::unique_ptr<AtomicOutput> out;
  std::filesystem::path target = file;
  if (atomic) {
    out = std::make_unique<AtomicOutput>(file);
    target = out->tempPath();
  }
  {
    DatasetPtr ds(driver->Create(target.c_str(), 0, 0, 0, GDT_Unknown, nullptr));
    if (!ds) throw Error(concat(file.string(), ": cannot create: ", CPLGetLastErrorMsg()));
    OGRSpatialReference srs;
    const bool hasSrs = !crsWkt.empty() && srs.importFromWkt(crsWkt.c_str()) == OGRERR_NONE;
    srs.SetAxisMappingStrategy(OAMS_TRADITIONAL_GIS_ORDER);
    OGRLayer* layer = ds->CreateLayer("regions", hasSrs ? &srs : nullptr, wkbMultiPolygon, nullptr);
    if (!layer) throw Error(concat(file.string(), ": cannot create layer: ", CPLGetLastErrorMsg()));
    OGRFieldDefn idDefn("id", OFTString), nameDefn("name", OFTString);
    layer->CreateField(&idDefn);
    layer->CreateField(&nameDefn);
    for (const Region& region : regions) {
      std::unique_ptr<OGRFeature, void (*)(OGRFeature*)> f(
          OGRFeature::CreateFeature(layer->GetLayerDefn()), OGRFeature::DestroyFeature);
      f->SetField("id", region.id.c_str());
      f->SetField("name", region.name.c_str());
      OGRMultiPolygon multi;
      for (const Polygon& p : region.polygons) {
        OGRPolygon poly;
        for (const auto& ring : p.rings) {
          OGRLinearRing r;
          for (const auto& v : ring) r.addPoint(v[0], v[1]);
          r.closeRings();
          poly.addRing(&r);
        }
        multi.addGeometry(&poly);
      }
      f->SetGeometry(&multi);
      if (layer->CreateFeature(f.get()) != OGRERR_NONE)
        throw Error(concat(file.string(), ": cannot write feature: ", CPLGetLastErrorMsg()));
    }
    closeGdalDataset(ds.release(), file);  // the single-file formats are written on close
  }
  if (out) {
    checkVectorFile(out->tempPath(), file, static_cast<long long>(regions.size()));
    out->commit();
  }
}

bool polygonContains(const Polygon& polygon, double x, double y) {
  bool inside = false;
  for (const auto& ring : polygon.rings) {
    const std::size_t n = ring.size();
    for (std::size_t i = 0, j = n - 1; i < n; j = i++) {
      const double xi = ring[i][0], yi = ring[i][1], xj = ring[j][0], yj = ring[j][1];
      if ((yi > y) != (yj > y) && x < (xj - xi) * (y - yi) / (yj - yi) + xi) inside = !inside;
    }
  }
  return inside;
}

std::string lasClassName(int code) {
  static const char* names[] = {"never classified", "unclassified", "ground",
                                "low vegetation",   "medium vegetation", "high vegetation",
                                "building",         "low point",   "reserved (model key-point)",
                                "water",            "rail",        "road surface",
                                "reserved (overlap)", "wire guard", "wire conductor",
                                "transmission tower", "wire connector", "bridge deck",
                                "high noise"};
  if (code >= 0 && code <= 18) return names[code];
  return concat("class ", code);
}

}  // namespace lisar::roughness
