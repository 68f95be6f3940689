#pragma once
// Coordinate reference systems through PROJ (GDAL's OGRSpatialReference), and local
// east-north-up frames through GeographicLib. Inside lisar every length is in metres; a CRS in
// feet tells the readers how to convert.
#include <array>
#include <memory>
#include <optional>
#include <string>

namespace lisar {

class Crs {
 public:
  Crs();  // no CRS
  ~Crs();
  Crs(const Crs&);
  Crs& operator=(const Crs&);
  Crs(Crs&&) noexcept;
  Crs& operator=(Crs&&) noexcept;

  static Crs fromEpsg(int code);                 // throws lisar::Error naming the code
  static Crs fromWkt(const std::string& wkt);    // throws lisar::Error on unparsable WKT
  static Crs fromUserString(const std::string& text);  // "EPSG:n", a WKT, or anything PROJ takes

  bool empty() const { return impl_ == nullptr; }
  const std::string& wkt() const;  // WKT2 of the CRS ("" when empty)
  std::string name() const;
  std::optional<int> epsg() const;  // EPSG code of the CRS when it has one (or can be identified)
  bool isProjected() const;
  bool isGeographic() const;
  // Unit names and their length in metres; "metre"/1 when empty or unspecified.
  std::string horizontalUnits() const;
  double horizontalToMetre() const;
  std::string verticalUnits() const;
  double verticalToMetre() const;

  // The same projection with metre units (false easting/northing converted), for stages that
  // work in metres; the CRS itself when it is already metric or empty.
  Crs withMetreUnits() const;

  // Geodetic latitude, longitude (degrees) of a point in this CRS's native units.
  std::array<double, 2> geodeticFromNative(double x, double y) const;
  // Native coordinates of a geodetic point.
  std::array<double, 2> nativeFromGeodetic(double latDeg, double lonDeg) const;

 struct Impl;  // public so the implementation's helpers can build one

 private:
  std::shared_ptr<const Impl> impl_;
};

// Whether two WKT strings name the same CRS, or CRSs whose horizontal parts are the same (a
// compound CRS given for a cloud, e.g. EPSG:7415 RD New + NAP, comes back from a GeoTIFF with
// its horizontal part only). False when either does not parse.
bool sameHorizontalCrs(const std::string& wktA, const std::string& wktB);

// A local east-north-up frame anchored at a geodetic point (GeographicLib's LocalCartesian on
// WGS 84). Names follow target-from-source.
class LocalFrame {
 public:
  LocalFrame(double latDeg, double lonDeg, double heightM);
  std::array<double, 3> enuFromGeodetic(double latDeg, double lonDeg, double heightM) const;
  std::array<double, 3> geodeticFromEnu(double e, double n, double u) const;
  static std::array<double, 3> ecefFromGeodetic(double latDeg, double lonDeg, double heightM);
  static std::array<double, 3> geodeticFromEcef(double x, double y, double z);
  std::array<double, 3> origin() const { return origin_; }

 private:
  std::array<double, 3> origin_;
};

}  // namespace lisar
