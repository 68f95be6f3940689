// lisar simulate MESH --sensor SENSOR.json -o DIR: a predicted SAR image of a PLY mesh through the
// headless OpenGL renderer (image.exr layers, quicklook.png, metadata.json).
#include <cstdio>
#include <memory>

#include "command_registry.hpp"
#include "lisar/core/error.hpp"
#include "lisar/mesh/ply_io.hpp"
#include "lisar/simulate/outputs.hpp"
#include "lisar/simulate/renderer.hpp"

namespace {

struct Opts {
  std::string mesh, sensor, out;
  int device = -1;
  bool listDevices = false;
};

lisar::tools::Action setup(CLI::App& sub) {
  auto o = std::make_shared<Opts>();
  sub.add_option("mesh", o->mesh,
                 "Mesh (PLY; face property `material` indexes the materials; vertex property "
                 "`ground_z`, when present, is the local ground the double bounce mirrors in)");
  sub.add_option("--sensor", o->sensor, "Sensor file (JSON)");
  sub.add_option("-o,--output", o->out, "Output directory");
  sub.add_option("--device", o->device,
                 "EGL device index (see --list-devices); -1: the first that works")
      ->capture_default_str();
  sub.add_flag("--list-devices", o->listDevices, "Print the EGL devices and exit");
  return [o] {
    if (o->listDevices) {
      for (const auto& line : lisar::listEglDevices()) std::printf("%s\n", line.c_str());
      return 0;
    }
    if (o->mesh.empty() || o->sensor.empty() || o->out.empty())
      throw lisar::Error("simulate: MESH, --sensor and -o are required");
    const lisar::SensorConfig sensor = lisar::readSensorFile(o->sensor);
    const lisar::TriangleMesh mesh = lisar::readPly(o->mesh);
    lisar::GlRendererOptions options;
    options.device = o->device;
    auto renderer = lisar::makeGlSarRenderer(options);
    lisar::RenderStats stats;
    const lisar::SarImage image = lisar::simulate(mesh, sensor, *renderer, &stats);
    lisar::writeSimulationOutputs(o->out, image, sensor, stats);
    std::printf(
        "simulate: %d x %d pixels (azimuth x range), %zu triangles (%zu degenerate skipped, %zu "
        "ground, %s), %.3f s (upload %.3f, render %.3f, read-back %.3f, scatter %.3f) on %s\n",
        image.grid.rows, image.grid.cols, stats.triangles, stats.degenerate, stats.groundFaces,
        mesh.groundZ.empty() ? "one ground plane" : "local ground from ground_z", stats.totalS,
        stats.uploadS, stats.renderS, stats.readbackS, stats.scatterS, stats.renderer.c_str());
    // The bounce method (the "auto" finding included) and the energy per bounce level.
    std::string levels;
    for (double e : stats.energyPerBounce)
      levels += (levels.empty() ? "" : ", ") + std::to_string(e);
    std::printf("simulate: bounces %s (%s), %s summation, energy per bounce level [%s]\n",
                stats.bounceMethod.c_str(), stats.bounceReason.c_str(), sensor.summation.c_str(),
                levels.c_str());
    return 0;
  };
}

lisar::tools::Command reg{"simulate", "Predict a SAR image of a mesh (headless OpenGL via EGL)",
                          setup};

}  // namespace
