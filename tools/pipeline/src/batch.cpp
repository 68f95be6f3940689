// lisar batch: plan, per-tile processing (buffer, run, crop), worker threads, mosaic.
#include "lisar/pipeline/batch.hpp"

#include <fcntl.h>
#include <gdal_priv.h>
#include <gdal_utils.h>
#include <spawn.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <climits>
#include <cmath>
#include <condition_variable>
#include <cstdio>
#include <fstream>
#include <limits>
#include <map>
#include <mutex>
#include <set>
#include <sstream>
#include <thread>

#include "lisar/core/atomic_file.hpp"
#include "lisar/core/error.hpp"
#include "lisar/core/gdal_close.hpp"
#include "lisar/core/json_options.hpp"
#include "lisar/core/progress.hpp"
#include "lisar/core/raster.hpp"
#include "lisar/lidar/io.hpp"
#include "lisar/pipeline/pipeline.hpp"
#include "lisar/simulate/geocode.hpp"
#include "lisar/simulate/outputs.hpp"

extern char** environ;

namespace lisar::pipeline {

namespace fs = std::filesystem;
using nlohmann::json;

namespace {

constexpr double kPi = 3.14159265358979323846;

// Products cropped and mosaicked: file under run/, name in core/ and mosaic/, metric grid?
struct Product {
  const char* runPath;
  const char* name;
  bool metric;  // dtm/dsm/roughness are in metres; geocoded is in the cloud's own units
  std::vector<std::string> bandNames;
};
const std::vector<Product>& products() {
  static const std::vector<Product> list = {
      {"dtm.tif", "dtm", true, {}},
      {"mesh/dsm.tif", "dsm", true, {}},
      {"roughness/sigma_h.tif", "sigma_h", true, {}},
      {"products/geocoded.tif",
       "geocoded",
       false,
       {"backscatter (beta0 dB)", "layover share", "shadow share"}},
  };
  return list;
}

json extentJson(const Extent& e) { return json::array({e.minX, e.minY, e.maxX, e.maxY}); }
Extent extentFrom(const json& j) { return {j.at(0), j.at(1), j.at(2), j.at(3)}; }

std::string tileNameFor(const fs::path& p, std::set<std::string>& used) {
  std::string base = p.stem().string();
  if (base.empty()) base = "tile";
  std::string name = base;
  for (int k = 2; used.count(name); ++k) name = concat(base, "_", k);
  used.insert(name);
  return name;
}

// Percentile of a sample (sorted in place).
double percentile(std::vector<double>& v, double q) {
  if (v.empty()) return 0;
  const std::size_t k = std::min(v.size() - 1, std::size_t(q * double(v.size() - 1) + 0.5));
  std::nth_element(v.begin(), v.begin() + std::ptrdiff_t(k), v.end());
  return v[k];
}

// Appends the points of src at idx to dst, keeping every attribute either side has (missing
// values are zero; extra dimensions are matched by name, others get NaN).
void appendPoints(PointCloud& dst, const PointCloud& src, const std::vector<std::size_t>& idx) {
  const std::size_t n0 = dst.size(), n1 = n0 + idx.size();
  auto field = [&](auto& d, const auto& s) {
    if (d.empty() && s.empty()) return;
    d.resize(n0);
    for (std::size_t i : idx) d.push_back(s.empty() ? 0 : s[i]);
  };
  field(dst.x, src.x);
  field(dst.y, src.y);
  field(dst.z, src.z);
  field(dst.intensity, src.intensity);
  field(dst.returnNumber, src.returnNumber);
  field(dst.numberOfReturns, src.numberOfReturns);
  field(dst.classification, src.classification);
  field(dst.gpsTime, src.gpsTime);
  field(dst.scanAngleDeg, src.scanAngleDeg);
  field(dst.userData, src.userData);
  field(dst.pointSourceId, src.pointSourceId);
  field(dst.red, src.red);
  field(dst.green, src.green);
  field(dst.blue, src.blue);
  for (const auto& e : src.extra)
    if (!dst.findExtra(e.name) && n0 == 0) {
      ExtraDimension copy = e;
      copy.values.clear();
      dst.extra.push_back(copy);
    }
  for (auto& e : dst.extra) {
    const ExtraDimension* s = src.findExtra(e.name);
    e.values.resize(n0, std::nan(""));
    for (std::size_t i : idx) e.values.push_back(s ? s->values[i] : std::nan(""));
  }
  LISAR_CHECK(dst.x.size() == n1);
}

// The tile's scene: the user's scene with this tile's input and output.
json tileScene(const BatchPlan& plan, std::size_t i) {
  json scene = plan.scene;
  scene["input"] = (plan.tileDir(i) / "input.las").string();
  scene["output"] = (plan.tileDir(i) / "run").string();
  return scene;
}

int bandCount(const fs::path& path) {
  GDALAllRegister();
  GDALDatasetH ds = GDALOpen(path.c_str(), GA_ReadOnly);
  if (!ds) throw Error(concat(path.string(), ": cannot open the raster"));
  const int n = GDALGetRasterCount(ds);
  GDALClose(ds);
  return n;
}

void cropProduct(const fs::path& in, const fs::path& out, const Extent& e,
                 const std::vector<std::string>& names) {
  const int bands = bandCount(in);
  std::vector<RasterF> cropped;
  for (int b = 1; b <= bands; ++b) cropped.push_back(cropToExtent(readRasterF(in, b), e));
  std::vector<const RasterF*> ptrs;
  for (const auto& c : cropped) ptrs.push_back(&c);
  writeGeoTiff(out, ptrs, names);
}

// The radar grid of a tile on a lattice shared by every tile (pixel centres at whole multiples
// of the spacings in the plane-wave frame), wide enough for the buffered cloud with its
// double-bounce mirror image: tiles' radar pixels then sample the same positions, so their
// geocoded products and radar images agree pixel for pixel. Only for a fixed plane-wave
// geometry (no orbit, no pass, no explicit grid); returns a note for the log.
// A fixed plane-wave geometry: no explicit grid, no pass, no orbit (the tiles then share it).
bool fixedPlaneWave(const json& scene) {
  if (!scene.is_object()) return false;
  if (scene.contains("sensor") && scene["sensor"].contains("rows")) return false;
  const json acquisition = scene.value("acquisition", json::object());
  return acquisition.value("pass", std::string()).empty() &&
         acquisition.value("orbit", json::object()).empty();
}

std::string alignRadarGrid(json& scene, const PointCloud& cloud) {
  const json defaults = defaultScene();
  json sensor = defaults["sensor"];
  if (scene.contains("sensor"))
    for (const auto& [k, v] : scene["sensor"].items()) sensor[k] = v;
  if (!fixedPlaneWave(scene)) return "radar grid: the scene's own (not aligned across tiles)";
  PlaneWaveGrid g;
  try {
    g.headingDeg = sensor.at("heading_deg").get<double>();
    g.incidenceDeg = sensor.at("incidence_deg").get<double>();
    g.rightLooking = sensor.at("look").get<std::string>() != "left";
    g.groundRange = sensor.at("range").get<std::string>() == "ground";
    g.azimuthSpacing = sensor.at("azimuth_spacing_m").get<double>();
    g.rangeSpacing = sensor.at("range_spacing_m").get<double>();
  } catch (const json::exception& e) {
    throw Error(concat("sensor: ", e.what()));
  }
  if (!(g.azimuthSpacing > 0 && g.rangeSpacing > 0) || cloud.empty())
    return "radar grid: the scene's own";
  const double hf = cloud.crs.horizontalToMetre(), vf = cloud.crs.verticalToMetre();
  double zLow = INFINITY;
  for (double z : cloud.z) zLow = std::min(zLow, z * vf);
  double r0 = INFINITY, r1 = -INFINITY, c0 = INFINITY, c1 = -INFINITY;
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    const double x = cloud.x[i] * hf, y = cloud.y[i] * hf, z = cloud.z[i] * vf;
    for (double h : {z, zLow, 2 * zLow - z}) {  // the point, its foot, its mirror image
      const auto rc = g.radarFromMap(Vec3d{x, y, h});
      r0 = std::min(r0, rc[0]), r1 = std::max(r1, rc[0]);
      c0 = std::min(c0, rc[1]), c1 = std::max(c1, rc[1]);
    }
  }
  // Margin: the DSM's cells and walls reach a little beyond the points.
  const int mr = int(std::ceil(3.0 / g.azimuthSpacing)) + 2;
  const int mc = int(std::ceil(3.0 / g.rangeSpacing)) + 2;
  const long long row0 = (long long)std::floor(r0) - mr, row1 = (long long)std::ceil(r1) + mr;
  const long long col0 = (long long)std::floor(c0) - mc, col1 = (long long)std::ceil(c1) + mc;
  json& out = scene["sensor"];
  out["rows"] = row1 - row0 + 1;
  out["cols"] = col1 - col0 + 1;
  out["azimuth0_m"] = double(row0) * g.azimuthSpacing;
  out["range0_m"] = double(col0) * g.rangeSpacing;
  return concat("radar grid aligned: ", row1 - row0 + 1, " x ", col1 - col0 + 1,
                " pixels from azimuth ", out["azimuth0_m"].get<double>(), " m, range ",
                out["range0_m"].get<double>(), " m");
}

std::string isoNow() {
  const std::time_t t = std::time(nullptr);
  char buf[32];
  std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%SZ", std::gmtime(&t));
  return buf;
}

std::string shellQuote(const std::string& s) {
  std::string q = "'";
  for (char ch : s) q += ch == '\'' ? std::string("'\\''") : std::string(1, ch);
  return q + "'";
}

}  // namespace

