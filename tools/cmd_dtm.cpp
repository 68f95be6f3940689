// lisar dtm IN -o dtm.tif: a terrain raster from the ground points (classes 2, 9 water, 11 road
// surface by default), holes TIN-filled.
#include <cstdio>
#include <memory>

#include "command_registry.hpp"
#include "lisar/core/error.hpp"
#include "lisar/lidar/dtm.hpp"
#include "lisar/lidar/io.hpp"

namespace {

struct Opts {
  std::string in, out, crs, cellValue = "adaptive";
  bool noFill = false;
  bool noClamp = false;
  lisar::DtmOptions dtm;
};

lisar::tools::Action setup(CLI::App& sub) {
  auto o = std::make_shared<Opts>();
  sub.add_option("input", o->in, "Point cloud with ground classified (see --ground-classes)")
      ->required();
  sub.add_option("-o,--output", o->out, "DTM raster: .tif (GeoTIFF) or .exr (float32)")->required();
  sub.add_option("--resolution", o->dtm.resolution, "Cell size in metres")->capture_default_str();
  sub.add_option("--ground-classes", o->dtm.groundClasses,
                 "Classes taken as ground: 2 and the bare-earth surfaces water 9 and road "
                 "surface 11 (use 2 for class 2 only, as PDAL)")
      ->delimiter(',')
      ->capture_default_str();
  sub.add_option("--cell-value", o->cellValue,
                 "adaptive, mean or lowest of the ground points in a cell. adaptive: their "
                 "least-squares plane over the cells of --smooth-radius (the mean with 0), "
                 "but the lowest point where the cell is under a vegetation cover: in the "
                 "(2 r + 1)^2 cells around it the ground points scatter more than "
                 "--rough-cover m RMS about their plane, or more than --cover-share of the "
                 "last/only returns are not ground (not counting classes 7, 9, 11, 18 nor "
                 "cells without ground)")
      ->capture_default_str();
  sub.add_option("--rough-cover", o->dtm.roughCover,
                 "adaptive: residual RMS in metres above which the ground points are a cover "
                 "(bare ground, lawns and paving stay below ~0.3 m)")
      ->capture_default_str();
  sub.add_option("--cover-share", o->dtm.coverShare,
                 "adaptive: share of the last/only returns rejected as non-ground above which "
                 "the cells are a cover (1 = off)")
      ->capture_default_str();
  sub.add_option("--rough-radius", o->dtm.roughRadius,
                 "adaptive: neighbourhood radius r in cells ((2 r + 1)^2 cells)")
      ->capture_default_str();
  sub.add_option("--smooth-radius", o->dtm.smoothRadius,
                 "adaptive: a cell that is no cover takes the least-squares plane of the ground "
                 "points in the (2 s + 1)^2 cells around it at its centre (0 = the cell's mean)")
      ->capture_default_str();
  sub.add_flag("--no-fill", o->noFill, "Leave cells without ground empty (no TIN filling)");
  sub.add_flag("--no-clamp", o->noClamp,
               "Keep the TIN value of a filled cell even above its lowest last/only return");
  sub.add_option("--crs", o->crs, "CRS when the file has none (EPSG:n or WKT)");
  return [o] {
    if (o->cellValue == "adaptive")
      o->dtm.cellValue = lisar::DtmCellValue::Adaptive;
    else if (o->cellValue == "mean")
      o->dtm.cellValue = lisar::DtmCellValue::Mean;
    else if (o->cellValue == "lowest")
      o->dtm.cellValue = lisar::DtmCellValue::Lowest;
    else
      throw lisar::Error("dtm: --cell-value must be adaptive, mean or lowest (got '" +
                         o->cellValue + "')");
    o->dtm.fillHoles = !o->noFill;
    o->dtm.clampFilled = !o->noClamp;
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
    if (stats.outliers || stats.noisePoints)
      std::printf("dtm: the grid's extent leaves out %zu far outliers; %zu noise points (classes 7, "
                  "18) do not stretch it\n",
                  stats.outliers, stats.noisePoints);
    if (o->dtm.cellValue == lisar::DtmCellValue::Adaptive)
      std::printf("dtm: %zu of %zu cells with ground under a cover (their lowest point)\n",
                  stats.cellsLowest, stats.cellsWithGround);
    return 0;
  };
}

lisar::tools::Command reg{"dtm", "Terrain raster (GeoTIFF/EXR) from ground points, TIN-filled",
                          setup};

}  // namespace
