#pragma once
// The SAR renderer interface (pbrt style: an abstract SarRenderer, one OpenGL/EGL implementation)
// and the image it produces: layers in radar geometry, rows = azimuth lines, cols = range samples.
#include <cstddef>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "lisar/mesh/triangle_mesh.hpp"
#include "lisar/simulate/sensor.hpp"

namespace lisar {

// Pixel (row, col) centre: azimuth a = azimuth0M + row * azimuthSpacingM (a = f.P), range
// coordinate azimuth0M + col * rangeSpacingM (-u.P in slant, -u.P / sin(theta) in ground range),
// P in the mesh's own coordinates.
struct SarGrid {
  int rows = 0, cols = 0;
  double azimuthSpacingM = 1, rangeSpacingM = 1;
  double azimuth0M = 0, range0M = 0;
  std::size_t cells() const { return std::size_t(rows) * std::size_t(cols); }
  nlohmann::json toJson() const;
};

// Layers, row-major rows x cols. Powers are radar brightness (summed power / cell area): flat
// ground of constant sigma0 reads sigma0 / sin(theta) in slant range, sigma0 in ground range.
struct SarImage {
  SarGrid grid;
  std::vector<float> intensity;  // sum of the bounce layers, speckled when the sensor says so
  std::vector<float> single;     // single bounce (noise free)
  std::vector<float> doubles;    // double bounce, both reciprocal orders (noise free)
  // Traced bounce levels 3, 4, 5 (noise free), each allocated only when max_bounces reaches it.
  std::vector<float> triple, bounce4, bounce5;
  std::vector<float> dominant;   // the dominant (coherent) share C of the intensity
  std::vector<float> shadow;     // share of the cell where occluded surface and nothing visible
  std::vector<float> layover;    // share of the cell covered by surface in layover (n.e < 0)
  std::vector<float> incidence;  // mean local incidence of the visible samples, degrees (NaN: none)
  std::vector<float> height;     // mean z of the visible scatterers, mesh coordinates (NaN: none)
  std::vector<float> count;      // sensor-view samples contributing (single + double)
  // Power-weighted mean position of the cell's returns (single + double) from its centre, in
  // pixels (azimuth: rows, range: columns); a sample sits at its exact range and at its
  // azimuth line, or at its triangle's centroid when the triangle is narrower in azimuth than
  // one sample (point-like). Filled only when the sensor asks for the sub-pixel impulse
  // response (psf with psf_position "subpixel"), else empty; 0 where the cell has no power.
  std::vector<float> azimuthOffset, rangeOffset;
  void allocate(const SarGrid& g);
  // The layer of bounce level 1..5 (nullptr for other levels); empty when not modelled.
  std::vector<float>* bounceLayer(int level);
  const std::vector<float>* bounceLayer(int level) const;
};

struct RenderStats {
  std::string renderer;                  // GL_RENDERER / GL_VERSION
  std::size_t triangles = 0;             // faces in the mesh
  std::size_t degenerate = 0;            // zero-area faces, skipped
  std::size_t groundFaces = 0;           // faces in the mirror plane (not mirrored)
  long long viewCols = 0, viewRows = 0;  // sensor-view samples (azimuth x elevation)
  int tiles = 0;
  double energyOutsideGrid =
      0;  // power (x cell area) in the grid's azimuth lines beyond its range ends
  double energyUnsampled = 0;       // power (x cell area) of triangles too small to catch a sample
  std::size_t shadowTriangles = 0;  // front faces drawn by the shadow pass (summed over tiles)
  std::size_t mirrorTriangles = 0;  // mirrored faces drawn by the double-bounce pass (same)
  // Multi-bounce bookkeeping: the method used ("none", "mirror", "traced") and why (the
  // "auto" method's finding), power x cell area per bounce level (index 0 = single bounce),
  // mirrored samples dropped because the real facet is hidden from the sensor, traced returns.
  std::string bounceMethod = "none", bounceReason;
  std::vector<double> energyPerBounce;
  std::size_t mirrorHiddenSamples = 0, tracedReturns = 0;
  double embreeBuildS = 0, traceS = 0;  // Embree BVH build; path tracing (render thread wall)
  // Wall seconds of the render thread per stage (count and scatter also run on worker threads,
  // overlapped with the GL passes: their columns hold only the time the render thread waited).
  double prepareS = 0, countS = 0, uploadS = 0, cullS = 0, renderS = 0, readbackS = 0, scatterS = 0,
         postS = 0, totalS = 0;
  nlohmann::json toJson() const;
};

class SarRenderer {
 public:
  virtual ~SarRenderer() = default;
  virtual std::string description() const = 0;  // the backend, e.g. the GL renderer string
  // Radar-geometry layers of the mesh (noise free: intensity = single + double; see simulate()).
  virtual SarImage render(const TriangleMesh& mesh, const SensorConfig& sensor,
                          RenderStats* stats = nullptr) = 0;
};

struct GlRendererOptions {
  // EGL device (EGL_EXT_device_enumeration order); -1: the first device giving a GL 4.5 core
  // context, then Mesa's surfaceless platform, then the default display.
  int device = -1;
  int maxTileSize = 4096;  // tile width; height up to 4x that (both capped by GL_MAX_TEXTURE_SIZE)
  long long maxTileSamples = 1LL << 24;  // and at most this many samples per tile
  // CPU threads of the count and scatter (0: one per hardware thread). The image is the same,
  // bit for bit, for any number.
  int threads = 0;
  // Draw only the faces that can change the shadow and double-bounce passes (exact culls from
  // the visible pass); false draws every front / mirrored face (a check of the culls).
  bool cull = true;
};
// Throws lisar::Error when no EGL display or no OpenGL 4.5 core context can be had.
std::unique_ptr<SarRenderer> makeGlSarRenderer(const GlRendererOptions& options = {});
// One line per EGL device: "index: name".
std::vector<std::string> listEglDevices();

// render() then the impulse response and speckle the sensor asks for.
SarImage simulate(const TriangleMesh& mesh, const SensorConfig& sensor, SarRenderer& renderer,
                  RenderStats* stats = nullptr);

}  // namespace lisar