RasterF cropToExtent(const RasterF& r, const Extent& e) {
  const GeoTransform& t = r.transform;
  const double cw = t.cellWidth(), ch = t.cellHeight();
  const int c0 = int(std::ceil((e.minX - t.t[0]) / cw - 0.5 - 1e-9));
  const int c1 = int(std::ceil((e.maxX - t.t[0]) / cw - 0.5 - 1e-9));
  const int r0 = int(std::ceil((t.t[3] - e.maxY) / ch - 0.5 - 1e-9));
  const int r1 = int(std::ceil((t.t[3] - e.minY) / ch - 0.5 - 1e-9));
  const float nan = std::numeric_limits<float>::quiet_NaN();
  const float fill = r.nodata ? float(*r.nodata) : nan;
  RasterF out(std::max(0, c1 - c0), std::max(0, r1 - r0), fill);
  out.transform = GeoTransform::northUp(t.t[0] + c0 * cw, t.t[3] - r0 * ch, cw);
  out.crsWkt = r.crsWkt;
  out.nodata = r.nodata ? r.nodata : std::optional<double>(nan);
  for (int row = 0; row < out.rows; ++row)
    for (int col = 0; col < out.cols; ++col)
      if (r.inside(col + c0, row + r0)) out.at(col, row) = r.at(col + c0, row + r0);
  return out;
}

double batchBufferM(double groundWindowM, double hMaxM, double incidenceDeg, double gridM) {
  const double theta = incidenceDeg * kPi / 180.0;
  const double layover = hMaxM / std::tan(theta), shadow = hMaxM * std::tan(theta);
  return std::max({groundWindowM, layover, shadow}) + 2 * gridM;
}

// planBatch's --tile-size: one pass over `input` bins its points into the cells of a square
// lattice of side tileSizeM (metres) and appends a tile per cell that holds points, its core
// the cell itself.
static void cutIntoTiles(const fs::path& input, double tileSizeM, std::set<std::string>& used,
                  bool& unitKnown, std::string& crsWkt, BatchPlan& plan) {
  struct Cell {
    Extent bounds{INFINITY, INFINITY, -INFINITY, -INFINITY};
    std::uint64_t points = 0;
    std::vector<double> zs;
  };
  std::map<std::pair<long long, long long>, Cell> cells;
  BatchTile failed;
  failed.input = input;
  try {
    if (!fs::exists(input)) throw Error(concat(input.string(), ": no such file"));
    const LasHeaderInfo header = readLasHeader(input);
    const std::uint64_t stride = std::max<std::uint64_t>(1, header.pointCount / 2000000);
    std::string wkt;
    double unit = 1, side = 0;
    std::uint64_t n = 0;
    readLasChunked(input, 1 << 20, [&](const PointCloud& chunk) {
      wkt = chunk.crs.wkt();
      unit = chunk.crs.horizontalToMetre();
      side = tileSizeM / unit;
      for (std::size_t i = 0; i < chunk.size(); ++i, ++n) {
        const double x = chunk.x[i], y = chunk.y[i];
        Cell& c = cells[{(long long)std::floor(x / side), (long long)std::floor(y / side)}];
        c.bounds = {std::min(c.bounds.minX, x), std::min(c.bounds.minY, y),
                    std::max(c.bounds.maxX, x), std::max(c.bounds.maxY, y)};
        ++c.points;
        if (n % stride == 0) c.zs.push_back(chunk.z[i] * chunk.crs.verticalToMetre());
      }
    });
    if (n == 0) throw Error(concat(input.string(), ": the file has no points"));
    if (unitKnown && wkt != crsWkt)
      throw Error(concat(input.string(), ": its CRS differs from the first tile's"));
    if (!unitKnown) {
      unitKnown = true;
      crsWkt = wkt;
      plan.unitToMetre = unit;
    }
    for (auto& [key, c] : cells) {
      BatchTile tile;
      tile.input = input;
      tile.cut = true;
      tile.name = tileNameFor(
          fs::path(concat(input.stem().string(), "_", key.first, "_", key.second, ".las")), used);
      tile.points = c.points;
      tile.bounds = c.bounds;
      tile.core = {double(key.first) * side, double(key.second) * side,
                   double(key.first + 1) * side, double(key.second + 1) * side};
      if (c.zs.empty()) c.zs.push_back(0);
      tile.zLow = percentile(c.zs, 0.01);
      tile.zHigh = percentile(c.zs, 0.999);
      plan.tiles.push_back(tile);
    }
  } catch (const Error& err) {
    failed.name = tileNameFor(input, used);
    failed.error = err.what();
    plan.tiles.push_back(failed);
  }
}

