// Speed against accuracy: each knob of the chain against a high-accuracy reference of the same
// scene (DTM 0.5 m, mesh error 0.05 m with walls, oversampling 8, double bounce on, speckle off,
// all on the reference's radar grid). Prints a table and writes a CSV for bench/plot_tradeoffs.sh.
//   bench_tradeoffs [--extent M] [--las FILE] [--csv FILE] [--geometry-extents E1,E2,...|none]
//                   [--no-knobs] [--las-geometry]
// Exact against plane-wave geometry: with --las the file itself (centred tracks in its own CRS),
// else the synthetic city at each extent in --geometry-extents
// (default 100,200) and each airborne straight track (45 deg incidence at 1, 3 and 10 km height,
// and 30 / 60 deg at 3 km), the same high-accuracy chain with acquisition.geometry "exact" is the
// reference and "plane_wave" the setting, on the exact run's grid; written to the CSV with knob
// "plane_wave(E m)" and value "H km/theta", plus the predicted wavefront error d^2/2R (range
// pixels, d the half-diagonal) in a second CSV (same path, suffix _geometry.csv).
// Errors: RMSE of beta0 in dB over pixels lit in both, IoU of the layover and shadow masks
// (share > 0.5), relative energy difference, and the mean distance (pixels) from each dihedral
// pixel (double bounce > 5% of the reference's maximum) to the reference's nearest one.
#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <string>
#include <vector>

#include "lisar/core/crs.hpp"
#include "lisar/core/json_options.hpp"
#include "lisar/core/progress.hpp"
#include "lisar/core/raster.hpp"
#include "lisar/lidar/io.hpp"
#include "lisar/lidar/point_cloud.hpp"
#include "lisar/pipeline/pipeline.hpp"
#include "lisar/simulate/orbit.hpp"

namespace fs = std::filesystem;
using nlohmann::json;

