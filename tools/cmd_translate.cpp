// lisar translate IN OUT: converts a point cloud between LAS, LAZ, PCD and PLY by extension
// (like PDAL's translate or LAStools' las2las). LAS <-> LAZ (and LAS -> LAS, LAZ -> LAZ) keeps
// the header, every VLR and EVLR and every point record byte for byte, except what compression
// itself changes; to or from PCD / PLY the points go through lisar's point cloud.
#include <cstdio>
#include <filesystem>
#include <memory>

#include "command_registry.hpp"
#include "lisar/core/error.hpp"
#include "lisar/lidar/io.hpp"

namespace {

struct Opts {
  std::string in, out;
  int threads = 0;
};

std::string lowerExtension(const std::string& path) {
  std::string ext = std::filesystem::path(path).extension().string();
  for (char& c : ext) c = char(std::tolower(static_cast<unsigned char>(c)));
  return ext;
}

lisar::tools::Action setup(CLI::App& sub) {
  auto o = std::make_shared<Opts>();
  sub.add_option("IN", o->in, "Input point cloud (LAS, LAZ, COPC, PCD, PLY)")->required();
  sub.add_option("OUT", o->out, "Output: .las, .laz, .pcd or .ply")->required();
  sub.add_option("--threads", o->threads, "LAZ threads (0: all cores)")->capture_default_str();
  return [o] {
    const std::string ext = lowerExtension(o->out);
    if (ext != ".las" && ext != ".laz" && ext != ".pcd" && ext != ".ply")
      throw lisar::Error(o->out + ": unknown output extension '" + ext +
                         "' (use .las, .laz, .pcd or .ply)");
    if (std::filesystem::exists(o->in) && std::filesystem::exists(o->out) &&
        std::filesystem::equivalent(o->in, o->out))
      throw lisar::Error(o->out + ": the output is the input file");
    if (lisar::isLasFile(o->in) && (ext == ".las" || ext == ".laz")) {
      lisar::translateLasFile(o->in, o->out, ext == ".laz", o->threads);
      const lisar::LasHeaderInfo h = lisar::readLasHeader(o->out);
      std::printf("translate: %s -> %s: %llu points, point format %d, %s\n", o->in.c_str(),
                  o->out.c_str(), static_cast<unsigned long long>(h.pointCount), h.pointFormat,
                  h.compressor ? "LAZ" : "LAS");
      return 0;
    }
    const lisar::PointCloud cloud = lisar::readPointCloud(o->in);
    lisar::writePointCloud(o->out, cloud);
    std::printf("translate: %s -> %s: %zu points\n", o->in.c_str(), o->out.c_str(), cloud.size());
    return 0;
  };
}

lisar::tools::Command reg{
    "translate", "Convert a point cloud between LAS, LAZ, PCD and PLY (by extension)", setup};

}  // namespace
