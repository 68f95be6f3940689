// lisar ground IN -o OUT.las: class 2 for ground, every point kept in input order.
#include <cctype>
#include <cstdio>
#include <filesystem>
#include <memory>

#include "command_registry.hpp"
#include "lisar/core/error.hpp"
#include "lisar/lidar/ground.hpp"
#include "lisar/lidar/io.hpp"

namespace {

struct Opts {
  std::string in, out, method = "auto", crs;
  bool compare = false;
  lisar::GroundOptions ground;
};

bool isLasPath(const std::string& path) {
  std::string ext = std::filesystem::path(path).extension().string();
  for (char& c : ext) c = char(std::tolower(static_cast<unsigned char>(c)));
  return ext == ".las";
}

void report(lisar::GroundMethod method, std::size_t ground, std::size_t points,
            std::size_t candidates) {
  std::printf("ground: method %s, %zu of %zu points ground (%.2f%%), %zu candidates\n",
              lisar::toString(method).c_str(), ground, points,
              100.0 * double(ground) / double(points), candidates);
}

void compareLine(const lisar::GroundErrors& e) {
  std::printf("compare: type I %.2f%%, type II %.2f%%, total %.2f%% (%zu ground, %zu object)\n",
              100 * e.typeI(), 100 * e.typeII(), 100 * e.total(), e.referenceGround,
              e.referenceObject);
}

lisar::tools::Action setup(CLI::App& sub) {
  auto o = std::make_shared<Opts>();
  sub.add_option("input", o->in, "Point cloud (LAS, PCD, PLY)")->required();
  sub.add_option("-o,--output", o->out, "Output point cloud (.las: LAS 1.4)")->required();
  sub.add_option("--method", o->method,
                 "auto (the file's class 2 when >= 1% of the points have it, else smrf), class, "
                 "smrf or pmf (PCL, slow)")
      ->capture_default_str();
  sub.add_flag("--all-returns", o->ground.allReturns,
               "Consider every return (default: last and only returns, as PDAL)");
  sub.add_option("--crs", o->crs, "CRS when the file has none (EPSG:n or WKT)");
  sub.add_flag("--compare", o->compare,
               "Print Type I / II / total error against the input's own class 2");
  auto& s = o->ground.smrf;
  sub.add_option("--cell", s.cell, "SMRF cell size, m")->capture_default_str();
  sub.add_option("--slope", s.slope, "SMRF slope threshold (rise/run)")->capture_default_str();
  sub.add_option("--window", s.maxWindow,
                 "SMRF max window radius, m: MUST COVER THE LARGEST BUILDING (at least half its "
                 "smallest width)")
      ->capture_default_str();
  sub.add_option("--threshold", s.threshold, "SMRF elevation threshold, m")->capture_default_str();
  sub.add_option("--scalar", s.scalar, "SMRF elevation scalar, m per unit slope")
      ->capture_default_str();
  sub.add_option("--mean-passes", s.meanPasses,
                 "SMRF refinement passes against the cell mean of the ground (lisar extension; 0 = "
                 "Pingel et al.)")
      ->capture_default_str();
  sub.add_option("--low-outlier-depth", s.lowOutlierDepth,
                 "SMRF low-outlier removal: a cell lower than the 3rd-lowest cell on the ring "
                 "around it by more than this (m) leaves the minimum surface; 0 = off")
      ->capture_default_str();
  sub.add_option("--low-outlier-ring", s.lowOutlierRing,
                 "SMRF low-outlier ring radius, m (low-point clusters must be narrower)")
      ->capture_default_str();
  sub.add_option("--grow-step", s.growStep,
                 "SMRF region growing: object cells the opening cut by 1-5 m whose lowest point "
                 "continues the terrain of two neighbours within this (m) become terrain again "
                 "(terrace lobes, crests); 0 = off (Pingel et al.)")
      ->capture_default_str();
  sub.add_flag("--square-windows", s.squareWindows,
               "SMRF square windows: faster for large --window, slightly less accurate");
  auto& p = o->ground.pmf;
  sub.add_option("--pmf-cell", p.cell, "PMF cell size, m")->capture_default_str();
  sub.add_option("--pmf-window", p.maxWindow, "PMF max window width, m")->capture_default_str();
  sub.add_option("--pmf-slope", p.slope, "PMF slope")->capture_default_str();
  sub.add_option("--pmf-initial-distance", p.initialDistance, "PMF initial distance, m")
      ->capture_default_str();
  sub.add_option("--pmf-max-distance", p.maxDistance, "PMF max distance, m")
      ->capture_default_str();
  return [o] {
    o->ground.method = lisar::groundMethodFromString(o->method);
    lisar::ReadOptions read;
    if (!o->crs.empty()) read.crsOverride = lisar::Crs::fromUserString(o->crs);
    if (o->ground.method != lisar::GroundMethod::Pmf && lisar::isLasFile(o->in) &&
        isLasPath(o->out)) {
      // LAS to LAS: streamed in chunks (memory bounded by the rasters and a chunk).
      const lisar::GroundFileResult r =
          lisar::classifyGroundLasFile(o->in, o->out, o->ground, read, o->compare);
      report(r.methodUsed, r.groundCount, r.points, r.candidates);
      if (o->compare) compareLine(r.comparison);
      return 0;
    }
    lisar::PointCloud cloud = lisar::readPointCloud(o->in, read);
    std::vector<std::uint8_t> reference;
    if (o->compare) {
      if (!cloud.hasClassification())
        throw lisar::Error(o->in + ": --compare needs a classification in the input");
      reference.resize(cloud.size());
      for (std::size_t i = 0; i < cloud.size(); ++i) reference[i] = cloud.classification[i] == 2;
    }
    const lisar::GroundResult result = lisar::classifyGround(cloud, o->ground);
    report(result.methodUsed, result.groundCount, cloud.size(), result.candidates);
    if (o->compare) compareLine(lisar::compareGround(reference, result.isGround));
    lisar::applyGroundClasses(cloud, result.isGround);
    lisar::writePointCloud(o->out, cloud);
    return 0;
  };
}

lisar::tools::Command reg{"ground", "Classify ground points (class 2): auto, class, smrf, pmf",
                          setup};

}  // namespace
