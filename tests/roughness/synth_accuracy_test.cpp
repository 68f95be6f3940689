// Accuracy against the synthetic city's truth (lisar synth): per truth region, sigma_h, the
// multi-return share and the canopy height. Prints a per-class table (docs/notes/issue-5.md).
#include <algorithm>
#include <cmath>
#include <cstdio>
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
  so.extent = 200.0;
  so.seed = 1;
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
  const RoughnessResult plane = estimateRoughness(cloud, &dtm, o);
  o.detrendTileM = 2.0;  // pitched roofs: one plane per 2 m tile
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

  std::map<std::string, Tally> sigmaTally, tiledTally;
  int shareChecked = 0, shareWithin = 0, canopyChecked = 0, canopyWithin = 0;
  double worstShare = 0, worstCanopy = 0;
  for (std::size_t r = 0; r < plane.regions.size(); ++r) {
    const int id = std::stoi(plane.regions[r].id);
    const SynthRegion& truth = city.region(id);
    const RegionStats& s = plane.stats[r];
    const RegionStats& t = tiled.stats[r];
    ASSERT_TRUE(s.estimated) << truth.name;
    if (truth.roughness >= 2 * so.rangeNoise) {
      const double tol = std::max(0.1 * truth.roughness, 0.01);
      for (auto* pair : {&sigmaTally, &tiledTally}) {
        const double est = pair == &sigmaTally ? s.sigmaH : t.sigmaH;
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
  std::printf("  %-16s %9s %14s %12s %14s %12s\n", "class", "eligible", "plane: within",
              "worst", "2 m tiles: in", "worst");
  for (const auto& [name, tally] : sigmaTally)
    std::printf("  %-16s %9d %14d %11.1f%% %14d %11.1f%%\n", name.c_str(), tally.eligible,
                tally.within, 100 * tally.worst, tiledTally[name].within,
                100 * tiledTally[name].worst);
  std::printf("multi-return share within 0.05: %d of %d regions (worst %.3f)\n", shareWithin,
              shareChecked, worstShare);
  std::printf("canopy height within 10%%: %d of %d canopy regions (worst %.1f%%)\n", canopyWithin,
              canopyChecked, 100 * worstCanopy);

  // What holds (measured on this seed; see docs/notes/issue-5.md):
  for (const char* cls : {"road", "ground", "water"}) {
    if (sigmaTally.count(cls)) {
      EXPECT_EQ(sigmaTally[cls].within, sigmaTally[cls].eligible) << cls;
    }
  }
  EXPECT_EQ(tiledTally["building"].within, tiledTally["building"].eligible);  // with 2 m tiles
  EXPECT_LE(sigmaTally["high_vegetation"].worst, 0.3);  // canopy surface: within 30%
  EXPECT_EQ(shareWithin, shareChecked);
  EXPECT_GT(canopyChecked, 0);
  EXPECT_EQ(canopyWithin, canopyChecked);  // deterministic scene: worst 9.0% on seed 1
}

}  // namespace
}  // namespace lisar::roughness
