#pragma once
// The sensor file (JSON) and the plane-wave SAR geometry derived from it (DESIGN.md, "SAR
// geometry"): azimuth f = (sin psi, cos psi, 0), horizontal look l, u = -sin(theta) l + cos(theta)
// z from the ground to the sensor; azimuth a = f.P, slant range r = -u.P (R0 = 0).
#include <array>
#include <cstdint>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

namespace lisar {

// sigma0(theta_l) = k cos^b(theta_l) + s cos^(1/r)(theta_l); `dominant` is the share of the power
// carried by a dominant (coherent) scatterer in speckle (0: Rayleigh, > 0: Rician).
struct SarMaterial {
  double k = 0.1;  // diffuse weight (linear; 0.1 = -10 dB)
  double b = 1.0;  // diffuse exponent
  double s = 0.0;  // specular weight
  double r = 0.1;  // specular roughness: exponent 1/r (small r: a narrow lobe)
  double dominant = 0.0;
  double sigma0(double cosLocalIncidence) const;
  double specular(double cosHalfAngle) const;  // s cos^(1/r)
};

enum class LookSide { Right, Left };
enum class RangeAxis { Slant, Ground };

// Every key of the sensor file, with its default. Ranges are checked by parseSensor.
struct SensorConfig {
  double incidenceDeg = 35.0;          // incidence_deg, required, 0 < theta < 90
  double headingDeg = 0.0;             // heading_deg, flight direction clockwise from north
  LookSide look = LookSide::Right;     // look: "right" | "left"
  std::string band = "X";              // band: X C S L P (sets wavelength_m) ...
  double wavelengthM = 0.031;          // ... or wavelength_m directly (not both)
  double azimuthSpacingM = 1.0;        // azimuth_spacing_m > 0
  double rangeSpacingM = 1.0;          // range_spacing_m > 0 (slant or ground metres, see `range`)
  RangeAxis range = RangeAxis::Slant;  // range: "slant" | "ground" (column axis = -u.P / sin theta)
  int looks = 1;                       // looks: 1..10000 averaged speckle looks
  std::uint64_t seed = 0;              // seed of the counter-based speckle RNG
  int oversampling = 2;      // oversampling k: sensor-view samples per pixel and axis, 1..64
  bool doubleBounce = true;  // double_bounce with the ground plane (image method)
  bool speckle = true;       // speckle
  bool psf = false;          // psf: sinc impulse response around strong pixels
  bool shadow = true;        // shadow: the shadow layer (false skips its pass: layer all 0)
  // shadow_method: "gaps" finds the radar shadow on the CPU from the visible pass alone (range
  // intervals of an azimuth line that no visible sample covers, between two visible samples
  // whose range step no continuous surface can make); "peel" draws a second GL pass (the nearest
  // front-facing surface behind the visible one marks its range as occluded).
  std::string shadowMethod = "gaps";
  std::vector<SarMaterial> materials{SarMaterial{}};  // materials (face property `material`)
  // Multi-bounce scattering (docs/notes/issue-15.md). max_bounces 1..5 (1 = single bounce only,
  // as double_bounce false); bounce_method "mirror" (the ground image method, double bounce
  // only), "traced" (specular paths followed with Embree from the rasterised first hits) or
  // "auto" (traced when the mesh has facing steep surfaces within a bounce's reach, or when
  // max_bounces > 2; mirror otherwise); summation "incoherent" (powers add; a path and its
  // reciprocal order give 2x) or "coherent" (complex amplitudes with the two-way phase 4 pi r /
  // lambda: the equal-length reciprocal orders add in phase, 4x, and the cell's coherent sum is
  // the dominant share C of the speckle model).
  int maxBounces = 2;
  std::string bounceMethod = "mirror";
  std::string summation = "incoherent";
  // Bounce levels modelled: max_bounces, or 1 when double_bounce is off.
  int bounces() const { return doubleBounce ? maxBounces : 1; }
  // Extra keys (documented in docs/notes/issue-7.md):
  std::optional<double> groundHeightM;  // ground_height_m: mirror plane (default: lowest vertex)
  double groundToleranceM = 0.05;       // ground_tolerance_m: faces this close to it are ground
  int groundMaterial = 0;               // ground_material: material of the mirror ground
  // origin_m [x, y, z]: the point subtracted (in double) from every vertex before the float32
  // conversion for the GPU (default: the mean of the vertices). Tiles of one city given the same
  // origin and grids on one lattice render their shared triangles to bit-identical samples.
  std::optional<std::array<double, 3>> originM;
  // Explicit grid (all four or none): rows, cols, azimuth0_m, range0_m (pixel (0,0) centre).
  std::optional<int> rows, cols;
  std::optional<double> azimuth0M, range0M;
  // Impulse response: pixels above psf_threshold (linear intensity) spread with sinc^2 of the
  // given resolutions (default 1.5 x spacing) over +-psf_half_width pixels, optional Hamming
  // window.
  double psfThreshold = 1.0;
  std::optional<double> azimuthResolutionM, rangeResolutionM;
  int psfHalfWidth = 8;
  std::string psfWindow = "none";  // "none" | "hamming"
  // psf_position: "subpixel" centres each strong pixel's response at the power-weighted mean
  // position of its returns within the cell (the renderer's exact ranges and azimuths);
  // "pixel" at the cell centre (whole-pixel offsets, the response of earlier versions).
  std::string psfPosition = "subpixel";

  nlohmann::json toJson() const;
};

// Parses and validates; `context` (the file name) starts every error message.
SensorConfig parseSensor(const nlohmann::json& json, const std::string& context);
SensorConfig readSensorFile(const std::string& path);

using Vec3 = std::array<double, 3>;

// The plane-wave geometry of a sensor configuration.
struct SarGeometry {
  double theta = 0;       // incidence, radians
  Vec3 f{};               // azimuth (flight) direction
  Vec3 l{};               // horizontal look direction
  Vec3 u{};               // unit vector from the ground to the sensor
  Vec3 e{};               // elevation cos(theta) l + sin(theta) z, perpendicular to f and u
  double rangeScale = 1;  // column coordinate = rangeScale * (-u.P): 1 slant, 1/sin(theta) ground

  explicit SarGeometry(const SensorConfig& sensor);
  double azimuth(const Vec3& p) const { return f[0] * p[0] + f[1] * p[1] + f[2] * p[2]; }
  double slantRange(const Vec3& p) const { return -(u[0] * p[0] + u[1] * p[1] + u[2] * p[2]); }
  double rangeCoord(const Vec3& p) const { return rangeScale * slantRange(p); }
  double elevation(const Vec3& p) const { return e[0] * p[0] + e[1] * p[1] + e[2] * p[2]; }
};

}  // namespace lisar
