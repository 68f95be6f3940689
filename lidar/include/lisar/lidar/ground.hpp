#pragma once
// Ground filtering: split ground (LAS class 2) from everything else.
//
//   auto  : the file's own class-2 points when there are enough of them (see AutoOptions), else
//           SMRF.
//   class : the file's class-2 points; an error when there are none.
//   smrf  : the simple morphological filter of Pingel, Clarke & McBride (2013), ours, on a
//           minimum-surface raster (lidar/src/ground/smrf.cpp).
//   pmf   : PCL's pcl::ProgressiveMorphologicalFilter (Zhang et al. 2003), for comparison
//           (lidar/src/ground/pmf_pcl.cpp). Slow: O(points x window area) per iteration.
//
// Every length option is in METRES; the filters convert them into the cloud's native units with
// Crs::horizontalToMetre() / verticalToMetre() (autzen is in feet), so the same defaults work on
// any CRS.
//
// Classes written (applyGroundClasses): ground -> 2. A non-ground point keeps its existing class
// when that class is a non-ground one (1, 3-6, 7, 9, ...); a point that was 0 (never classified)
// or 2 (ground before, not ground now) becomes 1 (unclassified). Order and count never change.
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "lisar/lidar/io.hpp"
#include "lisar/lidar/point_cloud.hpp"