namespace {

struct Layers {
  std::vector<float> intensity, layover, shadow, doubles;
  int rows = 0, cols = 0;
};

Layers readLayers(const fs::path& sar) {
  const lisar::ExrImage img = lisar::readExr(sar / "image.exr");
  return {img.channel("intensity"), img.channel("layover"), img.channel("shadow"),
          img.channel("double"), img.rows, img.cols};
}

double iou(const std::vector<float>& a, const std::vector<float>& b) {
  std::size_t both = 0, either = 0;
  for (std::size_t i = 0; i < a.size(); ++i) {
    const bool x = a[i] > 0.5f, y = b[i] > 0.5f;
    both += x && y;
    either += x || y;
  }
  return either ? double(both) / either : 1.0;
}

// Two-pass chamfer distance transform (pixels) to the nearest set pixel of `mask`.
std::vector<float> distanceTo(const std::vector<char>& mask, int rows, int cols) {
  const float inf = 1e9f;
  std::vector<float> d(mask.size());
  for (std::size_t i = 0; i < d.size(); ++i) d[i] = mask[i] ? 0.0f : inf;
  auto at = [&](int r, int c) -> float& { return d[std::size_t(r) * cols + c]; };
  const float a = 1.0f, b = std::sqrt(2.0f);
  for (int r = 0; r < rows; ++r)
    for (int c = 0; c < cols; ++c) {
      float& v = at(r, c);
      if (c > 0) v = std::min(v, at(r, c - 1) + a);
      if (r > 0) v = std::min(v, at(r - 1, c) + a);
      if (r > 0 && c > 0) v = std::min(v, at(r - 1, c - 1) + b);
      if (r > 0 && c + 1 < cols) v = std::min(v, at(r - 1, c + 1) + b);
    }
  for (int r = rows - 1; r >= 0; --r)
    for (int c = cols - 1; c >= 0; --c) {
      float& v = at(r, c);
      if (c + 1 < cols) v = std::min(v, at(r, c + 1) + a);
      if (r + 1 < rows) v = std::min(v, at(r + 1, c) + a);
      if (r + 1 < rows && c + 1 < cols) v = std::min(v, at(r + 1, c + 1) + b);
      if (r + 1 < rows && c > 0) v = std::min(v, at(r + 1, c - 1) + b);
    }
  return d;
}

struct Errors {
  double rmseDb = 0, layoverIou = 1, shadowIou = 1, energy = 0, dihedralPx = 0;
  std::size_t dihedralRef = 0, dihedralV = 0;  // dihedral pixels of the reference, the setting
};

Errors compare(const Layers& ref, const Layers& v) {
  Errors e;
  double sq = 0, sumRef = 0, sumV = 0;
  std::size_t n = 0;
  float maxDouble = 0;
  for (float x : ref.doubles) maxDouble = std::max(maxDouble, x);
  std::vector<char> refMask(ref.doubles.size()), vMask(ref.doubles.size());
  for (std::size_t i = 0; i < ref.intensity.size(); ++i) {
    sumRef += ref.intensity[i];
    sumV += v.intensity[i];
    if (ref.intensity[i] > 0 && v.intensity[i] > 0) {
      const double d = 10 * std::log10(v.intensity[i] / ref.intensity[i]);
      sq += d * d;
      ++n;
    }
    refMask[i] = ref.doubles[i] > 0.05f * maxDouble && maxDouble > 0;
    vMask[i] = v.doubles[i] > 0.05f * maxDouble && maxDouble > 0;
  }
  e.rmseDb = n ? std::sqrt(sq / n) : NAN;
  e.layoverIou = iou(ref.layover, v.layover);
  e.shadowIou = iou(ref.shadow, v.shadow);
  e.energy = sumRef > 0 ? (sumV - sumRef) / sumRef : 0;
  const auto dist = distanceTo(refMask, ref.rows, ref.cols);
  double total = 0;
  std::size_t count = 0;
  for (std::size_t i = 0; i < vMask.size(); ++i)
    if (vMask[i]) total += std::min(dist[i], 50.0f), ++count;
  e.dihedralPx = count ? total / count : (maxDouble > 0 ? NAN : 0);
  e.dihedralV = count;
  for (char m : refMask) e.dihedralRef += m;
  return e;
}

std::string concat_value(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%g", v);
  return buf;
}

struct Setting {
  std::string knob, value;
  json patch;  // merged over the base scene
};

// A straight airborne track (state vectors in ECEF, 200 m/s, +-60 s) whose zero-Doppler point for
// `target` (map coordinates of `crs`) sees it at `incidenceDeg` from `height` above it, flying along
// true heading psiDeg, right-looking: built in the target's ENU frame.
json straightTrack(const lisar::Crs& crs, const std::array<double, 3>& target, double incidenceDeg,
                   double psiDeg, double height) {
  const double deg = M_PI / 180.0;
  const auto ll = crs.geodeticFromNative(target[0], target[1]);
  const lisar::LocalFrame enu(ll[0], ll[1], target[2]);
  const double psi = psiDeg * deg, d = height * std::tan(incidenceDeg * deg);
  const std::array<double, 3> f{std::sin(psi), std::cos(psi), 0}, l{std::cos(psi), -std::sin(psi), 0};
  auto ecefAt = [&](double s) {
    const auto g = enu.geodeticFromEnu(-d * l[0] + s * f[0], -d * l[1] + s * f[1], height);
    return lisar::LocalFrame::ecefFromGeodetic(g[0], g[1], g[2]);
  };
  const double speed = 200.0, span = 60.0;
  json vectors = json::array();
  for (double t : {-span, span}) {
    const auto a = ecefAt(speed * t), b = ecefAt(speed * (t + 1e-3));
    vectors.push_back({{"time", t},
                       {"position", a},
                       {"velocity", {(b[0] - a[0]) / 1e-3, (b[1] - a[1]) / 1e-3, (b[2] - a[2]) / 1e-3}}});
  }
  return {{"epoch", "2026-12-12T10:00:00Z"}, {"state_vectors", vectors}};
}

void merge(json& into, const json& patch) {
  for (const auto& [k, v] : patch.items()) {
    if (v.is_object() && into.contains(k) && into[k].is_object())
      merge(into[k], v);
    else
      into[k] = v;
  }
}

}  // namespace

