// Speed against accuracy: each knob of the chain against a high-accuracy reference of the same
// scene (DTM 0.5 m, mesh error 0.05 m with walls, oversampling 8, double bounce on, speckle off,
// all on the reference's radar grid). Prints a table and writes a CSV for bench/plot_tradeoffs.sh.
//   bench_tradeoffs [--extent M] [--las FILE] [--csv FILE]
// Errors: RMSE of beta0 in dB over pixels lit in both, IoU of the layover and shadow masks
// (share > 0.5), relative energy difference, and the mean distance (pixels) from each dihedral
// pixel (double bounce > 5% of the reference's maximum) to the reference's nearest one.
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <string>
#include <vector>

#include "lisar/core/json_options.hpp"
#include "lisar/core/progress.hpp"
#include "lisar/core/raster.hpp"
#include "lisar/pipeline/pipeline.hpp"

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
  for (int i = 1; i + 1 < argc; i += 2) {
    const std::string a = argv[i];
    if (a == "--extent") extent = std::stod(argv[i + 1]);
    else if (a == "--las") las = argv[i + 1];
    else if (a == "--csv") csvPath = argv[i + 1];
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
  auto run = [&](const json& scene) {
    const auto summaries = lisar::pipeline::runScene(scene, work);
    double total = 0;
    for (const auto& s : summaries) {
      if (s.status == "ran") stageTime[s.name] = s.seconds;
      total += stageTime[s.name];
    }
    return std::pair{total, stageTime};
  };
  // The reference, then its grid fixed for every setting.
  auto [refTime, refStages] = run(base);
  const json meta = lisar::readJsonFile((work / sceneName / "sar" / "metadata.json").string());
  for (const char* k : {"rows", "cols", "azimuth0_m", "range0_m"}) base["sensor"][k] = meta["grid"][k];
  fs::copy_file(work / sceneName / "sar" / "image.exr", work / (sceneName + "_ref.exr"),
                fs::copy_options::overwrite_existing);
  const Layers ref = [&] {
    const lisar::ExrImage img = lisar::readExr(work / (sceneName + "_ref.exr"));
    return Layers{img.channel("intensity"), img.channel("layover"), img.channel("shadow"),
                  img.channel("double"), img.rows, img.cols};
  }();

  std::vector<Setting> settings;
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

  std::ofstream csv(csvPath);
  csv << "scene,knob,value,seconds,rmse_db,layover_iou,shadow_iou,energy_rel,dihedral_px\n";
  std::printf("%-22s %-6s %8s %8s %8s %8s %9s %9s\n", "knob", "value", "time_s", "rmse_dB",
              "lay_IoU", "shd_IoU", "energy", "dihed_px");
  std::printf("%-22s %-6s %8.2f %8.3f %8.3f %8.3f %9.4f %9.3f\n", "reference", "-", refTime, 0.0,
              1.0, 1.0, 0.0, 0.0);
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
  return 0;
}