BatchPlan planBatch(const json& userScene, const fs::path& baseDir,
                    const std::vector<fs::path>& tiles, const fs::path& outDir,
                    double tileSizeM) {
  if (tiles.empty()) throw Error("batch: no tiles given");
  if (!(tileSizeM >= 0 && std::isfinite(tileSizeM)))
    throw Error(concat("batch: --tile-size must be > 0 metres (got ", tileSizeM, ")"));
  if (!userScene.is_object()) throw Error("batch: the scene must be a JSON object");
  BatchPlan plan;
  plan.scene = userScene;
  plan.tileSizeM = tileSizeM;
  plan.baseDir = fs::absolute(baseDir);
  plan.outDir = fs::absolute(outDir).lexically_normal();
  // Options the buffer depends on, from the scene over the defaults.
  const json defaults = defaultScene();
  auto value = [&](const json::json_pointer& ptr) {
    return userScene.contains(ptr) ? userScene.at(ptr) : defaults.at(ptr);
  };
  try {
    plan.incidenceDeg = value("/sensor/incidence_deg"_json_pointer).get<double>();
    plan.groundWindowM = value("/ground/smrf/max_window"_json_pointer).get<double>();
    plan.gridM = value("/dtm/resolution"_json_pointer).get<double>();
  } catch (const json::exception& e) {
    throw Error(concat("batch: scene: ", e.what()));
  }
  if (!(plan.gridM > 0)) throw Error("batch: dtm.resolution must be positive");
  if (tileSizeM > 0 && std::abs(tileSizeM / plan.gridM - std::round(tileSizeM / plan.gridM)) > 1e-9)
    throw Error(concat("batch: --tile-size ", tileSizeM, " m must be a whole multiple of ",
                       "dtm.resolution (", plan.gridM, " m), so that the tiles' rasters meet"));
  if (!(plan.incidenceDeg > 0 && plan.incidenceDeg < 90))
    throw Error("batch: sensor.incidence_deg must be between 0 and 90 degrees");

  std::set<std::string> used;
  bool unitKnown = false;
  std::string crsWkt;
  for (const fs::path& path : tiles) {
    BatchTile tile;
    tile.input = fs::absolute(path).lexically_normal();
    if (tileSizeM > 0) {
      cutIntoTiles(tile.input, tileSizeM, used, unitKnown, crsWkt, plan);
      continue;
    }
    tile.name = tileNameFor(path, used);
    try {
      if (!fs::exists(tile.input)) throw Error(concat(tile.input.string(), ": no such file"));
      Extent e{INFINITY, INFINITY, -INFINITY, -INFINITY};
      std::vector<double> zs;
      std::uint64_t n = 0;
      std::string wkt;
      double unit = 1;
      // A bounded z sample (every k-th point) keeps planning memory small on large tiles.
      const LasHeaderInfo header = readLasHeader(tile.input);
      const std::uint64_t stride = std::max<std::uint64_t>(1, header.pointCount / 200000);
      readLasChunked(tile.input, 1 << 20, [&](const PointCloud& chunk) {
        wkt = chunk.crs.wkt();
        unit = chunk.crs.horizontalToMetre();
        for (std::size_t i = 0; i < chunk.size(); ++i, ++n) {
          e.minX = std::min(e.minX, chunk.x[i]);
          e.maxX = std::max(e.maxX, chunk.x[i]);
          e.minY = std::min(e.minY, chunk.y[i]);
          e.maxY = std::max(e.maxY, chunk.y[i]);
          if (n % stride == 0) zs.push_back(chunk.z[i] * chunk.crs.verticalToMetre());
        }
      });
      if (n == 0) throw Error(concat(tile.input.string(), ": the tile has no points"));
      if (unitKnown && wkt != crsWkt)
        throw Error(concat(tile.input.string(), ": its CRS differs from the first tile's"));
      if (!unitKnown) {
        unitKnown = true;
        crsWkt = wkt;
        plan.unitToMetre = unit;
      }
      tile.points = n;
      tile.bounds = e;
      tile.zLow = percentile(zs, 0.01);
      tile.zHigh = percentile(zs, 0.999);
    } catch (const Error& err) {
      tile.error = err.what();
    }
    plan.tiles.push_back(tile);
  }
  // Cores: bounds rounded to a tiling lattice, so that tiles cut on round coordinates meet
  // exactly even when sparse points stop short of the cut: a power of ten (tile units) at most a
  // fifth of the smallest tile side, and at least the DTM cell.
  double minSide = INFINITY;
  for (const BatchTile& t : plan.tiles)
    if (t.error.empty())
      minSide = std::min({minSide, t.bounds.maxX - t.bounds.minX, t.bounds.maxY - t.bounds.minY});
  double g = plan.gridM / plan.unitToMetre;
  if (std::isfinite(minSide) && minSide / 5 > g) {
    const double decade = std::pow(10.0, std::floor(std::log10(minSide / 5)));
    g = std::max(g, std::round(decade / g) * g);
  }
  plan.coreGrid = g;
  for (BatchTile& t : plan.tiles) {
    if (!t.error.empty() || t.cut) continue;
    t.core = {std::round(t.bounds.minX / g) * g, std::round(t.bounds.minY / g) * g,
              std::round(t.bounds.maxX / g) * g, std::round(t.bounds.maxY / g) * g};
    if (t.core.maxX <= t.core.minX) t.core.maxX = t.core.minX + g;
    if (t.core.maxY <= t.core.minY) t.core.maxY = t.core.minY + g;
  }
  assignTileBuffers(plan);
  return plan;
}

void assignTileBuffers(BatchPlan& plan) {
  const double u = plan.unitToMetre;
  auto reachM = [&](double h) {
    return batchBufferM(plan.groundWindowM, h, plan.incidenceDeg, plan.gridM);
  };
  plan.hMaxM = 0;
  plan.bufferM = 0;
  for (BatchTile& t : plan.tiles) {
    if (!t.error.empty()) continue;
    double h = t.zHigh - t.zLow;
    for (const BatchTile& o : plan.tiles) {
      if (!o.error.empty() || &o == &t) continue;
      const double spread = o.zHigh - o.zLow;
      if (spread <= h) continue;
      // Chebyshev distance (metres) from o's points to t's core: the buffer is a square.
      const double dx = std::max({0.0, o.bounds.minX - t.core.maxX, t.core.minX - o.bounds.maxX});
      const double dy = std::max({0.0, o.bounds.minY - t.core.maxY, t.core.minY - o.bounds.maxY});
      if (std::max(dx, dy) * u < reachM(spread)) h = spread;
    }
    t.hMaxM = std::max(0.0, h);
    t.bufferM = reachM(t.hMaxM);
    plan.hMaxM = std::max(plan.hMaxM, t.hMaxM);
    plan.bufferM = std::max(plan.bufferM, t.bufferM);
  }
  if (plan.bufferM == 0) plan.bufferM = reachM(0);
}

