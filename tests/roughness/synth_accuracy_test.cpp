// Accuracy against the synthetic city's truth (lisar synth): per truth region, sigma_h, the
// multi-return share and the canopy height, with the default options (automatic detrending:
// a plane or an envelope of planes per region, canopy surface in vegetated regions). Asserts
// the criteria and prints a per-class table beside two fixed detrendings (one plane per
// region, 2 m tiles) for comparison (docs/notes/issue-5.md). LISAR_VERBOSE=1 prints every
// eligible region; LISAR_SYNTH_SEED=N runs another seed, LISAR_SYNTH_EXTENT=M another size (m),
// LISAR_SYNTH_DENSITY=P another pulse density (pulses/m^2).
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <map>

#include "lisar/core/progress.hpp"
#include "lisar/lidar/synth.hpp"
#include "lisar/roughness/estimate.hpp"
#include "test_support.hpp"

namespace lisar::roughness {
namespace {

struct Tally {
  int eligible = 0, within = 0;
  double worst = 0;  // largest relative error among eligible regions
};

double percentile(std::vector<double> v, double p) {
  std::sort(v.begin(), v.end());
  const double pos = p / 100.0 * double(v.size() - 1);
  const std::size_t lo = std::size_t(pos);
  if (lo + 1 >= v.size()) return v.back();
  return v[lo] + (pos - double(lo)) * (v[lo + 1] - v[lo]);
}

TEST(RoughnessSynthAccuracy, SigmaShareAndCanopyAgainstTheTruth) {
  Progress::setQuiet(true);
  SynthOptions so;
  so.extent = std::getenv("LISAR_SYNTH_EXTENT") ? std::atof(std::getenv("LISAR_SYNTH_EXTENT")) : 200.0;
  so.density = std::getenv("LISAR_SYNTH_DENSITY") ? std::atof(std::getenv("LISAR_SYNTH_DENSITY")) : 10.0;
  so.seed = std::getenv("LISAR_SYNTH_SEED") ? std::strtoull(std::getenv("LISAR_SYNTH_SEED"), nullptr, 10) : 1;
  const bool defaultCity = so.seed == 1 && so.extent == 200.0 && so.density == 10.0;
  const SyntheticCity city = generateCity(so);
  const PointCloud cloud = scanCityToCloud(city);
  const RasterF dtm = city.dtm();
  Raster<std::int32_t> labels = city.regionRaster();
  for (auto& v : labels.values)
    if (v <= 0) v = -1;

  EstimateOptions o;
  o.regions.kind = RegionKind::Labels;
  o.labels = labels;
  o.rangeNoiseM = so.rangeNoise;
  const RoughnessResult plane = estimateRoughness(cloud, &dtm, o);  // the default: automatic
  EstimateOptions fixedPlane = o;
  fixedPlane.maxPlanes = 1;  // one plane per region
  const RoughnessResult one = estimateRoughness(cloud, &dtm, fixedPlane);
  o.detrendTileM = 2.0;  // one plane per 2 m tile
  const RoughnessResult tiled = estimateRoughness(cloud, &dtm, o);
  ASSERT_EQ(plane.regions.size(), city.regions().size());

  // Truth multi-return share per region: first returns by the true region of the surface hit.
  const ExtraDimension* regionId = cloud.findExtra("region_id");
  ASSERT_NE(regionId, nullptr);
  std::map<int, std::pair<double, double>> shareTruth;  // id -> (first returns, multi)
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    if (cloud.returnNumber[i] != 1) continue;
    auto& [firsts, multi] = shareTruth[int(regionId->values[i])];
    firsts += 1;
    multi += cloud.numberOfReturns[i] > 1;
  }
  // Truth canopy height: 95th percentile of DSM - DTM over the region's truth cells.
  const RasterF dsm = city.dsm();
  std::map<int, std::vector<double>> canopyCells;
  for (std::size_t c = 0; c < labels.values.size(); ++c)
    if (labels.values[c] > 0) canopyCells[labels.values[c]].push_back(dsm.values[c] - dtm.values[c]);

