#pragma once
// Radar bands, the Rayleigh / Fraunhofer smoothness criteria, and the documented mapping from a
// region's roughness class to the renderer's material parameters.
#include <array>
#include <cstdint>
#include <string>
#include <vector>

namespace lisar::roughness {

struct Band {
  std::string name;    // "X", "C", "S", "L", "P"
  double wavelengthM;  // X 0.031, C 0.056, S 0.094, L 0.235, P 0.69
};

// The five standard bands in the order X, C, S, L, P.
const std::vector<Band>& standardBands();
// Parses "X,C,S" (case-insensitive, no duplicates); an unknown name is a lisar::Error naming it.
std::vector<Band> parseBands(const std::string& list);

// Checks 0 < incidence < 90 degrees (a lisar::Error naming the value otherwise).
void validateIncidence(double incidenceDeg);

// Roughness class of a surface at one band. Codes are the values of the class_<band> rasters
// (0 is nodata: no estimate for the region).
enum class SurfaceClass : std::uint8_t {
  None = 0,             // not estimated (no or too few points)
  Smooth = 1,           // sigma_h < lambda / (32 cos theta)   (Fraunhofer)
  Intermediate = 2,     // between the two criteria
  Rough = 3,            // sigma_h > lambda / (8 cos theta)    (Rayleigh)
  BelowNoiseFloor = 4,  // sigma_h <= the LiDAR noise floor: the class is not determined
};
const char* surfaceClassName(SurfaceClass c);  // "none", "smooth", "intermediate", ...

struct BandThresholds {
  double smoothBelowM;  // Fraunhofer: lambda / (32 cos theta)
  double roughAboveM;   // Rayleigh:   lambda / (8 cos theta)
};
BandThresholds bandThresholds(const Band& band, double incidenceDeg);

// Class of an RMS height sigma at a band, from sigma alone (no noise-floor test).
SurfaceClass classifySigma(double sigmaM, const BandThresholds& thresholds);

// Renderer material: sigma0(theta_l) = k cos^b(theta_l) + s cos^(1/r)(theta_l); dominant is the
// speckle dominant-scatterer fraction m in [0, 1]. The JSON form {"k","b","s","r","dominant"} is
// the renderer's sensor-file `materials` entry.
struct Material {
  std::string name;
  double k, b, s, r, dominant;
};

// The roughness materials, indexed by material id (the material_<band> raster values):
//   0 no_estimate   region without a roughness estimate: the intermediate parameters
//   1 smooth        specular: weak diffuse, strong narrow lobe, mostly coherent speckle
//   2 intermediate  both terms, a wide specular lobe, some coherent power
//   3 rough         Lambert-like diffuse only, fully developed speckle
//   4 vegetation    volume scattering (vegetated regions at every band): flat diffuse, no lobe
// These are plausible physical defaults (not calibrated against real sigma0): a smooth surface
// reflects away from a monostatic sensor except at normal incidence, a rough one scatters back
// diffusely with Rayleigh speckle.
const std::vector<Material>& roughnessMaterials();
// The table with overrides from a JSON file (`lisar roughness --materials FILE`): an object keyed
// by material name, each value an object with any of "k", "b", "s", "r", "dominant", e.g.
// {"smooth": {"k": 0.02}, "vegetation": {"dominant": 0.1}}; the rest keep their defaults.
// Unknown names or keys, wrong types and values out of range (k, s >= 0; b, r > 0; dominant in
// [0, 1]) are errors naming the file and the key.
std::vector<Material> readMaterialOverrides(const std::string& path);
enum MaterialId : int {
  kMaterialNoEstimate = 0,
  kMaterialSmooth = 1,
  kMaterialIntermediate = 2,
  kMaterialRough = 3,
  kMaterialVegetation = 4
};
// Material of a region at a band: vegetation wins; otherwise by the class of sigma_h (a region
// below the noise floor takes the class its sigma_h gives, the best estimate there is).
int materialFor(bool estimated, bool vegetated, SurfaceClass sigmaClass);

}  // namespace lisar::roughness