void writePlan(const BatchPlan& plan) {
  json tiles = json::array();
  for (const BatchTile& t : plan.tiles)
    tiles.push_back({{"name", t.name},
                     {"input", t.input.string()},
                     {"bounds", extentJson(t.bounds)},
                     {"core", extentJson(t.core)},
                     {"points", t.points},
                     {"z_low", t.zLow},
                     {"z_high", t.zHigh},
                     {"h_max_m", t.hMaxM},
                     {"buffer_m", t.bufferM},
                     {"cut", t.cut},
                     {"error", t.error}});
  const json j = {{"scene", plan.scene},
                  {"base_dir", plan.baseDir.string()},
                  {"unit_to_metre", plan.unitToMetre},
                  {"incidence_deg", plan.incidenceDeg},
                  {"ground_window_m", plan.groundWindowM},
                  {"h_max_m", plan.hMaxM},
                  {"buffer_m", plan.bufferM},
                  {"grid_m", plan.gridM},
                  {"core_grid", plan.coreGrid},
                  {"tile_size_m", plan.tileSizeM},
                  {"tiles", tiles}};
  ensureDirectory(plan.outDir);
  writeFileAtomic(plan.outDir / "batch.json", j.dump(2));
}

BatchPlan readPlan(const fs::path& outDir) {
  const fs::path file = outDir / "batch.json";
  if (!fs::exists(file))
    throw Error(
        concat(file.string(), ": no batch plan (run lisar batch SCENE TILES -o DIR first)"));
  const json j = readJsonFile(file.string());
  BatchPlan plan;
  try {
    plan.scene = j.at("scene");
    plan.baseDir = j.at("base_dir").get<std::string>();
    plan.outDir = fs::absolute(outDir).lexically_normal();
    plan.unitToMetre = j.at("unit_to_metre");
    plan.incidenceDeg = j.at("incidence_deg");
    plan.groundWindowM = j.at("ground_window_m");
    plan.hMaxM = j.at("h_max_m");
    plan.bufferM = j.at("buffer_m");
    plan.gridM = j.at("grid_m");
    plan.coreGrid = j.at("core_grid");
    plan.tileSizeM = j.value("tile_size_m", 0.0);
    for (const json& t : j.at("tiles")) {
      BatchTile tile;
      tile.name = t.at("name");
      tile.input = t.at("input").get<std::string>();
      tile.bounds = extentFrom(t.at("bounds"));
      tile.core = extentFrom(t.at("core"));
      tile.points = t.at("points");
      tile.zLow = t.at("z_low");
      tile.zHigh = t.at("z_high");
      // Plans written before per-tile buffers: the global one.
      tile.hMaxM = t.value("h_max_m", plan.hMaxM);
      tile.bufferM = t.value("buffer_m", plan.bufferM);
      tile.cut = t.value("cut", false);
      tile.error = t.at("error");
      plan.tiles.push_back(tile);
    }
  } catch (const json::exception& e) {
    throw Error(concat(file.string(), ": not a batch plan (", e.what(), ")"));
  }
  return plan;
}

bool tileDone(const BatchPlan& plan, std::size_t index) {
  std::error_code ec;
  return fs::exists(plan.tileDir(index) / "DONE", ec);
}

TileResult processTile(const BatchPlan& plan, std::size_t index) {
  if (index >= plan.tiles.size())
    throw Error(concat("batch: tile index ", index, " is out of range (the plan has ",
                       plan.tiles.size(), " tiles)"));
  const BatchTile& tile = plan.tiles[index];
  TileResult result;
  result.name = tile.name;
  if (tileDone(plan, index)) {
    result.status = "skipped";
    return result;
  }
  const auto start = std::chrono::steady_clock::now();
  const fs::path dir = plan.tileDir(index);
  try {
    if (!tile.error.empty()) throw Error(tile.error);
    ensureDirectory(dir / "core");
    // 1. The buffered input: this tile and every neighbour whose extent reaches the buffer.
    const fs::path input = dir / "input.las";
    PointCloud merged;  // the buffered input, kept for the radar lattice (no second read)
    const Extent wanted = tile.core.grown(plan.buffer(index));
    std::fprintf(stderr, "batch: %s: h_max %.1f m, buffer %.1f m\n", tile.name.c_str(), tile.hMaxM,
                 tile.bufferM);
    if (!fs::exists(input)) {  // atomic: present means complete
      bool crsSet = false;
      std::set<fs::path> readFiles;  // tiles cut from one file: the file is read once
      ReadOptions byBox;  // a COPC file decodes only the octree nodes that meet the box
      byBox.box = std::array<double, 4>{wanted.minX, wanted.minY, wanted.maxX, wanted.maxY};
      for (std::size_t j = 0; j < plan.tiles.size(); ++j) {
        const BatchTile& other = plan.tiles[j];
        if (!other.error.empty() || !other.bounds.intersects(wanted)) continue;
        if (!readFiles.insert(other.input).second) continue;
        const PointCloud cloud = readPointCloud(other.input, byBox);
        std::vector<std::size_t> keep;
        for (std::size_t i = 0; i < cloud.size(); ++i)
          if (wanted.contains(cloud.x[i], cloud.y[i])) keep.push_back(i);
        if (!crsSet) {
          merged.crs = cloud.crs;
          crsSet = true;
        }
        appendPoints(merged, cloud, keep);
        std::fprintf(stderr, "batch: %s: %zu points from %s\n", tile.name.c_str(), keep.size(),
                     other.name.c_str());
      }
      writeLas(input, merged);
      result.points = merged.size();
    } else {
      merged = readPointCloud(input);
      result.points = merged.size();
    }
    // 2. The chain, on the shared radar lattice.
    json scene = tileScene(plan, index);
    const std::string gridNote = alignRadarGrid(scene, merged);
    merged = PointCloud();  // free it before the chain runs
    std::fprintf(stderr, "batch: %s: %s\n", tile.name.c_str(), gridNote.c_str());
    const auto summaries = runScene(scene, plan.baseDir);
    for (const auto& s : summaries)
      std::fprintf(stderr, "batch: %s: %-10s %-11s %8.2f s  %s\n", tile.name.c_str(),
                   s.name.c_str(), s.status.c_str(), s.seconds, s.note.c_str());
    // 3. Crops to the core (metric products in metres, geocoded in the tile units).
    for (const Product& p : products()) {
      const fs::path in = dir / "run" / p.runPath;
      if (!fs::exists(in)) throw Error(concat(in.string(), ": the run did not write it"));
      const double f = p.metric ? plan.unitToMetre : 1.0;
      const Extent core{tile.core.minX * f, tile.core.minY * f, tile.core.maxX * f,
                        tile.core.maxY * f};
      cropProduct(in, dir / "core" / (std::string(p.name) + ".tif"), core, p.bandNames);
    }
  } catch (const Error& e) {
    throw Error(concat("tile ", tile.name, " (", tile.input.string(), "): ", e.what()));
  }
  result.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  result.status = "done";
  // 4. DONE last: its presence means every output above is complete.
  writeFileAtomic(dir / "DONE", json{{"tile", tile.name},
                                     {"points", result.points},
                                     {"seconds", result.seconds},
                                     {"finished", isoNow()}}
                                    .dump(2));
  return result;
}