  std::map<std::string, Tally> sigmaTally, oneTally, tiledTally;
  int shareChecked = 0, shareWithin = 0, canopyChecked = 0, canopyWithin = 0;
  double worstShare = 0, worstCanopy = 0;
  for (std::size_t r = 0; r < plane.regions.size(); ++r) {
    const int id = std::stoi(plane.regions[r].id);
    const SynthRegion& truth = city.region(id);
    const RegionStats& s = plane.stats[r];
    const RegionStats& t = tiled.stats[r];
    ASSERT_TRUE(s.estimated) << truth.name;
    if (std::getenv("LISAR_VERBOSE") && truth.roughness >= 2 * so.rangeNoise)
      std::printf("REG %-16s %-14s truth %8.4f est %8.4f (%+6.1f%%) tiled %8.4f planes %d env %d "
                  "n %llu clip %llu share %.3f canopy %.2f\n",
                  truth.className.c_str(), truth.name.c_str(), truth.roughness, s.sigmaH,
                  100 * (s.sigmaH - truth.roughness) / truth.roughness, t.sigmaH, s.detrendPlanes,
                  s.envelope, (unsigned long long)s.surfacePoints,
                  (unsigned long long)s.clippedPoints, s.multiReturnShare, s.canopyHeight);
    if (std::getenv("LISAR_VERBOSE") && truth.roughness >= 2 * so.rangeNoise)
      for (const SynthBuilding& b : city.buildings())
        if (b.regionId == id)
          std::printf("    %s roof %s pitch %.1f eave %.1f top %.1f\n", b.kind.c_str(),
                      b.roofType.c_str(), b.pitchDeg, b.eaveZ - b.groundZ, b.topZ - b.groundZ);
    if (truth.roughness >= 2 * so.rangeNoise) {
      const double tol = std::max(0.1 * truth.roughness, 0.01);
      for (auto* pair : {&sigmaTally, &oneTally, &tiledTally}) {
        const double est = pair == &sigmaTally ? s.sigmaH
                           : pair == &oneTally ? one.stats[r].sigmaH
                                               : t.sigmaH;
        Tally& tally = (*pair)[truth.className];
        ++tally.eligible;
        tally.within += std::abs(est - truth.roughness) <= tol;
        tally.worst = std::max(tally.worst, std::abs(est - truth.roughness) / truth.roughness);
      }
    }
    const auto it = shareTruth.find(id);
    if (it != shareTruth.end() && it->second.first >= 50) {
      const double share = it->second.second / it->second.first;
      ++shareChecked;
      shareWithin += std::abs(s.multiReturnShare - share) <= 0.05;
      worstShare = std::max(worstShare, std::abs(s.multiReturnShare - share));
    }
    if (truth.material == SynthMaterial::Foliage) {
      ASSERT_TRUE(s.vegetated) << truth.name;
      const double canopyTruth = percentile(canopyCells[id], 95.0);
      ++canopyChecked;
      const double err = std::abs(s.canopyHeight - canopyTruth) / canopyTruth;
      canopyWithin += err <= 0.1;
      worstCanopy = std::max(worstCanopy, err);
    } else if (truth.className == "building" || truth.className == "road") {
      EXPECT_FALSE(s.vegetated) << truth.name;
    }
  }
  std::printf("sigma_h within 10%% (or 1 cm) of the truth, regions with truth >= 2 x noise:\n");
  std::printf("  %-16s %8s %9s %8s %11s %8s %11s %8s\n", "class", "eligible", "default", "worst",
              "one plane", "worst", "2 m tiles", "worst");
  for (const auto& [name, tally] : sigmaTally)
    std::printf("  %-16s %8d %9d %7.1f%% %11d %7.1f%% %11d %7.1f%%\n", name.c_str(),
                tally.eligible, tally.within, 100 * tally.worst, oneTally[name].within,
                100 * oneTally[name].worst, tiledTally[name].within, 100 * tiledTally[name].worst);
  std::printf("multi-return share within 0.05: %d of %d regions (worst %.3f)\n", shareWithin,
              shareChecked, worstShare);
  std::printf("canopy height within 10%%: %d of %d canopy regions (worst %.1f%%)\n", canopyWithin,
              canopyChecked, 100 * worstCanopy);

  // The criteria, every class at once with the default options.
  int eligible = 0;
  for (const auto& [name, tally] : sigmaTally) {
    EXPECT_EQ(tally.within, tally.eligible) << name << ": worst " << 100 * tally.worst << "%";
    eligible += tally.eligible;
  }
  EXPECT_EQ(shareWithin, shareChecked);
  EXPECT_EQ(canopyWithin, canopyChecked);
  // How many regions of each kind the default city (seed 1) holds: the test must not pass
  // vacuously. Other seeds have other layouts (no pitched roof above the noise, fewer regions).
  if (defaultCity) {
    EXPECT_GE(eligible, 15);
    EXPECT_GE(sigmaTally["building"].eligible, 3);  // pitched roofs
    EXPECT_GE(sigmaTally["high_vegetation"].eligible, 3);
    EXPECT_GE(sigmaTally["ground"].eligible, 3);
    EXPECT_GE(shareChecked, 40);
    EXPECT_GE(canopyChecked, 3);
    // What the automatic choice buys: one plane fails the pitched roofs, 2 m tiles the lawns.
    EXPECT_LT(oneTally["building"].within, oneTally["building"].eligible);
    EXPECT_LT(tiledTally["ground"].within, tiledTally["ground"].eligible);
  }
}

}  // namespace
}  // namespace lisar::roughness
