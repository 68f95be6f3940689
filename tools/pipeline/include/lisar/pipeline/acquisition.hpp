#pragma once
// The acquisition geometry of a `lisar run` scene: the sensor given as incidence, heading and look
// side (the sensor object), as a pass direction (ascending/descending: the heading of a
// sun-synchronous orbit at the scene's latitude), or as orbit state vectors (ECEF, UTC). With
// state vectors the scene centre's zero-Doppler solution gives incidence, heading and look side;
// the plane-wave model is kept while its wavefront error d^2/(2R) across the scene stays below
// max_plane_wave_error_px range pixels, else every mesh vertex is moved to its exact
// range-Doppler position (warpForExactGeometry) before rendering. geometryNote says which, why.
#include <filesystem>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>

#include "lisar/mesh/triangle_mesh.hpp"
#include "lisar/simulate/orbit.hpp"

namespace lisar::pipeline {

nlohmann::json defaultAcquisition();

struct Acquisition {
  // From the sensor object (or derived below).
  double incidenceDeg = 35, headingDeg = 0;
  bool rightLooking = true;
  double rangeSpacingM = 1;
  std::string pass;  // "", "ascending", "descending"
  double inclinationDeg = 98.2;
  std::optional<Orbit> orbit;
  std::string mode = "auto";  // auto | plane_wave | exact
  double maxPlaneWaveErrorPx = 0.1;
  // Resolved once the cloud is known.
  bool derived = false;     // incidence/heading/look derived from pass or orbit
  bool exact = false;       // vertices warped to exact range-Doppler geometry
  double planeWaveErrorM = 0;
  double centreTime = 0, centreRange = 0;  // zero-Doppler of the scene centre (orbit only)
  double azimuthPerSecond = 0;             // metres of azimuth coordinate per second (orbit)
  std::array<double, 3> centre{};          // scene centre, mesh frame (metric CRS)
  double halfWidthM = 0;                   // half the cloud's horizontal diagonal (m)
  double heightRangeM = 0;                 // max z - min z of the cloud (m)
  std::string crsWkt;                      // the metric CRS of the mesh frame
  std::string geometryNote;
};

Acquisition parseAcquisition(const nlohmann::json& acquisition, const nlohmann::json& sensor);
// Reads the cloud's extent and CRS, derives the geometry, decides plane wave or exact.
void resolveAcquisition(Acquisition& acquisition, const std::filesystem::path& cloud,
                        const nlohmann::json& scene);
// Overrides the plane-wave / exact decision (the target-error mode); only with an orbit and
// geometry "auto". `why` ends the geometry note.
void chooseGeometry(Acquisition& acquisition, bool exact, const std::string& why);
// Writes the derived incidence, heading and look side into a sensor object.
void applyAcquisition(const Acquisition& acquisition, nlohmann::json& sensor);
// The roughness band whose materials the renderer uses: `band`, or the nearest to wavelength_m.
std::string roughnessBandFor(const nlohmann::json& sensor);
// Exact geometry: each vertex moved so that its plane-wave azimuth and range are its exact
// zero-Doppler azimuth (scaled time) and slant range; the mesh itself when !exact.
TriangleMesh warpForExactGeometry(const Acquisition& acquisition, const TriangleMesh& mesh);

// The products stage: products/geocoded.tif and products/radar.json; returns the summary note.
// sceneCrs: the scene's `crs` key, for a cloud whose file has none (as the chain read it).
std::string writeProducts(const std::filesystem::path& out, const std::filesystem::path& cloud,
                          const Acquisition& acquisition, double resolutionM,
                          const std::string& sceneCrs = "");

}  // namespace lisar::pipeline