TileResult runTileSubprocess(const BatchPlan& plan, std::size_t index, const fs::path& executable) {
  TileResult result;
  result.name = plan.tiles.at(index).name;
  if (tileDone(plan, index)) {
    result.status = "skipped";
    return result;
  }
  const fs::path dir = plan.tileDir(index);
  ensureDirectory(dir);
  const fs::path log = dir / "log.txt";
  const std::string exe = executable.string(), idx = std::to_string(index),
                    out = plan.outDir.string();
  std::vector<std::string> args = {exe, "batch", "--tile-index", idx, "-o", out};
  std::vector<char*> argv;
  for (auto& a : args) argv.push_back(a.data());
  argv.push_back(nullptr);
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_addopen(&actions, 1, log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  posix_spawn_file_actions_adddup2(&actions, 1, 2);
  posix_spawn_file_actions_addopen(&actions, 0, "/dev/null", O_RDONLY, 0);
  const auto start = std::chrono::steady_clock::now();
  pid_t pid = 0;
  const int rc = posix_spawn(&pid, exe.c_str(), &actions, nullptr, argv.data(), environ);
  posix_spawn_file_actions_destroy(&actions);
  if (rc != 0) {
    result.status = "failed";
    result.error = concat("cannot start ", exe, ": ", std::strerror(rc));
    return result;
  }
  int status = 0;
  struct rusage usage {};
  while (wait4(pid, &status, 0, &usage) < 0 && errno == EINTR) {
  }
  result.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  result.peakRssKb = usage.ru_maxrss;
  if (WIFEXITED(status) && WEXITSTATUS(status) == 0 && tileDone(plan, index)) {
    result.status = "done";
    try {
      result.points = readJsonFile((dir / "DONE").string()).value("points", std::uint64_t(0));
    } catch (const Error&) {
    }
    return result;
  }
  result.status = "failed";
  std::ifstream in(log);
  std::string line, last;
  while (std::getline(in, line))
    if (line.rfind("lisar: ", 0) == 0) last = line.substr(7);
  if (last.empty())
    last = WIFSIGNALED(status) ? concat("killed by signal ", WTERMSIG(status))
                               : concat("exit status ", WEXITSTATUS(status));
  result.error = concat(last, " (log: ", log.string(), ")");
  return result;
}

std::vector<TileResult> runTiles(const BatchPlan& plan, const BatchRunOptions& options) {
  const std::size_t n = plan.tiles.size();
  std::vector<TileResult> results(n);
  TileRunner runner = options.runner ? options.runner : TileRunner(processTile);
  std::atomic<std::size_t> next{0};
  std::mutex mutex;
  std::size_t finished = 0, failed = 0;
  Progress progress("batch tiles", n);
  auto work = [&] {
    for (std::size_t i; (i = next++) < n;) {
      TileResult r;
      try {
        r = runner(plan, i);
      } catch (const std::exception& e) {
        r.name = plan.tiles[i].name;
        r.status = "failed";
        r.error = e.what();
      }
      std::lock_guard lock(mutex);
      if (r.status == "failed") {
        ++failed;
        std::fprintf(stderr, "\nbatch: tile %s failed: %s\n", r.name.c_str(), r.error.c_str());
      }
      results[i] = std::move(r);
      progress.update(++finished);
    }
  };
  const int jobs = std::max(1, std::min<int>(options.jobs, int(n)));
  std::vector<std::thread> threads;
  for (int t = 1; t < jobs; ++t) threads.emplace_back(work);
  work();
  for (auto& t : threads) t.join();
  progress.finish();
  return results;
}

std::vector<fs::path> mosaicTiles(const BatchPlan& plan) {
  GDALAllRegister();
  const fs::path dir = plan.outDir / "mosaic";
  ensureDirectory(dir);
  std::vector<fs::path> written;
  for (const Product& p : products()) {
    std::vector<std::string> sources;
    for (std::size_t i = 0; i < plan.tiles.size(); ++i) {
      const fs::path core = plan.tileDir(i) / "core" / (std::string(p.name) + ".tif");
      if (tileDone(plan, i) && fs::exists(core)) sources.push_back(core.string());
    }
    if (sources.empty()) continue;
    std::vector<const char*> names;
    for (const auto& s : sources) names.push_back(s.c_str());
    // VRT first (to a temporary name in the same folder, so relative source paths hold).
    const fs::path vrt = dir / (std::string(p.name) + ".vrt");
    AtomicOutput vrtOut(vrt);  // temporary names unique per process (two batches, one folder)
    const fs::path& vrtTmp = vrtOut.tempPath();
    const char* vrtArgs[] = {"-resolution", "highest", nullptr};
    GDALBuildVRTOptions* vo = GDALBuildVRTOptionsNew(const_cast<char**>(vrtArgs), nullptr);
    int usageError = 0;
    GDALDatasetH v =
        GDALBuildVRT(vrtTmp.c_str(), int(names.size()), nullptr, names.data(), vo, &usageError);
    GDALBuildVRTOptionsFree(vo);
    if (!v) throw Error(concat(vrt.string(), ": GDALBuildVRT failed: ", CPLGetLastErrorMsg()));
    closeGdalDataset(v, vrt);
    vrtOut.commit();
    written.push_back(vrt);
    // Merged GeoTIFF from the VRT.
    const fs::path tif = dir / (std::string(p.name) + ".tif");
    AtomicOutput tifOut(tif);
    const fs::path& tifTmp = tifOut.tempPath();
    GDALDatasetH src = GDALOpen(vrt.c_str(), GA_ReadOnly);
    if (!src) throw Error(concat(vrt.string(), ": cannot open the VRT"));
    const char* tArgs[] = {
        "-of",  "GTiff", "-co", "TILED=YES", "-co", "COMPRESS=DEFLATE", "-co", "BIGTIFF=IF_SAFER",
        nullptr};
    GDALTranslateOptions* to = GDALTranslateOptionsNew(const_cast<char**>(tArgs), nullptr);
    GDALDatasetH merged = GDALTranslate(tifTmp.c_str(), src, to, &usageError);
    GDALTranslateOptionsFree(to);
    GDALClose(src);
    if (!merged)
      throw Error(concat(tif.string(), ": GDALTranslate failed: ", CPLGetLastErrorMsg()));
    closeGdalDataset(merged, tif);
    tifOut.commit();
    written.push_back(tif);
  }
  std::string note;
  for (const fs::path& f : mosaicRadar(plan, &note)) written.push_back(f);
  if (!note.empty()) std::fprintf(stderr, "batch: radar-geometry mosaic: %s\n", note.c_str());
  return written;
}

std::vector<fs::path> mosaicRadar(const BatchPlan& plan, std::string* note) {
  auto skip = [&](const std::string& why) {
    if (note) *note = why;
    return std::vector<fs::path>{};
  };
  // The finished tiles with a radar image, and where each sits on the lattice.
  struct RadarTile {
    std::size_t index;
    json meta;
    long long row0 = 0, col0 = 0;
    int rows = 0, cols = 0;
    Extent coreM;  // metres
    std::size_t owned = 0;
  };
  std::vector<RadarTile> tiles;
  for (std::size_t i = 0; i < plan.tiles.size(); ++i) {
    const fs::path sar = plan.tileDir(i) / "run" / "sar";
    if (!tileDone(plan, i) || !fs::exists(sar / "metadata.json") || !fs::exists(sar / "image.exr"))
      continue;
    RadarTile t;
    t.index = i;
    t.meta = readJsonFile((sar / "metadata.json").string());
    const double u = plan.unitToMetre;
    const Extent& c = plan.tiles[i].core;
    t.coreM = {c.minX * u, c.minY * u, c.maxX * u, c.maxY * u};
    tiles.push_back(std::move(t));
  }
  if (tiles.empty()) return skip("no finished tile has a radar image");
  if (!fixedPlaneWave(plan.scene))
    return skip("the scene's radar geometry (orbit, pass or explicit grid) differs per tile");
  const fs::path dtmPath = plan.outDir / "mosaic" / "dtm.tif";
  if (!fs::exists(dtmPath)) return skip(concat(dtmPath.string(), " is missing"));
  const json& sensor0 = tiles[0].meta.at("sensor");
  PlaneWaveGrid g;
  try {
    g.headingDeg = sensor0.at("heading_deg");
    g.incidenceDeg = sensor0.at("incidence_deg");
    g.rightLooking = sensor0.at("look") != "left";
    g.groundRange = sensor0.at("range") == "ground";
    g.azimuthSpacing = tiles[0].meta.at("grid").at("azimuth_spacing_m");
    g.rangeSpacing = tiles[0].meta.at("grid").at("range_spacing_m");
    for (RadarTile& t : tiles) {
      const json& s = t.meta.at("sensor");
      const json& grid = t.meta.at("grid");
      for (const char* key : {"heading_deg", "incidence_deg", "look", "range"})
        if (s.at(key) != sensor0.at(key))
          return skip(concat("tile ", plan.tiles[t.index].name, ": sensor ", key, " differs"));
      if (grid.at("azimuth_spacing_m") != tiles[0].meta["grid"]["azimuth_spacing_m"] ||
          grid.at("range_spacing_m") != tiles[0].meta["grid"]["range_spacing_m"])
        return skip(concat("tile ", plan.tiles[t.index].name, ": other pixel spacings"));
      const double r0 = grid.at("azimuth0_m").get<double>() / g.azimuthSpacing;
      const double c0 = grid.at("range0_m").get<double>() / g.rangeSpacing;
      if (std::abs(r0 - std::round(r0)) > 1e-6 || std::abs(c0 - std::round(c0)) > 1e-6)
        return skip(
            concat("tile ", plan.tiles[t.index].name, ": its radar grid is off the lattice"));
      t.row0 = std::llround(r0);
      t.col0 = std::llround(c0);
      t.rows = grid.at("rows");
      t.cols = grid.at("cols");
    }
  } catch (const json::exception& e) {
    throw Error(concat("batch: radar mosaic: a tile's sar/metadata.json: ", e.what()));
  }
  // The union of the tiles' grids (lattice indices).
  long long R0 = LLONG_MAX, C0 = LLONG_MAX, R1 = LLONG_MIN, C1 = LLONG_MIN;
  for (const RadarTile& t : tiles) {
    R0 = std::min(R0, t.row0), C0 = std::min(C0, t.col0);
    R1 = std::max(R1, t.row0 + t.rows), C1 = std::max(C1, t.col0 + t.cols);
  }
  const long long urows = R1 - R0, ucols = C1 - C0;
  // Owner of each pixel: the tile whose core holds its ground point on the mosaic DTM.
  const RasterF dtm = readRasterF(dtmPath);
  double zStart = 0;
  {
    std::vector<double> zs;
    const std::size_t stride = std::max<std::size_t>(1, dtm.values.size() / 65536);
    for (std::size_t i = 0; i < dtm.values.size(); i += stride)
      if (!dtm.isNodata(dtm.values[i])) zs.push_back(dtm.values[i]);
    zStart = percentile(zs, 0.5);
  }
  g.azimuth0 = double(R0) * g.azimuthSpacing;
  g.range0 = double(C0) * g.rangeSpacing;
  const double tol = 1e-4 * std::min(g.azimuthSpacing, g.rangeSpacing);
  std::vector<int> owner(std::size_t(urows * ucols), -1);
  std::size_t last = 0;
  for (long long row = 0; row < urows; ++row) {
    double z = zStart;
    for (long long col = 0; col < ucols; ++col) {
      auto xy = g.mapFromRadar(double(row), double(col), z);
      bool onDtm = false;
      for (int it = 0; it < 50; ++it) {
        const auto h = sampleBilinear(dtm, xy[0], xy[1]);
        if (!h) break;
        onDtm = true;
        const auto next = g.mapFromRadar(double(row), double(col), *h);
        const double moved = std::hypot(next[0] - xy[0], next[1] - xy[1]);
        xy = next;
        z = *h;
        if (moved < tol) break;
      }
      if (!onDtm) {
        z = zStart;
        continue;
      }
      auto inCore = [&](std::size_t k) {
        const Extent& e = tiles[k].coreM;
        return xy[0] >= e.minX && xy[0] < e.maxX && xy[1] >= e.minY && xy[1] < e.maxY;
      };
      std::size_t k = last;
      if (!inCore(k)) {
        k = tiles.size();
        for (std::size_t j = 0; j < tiles.size(); ++j)
          if (inCore(j)) {
            k = j;
            break;
          }
      }
      if (k == tiles.size()) continue;
      last = k;
      owner[std::size_t(row * ucols + col)] = int(k);
    }
  }
  // Crop to the owned pixels.
  long long or0 = urows, oc0 = ucols, or1 = -1, oc1 = -1;
  for (long long row = 0; row < urows; ++row)
    for (long long col = 0; col < ucols; ++col)
      if (owner[std::size_t(row * ucols + col)] >= 0) {
        or0 = std::min(or0, row), or1 = std::max(or1, row);
        oc0 = std::min(oc0, col), oc1 = std::max(oc1, col);
      }
  if (or1 < 0) return skip("no radar pixel has its ground point in a finished core");
  const int rows = int(or1 - or0 + 1), cols = int(oc1 - oc0 + 1);
  // Layers: a single run's, in its order, then any others the tiles have.
  std::vector<std::string> names = {"intensity", "single",    "double", "shadow",
                                    "layover",   "incidence", "height", "count"};
  const float nan = std::numeric_limits<float>::quiet_NaN();
  std::vector<std::vector<float>> layers;
  std::size_t uncovered = 0;
  std::vector<char> filled(std::size_t(rows) * cols, 0);
  for (std::size_t k = 0; k < tiles.size(); ++k) {
    RadarTile& t = tiles[k];
    const ExrImage img = readExr(plan.tileDir(t.index) / "run" / "sar" / "image.exr");
    if (img.rows != t.rows || img.cols != t.cols)
      throw Error(concat(plan.tileDir(t.index).string(), "/run/sar/image.exr: ", img.rows, " x ",
                         img.cols, " pixels, its metadata.json says ", t.rows, " x ", t.cols));
    if (k == 0) {
      std::vector<std::string> present;
      for (const auto& n : names)
        if (std::find(img.names.begin(), img.names.end(), n) != img.names.end())
          present.push_back(n);
      for (const auto& n : img.names)
        if (std::find(names.begin(), names.end(), n) == names.end()) present.push_back(n);
      names = present;
      layers.assign(names.size(), std::vector<float>(std::size_t(rows) * cols, nan));
    }
    std::vector<const std::vector<float>*> src;
    for (const auto& n : names) src.push_back(&img.channel(n));
    const long long dr = t.row0 - R0 - or0, dc = t.col0 - C0 - oc0;
    for (int r = 0; r < t.rows; ++r) {
      const long long mr = r + dr;
      if (mr < 0 || mr >= rows) continue;
      for (int c = 0; c < t.cols; ++c) {
        const long long mc = c + dc;
        if (mc < 0 || mc >= cols) continue;
        const std::size_t o = std::size_t((mr + or0) * ucols + (mc + oc0));
        if (owner[o] != int(k)) continue;
        const std::size_t to = std::size_t(mr * cols + mc), from = std::size_t(r) * t.cols + c;
        for (std::size_t l = 0; l < names.size(); ++l) layers[l][to] = (*src[l])[from];
        filled[to] = 1;
        ++t.owned;
      }
    }
  }
  for (long long r = 0; r < rows; ++r)
    for (long long c = 0; c < cols; ++c)
      uncovered += owner[std::size_t((r + or0) * ucols + c + oc0)] >= 0 && !filled[r * cols + c];
  // Outputs, as a single run writes them.
  const fs::path dir = plan.outDir / "mosaic" / "sar";
  ensureDirectory(dir);
  std::vector<ExrLayer> exr;
  for (std::size_t l = 0; l < names.size(); ++l) exr.push_back({names[l], layers[l].data()});
  writeExr(dir / "image.exr", cols, rows, exr);
  const std::size_t qi =
      std::size_t(std::find(names.begin(), names.end(), "intensity") - names.begin());
  const QuicklookStretch stretch =
      writeQuicklookPng(dir / "quicklook.png", rows, cols, layers[qi < names.size() ? qi : 0]);
  json meta = tiles[0].meta;
  const double a0 = double(R0 + or0) * g.azimuthSpacing, r0 = double(C0 + oc0) * g.rangeSpacing;
  meta["grid"] = {{"rows", rows},
                  {"cols", cols},
                  {"azimuth_spacing_m", g.azimuthSpacing},
                  {"range_spacing_m", g.rangeSpacing},
                  {"azimuth0_m", a0},
                  {"range0_m", r0}};
  meta["sensor"]["rows"] = rows;
  meta["sensor"]["cols"] = cols;
  meta["sensor"]["azimuth0_m"] = a0;
  meta["sensor"]["range0_m"] = r0;
  meta["quicklook"]["min_db"] = stretch.minDb;
  meta["quicklook"]["max_db"] = stretch.maxDb;
  json perTile = json::array(), stats = json::object();
  std::size_t owned = 0;
  for (const RadarTile& t : tiles) {
    const std::string& name = plan.tiles[t.index].name;
    perTile.push_back({{"tile", name},
                       {"row_offset", t.row0 - R0 - or0},
                       {"col_offset", t.col0 - C0 - oc0},
                       {"rows", t.rows},
                       {"cols", t.cols},
                       {"pixels", t.owned}});
    stats[name] = t.meta.value("statistics", json::object());
    owned += t.owned;
  }
  meta["statistics"] = {{"tiles", stats}};
  meta["mosaic"] = {
      {"tiles", perTile},
      {"pixels", std::size_t(rows) * cols},
      {"owned_pixels", owned},
      {"owned_but_outside_the_tile_image", uncovered},
      {"ownership",
       "a pixel takes the value of the tile whose core holds its ground point: its azimuth and "
       "range line intersected with mosaic/dtm.tif"},
      {"nodata", "NaN in every layer: the pixel's ground point lies in no finished tile's core"},
      {"materials", "sensor.materials are the first tile's; each tile used its own"}};
  writeFileAtomic(dir / "metadata.json", meta.dump(2) + "\n");
  if (note) note->clear();
  return {dir / "image.exr", dir / "quicklook.png", dir / "metadata.json"};
}

std::string formatSummary(const std::vector<TileResult>& results, double seconds) {
  std::ostringstream s;
  char line[512];
  std::snprintf(line, sizeof line, "%-24s %-8s %10s %9s %10s  %s\n", "tile", "status", "points",
                "seconds", "peak MiB", "error");
  s << line;
  std::size_t done = 0, skipped = 0, failed = 0;
  std::uint64_t points = 0;
  for (const TileResult& r : results) {
    std::snprintf(line, sizeof line, "%-24s %-8s %10llu %9.1f %10.0f  %s\n", r.name.c_str(),
                  r.status.c_str(), static_cast<unsigned long long>(r.points), r.seconds,
                  r.peakRssKb / 1024.0, r.error.c_str());
    s << line;
    done += r.status == "done";
    skipped += r.status == "skipped";
    failed += r.status == "failed";
    if (r.status == "done") points += r.points;
  }
  s << concat(results.size(), " tiles: ", done, " done, ", skipped, " skipped (already done), ",
              failed, " failed; ", points, " buffered points in ", seconds, " s\n");
  return s.str();
}

json summaryJson(const std::vector<TileResult>& results, double seconds) {
  json tiles = json::array();
  for (const TileResult& r : results)
    tiles.push_back({{"name", r.name},
                     {"status", r.status},
                     {"points", r.points},
                     {"seconds", r.seconds},
                     {"peak_rss_kb", r.peakRssKb},
                     {"error", r.error}});
  return {{"seconds", seconds}, {"tiles", tiles}};
}

std::vector<fs::path> splitLasIntoTiles(const fs::path& las, int n, const fs::path& dir,
                                        double align) {
  if (n < 1) throw Error("split: the number of tiles per side must be at least 1");
  const PointCloud cloud = readPointCloud(las);
  if (cloud.empty()) throw Error(concat(las.string(), ": no points to split"));
  auto [minX, minY, maxX, maxY] = xyBounds(cloud);
  if (align > 0) {
    minX = std::floor(minX / align) * align;
    minY = std::floor(minY / align) * align;
    maxX = std::ceil(maxX / align) * align;
    maxY = std::ceil(maxY / align) * align;
  }
  double sx = (maxX - minX) / n, sy = (maxY - minY) / n;
  if (align > 0) {
    sx = std::ceil(sx / align) * align;
    sy = std::ceil(sy / align) * align;
  }
  if (!(sx > 0)) sx = 1;
  if (!(sy > 0)) sy = 1;
  std::vector<std::vector<std::size_t>> cells(std::size_t(n) * n);
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    const int cx = std::clamp(int(std::floor((cloud.x[i] - minX) / sx)), 0, n - 1);
    const int cy = std::clamp(int(std::floor((cloud.y[i] - minY) / sy)), 0, n - 1);
    cells[std::size_t(cy) * n + cx].push_back(i);
  }
  ensureDirectory(dir);
  std::vector<fs::path> files;
  for (int cy = 0; cy < n; ++cy)
    for (int cx = 0; cx < n; ++cx) {
      const auto& idx = cells[std::size_t(cy) * n + cx];
      if (idx.empty()) continue;
      PointCloud part;
      part.crs = cloud.crs;
      appendPoints(part, cloud, idx);
      const fs::path file = dir / concat(las.stem().string(), "_", cx, "_", cy, ".las");
      writeLas(file, part);
      files.push_back(file);
    }
  return files;
}

