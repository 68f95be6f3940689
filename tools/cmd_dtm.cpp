// lisar dtm IN -o dtm.tif: a terrain raster from the ground points (class 2), holes TIN-filled.
#include <cstdio>
#include <memory>

#include "command_registry.hpp"
#include "lisar/core/error.hpp"
#include "lisar/lidar/dtm.hpp"
#include "lisar/lidar/io.hpp"

namespace {

struct Opts {
  std::string in, out, crs, cellValue = "mean";
  bool noFill = false;
  lisar::DtmOptions dtm;
};

lisar::tools::Action setup(CLI::App& sub) {
  auto o = std::make_shared<Opts>();
  sub.add_option("input", o->in, "Point cloud with ground classified (class 2)")->required();
  sub.add_option("-o,--output", o->out, "DTM raster: .tif (GeoTIFF) or .exr (float32)")
      ->required();
  sub.add_option("--resolution", o->dtm.resolution, "Cell size in metres")->capture_default_str();
  sub.add_option("--cell-value", o->cellValue, "mean or lowest of the ground points in a cell")
      ->capture_default_str();
  sub.add_flag("--no-fill", o->noFill, "Leave cells without ground empty (no TIN filling)");
  sub.add_option("--crs", o->crs, "CRS when the file has none (EPSG:n or WKT)");
  return [o] {
    if (o->cellValue == "mean")
      o->dtm.cellValue = lisar::DtmCellValue::Mean;
    else if (o->cellValue == "lowest")
      o->dtm.cellValue = lisar::DtmCellValue::Lowest;
    else
      throw lisar::Error("dtm: --cell-value must be mean or lowest (got '" + o->cellValue + "')");
    o->dtm.fillHoles = !o->noFill;
    lisar::ReadOptions read;
    if (!o->crs.empty()) read.crsOverride = lisar::Crs::fromUserString(o->crs);
    lisar::DtmStats stats;
    // LAS is streamed in chunks (memory: the raster and a chunk); PCD/PLY are read whole.
    const lisar::RasterF dtm =
        lisar::isLasFile(o->in)
            ? lisar::buildDtmFromLas(o->in, o->dtm, read, &stats)
            : lisar::buildDtm(lisar::readPointCloud(o->in, read), o->dtm, nullptr, &stats);
    lisar::writeDtm(o->out, dtm, stats.verticalUnits);
    std::printf(
        "dtm: %d x %d cells of %g m, %zu ground points, %zu cells with ground, %zu TIN-filled, "
        "%zu nodata; z in %s\n",
        dtm.cols, dtm.rows, o->dtm.resolution, stats.groundPoints, stats.cellsWithGround,
        stats.cellsFilled, stats.cellsNodata, stats.verticalUnits.c_str());
    return 0;
  };
}

lisar::tools::Command reg{"dtm", "Terrain raster (GeoTIFF/EXR) from ground points, TIN-filled",
                          setup};

}  // namespace
