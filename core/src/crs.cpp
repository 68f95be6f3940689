#include "lisar/core/crs.hpp"

#include <GeographicLib/Geocentric.hpp>
#include <GeographicLib/LocalCartesian.hpp>
#include <cpl_conv.h>
#include <cpl_error.h>
#include <ogr_spatialref.h>

#include <cstdlib>
#include <memory>
#include <mutex>

#include "lisar/core/error.hpp"

namespace lisar {

struct Crs::Impl {
  OGRSpatialReference srs;
  std::string wkt;
  // The transformations to and from WGS 84, made once: creating one searches PROJ's database
  // (for a WKT-only CRS such as autzen's LCC in feet, by name), which made the per-vertex exact
  // warp run for minutes. One OGRCoordinateTransformation is not thread-safe: the mutex.
  mutable std::mutex transformMutex;
  mutable std::unique_ptr<OGRCoordinateTransformation> toWgs84, fromWgs84;
};

namespace {

// PROJ/GDAL would print "ERROR 1: ..." for input we reject anyway: errors reach the user through
// lisar::Error only.
void quietGdalErrors() {
  static const bool once = [] {
    CPLSetErrorHandler(CPLQuietErrorHandler);
    return true;
  }();
  (void)once;
}

std::shared_ptr<Crs::Impl> finish(std::unique_ptr<Crs::Impl> impl) {
  impl->srs.SetAxisMappingStrategy(OAMS_TRADITIONAL_GIS_ORDER);
  char* text = nullptr;
  const char* options[] = {"FORMAT=WKT2_2019", "MULTILINE=NO", nullptr};
  if (impl->srs.exportToWkt(&text, options) != OGRERR_NONE || !text) impl->srs.exportToWkt(&text);
  impl->wkt = text ? text : "";
  CPLFree(text);
  return std::shared_ptr<Crs::Impl>(std::move(impl));
}

}  // namespace

Crs::Crs() = default;
Crs::~Crs() = default;
Crs::Crs(const Crs&) = default;
Crs& Crs::operator=(const Crs&) = default;
Crs::Crs(Crs&&) noexcept = default;
Crs& Crs::operator=(Crs&&) noexcept = default;

Crs Crs::fromEpsg(int code) {
  quietGdalErrors();
  auto impl = std::make_unique<Impl>();
  if (impl->srs.importFromEPSG(code) != OGRERR_NONE)
    throw Error(concat("EPSG:", code, ": unknown CRS code"));
  Crs crs;
  crs.impl_ = finish(std::move(impl));
  return crs;
}

Crs Crs::fromWkt(const std::string& wkt) {
  quietGdalErrors();
  auto impl = std::make_unique<Impl>();
  if (impl->srs.importFromWkt(wkt.c_str()) != OGRERR_NONE)
    throw Error(concat("cannot parse CRS WKT: '", wkt.substr(0, 60), "...'"));
  Crs crs;
  crs.impl_ = finish(std::move(impl));
  return crs;
}

Crs Crs::fromUserString(const std::string& text) {
  quietGdalErrors();
  auto impl = std::make_unique<Impl>();
  if (impl->srs.SetFromUserInput(text.c_str()) != OGRERR_NONE)
    throw Error(concat("'", text, "': not a CRS PROJ understands (use EPSG:n or WKT)"));
  Crs crs;
  crs.impl_ = finish(std::move(impl));
  return crs;
}

const std::string& Crs::wkt() const {
  static const std::string none;
  return impl_ ? impl_->wkt : none;
}

std::string Crs::name() const {
  if (!impl_) return "";
  const char* n = impl_->srs.GetName();
  return n ? n : "";
}

std::optional<int> Crs::epsg() const {
  if (!impl_) return std::nullopt;
  // A compound CRS first: its horizontal part's GEOGCS would otherwise answer (EPSG:7415, RD New
  // + NAP, read as 4289).
  for (const char* key : {"COMPD_CS", "PROJCS", "GEOGCS"}) {
    const char* authority = impl_->srs.GetAuthorityName(key);
    const char* code = impl_->srs.GetAuthorityCode(key);
    if (authority && code && std::string(authority) == "EPSG") return std::atoi(code);
  }
  const char* authority = impl_->srs.GetAuthorityName(nullptr);
  const char* code = impl_->srs.GetAuthorityCode(nullptr);
  if (authority && code && std::string(authority) == "EPSG") return std::atoi(code);
  return std::nullopt;
}

bool Crs::isProjected() const { return impl_ && impl_->srs.IsProjected(); }
bool Crs::isGeographic() const { return impl_ && impl_->srs.IsGeographic(); }

std::string Crs::horizontalUnits() const {
  if (!impl_) return "metre";
  const char* name = nullptr;
  if (impl_->srs.IsProjected() || impl_->srs.IsLocal()) {
    impl_->srs.GetLinearUnits(&name);
  } else if (impl_->srs.IsGeographic()) {
    impl_->srs.GetAngularUnits(&name);
  }
  return name ? name : "metre";
}

double Crs::horizontalToMetre() const {
  if (!impl_ || !(impl_->srs.IsProjected() || impl_->srs.IsLocal())) return 1.0;
  return impl_->srs.GetLinearUnits(nullptr);
}

std::string Crs::verticalUnits() const {
  if (!impl_) return "metre";
  if (impl_->srs.IsVertical() || impl_->srs.IsCompound()) {
    const char* name = nullptr;
    impl_->srs.GetTargetLinearUnits("VERT_CS", &name);
    if (name) return name;
  }
  // Without a vertical CRS, heights are taken in the horizontal unit (LAS practice).
  return impl_->srs.IsGeographic() ? "metre" : horizontalUnits();
}

double Crs::verticalToMetre() const {
  if (!impl_) return 1.0;
  if (impl_->srs.IsVertical() || impl_->srs.IsCompound()) {
    const char* name = nullptr;
    const double f = impl_->srs.GetTargetLinearUnits("VERT_CS", &name);
    if (name) return f;
  }
  return impl_->srs.IsGeographic() ? 1.0 : horizontalToMetre();
}

Crs Crs::withMetreUnits() const {
  if (!impl_ || !impl_->srs.IsProjected() || horizontalToMetre() == 1.0) return *this;
  auto impl = std::make_unique<Impl>();
  impl->srs = impl_->srs;
  if (impl->srs.SetLinearUnitsAndUpdateParameters(SRS_UL_METER, 1.0) != OGRERR_NONE)
    throw Error(concat("cannot express ", name(), " in metres"));
  Crs crs;
  crs.impl_ = finish(std::move(impl));
  return crs;
}

namespace {
OGRSpatialReference& wgs84() {
  static OGRSpatialReference* srs = [] {
    auto* s = new OGRSpatialReference();
    s->importFromEPSG(4326);
    s->SetAxisMappingStrategy(OAMS_TRADITIONAL_GIS_ORDER);  // lon, lat
    return s;
  }();
  return *srs;
}
}  // namespace

std::array<double, 2> Crs::geodeticFromNative(double x, double y) const {
  if (!impl_) throw Error("cannot convert to latitude/longitude: the data has no CRS");
  std::lock_guard<std::mutex> lock(impl_->transformMutex);
  auto& ct = impl_->toWgs84;
  if (!ct) ct.reset(OGRCreateCoordinateTransformation(&impl_->srs, &wgs84()));
  if (!ct || !ct->Transform(1, &x, &y))
    throw Error(concat("cannot transform (", x, ", ", y, ") from ", name(), " to WGS 84"));
  return {y, x};
}

std::array<double, 2> Crs::nativeFromGeodetic(double latDeg, double lonDeg) const {
  if (!impl_) throw Error("cannot convert from latitude/longitude: the data has no CRS");
  std::lock_guard<std::mutex> lock(impl_->transformMutex);
  auto& ct = impl_->fromWgs84;
  if (!ct) ct.reset(OGRCreateCoordinateTransformation(&wgs84(), &impl_->srs));
  double x = lonDeg, y = latDeg;
  if (!ct || !ct->Transform(1, &x, &y))
    throw Error(concat("cannot transform (", latDeg, ", ", lonDeg, ") to ", name()));
  return {x, y};
}

LocalFrame::LocalFrame(double latDeg, double lonDeg, double heightM)
    : origin_{latDeg, lonDeg, heightM} {}

std::array<double, 3> LocalFrame::enuFromGeodetic(double lat, double lon, double h) const {
  GeographicLib::LocalCartesian lc(origin_[0], origin_[1], origin_[2]);
  std::array<double, 3> r;
  lc.Forward(lat, lon, h, r[0], r[1], r[2]);
  return r;
}

std::array<double, 3> LocalFrame::geodeticFromEnu(double e, double n, double u) const {
  GeographicLib::LocalCartesian lc(origin_[0], origin_[1], origin_[2]);
  std::array<double, 3> r;
  lc.Reverse(e, n, u, r[0], r[1], r[2]);
  return r;
}

std::array<double, 3> LocalFrame::ecefFromGeodetic(double lat, double lon, double h) {
  std::array<double, 3> r;
  GeographicLib::Geocentric::WGS84().Forward(lat, lon, h, r[0], r[1], r[2]);
  return r;
}

std::array<double, 3> LocalFrame::geodeticFromEcef(double x, double y, double z) {
  std::array<double, 3> r;
  GeographicLib::Geocentric::WGS84().Reverse(x, y, z, r[0], r[1], r[2]);
  return r;
}

bool sameHorizontalCrs(const std::string& wktA, const std::string& wktB) {
  OGRSpatialReference a, b;
  if (a.importFromWkt(wktA.c_str()) != OGRERR_NONE || b.importFromWkt(wktB.c_str()) != OGRERR_NONE)
    return false;
  if (a.IsSame(&b)) return true;
  a.StripVertical();
  b.StripVertical();
  return a.IsSame(&b);
}

}  // namespace lisar