int main(int argc, char** argv) {
  double extent = 200;
  std::string las, csvPath = "tradeoffs.csv";
  std::vector<double> geometryExtents = {100, 200};
  bool knobs = true;
  bool lasGeometry = false;  // --las-geometry: the exact/plane-wave curve on the LAS file too
  for (int i = 1; i < argc; i += 2) {
    const std::string a = argv[i];
    if (a == "--no-knobs") {  // only the geometry curve (the reference still runs once)
      knobs = false;
      --i;
      continue;
    }
    if (a == "--las-geometry") {
      lasGeometry = true;
      --i;
      continue;
    }
    if (i + 1 >= argc) {
      std::fprintf(stderr, "option %s needs a value\n", a.c_str());
      return 2;
    }
    if (a == "--extent") extent = std::stod(argv[i + 1]);
    else if (a == "--las") las = argv[i + 1];
    else if (a == "--csv") csvPath = argv[i + 1];
    else if (a == "--geometry-extents") {
      geometryExtents.clear();
      const std::string list = argv[i + 1];
      for (std::size_t p = 0; list != "none" && p < list.size();) {
        const std::size_t q = std::min(list.find(',', p), list.size());
        geometryExtents.push_back(std::stod(list.substr(p, q - p)));
        p = q + 1;
      }
    }
    else {
      std::fprintf(stderr, "unknown option %s\n", a.c_str());
      return 2;
    }
  }
  lisar::Progress::setQuiet(true);
  const fs::path work = fs::temp_directory_path() / "lisar_tradeoffs";
  fs::create_directories(work);
  const std::string sceneName = las.empty() ? "synthetic" : fs::path(las).stem().string();
  json base = {{"input", las.empty() ? std::string("synthetic") : fs::absolute(las).string()},
               {"output", (work / sceneName).string()},
               {"synthetic", {{"extent", extent}, {"density", 6.0}}},
               {"dtm", {{"resolution", 0.5}}},
               {"mesh", {{"max_error", 0.05}, {"walls", true}, {"resolution", 1.0}}},
               {"sensor",
                {{"azimuth_spacing_m", 1.0}, {"range_spacing_m", 1.0}, {"oversampling", 8},
                 {"double_bounce", true}, {"speckle", false}, {"psf", false}}}};
  std::map<std::string, double> stageTime;
  // The references are always redone (force): the stamps do not know the renderer's version, so a
  // reference left from an older build would be compared with images of the new one.
  auto run = [&](const json& scene, bool force = false) {
    lisar::pipeline::RunOptions options;
    options.force = force;
    const auto summaries = lisar::pipeline::runScene(scene, work, options);
    double total = 0;
    for (const auto& s : summaries) {
      if (s.name == "quicklooks") continue;  // pictures for the report, not the knobs' cost
      if (s.status == "ran") stageTime[s.name] = s.seconds;
      total += stageTime[s.name];
    }
    return std::pair{total, stageTime};
  };
  // The reference, then its grid fixed for every setting.
  auto [refTime, refStages] = run(base, true);
  const json meta = lisar::readJsonFile((work / sceneName / "sar" / "metadata.json").string());
  for (const char* k : {"rows", "cols", "azimuth0_m", "range0_m"}) base["sensor"][k] = meta["grid"][k];
  // The reference again on its own explicit grid: every setting renders on an explicit grid, and
  // the renderer's explicit grid is not bit-identical to its free one (0.31 dB RMSE, 2026-12-12).
  {
    const auto again = run(base, true);
    refTime = again.first;
  }
  fs::copy_file(work / sceneName / "sar" / "image.exr", work / (sceneName + "_ref.exr"),
                fs::copy_options::overwrite_existing);
  const Layers ref = [&] {
    const lisar::ExrImage img = lisar::readExr(work / (sceneName + "_ref.exr"));
    return Layers{img.channel("intensity"), img.channel("layover"), img.channel("shadow"),
                  img.channel("double"), img.rows, img.cols};
  }();

  std::vector<Setting> settings;
  if (knobs) {
  for (double r : {0.5, 1.0, 2.0, 4.0})
    settings.push_back({"dtm_resolution_m", concat_value(r), {{"dtm", {{"resolution", r}}}}});
  for (bool walls : {true, false})
    for (double m : {0.05, 0.1, 0.25, 0.5, 1.0, 2.0})
      settings.push_back({walls ? "mesh_error_m(walls)" : "mesh_error_m(no walls)", concat_value(m),
                          {{"mesh", {{"max_error", m}, {"walls", walls}}}}});
  for (int k : {1, 2, 4, 8})
    settings.push_back({"oversampling", std::to_string(k), {{"sensor", {{"oversampling", k}}}}});
  for (bool db : {true, false})
    settings.push_back({"double_bounce", db ? "on" : "off", {{"sensor", {{"double_bounce", db}}}}});
  for (int looks : {1, 4, 16})
    settings.push_back({"looks", std::to_string(looks),
                        {{"sensor", {{"speckle", true}, {"looks", looks}}}}});
  for (bool psf : {false, true})
    settings.push_back({"psf", psf ? "on" : "off", {{"sensor", {{"psf", psf}}}}});
  }

  std::ofstream csv(csvPath);
  csv << "scene,knob,value,seconds,rmse_db,layover_iou,shadow_iou,energy_rel,dihedral_px\n";
  std::printf("%-22s %-6s %8s %8s %8s %8s %9s %9s\n", "knob", "value", "time_s", "rmse_dB",
              "lay_IoU", "shd_IoU", "energy", "dihed_px");
  std::printf("%-22s %-6s %8.2f %8.3f %8.3f %8.3f %9.4f %9.3f\n", "reference", "-", refTime, 0.0,
              1.0, 1.0, 0.0, 0.0);
  {
    const Errors self = compare(ref, ref);
    float maxDouble = 0;
    for (float x : ref.doubles) maxDouble = std::max(maxDouble, x);
    std::printf("(reference: %zu dihedral pixels above 5%% of the brightest double bounce, %g)\n",
                self.dihedralRef, double(maxDouble));
  }
  for (const Setting& s : settings) {
    json scene = base;
    merge(scene, s.patch);
    const auto [seconds, stages] = run(scene);
    const Layers v = readLayers(work / sceneName / "sar");
    const Errors e = compare(ref, v);
    std::printf("%-22s %-6s %8.2f %8.3f %8.3f %8.3f %9.4f %9.3f\n", s.knob.c_str(),
                s.value.c_str(), seconds, e.rmseDb, e.layoverIou, e.shadowIou, e.energy,
                e.dihedralPx);
    csv << sceneName << "," << s.knob << "," << s.value << "," << seconds << "," << e.rmseDb << ","
        << e.layoverIou << "," << e.shadowIou << "," << e.energy << "," << e.dihedralPx << "\n";
  }
  std::printf("(time_s: the whole chain, stages not redone counted at their last time)\n");
  // On a LAS file only with --las-geometry (five more exact + plane-wave chains, ~30 s on
  // autzen_trim).
  if (geometryExtents.empty() || (!las.empty() && !lasGeometry)) return 0;

  // Exact against plane-wave geometry: the exact run is the reference of its own grid.
  const std::string geoPath =
      (fs::path(csvPath).parent_path() / (fs::path(csvPath).stem().string() + "_geometry.csv")).string();
  std::ofstream geo(geoPath);
  geo << "extent_m,height_m,incidence_deg,slant_range_m,predicted_px,exact_s,plane_wave_s,"
         "simulate_exact_s,simulate_plane_wave_s,rmse_db,layover_iou,shadow_iou,energy_rel,"
         "dihedral_px,dihedral_pixels_exact,dihedral_pixels_plane_wave\n";
  std::printf("\n%-8s %-7s %-5s %8s %8s %8s %8s %8s %8s %8s %9s %9s %8s\n", "extent", "H_m",
              "theta", "R_m", "pred_px", "sim_ex_s", "sim_pw_s", "rmse_dB", "lay_IoU", "shd_IoU",
              "energy", "dihed_px", "dihed_n");
  struct Track { double height, incidence; };
  const std::vector<Track> tracks = {{1000, 45}, {3000, 45}, {10000, 45}, {3000, 30}, {3000, 60}};
  // One case per synthetic extent, or the LAS file itself (its centre in its own CRS).
  struct GeometryCase {
    double extentM;  // the scene's larger side (m), the column "extent"
    lisar::Crs crs;
    std::array<double, 3> centre;  // native x, y; z in metres
    double halfDiagonalM;
  };
  std::vector<GeometryCase> cases;
  if (las.empty()) {
    // The synthetic city's south-west corner and base elevation (SynthOptions defaults).
    for (double e : geometryExtents)
      cases.push_back({e, lisar::Crs::fromEpsg(32632),
                       {513000 + 0.5 * e, 5403000 + 0.5 * e, 250}, 0.5 * std::sqrt(2.0) * e});
  } else {
    const lisar::PointCloud cloud = lisar::readPointCloud(las);
    const auto box = lisar::xyBounds(cloud);
    double zMin = 1e300, zMax = -1e300;
    for (double z : cloud.z) zMin = std::min(zMin, z), zMax = std::max(zMax, z);
    const double h = cloud.crs.horizontalToMetre(), v = cloud.crs.verticalToMetre();
    const double wx = (box.maxX - box.minX) * h, wy = (box.maxY - box.minY) * h;
    cases.push_back({std::max(wx, wy), cloud.crs,
                     {0.5 * (box.minX + box.maxX), 0.5 * (box.minY + box.maxY), 0.5 * (zMin + zMax) * v},
                     0.5 * std::hypot(wx, wy)});
  }
  for (const GeometryCase& gc : cases) {
    const double e = gc.extentM;
    json scene = base;
    scene["sensor"].erase("rows");
    scene["sensor"].erase("cols");
    scene["sensor"].erase("azimuth0_m");
    scene["sensor"].erase("range0_m");
    if (las.empty()) scene["synthetic"]["extent"] = e;
    scene["output"] = (work / ("geometry_" + sceneName + "_" + concat_value(std::round(e)))).string();
    const std::array<double, 3> centre = gc.centre;
    const double halfDiagonal = gc.halfDiagonalM;
    for (const Track& t : tracks) {
      json exact = scene;
      exact["acquisition"] = {{"geometry", "exact"},
                              {"orbit", straightTrack(gc.crs, centre, t.incidence, 0.0, t.height)}};
      const auto [exactTime, exactStages] = run(exact, true);
      const double simExact = exactStages.at("simulate");
      (void)simExact;
      const fs::path sar = fs::path(exact["output"].get<std::string>()) / "sar";
      const json m = lisar::readJsonFile((sar / "metadata.json").string());
      for (const char* k : {"rows", "cols", "azimuth0_m", "range0_m"}) exact["sensor"][k] = m["grid"][k];
      const auto [exactTime2, exactStages2] = run(exact, true);  // on its explicit grid, as above
      const double simExact2 = exactStages2.at("simulate");
      const Layers reference = readLayers(sar);
      json plane = exact;
      plane["acquisition"]["geometry"] = "plane_wave";
      const auto [planeTime, planeStages] = run(plane);
      const double simPlane = planeStages.at("simulate");
      const Errors err = compare(reference, readLayers(sar));
      const double range = t.height / std::cos(t.incidence * M_PI / 180.0);
      const double predicted =
          lisar::planeWaveRangeError(halfDiagonal, range) / base["sensor"]["range_spacing_m"].get<double>();
      std::printf("%-8g %-7g %-5g %8.0f %8.3f %8.2f %8.2f %8.3f %8.3f %8.3f %9.4f %9.3f %8zu\n", e,
                  t.height, t.incidence, range, predicted, simExact2, simPlane, err.rmseDb,
                  err.layoverIou, err.shadowIou, err.energy, err.dihedralPx, err.dihedralRef);
      geo << e << "," << t.height << "," << t.incidence << "," << range << "," << predicted << ","
          << exactTime2 << "," << planeTime << "," << simExact2 << "," << simPlane << "," << err.rmseDb
          << "," << err.layoverIou << "," << err.shadowIou << "," << err.energy << ","
          << err.dihedralPx << "," << err.dihedralRef << "," << err.dihedralV << "\n";
      csv << sceneName << ",plane_wave(" << e << " m)," << t.height / 1000 << "km/" << t.incidence
          << "," << planeTime << "," << err.rmseDb << "," << err.layoverIou << "," << err.shadowIou
          << "," << err.energy << "," << err.dihedralPx << "\n";
    }
  }
  std::printf("(sim_*_s: the simulate stage alone, exact including the vertex warp; pred_px: "
              "d^2/2R over the range spacing)\nwrote %s\n", geoPath.c_str());
  return 0;
}