namespace lisar {

enum class GroundMethod { Auto, Class, Smrf, Pmf };
GroundMethod groundMethodFromString(const std::string& name);  // throws lisar::Error
std::string toString(GroundMethod method);

// SMRF parameters (PDAL's filters.smrf uses the same names and defaults).
struct SmrfOptions {
  // Cell size of the minimum-surface raster, metres. Smaller resolves more detail but costs
  // memory (one float per cell) and needs the point spacing to be finer than the cell.
  double cell = 1.0;
  // Slope threshold (rise over run, dimensionless): an opening step of radius r flags a cell as
  // an object when it lowers the surface by more than slope * r. Terrain steeper than this is at
  // risk of being cut. A building is only detected when its height exceeds slope * its
  // half-width (0.15 x 100 m = 15 m for a 200 m roof).
  double slope = 0.15;
  // Maximum window RADIUS, metres. The opening removes objects narrower than twice the radius,
  // so this MUST COVER THE LARGEST BUILDING: at least half of its smallest horizontal extent
  // (a 200 m x 200 m roof needs > 100 m). Default 30 m (buildings up to ~60 m across), not
  // PDAL's 18 m: on the synthetic city 18 m leaves its block and courtyard buildings as ground
  // (DTM RMSE under buildings 2.6 m; 0.14 m with 30 m). Larger windows cost time (about
  // radius^2 / 2 raster passes; see squareWindows) and smooth ridges and terrain edges.
  double maxWindow = 30.0;
  // Elevation threshold, metres: a point within threshold + scalar * local slope of the
  // provisional ground surface (bilinear between cell centres) is ground.
  double threshold = 0.5;
  // Elevation scalar (metres per unit of slope): loosens the threshold on steep terrain.
  double scalar = 1.25;
  // Refinement passes (a lisar extension; 0 = Pingel's SMRF exactly): classify again against
  // the per-cell MEAN of the points accepted so far instead of the minimum surface, which sits
  // below rough ground.
  int meanPasses = 0;
  // Square windows (van Herk / Gil-Werman, O(1) per cell and radius) instead of octagons: faster
  // for large windows, but more Type I on the synthetic city (7.5% against 5.7% at 30 m).
  bool squareWindows = false;
  // Low-outlier removal before the morphology (lisar extension, issue 17; 0 = off): a cell whose
  // lowest candidate lies more than lowOutlierDepth metres below the third-lowest filled cell
  // on the ring of radius lowOutlierRing metres around it is dropped from the minimum surface
  // and filled like an empty cell. Why a ring and not the neighbours: a cluster of low points
  // (multipath) narrower than the ring hides each of its cells among the others; the third
  // lowest tolerates two outliers on the ring. Without it, low outliers a few per 1000 points
  // pull the progressive opening down everywhere and every cell becomes an "object" (measured:
  // the whole low-noise scene rejected). Terrain cannot be lower than everything 8 m around it
  // by more than 1 m except in a closed pit narrower than 16 m, which it then loses.
  double lowOutlierDepth = 1.0;
  double lowOutlierRing = 8.0;
  // Object refinement by region growing (lisar extension, issue 17; 0 = off): an object cell
  // with a candidate that the widest opening lowered by 1-5 m becomes terrain again when, in at
  // least two of the 8 directions, the nearest filled cell (within 3 cells) is terrain and,
  // extrapolated along its own slope, meets its lowest point within growStep metres; repeated
  // until nothing changes. The opening cuts
  // convex terrain (terrace lobes, hill tops, crests of steep slopes) although it joins the
  // ground without a step; roofs, crowns and walls stand more than growStep above their
  // neighbours and stay objects. 0.2 m: 0.3-0.5 m did as well on the hard scenes but accepted
  // more meadow on the synthetic city (Type II 12.7 % at 0.3, 9.8 % at 0.2, 8.7 % off).
  double growStep = 0.2;
  // Threads for the raster rows and point blocks (0: all cores). The result does not depend on
  // it (every cell and point is computed the same way).
  int threads = 0;
};

// PCL progressive morphological filter parameters (PCL's names; lengths in metres).
struct PmfOptions {
  double cell = 1.0;            // PCL cell_size
  double maxWindow = 33.0;      // PCL max_window_size: full window WIDTH, metres
  double slope = 1.0;           // PCL slope
  double initialDistance = 0.5; // PCL initial_distance, metres
  double maxDistance = 3.0;     // PCL max_distance, metres
  double base = 2.0;            // window growth base (exponential)
};

struct GroundOptions {
  GroundMethod method = GroundMethod::Auto;
  // false (default, as PDAL): only last and only returns (return == number of returns) are
  // ground candidates; other returns are non-ground. Points without return information (PCD)
  // are all candidates. Noise classes 7 and 18 are never ground candidates.
  bool allReturns = false;
  // auto uses the file's class 2 when at least minClassFraction of the candidates and at least
  // minClassPoints points are class 2.
  double minClassFraction = 0.01;
  std::size_t minClassPoints = 3;
  SmrfOptions smrf;
  PmfOptions pmf;
};

struct GroundResult {
  std::vector<std::uint8_t> isGround;  // one per point, 1 = ground
  GroundMethod methodUsed = GroundMethod::Smrf;
  std::size_t candidates = 0;  // points considered (last/only returns, not noise)
  std::size_t groundCount = 0;
};

// Candidate mask (last/only returns unless allReturns; never noise classes 7/18).
std::vector<std::uint8_t> groundCandidates(const PointCloud& cloud, bool allReturns);

// Runs the chosen method. Throws lisar::Error (message starting "ground: ...") on an empty
// cloud, on --method class without class-2 points, or on a raster too large for memory.
GroundResult classifyGround(const PointCloud& cloud, const GroundOptions& options);

// The filters themselves, on the candidate subset (mask entries 0 are never ground).
std::vector<std::uint8_t> smrfGround(const PointCloud& cloud,
                                     const std::vector<std::uint8_t>& candidates,
                                     const SmrfOptions& options);
std::vector<std::uint8_t> pmfGround(const PointCloud& cloud,
                                    const std::vector<std::uint8_t>& candidates,
                                    const PmfOptions& options);

// Writes classes per the rule at the top of this file (adds the classification array if absent).
void applyGroundClasses(PointCloud& cloud, const std::vector<std::uint8_t>& isGround);

// Sithole & Vosselman (2004) errors of a prediction against a reference, over the points where
// `considered` is 1 (all when empty). Type I: reference ground rejected / reference ground;
// Type II: reference object accepted / reference objects; total: all wrong / all.
struct GroundErrors {
  std::size_t referenceGround = 0, referenceObject = 0;
  std::size_t groundRejected = 0, objectAccepted = 0;
  double typeI() const { return referenceGround ? double(groundRejected) / referenceGround : 0; }
  double typeII() const {
    return referenceObject ? double(objectAccepted) / referenceObject : 0;
  }
  double total() const {
    const std::size_t n = referenceGround + referenceObject;
    return n ? double(groundRejected + objectAccepted) / n : 0;
  }
  // Cohen's kappa of the two-class table (agreement beyond chance; 1 = perfect, 0 = chance).
  double kappa() const {
    const double n = double(referenceGround + referenceObject);
    if (n == 0) return 0;
    const double predictedGround = double(referenceGround - groundRejected + objectAccepted);
    const double observed = 1 - total();
    const double chance = (double(referenceGround) * predictedGround +
                           double(referenceObject) * (n - predictedGround)) /
                          (n * n);
    return chance < 1 ? (observed - chance) / (1 - chance) : 1;
  }
};
GroundErrors compareGround(const std::vector<std::uint8_t>& reference,
                           const std::vector<std::uint8_t>& predicted,
                           const std::vector<std::uint8_t>& considered = {});

// Streaming ground classification of the LAS file `in` into the LAS 1.4 file `out` (every
// point, input order, classes per the rule at the top; the input's scale and offset), read in
// chunks of `chunkPoints`: the same classes as classifyGround + applyGroundClasses on the
// whole cloud, for auto, class and smrf (pmf needs the whole cloud: a lisar::Error). Passes
// over the file: 2 (the minimum surface and the class counts; classify and write), plus one
// per SMRF mean pass. Memory: the rasters and about two chunks. With `compare`, the errors
// against the input's own class 2 are returned too.
struct GroundFileResult {
  GroundMethod methodUsed = GroundMethod::Smrf;
  std::size_t points = 0, candidates = 0, groundCount = 0;
  GroundErrors comparison;  // filled when compare is set
};
GroundFileResult classifyGroundLasFile(const std::filesystem::path& in,
                                       const std::filesystem::path& out,
                                       const GroundOptions& options, const ReadOptions& read = {},
                                       bool compare = false,
                                       std::size_t chunkPoints = std::size_t(1) << 20);

}  // namespace lisar
