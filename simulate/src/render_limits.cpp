#include "lisar/simulate/render_limits.hpp"

#include <algorithm>
#include <cmath>

#include "lisar/core/error.hpp"
#include "lisar/core/memory.hpp"

namespace lisar {

RenderCost estimateRenderCost(const TriangleMesh& mesh, const SensorConfig& sensor) {
  const SarGeometry g(sensor);
  const int k = sensor.oversampling;
  const double da = sensor.azimuthSpacingM, dr = sensor.rangeSpacingM, s = g.rangeScale;
  // The renderer's elevation spacing: k samples per range cell on ground (tan) and walls (cot),
  // at most 16 k on the ground.
  const double slantSpacing = dr / s, tanT = std::tan(g.theta), cotT = 1.0 / tanT;
  double dy = slantSpacing / (k * std::max(tanT, cotT));
  dy = std::max(dy, slantSpacing * cotT / (16.0 * k));
  double lowest = INFINITY;
  for (const auto& v : mesh.vertices) lowest = std::min(lowest, v[2]);
  const double plane = sensor.groundHeightM.value_or(lowest);
  double xMin = INFINITY, xMax = -INFINITY, yMin = INFINITY, yMax = -INFINITY;
  double rMin = INFINITY, rMax = -INFINITY;
  for (std::size_t i = 0; i < mesh.vertices.size(); ++i) {
    const auto& v = mesh.vertices[i];
    const double ground =
        i < mesh.groundZ.size() && std::isfinite(mesh.groundZ[i]) ? mesh.groundZ[i] : plane;
    for (int m = 0; m < (sensor.doubleBounce ? 2 : 1); ++m) {
      const Vec3 p{v[0], v[1], m == 1 ? 2 * ground - v[2] : v[2]};
      const double x = g.azimuth(p), y = g.elevation(p), d = g.slantRange(p);
      const double foot = d + std::cos(g.theta) * (p[2] - ground);
      xMin = std::min(xMin, x), xMax = std::max(xMax, x);
      yMin = std::min(yMin, y), yMax = std::max(yMax, y);
      rMin = std::min({rMin, s * d, m == 1 ? s * foot : s * d});
      rMax = std::max({rMax, s * d, m == 1 ? s * foot : s * d});
    }
  }
  RenderCost cost;
  if (sensor.rows) {
    cost.gridRows = *sensor.rows;
    cost.gridCols = *sensor.cols;
  } else if (mesh.vertices.empty()) {
    cost.gridRows = cost.gridCols = 1;
  } else {
    cost.gridRows = std::floor((xMax - xMin) / da) + 1;
    cost.gridCols = std::floor((rMax - rMin) / dr) + 1;
  }
  cost.viewCols = cost.gridRows * k;
  cost.viewRows = mesh.vertices.empty() ? 1 : std::max(1.0, std::ceil((yMax - yMin) / dy));
  return cost;
}

double largestIncidenceWithinLimit(const TriangleMesh& mesh, const SensorConfig& sensor) {
  SensorConfig probe = sensor;
  auto fits = [&](double deg) {
    probe.incidenceDeg = deg;
    const RenderCost cost = estimateRenderCost(mesh, probe);
    return cost.samples() <= cost.sampleLimit();
  };
  // The count falls from grazing towards 45 deg; search (45, 89.999] in 0.001 deg steps.
  if (!fits(45.0)) return 0;
  long lo = 45000, hi = 89999;  // thousandths of a degree; fits(lo) holds
  if (fits(hi / 1000.0)) return hi / 1000.0;
  while (hi - lo > 1) {
    const long mid = (lo + hi) / 2;
    (fits(mid / 1000.0) ? lo : hi) = mid;
  }
  return lo / 1000.0;
}

void checkRenderCost(const TriangleMesh& mesh, const SensorConfig& sensor) {
  const RenderCost cost = estimateRenderCost(mesh, sensor);
  if (!(cost.samples() <= cost.sampleLimit())) {
    const double largest = largestIncidenceWithinLimit(mesh, sensor);
    throw Error(concat(
        "simulate: at incidence ", sensor.incidenceDeg, " deg the sensor view needs ",
        cost.viewCols, " x ", cost.viewRows, " = ", cost.samples(),
        " samples, more than the limit of ", cost.sampleLimit(), " (", kMaxSamplesPerPixel,
        " per pixel or ", kMinSampleBudget, " in all)",
        " (the elevation sampling grows with tan(incidence) near grazing); ",
        largest > 0 ? concat("the largest incidence that fits this scene is ", largest, " deg; ")
                    : std::string(),
        "or coarsen azimuth_spacing_m / range_spacing_m or lower oversampling (",
        sensor.oversampling, ")"));
  }
  // Beyond the renderer's own cell limit (2^28 cells) its message says what to change.
  if (cost.gridRows * cost.gridCols > double(1 << 28)) return;
  requireMemory(cost.bytes(),
                concat("simulate: an image of ", cost.gridRows, " x ", cost.gridCols, " pixels"),
                "coarsen azimuth_spacing_m / range_spacing_m or give a smaller grid (rows, cols)");
}

}  // namespace lisar
