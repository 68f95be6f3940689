#include <chrono>
#include <limits>

#include "lisar/simulate/psf.hpp"
#include "lisar/simulate/render_limits.hpp"
#include "lisar/simulate/renderer.hpp"
#include "lisar/simulate/speckle.hpp"

namespace lisar {

nlohmann::json SarGrid::toJson() const {
  return {{"rows", rows},
          {"cols", cols},
          {"azimuth_spacing_m", azimuthSpacingM},
          {"range_spacing_m", rangeSpacingM},
          {"azimuth0_m", azimuth0M},
          {"range0_m", range0M}};
}

nlohmann::json RenderStats::toJson() const {
  return {{"renderer", renderer},
          {"triangles", triangles},
          {"degenerate_triangles", degenerate},
          {"ground_triangles", groundFaces},
          {"view_samples", {{"azimuth", viewCols}, {"elevation", viewRows}}},
          {"tiles", tiles},
          {"shadow_pass_triangles", shadowTriangles},
          {"mirror_pass_triangles", mirrorTriangles},
          {"energy_outside_grid", energyOutsideGrid},
          {"energy_unsampled", energyUnsampled},
          {"bounce_method", bounceMethod},
          {"bounce_method_reason", bounceReason},
          {"energy_per_bounce", energyPerBounce},
          {"mirror_hidden_samples", mirrorHiddenSamples},
          {"traced_returns", tracedReturns},
          {"seconds",
           {{"prepare", prepareS},
            {"count", countS},
            {"upload", uploadS},
            {"cull", cullS},
            {"render", renderS},
            {"readback", readbackS},
            {"scatter", scatterS},
            {"embree_build", embreeBuildS},
            {"trace", traceS},
            {"post", postS},
            {"total", totalS}}}};
}

void SarImage::allocate(const SarGrid& g) {
  grid = g;
  const std::size_t n = g.cells();
  for (auto* layer : {&intensity, &single, &doubles, &dominant, &shadow, &layover, &count})
    layer->assign(n, 0.f);
  incidence.assign(n, std::numeric_limits<float>::quiet_NaN());
  height.assign(n, std::numeric_limits<float>::quiet_NaN());
}

std::vector<float>* SarImage::bounceLayer(int level) {
  switch (level) {
    case 1:
      return &single;
    case 2:
      return &doubles;
    case 3:
      return &triple;
    case 4:
      return &bounce4;
    case 5:
      return &bounce5;
    default:
      return nullptr;
  }
}

const std::vector<float>* SarImage::bounceLayer(int level) const {
  return const_cast<SarImage*>(this)->bounceLayer(level);
}

SarImage simulate(const TriangleMesh& mesh, const SensorConfig& sensor, SarRenderer& renderer,
                  RenderStats* stats) {
  RenderStats local;
  checkRenderCost(mesh, sensor);  // before anything is allocated or rendered
  SarImage image = renderer.render(mesh, sensor, &local);
  const auto t0 = std::chrono::steady_clock::now();
  if (sensor.psf) {
    PsfOptions o;
    o.threshold = sensor.psfThreshold;
    o.azimuthResolutionPx =
        sensor.azimuthResolutionM.value_or(1.5 * sensor.azimuthSpacingM) / sensor.azimuthSpacingM;
    o.rangeResolutionPx =
        sensor.rangeResolutionM.value_or(1.5 * sensor.rangeSpacingM) / sensor.rangeSpacingM;
    o.halfWidth = sensor.psfHalfWidth;
    o.hamming = sensor.psfWindow == "hamming";
    const std::vector<float> reference = image.intensity;
    const bool subpixel = !image.azimuthOffset.empty();  // the renderer's sub-pixel positions
    applyPsf(image.grid.rows, image.grid.cols, reference, {&image.intensity, &image.dominant}, o,
             subpixel ? &image.azimuthOffset : nullptr, subpixel ? &image.rangeOffset : nullptr);
  }
  if (sensor.speckle) {
    const std::vector<float> total = image.intensity;
    applySpeckle(total, image.dominant, sensor.looks, sensor.seed, image.intensity);
  }
  local.postS = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  local.totalS += local.postS;
  if (stats) *stats = local;
  return image;
}

}  // namespace lisar
