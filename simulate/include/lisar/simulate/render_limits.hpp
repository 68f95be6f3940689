#pragma once
// What a render will cost, estimated from the mesh's extent before anything is allocated: the
// sensor-view samples (the elevation spacing of the renderer shrinks as 1 / tan(incidence), so
// near grazing the sample count grows without bound: 89.9999 deg ran for minutes) and the bytes
// of the image layers. simulate() refuses a render beyond the limits with what it would need, the
// largest incidence that fits and the options that make it fit.
#include <algorithm>
#include <string>

#include "lisar/mesh/triangle_mesh.hpp"
#include "lisar/simulate/sensor.hpp"

namespace lisar {

// The sensor-view samples simulate() renders: at most kMaxSamplesPerPixel per image pixel, or
// kMinSampleBudget in all, whichever is more. Near grazing the samples per pixel explode (8000 at
// 89.99 deg, 80000 at 89.999 deg: 335 s for a 100 m city); a large image at any ordinary
// incidence has a few to some tens per pixel. 2e8 samples took 10-20 s on the shared 2-core
// machine (docs/notes/issue-20.md).
constexpr double kMaxSamplesPerPixel = 2048;
constexpr double kMinSampleBudget = 2e8;
// Bytes per image cell while a render runs: 10 float layers and accumulators, the impulse
// response's and the speckle's copies, the sub-pixel offsets, the quicklook and the EXR encoder.
constexpr double kRenderBytesPerCell = 72.0;

struct RenderCost {
  double gridRows = 0, gridCols = 0;  // the image
  double viewCols = 0, viewRows = 0;  // sensor-view samples: azimuth x elevation
  double samples() const { return viewCols * viewRows; }
  double sampleLimit() const {
    return std::max(kMinSampleBudget, kMaxSamplesPerPixel * gridRows * gridCols);
  }
  double bytes() const { return gridRows * gridCols * kRenderBytesPerCell; }
};

// The same grid and sampling as the GL renderer chooses (gl_renderer.cpp, render()).
RenderCost estimateRenderCost(const TriangleMesh& mesh, const SensorConfig& sensor);

// The largest incidence (degrees, 0.001 steps, at most 89.999) whose render of this mesh stays
// within its sample limit with the sensor's other settings; 0 when none does.
double largestIncidenceWithinLimit(const TriangleMesh& mesh, const SensorConfig& sensor);

// Throws lisar::Error "simulate: ..." when the render exceeds its sample limit or the memory
// available (lisar/core/memory.hpp).
void checkRenderCost(const TriangleMesh& mesh, const SensorConfig& sensor);

}  // namespace lisar
