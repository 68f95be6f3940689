// lisar normalize IN --dtm dtm.tif -o OUT.las: HeightAboveGround (float32, metres) per point.
#include <cctype>
#include <cstdio>
#include <filesystem>
#include <memory>

#include "command_registry.hpp"
#include "lisar/core/error.hpp"
#include "lisar/lidar/io.hpp"
#include "lisar/lidar/normalize.hpp"

namespace {

struct Opts {
  std::string in, dtm, out, crs;
  lisar::NormalizeOptions normalize;
};

lisar::tools::Action setup(CLI::App& sub) {
  auto o = std::make_shared<Opts>();
  sub.add_option("input", o->in, "Point cloud")->required();
  sub.add_option("--dtm", o->dtm, "DTM raster in the cloud's CRS and z units (lisar dtm)")
      ->required();
  sub.add_option("-o,--output", o->out, "Output .las with the HeightAboveGround dimension")
      ->required();
  sub.add_flag("--replace-z", o->normalize.replaceZ,
               "Also set z to the height above ground (points without ground are dropped)");
  sub.add_option("--crs", o->crs, "CRS when the file has none (EPSG:n or WKT)");
  return [o] {
    lisar::ReadOptions read;
    if (!o->crs.empty()) read.crsOverride = lisar::Crs::fromUserString(o->crs);
    const lisar::RasterF dtm = lisar::readRasterF(o->dtm);
    std::string ext = std::filesystem::path(o->out).extension().string();
    for (char& c : ext) c = char(std::tolower(static_cast<unsigned char>(c)));
    const bool stream = lisar::isLasFile(o->in) && ext == ".las";
    // LAS to LAS is streamed in chunks (memory: the DTM and a chunk, whatever the file's size).
    lisar::PointCloud cloud;
    const lisar::NormalizeResult r =
        stream ? lisar::normalizeLasFile(o->in, dtm, o->out, o->normalize, read)
               : lisar::normalizeHeights(cloud = lisar::readPointCloud(o->in, read), dtm,
                                         o->normalize);
    if (r.withoutGround)
      std::fprintf(stderr,
                   "lisar: warning: %zu of %zu points lie outside %s or over its nodata: %s\n",
                   r.withoutGround, r.points, o->dtm.c_str(),
                   o->normalize.replaceZ ? "removed (--replace-z)"
                                         : "HeightAboveGround = -9999 (nodata)");
    if (!stream) lisar::writePointCloud(o->out, cloud);
    std::printf("normalize: %zu points written, %zu without ground height\n",
                r.points - r.removed, r.withoutGround);
    return 0;
  };
}

lisar::tools::Command reg{"normalize", "Height above ground per point from a DTM", setup};

}  // namespace