// ---- Slurm ----

SlurmScripts writeSlurmScripts(const BatchPlan& plan, const SlurmOptions& o) {
  if (o.executable.empty()) throw Error("batch --slurm: the lisar executable is unknown");
  const fs::path dir = plan.outDir / "slurm";
  ensureDirectory(dir);
  const std::string exe = shellQuote(fs::absolute(o.executable).string());
  const std::string out = shellQuote(plan.outDir.string());
  auto header = [&](const std::string& job) {
    std::string h = "#!/bin/bash\n";
    h += concat("#SBATCH --job-name=", job, "\n");
    h += concat("#SBATCH --cpus-per-task=", o.cpusPerTask, "\n");
    h += concat("#SBATCH --time=", o.timeLimit, "\n");
    if (!o.partition.empty()) h += concat("#SBATCH --partition=", o.partition, "\n");
    if (!o.memory.empty()) h += concat("#SBATCH --mem=", o.memory, "\n");
    return h;
  };
  SlurmScripts s{dir / "array.sh", dir / "mosaic.sh"};
  // One task per tile; a finished tile (DONE) exits at once, so a requeued array resumes.
  std::string array = header("lisar-batch");
  array += concat("#SBATCH --array=0-", plan.tiles.size() - 1, "\n");
  array += concat("#SBATCH --output=", (dir / "tile-%a.log").string(), "\n");
  array += "set -euo pipefail\n";
  array += concat("exec ", exe, " batch --tile-index \"$SLURM_ARRAY_TASK_ID\" -o ", out, "\n");
  writeFileAtomic(s.array, array);
  std::string mosaic = header("lisar-mosaic");
  mosaic += concat("#SBATCH --output=", (dir / "mosaic.log").string(), "\n");
  mosaic += "set -euo pipefail\n";
  mosaic += concat("exec ", exe, " batch --mosaic-only -o ", out, "\n");
  writeFileAtomic(s.mosaic, mosaic);
  fs::permissions(s.array, fs::perms::owner_exec | fs::perms::group_exec, fs::perm_options::add);
  fs::permissions(s.mosaic, fs::perms::owner_exec | fs::perms::group_exec, fs::perm_options::add);
  return s;
}

