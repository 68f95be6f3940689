#include "lisar/pipeline/acquisition.hpp"

#include <cmath>
#include <limits>

#include "lisar/core/atomic_file.hpp"
#include "lisar/core/crs.hpp"
#include "lisar/core/error.hpp"
#include "lisar/core/json_options.hpp"
#include "lisar/core/raster.hpp"
#include "lisar/lidar/io.hpp"
#include "lisar/roughness/bands.hpp"
#include "lisar/simulate/geocode.hpp"

namespace lisar::pipeline {

namespace fs = std::filesystem;
using nlohmann::json;

namespace {
constexpr double kDeg = M_PI / 180.0;

// Map (metric CRS) -> ECEF, through the metric CRS's geodetic conversion.
struct EcefFromMap {
  Crs crs;
  Vec3d operator()(const Vec3d& p) const {
    const auto ll = crs.geodeticFromNative(p[0], p[1]);
    return LocalFrame::ecefFromGeodetic(ll[0], ll[1], p[2]);
  }
};

PlaneWaveGrid planeWave(const Acquisition& a) {
  PlaneWaveGrid g;
  g.headingDeg = a.headingDeg;
  g.incidenceDeg = a.incidenceDeg;
  g.rightLooking = a.rightLooking;
  return g;
}

double dot(const Vec3d& a, const Vec3d& b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }

// "exact range-Doppler geometry: incidence ..., R = ... m; plane-wave error d^2/2R = ... m"
std::string orbitNote(const Acquisition& a) {
  return concat(a.exact ? "exact range-Doppler geometry" : "plane wave", ": incidence ",
                a.incidenceDeg, " deg, heading ", a.headingDeg, " deg, ",
                a.rightLooking ? "right" : "left", "-looking, R = ", a.centreRange,
                " m; plane-wave error d^2/2R = ", a.planeWaveErrorM, " m");
}
}  // namespace

json defaultAcquisition() {
  return json{
      {"geometry", "auto"},  // auto | plane_wave | exact (exact needs an orbit)
      {"pass", ""},          // "", "ascending", "descending": heading of a sun-synchronous orbit
      {"inclination_deg", 98.2},
      {"max_plane_wave_error_px", 0.1},  // plane wave while d^2/(2R) < this x range spacing
      {"orbit", json::object()},  // {"epoch": UTC, "state_vectors": [{"time", "position", "velocity"}]}
  };
}

Acquisition parseAcquisition(const json& acq, const json& sensor) {
  Acquisition a;
  rejectUnknownKeys(acq, {"geometry", "pass", "inclination_deg", "max_plane_wave_error_px", "orbit"},
                    "acquisition");
  a.mode = acq.at("geometry").get<std::string>();
  if (a.mode != "auto" && a.mode != "plane_wave" && a.mode != "exact")
    throw Error(concat("acquisition.geometry: '", a.mode, "' (expected auto, plane_wave, exact)"));
  a.pass = acq.at("pass").get<std::string>();
  if (!a.pass.empty() && a.pass != "ascending" && a.pass != "descending")
    throw Error(concat("acquisition.pass: '", a.pass, "' (expected ascending or descending)"));
  a.inclinationDeg = acq.at("inclination_deg").get<double>();
  a.maxPlaneWaveErrorPx = acq.at("max_plane_wave_error_px").get<double>();
  if (!(a.maxPlaneWaveErrorPx > 0))
    throw Error("acquisition.max_plane_wave_error_px: must be positive");
  a.incidenceDeg = sensor.value("incidence_deg", 35.0);
  a.headingDeg = sensor.value("heading_deg", 0.0);
  a.rightLooking = sensor.value("look", std::string("right")) != "left";
  a.rangeSpacingM = sensor.value("range_spacing_m", 1.0);
  const json& orbit = acq.at("orbit");
  if (!orbit.empty()) {
    rejectUnknownKeys(orbit, {"epoch", "state_vectors"}, "acquisition.orbit");
    std::vector<StateVector> vectors;
    if (!orbit.contains("state_vectors") || !orbit["state_vectors"].is_array())
      throw Error("acquisition.orbit.state_vectors: a list of {time, position, velocity} is needed");
    std::size_t index = 0;
    for (const json& sv : orbit["state_vectors"]) {
      const std::string where = concat("acquisition.orbit.state_vectors[", index++, "]");
      rejectUnknownKeys(sv, {"time", "position", "velocity"}, where);
      try {
        StateVector v;
        v.time = sv.at("time").get<double>();
        v.position = sv.at("position").get<Vec3d>();
        v.velocity = sv.at("velocity").get<Vec3d>();
        vectors.push_back(v);
      } catch (const json::exception& e) {
        throw Error(concat(where, ": time (s), position [x,y,z] and velocity [vx,vy,vz] needed"));
      }
    }
    a.orbit.emplace(std::move(vectors), orbit.value("epoch", std::string()));
    if (!a.pass.empty()) throw Error("acquisition: give either pass or orbit, not both");
  }
  if (a.mode == "exact" && !a.orbit)
    throw Error("acquisition.geometry: exact geometry needs orbit state vectors");
  return a;
}

void resolveAcquisition(Acquisition& a, const fs::path& cloudPath, const json& scene) {
  ReadOptions read;
  if (const std::string crs = scene["crs"]; !crs.empty()) read.crsOverride = Crs::fromUserString(crs);
  const PointCloud cloud = readPointCloud(cloudPath, read);
  if (cloud.empty()) return;
  const auto [minX, minY, maxX, maxY] = xyBounds(cloud);
  double sumZ = 0, minZ = INFINITY, maxZ = -INFINITY;
  for (double z : cloud.z) sumZ += z, minZ = std::min(minZ, z), maxZ = std::max(maxZ, z);
  const double hf = cloud.crs.horizontalToMetre(), vf = cloud.crs.verticalToMetre();
  a.centre = {0.5 * (minX + maxX) * hf, 0.5 * (minY + maxY) * hf, sumZ / cloud.size() * vf};
  const double halfWidth = 0.5 * std::hypot(maxX - minX, maxY - minY) * hf;
  a.halfWidthM = halfWidth;
  a.heightRangeM = (maxZ - minZ) * vf;
  const Crs metric = cloud.crs.withMetreUnits();
  a.crsWkt = metric.wkt();
  if (!a.pass.empty() && !a.orbit) {
    if (cloud.crs.empty()) throw Error("acquisition.pass: the cloud has no CRS (latitude unknown)");
    const double lat = metric.geodeticFromNative(a.centre[0], a.centre[1])[0];
    const double s = std::cos(a.inclinationDeg * kDeg) / std::cos(lat * kDeg);
    if (std::abs(s) > 1) throw Error(concat("acquisition.pass: latitude ", lat, " is beyond the orbit"));
    const double psi = std::asin(s) / kDeg;  // ascending heading (west of north for i > 90)
    a.headingDeg = std::fmod((a.pass == "ascending" ? psi : 180.0 - psi) + 360.0, 360.0);
    a.derived = true;
    a.geometryNote = concat("plane wave, ", a.pass, " pass: heading ", a.headingDeg, " deg");
    return;
  }
  if (!a.orbit) {
    a.geometryNote = "plane wave (sensor given by its angles)";
    return;
  }
  if (cloud.crs.empty()) throw Error("acquisition.orbit: the cloud has no CRS (ECEF unknown)");
  const EcefFromMap ecef{metric};
  const auto solve = [&](const Vec3d& p, double guess) { return a.orbit->zeroDoppler(ecef(p), guess); };
  const ZeroDopplerSolution c0 = a.orbit->zeroDoppler(ecef(a.centre));
  // Gradients of the zero-Doppler time and of the range in the map frame (1 m steps): the
  // azimuth direction follows grad t, the direction to the sensor is -grad R.
  Vec3d gradT{}, gradR{};
  for (int k = 0; k < 3; ++k) {
    Vec3d p = a.centre, q = a.centre;
    p[k] += 1.0;
    q[k] -= 1.0;
    const auto sp = solve(p, c0.time), sq = solve(q, c0.time);
    gradT[k] = 0.5 * (sp.time - sq.time);
    gradR[k] = 0.5 * (sp.slantRange - sq.slantRange);
  }
  const double gt = std::hypot(gradT[0], gradT[1]);
  a.headingDeg = std::fmod(std::atan2(gradT[0], gradT[1]) / kDeg + 360.0, 360.0);
  const Vec3d u{-gradR[0], -gradR[1], -gradR[2]};
  a.incidenceDeg = std::acos(std::clamp(u[2] / std::sqrt(dot(u, u)), -1.0, 1.0)) / kDeg;
  // Right-looking when the horizontal look direction (grad R) is to the right of the flight.
  const double cross = std::sin(a.headingDeg * kDeg) * gradR[1] - std::cos(a.headingDeg * kDeg) * gradR[0];
  a.rightLooking = cross < 0;
  a.azimuthPerSecond = 1.0 / gt;
  a.centreTime = c0.time;
  a.centreRange = c0.slantRange;
  a.derived = true;
  a.planeWaveErrorM = planeWaveRangeError(halfWidth, c0.slantRange);
  const double limit = a.maxPlaneWaveErrorPx * a.rangeSpacingM;
  a.exact = a.mode == "exact" || (a.mode == "auto" && a.planeWaveErrorM > limit);
  a.geometryNote = concat(
      orbitNote(a), " against a limit of ", limit, " m (", a.maxPlaneWaveErrorPx, " range pixel)",
      a.mode == "auto" ? "" : concat(", geometry forced to ", a.mode));
}

void chooseGeometry(Acquisition& a, bool exact, const std::string& why) {
  if (!a.orbit || a.mode != "auto") return;
  a.exact = exact;
  a.geometryNote = concat(orbitNote(a), "; ", why);
}

void applyAcquisition(const Acquisition& a, json& sensor) {
  if (!a.derived) return;
  sensor["incidence_deg"] = a.incidenceDeg;
  sensor["heading_deg"] = a.headingDeg;
  sensor["look"] = a.rightLooking ? "right" : "left";
}

std::string roughnessBandFor(const json& sensor) {
  if (sensor.contains("band")) return sensor["band"].get<std::string>();
  if (!sensor.contains("wavelength_m")) return "X";
  const double lambda = sensor["wavelength_m"].get<double>();
  std::string best = "X";
  double bestRatio = INFINITY;
  for (const auto& band : roughness::standardBands()) {
    const double ratio = std::abs(std::log(band.wavelengthM / lambda));
    if (ratio < bestRatio) bestRatio = ratio, best = band.name;
  }
  return best;
}

TriangleMesh warpForExactGeometry(const Acquisition& a, const TriangleMesh& mesh) {
  if (!a.exact) return mesh;
  const EcefFromMap ecef{Crs::fromWkt(a.crsWkt)};
  const PlaneWaveGrid g = planeWave(a);
  const Vec3d f = g.azimuthDirection(), u = g.toSensor();
  const double ac = dot(f, a.centre), rc = -dot(u, a.centre);
  TriangleMesh out = mesh;
  for (auto& p : out.vertices) {
    const ZeroDopplerSolution s = a.orbit->zeroDoppler(ecef(p), a.centreTime);
    const double exactA = ac + (s.time - a.centreTime) * a.azimuthPerSecond;
    const double exactR = rc + (s.slantRange - a.centreRange);
    const double da = exactA - dot(f, p), dr = exactR + dot(u, p);
    for (int k = 0; k < 3; ++k) p[k] += da * f[k] - dr * u[k];
  }
  return out;
}

std::string writeProducts(const fs::path& out, const fs::path& cloudPath, const Acquisition& a,
                          double resolutionM, const std::string& sceneCrs) {
  const json metadata = readJsonFile((out / "sar" / "metadata.json").string());
  const ExrImage image = readExr(out / "sar" / "image.exr");
  const json& grid = metadata.at("grid");
  const json& sensor = metadata.at("sensor");
  PlaneWaveGrid g;
  g.rows = grid.at("rows");
  g.cols = grid.at("cols");
  g.azimuthSpacing = grid.at("azimuth_spacing_m");
  g.rangeSpacing = grid.at("range_spacing_m");
  g.azimuth0 = grid.at("azimuth0_m");
  g.range0 = grid.at("range0_m");
  g.incidenceDeg = sensor.at("incidence_deg");
  g.headingDeg = sensor.at("heading_deg");
  g.rightLooking = sensor.value("look", std::string("right")) != "left";
  g.groundRange = sensor.value("range", std::string("slant")) == "ground";

  // The map grid in the cloud's own CRS and units, over the cloud's extent.
  ReadOptions read;
  if (!sceneCrs.empty()) read.crsOverride = Crs::fromUserString(sceneCrs);
  const PointCloud cloud = readPointCloud(cloudPath, read);
  const RasterF dtm = readRasterF(out / "dtm.tif");  // metric
  const double hf = cloud.crs.horizontalToMetre();
  const auto [minX, minY, maxX, maxY] = xyBounds(cloud);
  const double cellM = resolutionM > 0 ? resolutionM : dtm.transform.cellWidth();
  const double cell = cellM / hf;
  const double x0 = std::floor(minX / cell) * cell, y1 = std::ceil(maxY / cell) * cell;
  const int cols = std::max(1, int(std::ceil((maxX - x0) / cell)));
  const int rows = std::max(1, int(std::ceil((y1 - minY) / cell)));
  const float nan = std::numeric_limits<float>::quiet_NaN();
  RasterF heights(cols, rows, nan);  // terrain height in metres under each map cell
  heights.transform = GeoTransform::northUp(x0, y1, cell);
  heights.crsWkt = cloud.crs.wkt();
  heights.nodata = nan;
  for (int r = 0; r < rows; ++r)
    for (int c = 0; c < cols; ++c) {
      const auto h = sampleBilinear(dtm, heights.transform.worldX(c + 0.5, r + 0.5) * hf,
                                    heights.transform.worldY(c + 0.5, r + 0.5) * hf);
      if (h) heights.at(c, r) = float(*h);
    }
  const std::vector<float>& intensity = image.channel("intensity");
  std::vector<float> db(intensity.size());
  for (std::size_t i = 0; i < db.size(); ++i)
    db[i] = intensity[i] > 0 ? float(10.0 * std::log10(intensity[i])) : nan;
  const auto layers = geocodeLayers(g,
                                    {{"backscatter_db", &db, true},
                                     {"layover", &image.channel("layover"), false},
                                     {"shadow", &image.channel("shadow"), false}},
                                    heights, 1.0, hf);
  ensureDirectory(out / "products");
  writeGeoTiff(out / "products" / "geocoded.tif",
               std::vector<const RasterF*>{&layers[0], &layers[1], &layers[2]},
               {"backscatter (beta0 dB)", "layover share", "shadow share"});

  // Radar-geometry axes and corner coordinates.
  json radar;
  radar["rows"] = g.rows;
  radar["cols"] = g.cols;
  radar["geometry"] = a.geometryNote;
  radar["azimuth_axis"] = {{"first_m", g.azimuth0}, {"spacing_m", g.azimuthSpacing}};
  radar["range_axis"] = {{"kind", g.groundRange ? "ground" : "slant"},
                         {"first_offset_m", g.range0},
                         {"spacing_m", g.rangeSpacing}};
  if (a.orbit) {
    const Vec3d f = g.azimuthDirection(), u = g.toSensor();
    const double ac = dot(f, a.centre), rc = -dot(u, a.centre);
    radar["azimuth_axis"]["epoch"] = a.orbit->epochUtc();
    radar["azimuth_axis"]["first_time_s"] = a.centreTime + (g.azimuth0 - ac) / a.azimuthPerSecond;
    radar["azimuth_axis"]["time_spacing_s"] = g.azimuthSpacing / a.azimuthPerSecond;
    if (!g.groundRange) radar["range_axis"]["first_slant_range_m"] = a.centreRange + (g.range0 - rc);
  }
  const std::string metricWkt = a.crsWkt.empty() ? dtm.crsWkt : a.crsWkt;
  const Crs metric = metricWkt.empty() ? Crs() : Crs::fromWkt(metricWkt);
  json corners = json::array();
  for (auto [row, col] : {std::pair{0, 0}, {0, g.cols - 1}, {g.rows - 1, 0}, {g.rows - 1, g.cols - 1}}) {
    auto xy = mapFromRadarOnDtm(g, row, col, dtm);
    if (!xy) xy = g.mapFromRadar(row, col, a.centre[2]);
    json corner = {{"row", row}, {"col", col}, {"x", (*xy)[0] / hf}, {"y", (*xy)[1] / hf}};
    if (!metric.empty()) {
      const auto ll = metric.geodeticFromNative((*xy)[0], (*xy)[1]);
      corner["latitude_deg"] = ll[0];
      corner["longitude_deg"] = ll[1];
    }
    corners.push_back(corner);
  }
  radar["corners"] = corners;
  radar["crs"] = cloud.crs.name();
  writeFileAtomic(out / "products" / "radar.json", radar.dump(2) + "\n");
  return concat("geocoded ", cols, " x ", rows, " cells of ", cellM, " m in ",
                cloud.crs.empty() ? std::string("no CRS") : cloud.crs.name());
}

}  // namespace lisar::pipeline