std::optional<std::string> parseSbatchJobId(const std::string& output) {
  std::istringstream in(output);
  std::string line;
  while (std::getline(in, line)) {
    const std::string id = line.substr(0, line.find(';'));
    if (!id.empty() &&
        std::all_of(id.begin(), id.end(), [](char c) { return c >= '0' && c <= '9'; }))
      return id;
    // Non-parsable form: "Submitted batch job 123".
    const std::string prefix = "Submitted batch job ";
    if (line.rfind(prefix, 0) == 0) return parseSbatchJobId(line.substr(prefix.size()));
  }
  return std::nullopt;
}

namespace {
std::string runCommand(const std::string& command, int* exitCode) {
  FILE* pipe = ::popen((command + " 2>&1").c_str(), "r");
  if (!pipe) throw Error(concat("cannot run '", command, "'"));
  std::string out;
  char buf[512];
  while (std::size_t n = std::fread(buf, 1, sizeof buf, pipe)) out.append(buf, n);
  const int status = ::pclose(pipe);
  *exitCode = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  return out;
}
}  // namespace

SlurmSubmission submitSlurm(const SlurmScripts& scripts) {
  auto submit = [](const std::string& args, const fs::path& script) {
    int rc = 0;
    // timeout: a wedged controller must never hang an unattended batch.
    const std::string cmd =
        concat("timeout 120 sbatch --parsable ", args, " ", shellQuote(script.string()));
    std::string out = runCommand(cmd, &rc);
    const auto id = parseSbatchJobId(out);
    while (!out.empty() && (out.back() == '\n' || out.back() == '\r')) out.pop_back();
    if (rc != 0 || !id)
      throw Error(concat("batch --slurm: '", cmd, "' failed (exit ", rc, "): ", out));
    return *id;
  };
  SlurmSubmission s;
  s.arrayJob = submit("", scripts.array);
  // A failed tile makes the dependency unsatisfiable: the mosaic job is then cancelled rather
  // than left pending for ever (rerun `lisar batch --slurm` after fixing the tile: DONE tiles
  // are skipped).
  s.mosaicJob = submit(concat("--dependency=afterok:", s.arrayJob, " --kill-on-invalid-dep=yes"),
                       scripts.mosaic);
  return s;
}

}  // namespace lisar::pipeline
