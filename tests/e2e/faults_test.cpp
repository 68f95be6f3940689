// Issue 20, "nothing lost, nothing silent": one test per numbered case of the issue, run against
// the built binary (or LISAR_FAULTS_BINARY, to see how an older build fares: the table of
// docs/notes/issue-20.md). Full disks are real: a 600 KB tmpfs mounted by the test (skipped with
// a message where mount is not permitted).
#include <gtest/gtest.h>
#include <signal.h>
#include <spawn.h>
#include <sys/mount.h>
#include <sys/statvfs.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstring>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <thread>

#include "lisar/core/atomic_file.hpp"
#include "lisar/core/crs.hpp"
#include "lisar/core/error.hpp"
#include "lisar/core/output_lock.hpp"
#include "lisar/core/raster.hpp"
#include "lisar/lidar/io.hpp"
#include "test_support.hpp"

extern char** environ;

namespace lisar {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

std::string binary() {
  const char* other = std::getenv("LISAR_FAULTS_BINARY");
  return other && *other ? other : LISAR_BINARY;
}

// Runs lisar with the arguments (shell-quoted by the caller) and an optional environment prefix
// ("LISAR_MEMORY_LIMIT=1G"), under `timeout` so that a hang is a failure, not a stuck suite.
test::CommandResult run(const std::string& args, const std::string& env = "", int timeoutS = 120) {
  test::TempDir dir;
  const auto out = dir / "stdout", err = dir / "stderr";
  const std::string command = env + " timeout " + std::to_string(timeoutS) + " " + binary() +
                              " -q " + args + " >" + out.string() + " 2>" + err.string() +
                              " </dev/null";
  const int status = std::system(command.c_str());
  test::CommandResult r;
  r.exitCode = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  r.out = test::readFile(out);
  r.err = test::readFile(err);
  return r;
}

// Caps the address space of a command where an older build would allocate tens of GB (the "before"
// column of the note's table is taken with LISAR_FAULTS_BINARY on a shared machine).
const std::string kCapped = "ulimit -v 8000000;";

void writeText(const fs::path& p, const std::string& text) { std::ofstream(p) << text; }

// Files under dir that are empty or temporaries of lisar ("what a failed write must not leave").
std::vector<std::string> debris(const fs::path& dir) {
  std::vector<std::string> bad;
  for (const auto& e : fs::recursive_directory_iterator(dir)) {
    if (!e.is_regular_file()) continue;
    const std::string name = e.path().filename().string();
    if (name == "filler" || name == ".lisar.lock") continue;
    if (e.file_size() == 0 || name.find(".tmp") != std::string::npos)
      bad.push_back(e.path().string());
  }
  return bad;
}

// A small tmpfs (600 KB unless told) under a temporary folder, unmounted at the end.
class SmallDisk {
 public:
  explicit SmallDisk(const std::string& size = "600k") : root_(dir_ / "small") {
    fs::create_directories(root_);
    mounted_ = ::mount("tmpfs", root_.c_str(), "tmpfs", 0, ("size=" + size).c_str()) == 0;
    if (!mounted_) why_ = std::strerror(errno);
  }
  ~SmallDisk() {
    if (mounted_) ::umount2(root_.c_str(), MNT_DETACH);
  }
  bool mounted() const { return mounted_; }
  const std::string& why() const { return why_; }
  const fs::path& path() const { return root_; }
  // Fills the disk so that about `freeBytes` stay free (tmpfs counts whole 4 KB pages).
  void leaveFree(std::uintmax_t freeBytes) {
    fs::remove(root_ / "filler");
    struct statvfs s {};
    ::statvfs(root_.c_str(), &s);
    const std::uintmax_t avail = std::uintmax_t(s.f_bavail) * s.f_frsize;
    const std::uintmax_t fill = avail > freeBytes ? avail - freeBytes : 0;
    std::ofstream f(root_ / "filler", std::ios::binary);
    const std::string block(4096, 'x');
    for (std::uintmax_t n = 0; n < fill; n += block.size())
      f.write(block.data(), std::streamsize(std::min<std::uintmax_t>(block.size(), fill - n)));
  }

 private:
  test::TempDir dir_;
  fs::path root_;
  bool mounted_ = false;
  std::string why_;
};

#define LISAR_REQUIRE_SMALL_DISK_OF(disk, size) \
  SmallDisk disk(size);                         \
  if (!disk.mounted())                          \
  GTEST_SKIP() << "cannot mount a tmpfs (" << disk.why() << "): the full-disk test needs root"
#define LISAR_REQUIRE_SMALL_DISK(disk) LISAR_REQUIRE_SMALL_DISK_OF(disk, "600k")

// The shared inputs: a small synthetic city and its ground, DTM, normalized cloud and mesh.
struct Inputs {
  test::TempDir dir;
  fs::path ground, dtm, normalized, mesh, sensor;
  bool ok = false;
};
const Inputs& inputs() {
  static Inputs* in = [] {
    auto* i = new Inputs;
    const fs::path d = i->dir.path();
    i->ground = d / "ground.las";
    i->dtm = d / "dtm.tif";
    i->normalized = d / "normalized.las";
    i->mesh = d / "city.ply";
    i->sensor = d / "sensor.json";
    // The current binary makes the inputs (an older one under test may lack a flag).
    auto make = [](const std::string& args) { return test::runLisar(args).exitCode == 0; };
    writeText(
        i->sensor,
        json{{"incidence_deg", 35.0}, {"azimuth_spacing_m", 1.0}, {"range_spacing_m", 1.0}}.dump());
    i->ok = make("synth -o " + (d / "synth").string() + " --extent 100 --density 2") &&
            make("ground " + (d / "synth" / "cloud.las").string() + " -o " + i->ground.string()) &&
            make("dtm " + i->ground.string() + " -o " + i->dtm.string()) &&
            make("normalize " + i->ground.string() + " --dtm " + i->dtm.string() + " -o " +
                 i->normalized.string()) &&
            make("mesh " + i->ground.string() + " -o " + i->mesh.string() + " --walls");
    return i;
  }();
  return *in;
}
#define LISAR_REQUIRE_INPUTS(var) \
  const Inputs& var = inputs();   \
  ASSERT_TRUE(var.ok) << "could not make the shared inputs with " << LISAR_BINARY

PointCloud flatGround(double originE, double originN, double side) {
  PointCloud c;
  for (double x = 0.5; x < side; x += 1.0)
    for (double y = 0.5; y < side; y += 1.0) {
      c.x.push_back(originE + x);
      c.y.push_back(originN + y);
      c.z.push_back(300.0 + 0.02 * x + 0.01 * std::sin(y));
    }
  c.enableAllAttributes();
  for (std::size_t i = 0; i < c.size(); ++i) c.classification[i] = 2;
  c.crs = Crs::fromEpsg(32632);
  return c;
}

void addPoint(PointCloud& c, double x, double y, double z, std::uint8_t cls) {
  const std::size_t n = c.size();
  c.resize(n + 1);
  c.x[n] = x, c.y[n] = y, c.z[n] = z, c.classification[n] = cls;
}

// ---- Case 1: a full disk ---------------------------------------------------------------------

// Writes `first` (which fits), then `second` to the same path on a disk with `freeBytes` left:
// the second must fail with a line naming the file, and the first stay byte for byte.
void expectFailedOverwriteKeepsPrevious(SmallDisk& disk, const std::string& name,
                                        const std::string& first, const std::string& second,
                                        std::uintmax_t freeBytes) {
  const fs::path target = disk.path() / name;
  auto r = run(first + " -o " + target.string());
  ASSERT_EQ(r.exitCode, 0) << r.err;
  const std::string good = test::readFile(target);
  ASSERT_FALSE(good.empty());
  disk.leaveFree(freeBytes);
  r = run(second + " -o " + target.string());
  EXPECT_NE(r.exitCode, 0) << name << ": a write to a full disk passed\n" << r.err;
  EXPECT_NE(r.err.find(target.string()), std::string::npos) << r.err;
  EXPECT_TRUE(test::readFile(target) == good) << name << ": the previous file was destroyed";
  EXPECT_EQ(debris(disk.path()), std::vector<std::string>{}) << name;
  fs::remove(target);
  fs::remove(disk.path() / "filler");
}

TEST(Faults, Case1FullDiskGeoTiffFailsAndKeepsThePreviousFile) {
  LISAR_REQUIRE_SMALL_DISK(disk);
  LISAR_REQUIRE_INPUTS(in);
  // 1 m: 28 KB; 0.25 m: 340 KB, more than the 120 KB left.
  expectFailedOverwriteKeepsPrevious(disk, "dtm.tif", "dtm " + in.ground.string(),
                                     "dtm " + in.ground.string() + " --resolution 0.25",
                                     120 * 1024);
}

TEST(Faults, Case1FullDiskEveryOutputKindFailsNamingTheFile) {
  LISAR_REQUIRE_SMALL_DISK(disk);
  LISAR_REQUIRE_INPUTS(in);
  // EXR (a DTM as EXR), PLY and OBJ meshes, LAS: each written once, then again with 16 KB left.
  expectFailedOverwriteKeepsPrevious(disk, "dtm.exr",
                                     "dtm " + in.ground.string() + " --resolution 4",
                                     "dtm " + in.ground.string() + " --resolution 0.5", 16 * 1024);
  expectFailedOverwriteKeepsPrevious(disk, "city.ply", "mesh " + in.dtm.string() + " --max-error 5",
                                     "mesh " + in.dtm.string() + " --max-error 0.01", 16 * 1024);
  expectFailedOverwriteKeepsPrevious(disk, "city.obj", "mesh " + in.dtm.string() + " --max-error 5",
                                     "mesh " + in.dtm.string() + " --max-error 0.01", 16 * 1024);
  // LAS: the ground cloud (600 KB or more) never fits: no file, a line naming it.
  disk.leaveFree(64 * 1024);
  auto r = run("ground " + in.normalized.string() + " -o " + (disk.path() / "g.las").string());
  EXPECT_NE(r.exitCode, 0) << r.err;
  EXPECT_NE(r.err.find((disk.path() / "g.las").string()), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(disk.path() / "g.las"));
  EXPECT_EQ(debris(disk.path()), std::vector<std::string>{});
  // Roughness: rasters, GeoJSON, CSV and JSON; none may be left empty or broken.
  disk.leaveFree(48 * 1024);
  r = run("roughness " + in.normalized.string() + " --dtm " + in.dtm.string() + " -o " +
          (disk.path() / "rough").string());
  EXPECT_NE(r.exitCode, 0) << r.err;
  EXPECT_NE(r.err.find((disk.path() / "rough").string()), std::string::npos) << r.err;
  EXPECT_EQ(debris(disk.path()), std::vector<std::string>{});
  if (fs::exists(disk.path() / "rough" / "regions.geojson")) {
    EXPECT_NO_THROW(json::parse(test::readFile(disk.path() / "rough" / "regions.geojson")));
  }
  fs::remove_all(disk.path() / "rough");
  // The SAR outputs (EXR, PNG, JSON) of `lisar simulate`.
  disk.leaveFree(16 * 1024);
  r = run("simulate " + in.mesh.string() + " --sensor " + in.sensor.string() + " -o " +
          (disk.path() / "sar").string());
  EXPECT_NE(r.exitCode, 0) << r.err;
  EXPECT_NE(r.err.find((disk.path() / "sar").string()), std::string::npos) << r.err;
  EXPECT_EQ(debris(disk.path()), std::vector<std::string>{});
}

TEST(Faults, Case1FullDiskRunNeverStampsAFailedStage) {
  // 4 MB: the whole chain with its quicklooks and report fits once.
  LISAR_REQUIRE_SMALL_DISK_OF(disk, "4m");
  test::TempDir dir;
  const fs::path out = disk.path() / "run";
  // The input on the normal disk (3600 points): the whole chain fits on the small disk once.
  writeLas(dir / "in.las", flatGround(513000, 5403000, 60));
  json scene = {{"output", out.string()},
                {"input", (dir / "in.las").string()},
                {"sensor", {{"azimuth_spacing_m", 1.0}, {"range_spacing_m", 1.0}}}};
  writeText(dir / "scene.json", scene.dump());
  auto r = run("run " + (dir / "scene.json").string());
  ASSERT_EQ(r.exitCode, 0) << r.err;
  const std::string goodDtm = test::readFile(out / "dtm.tif");
  // Then a finer DTM with 24 KB left: the dtm stage cannot write it.
  scene["dtm"] = {{"resolution", 0.25}};
  writeText(dir / "scene.json", scene.dump());
  disk.leaveFree(24 * 1024);
  r = run("run " + (dir / "scene.json").string());
  EXPECT_NE(r.exitCode, 0) << r.out;
  EXPECT_NE(r.err.find("stage dtm: " + (out / "dtm.tif").string() + ": write failed"),
            std::string::npos)
      << r.err;
  EXPECT_FALSE(fs::exists(out / ".lisar" / "dtm.json")) << "the failed dtm stage is stamped";
  EXPECT_TRUE(test::readFile(out / "dtm.tif") == goodDtm) << "the previous dtm.tif was destroyed";
  EXPECT_EQ(debris(out), std::vector<std::string>{});
  for (const auto& e : fs::directory_iterator(out / ".lisar"))  // every stamp whole
    EXPECT_NO_THROW(json::parse(test::readFile(e.path()))) << e.path();
}

// ---- Case 2: grazing incidence ---------------------------------------------------------------

TEST(Faults, Case2NearGrazingIncidenceIsRefusedAtOnceWithTheLargestThatRuns) {
  LISAR_REQUIRE_INPUTS(in);
  test::TempDir dir;
  writeText(dir / "s.json",
            json{{"incidence_deg", 89.9999}, {"azimuth_spacing_m", 1.0}, {"range_spacing_m", 1.0}}
                .dump());
  const auto start = std::chrono::steady_clock::now();
  const auto r = run("simulate " + in.mesh.string() + " --sensor " + (dir / "s.json").string() +
                         " -o " + (dir / "sar").string(),
                     "", 60);
  const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  EXPECT_EQ(r.exitCode, 1) << "exit " << r.exitCode << " after " << s << " s (124: it hung)";
  EXPECT_NE(r.err.find("the largest incidence that fits this scene is"), std::string::npos)
      << r.err;
  EXPECT_FALSE(fs::exists(dir / "sar" / "image.exr"));
}

// ---- Case 3: outliers and memory -------------------------------------------------------------

TEST(Faults, Case3OutliersDoNotStretchTheDtmGrid) {
  test::TempDir dir;
  const PointCloud clean = flatGround(513000, 5403000, 150);
  PointCloud noisy = clean;
  addPoint(noisy, 513000 + 15000, 5403000 + 15000, 300, 7);  // low noise, 15 km away
  addPoint(noisy, 513000 - 5000, 5403000 + 75, 300, 2);      // a "ground" point 5 km away
  addPoint(noisy, 513075, 5403000 + 5000, 2000, 18);         // high noise
  writeLas(dir / "clean.las", clean);
  writeLas(dir / "noisy.las", noisy);
  for (const char* las : {"clean", "noisy"}) {
    const auto r = run(std::string("dtm ") + (dir / (std::string(las) + ".las")).string() + " -o " +
                           (dir / (std::string(las) + ".tif")).string(),
                       kCapped);
    ASSERT_EQ(r.exitCode, 0) << las << ": " << r.err;
  }
  const RasterF a = readRasterF(dir / "clean.tif"), b = readRasterF(dir / "noisy.tif");
  EXPECT_EQ(b.cols, a.cols);
  EXPECT_EQ(b.rows, a.rows);
  EXPECT_EQ(b.transform.t, a.transform.t);
  EXPECT_EQ(b.values, a.values);  // the outliers change no cell either
}

TEST(Faults, Case3LimitsAreBytesAgainstTheMemoryAvailable) {
  LISAR_REQUIRE_INPUTS(in);
  // 0.01 m cells over 100 m: 1e8 cells, about 13 GB; with 1 GB available it is refused at once.
  auto r = run("dtm " + in.ground.string() + " -o /dev/null/x.tif --resolution 0.01",
               kCapped + " LISAR_MEMORY_LIMIT=1G", 60);
  EXPECT_EQ(r.exitCode, 1) << r.err;
  EXPECT_NE(r.err.find("needs about"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("1.07 GB is available"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("--resolution"), std::string::npos) << r.err;
  // A 16000 x 16000 sensor grid: 256 M pixels, about 18 GB of layers.
  test::TempDir dir;
  writeText(dir / "s.json", json{{"incidence_deg", 35.0},
                                 {"rows", 16000},
                                 {"cols", 16000},
                                 {"azimuth0_m", 0.0},
                                 {"range0_m", 0.0}}
                                .dump());
  r = run("simulate " + in.mesh.string() + " --sensor " + (dir / "s.json").string() + " -o " +
              (dir / "sar").string(),
          kCapped + " LISAR_MEMORY_LIMIT=4G", 60);
  EXPECT_EQ(r.exitCode, 1) << r.err;
  EXPECT_NE(r.err.find("16000 x 16000 pixels needs about 18.4 GB"), std::string::npos) << r.err;
}

// ---- Case 4: one writer per output folder ----------------------------------------------------

TEST(Faults, Case4ASecondWriterOfAnOutputFolderFailsAtOnce) {
  test::TempDir dir;
  const fs::path out = dir / "out";
  writeText(
      dir / "scene.json",
      json{{"output", out.string()}, {"synthetic", {{"extent", 100.0}, {"density", 2.0}}}}.dump());
  {
    const OutputLock held(out);  // as a first `lisar run` would
    const auto r = run("run " + (dir / "scene.json").string(), "", 30);
    EXPECT_NE(r.exitCode, 0);
    EXPECT_NE(r.err.find(concat("another lisar (pid ", ::getpid(), ") is writing this output")),
              std::string::npos)
        << r.err;
    EXPECT_FALSE(fs::exists(out / "synth")) << "the second run wrote into the folder";
    // `lisar batch` on a locked folder likewise.
    const auto b = run("batch " + (dir / "scene.json").string() + " " +
                           (dir / "none.las").string() + " -o " + out.string(),
                       "", 30);
    EXPECT_NE(b.exitCode, 0);
    EXPECT_NE(b.err.find("is writing this output folder"), std::string::npos) << b.err;
  }
  // Temporary names are unique per process and per output.
  AtomicOutput one(out / "mosaic.tif"), two(out / "mosaic.tif");
  EXPECT_NE(one.tempPath(), two.tempPath());
  EXPECT_EQ(temporaryOwnerPid(one.tempPath().filename().string()), ::getpid());
}

// ---- Case 5: header bounds -------------------------------------------------------------------

// LAS 1.2+ header: max X, min X, max Y, min Y, max Z, min Z as doubles from byte 179.
void setHeaderBounds(const fs::path& las, const double (&bounds)[6]) {
  std::fstream f(las, std::ios::in | std::ios::out | std::ios::binary);
  f.seekp(179);
  f.write(reinterpret_cast<const char*>(bounds), sizeof bounds);
}

TEST(Faults, Case5LyingHeaderBoundsAreNeverTrusted) {
  test::TempDir dir;
  writeLas(dir / "honest.las", flatGround(513000, 5403000, 60));
  ASSERT_EQ(
      run("dtm " + (dir / "honest.las").string() + " -o " + (dir / "honest.tif").string()).exitCode,
      0);
  const RasterF reference = readRasterF(dir / "honest.tif");
  const double nan = std::nan("");
  const struct {
    const char* name;
    double b[6];
  } lies[] = {{"zeroed", {0, 0, 0, 0, 0, 0}},
              {"nan", {nan, nan, nan, nan, nan, nan}},
              {"huge", {1e300, -1e300, 1e300, -1e300, 1e300, -1e300}},
              {"inverted", {513000, 513060, 5403000, 5403060, 300, 302}},
              {"far", {528000, 513000, 5418000, 5403000, 302, 300}}};
  for (const auto& lie : lies) {
    const fs::path las = dir / (std::string(lie.name) + ".las");
    fs::copy_file(dir / "honest.las", las);
    setHeaderBounds(las, lie.b);
    const fs::path tif = dir / (std::string(lie.name) + ".tif");
    const auto r = run("dtm " + las.string() + " -o " + tif.string(), kCapped, 60);
    ASSERT_EQ(r.exitCode, 0) << lie.name << ": " << r.err;
    const RasterF d = readRasterF(tif);
    EXPECT_EQ(d.cols, reference.cols) << lie.name;
    EXPECT_EQ(d.values, reference.values) << lie.name;
    const auto g =
        run("ground " + las.string() + " -o " + (dir / "g.las").string() + " --method smrf",
            kCapped, 60);
    EXPECT_EQ(g.exitCode, 0) << lie.name << ": " << g.err;
  }
}

// ---- Case 6: values by type and range --------------------------------------------------------

TEST(Faults, Case6SceneValuesAreValidatedByTypeAndRangeNamingTheKeyPath) {
  test::TempDir dir;
  const struct {
    const char* text;      // the scene file, verbatim
    const char* expected;  // the one line it must give
  } cases[] = {
      {R"({"roughness": {"min_points": -1}})", "roughness.min_points: must be >= 1 (got -1)"},
      {R"({"synthetic": {"seed": -3}})", "synthetic.seed: must be >= 0 (got -3)"},
      {R"({"mesh": {"max_triangles": 2.5}})", "mesh.max_triangles: expected an integer (got 2.5)"},
      {R"({"mesh": {"wall_min_slope_deg": 120}})",
       "mesh.wall_min_slope_deg: must be in (0, 90] (got 120)"},
      {R"({"mesh": {"wall_min_height": -3}})",
       "mesh.wall_min_height: must be in [0, 10000] (got -3)"},
      {R"({"products": {"geocode_resolution_m": -1}})",
       "products.geocode_resolution_m: must be in [0, 10000] (got -1)"},
      {R"({"mesh": {"walls": true, "walls": false}})", "duplicate key 'mesh.walls'"},
      {R"({"dtm": {"resolution": 1}, "dtm": {"resolution": 2}})", "duplicate key 'dtm'"},
  };
  int i = 0;
  for (const auto& c : cases) {
    const fs::path scene = dir / concat("s", i++, ".json");
    std::string text = c.text;
    text.insert(1, concat("\"output\": \"", (dir / "out").string(), "\", "));
    writeText(scene, text);
    const auto r = run("run " + scene.string(), "", 30);
    EXPECT_EQ(r.exitCode, 1) << c.text;
    EXPECT_NE(r.err.find(c.expected), std::string::npos) << c.text << "\n" << r.err;
    EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;  // one line
    EXPECT_FALSE(fs::exists(dir / "out" / "synth")) << c.text << ": work began";
  }
}

TEST(Faults, Case6WavelengthIsUsableInRun) {
  test::TempDir dir;
  writeText(dir / "scene.json",
            json{{"output", (dir / "out").string()},
                 {"synthetic", {{"extent", 100.0}, {"density", 2.0}}},
                 {"sensor",
                  {{"wavelength_m", 0.056}, {"azimuth_spacing_m", 2.0}, {"range_spacing_m", 2.0}}}}
                .dump());
  const auto r = run("run " + (dir / "scene.json").string());
  ASSERT_EQ(r.exitCode, 0) << r.err;
  const json meta = json::parse(test::readFile(dir / "out" / "sar" / "metadata.json"));
  EXPECT_EQ(meta["sensor"]["wavelength_m"], 0.056);
  EXPECT_FALSE(meta["sensor"].contains("band"));
  EXPECT_TRUE(fs::exists(dir / "out" / "roughness" / "material_C.tif"));  // C: 5.6 cm
}

// ---- Case 7: no raw library message ----------------------------------------------------------

TEST(Faults, Case7LibraryExceptionsNeverReachTheUserRaw) {
  test::TempDir dir;
  const struct {
    const char* text;
    const char* expected;
  } scenes[] = {
      {R"({"sensor": {"incidence_deg": "steep"}})",
       "sensor: key 'incidence_deg': wrong type (string)"},
      {R"({"sensor": {"incidence_deg": null}})", "sensor: key 'incidence_deg': wrong type (null)"},
      {R"({"dtm": {"resolution": 1e309}})", "invalid JSON"},
      {R"({"sensor": 5})", "key 'sensor': expected a JSON object, got number"},
  };
  int i = 0;
  for (const auto& s : scenes) {
    const fs::path scene = dir / concat("s", i++, ".json");
    writeText(scene, s.text);
    const auto r = run("run " + scene.string(), "", 30);
    EXPECT_EQ(r.exitCode, 1) << s.text;
    EXPECT_NE(r.err.find(s.expected), std::string::npos) << s.text << "\n" << r.err;
    EXPECT_EQ(r.err.find("json.exception"), std::string::npos) << r.err;
  }
  writeText(dir / "bad.pcd",
            "# .PCD v0.7\nVERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\n"
            "WIDTH 5\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS -5\nDATA ascii\n1 2 3\n");
  const auto r = run("info " + (dir / "bad.pcd").string(), "", 30);
  EXPECT_EQ(r.exitCode, 1);
  EXPECT_NE(r.err.find((dir / "bad.pcd").string() + ": PCD header: POINTS '-5'"), std::string::npos)
      << r.err;
  EXPECT_EQ(r.err.find("_M_default_append"), std::string::npos) << r.err;
  // Found by fuzz_pcl_readers: PCL 1.13 dereferences null on a header without DATA, or with an
  // unknown line.
  for (const auto& [file, expected] :
       {std::pair{"pcd_without_data_line", "PCD header: line 3: unknown key"},
        std::pair{"pcd_unknown_header_line", "PCD header: line 2: unknown key"}}) {
    const fs::path copy = dir / (std::string(file) + ".pcd");
    fs::copy_file(fs::path(LISAR_SOURCE_DIR) / "fuzz" / "regressions" / "pcl" / file, copy);
    const auto n = run("info " + copy.string(), "", 30);
    EXPECT_EQ(n.exitCode, 1) << n.err;
    EXPECT_NE(n.err.find(copy.string() + ": " + expected), std::string::npos) << n.err;
  }
  writeText(dir / "nodata.pcd", "VERSION 0.7\nFIELDS x\nSIZE 4\nTYPE F\nWIDTH 1\nPOINTS 1\n");
  const auto n = run("info " + (dir / "nodata.pcd").string(), "", 30);
  EXPECT_NE(n.err.find((dir / "nodata.pcd").string() + ": PCD header: no DATA line"),
            std::string::npos)
      << n.err;
}

// ---- Case 8: temporaries of killed runs ------------------------------------------------------

long deadPid() {
  for (long pid = 4000000; pid > 1000; pid -= 7919)
    if (::kill(pid_t(pid), 0) != 0 && errno == ESRCH) return pid;
  return -1;
}

TEST(Faults, Case8StaleTemporariesOfDeadProcessesAreRemovedAtTheNextStart) {
  test::TempDir dir;
  const fs::path out = dir / "out";
  fs::create_directories(out / "synth");
  const long pid = deadPid();
  ASSERT_GT(pid, 0);
  const fs::path stale = out / "synth" / concat(".cloud.tmp", pid, "_7.las");
  const fs::path alive = out / "synth" / concat(".cloud.tmp", ::getpid(), "_7.las");
  writeText(stale, std::string(1000, 'x'));
  writeText(alive, std::string(1000, 'x'));
  writeText(dir / "broken.las", "not a LAS file");  // the run stops at the ground stage
  writeText(dir / "scene.json",
            json{{"output", out.string()}, {"input", (dir / "broken.las").string()}}.dump());
  const auto r = run("run " + (dir / "scene.json").string(), "", 30);
  EXPECT_NE(r.exitCode, 0);
  EXPECT_FALSE(fs::exists(stale)) << r.err;
  EXPECT_TRUE(fs::exists(alive)) << "a live process's temporary was removed";
  EXPECT_NE(r.err.find("removed 1 temporary files"), std::string::npos) << r.err;
}

// Starts lisar, waits until a temporary appears under dir, sends the signal; returns the status.
int interruptMidWrite(const std::vector<std::string>& args, const fs::path& dir, int sig) {
  std::vector<std::string> all = {binary(), "-q"};
  all.insert(all.end(), args.begin(), args.end());
  std::vector<char*> argv;
  for (auto& a : all) argv.push_back(a.data());
  argv.push_back(nullptr);
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_addopen(&actions, 2, "/dev/null", O_WRONLY, 0);
  pid_t pid = 0;
  if (posix_spawn(&pid, all[0].c_str(), &actions, nullptr, argv.data(), environ) != 0) return -1;
  posix_spawn_file_actions_destroy(&actions);
  bool seen = false;
  for (int i = 0; i < 6000 && !seen; ++i) {
    std::error_code ec;
    if (fs::exists(dir, ec))
      for (const auto& e : fs::recursive_directory_iterator(dir, ec))
        seen = seen || e.path().filename().string().find(".tmp") != std::string::npos;
    if (!seen) std::this_thread::sleep_for(std::chrono::milliseconds(5));
    int status = 0;
    if (::waitpid(pid, &status, WNOHANG) == pid) return -2;  // finished before a temporary showed
  }
  ::kill(pid, sig);
  int status = 0;
  ::waitpid(pid, &status, 0);
  return status;
}

TEST(Faults, Case8SigintAndSigtermRemoveTemporariesAndExit130And143) {
  for (const int sig : {SIGINT, SIGTERM}) {
    test::TempDir dir;
    const fs::path out = dir / "synth";
    const int status = interruptMidWrite(
        {"synth", "-o", out.string(), "--extent", "300", "--density", "6"}, out, sig);
    ASSERT_NE(status, -2) << "synth finished before it could be interrupted";
    ASSERT_TRUE(WIFEXITED(status)) << "killed by signal " << WTERMSIG(status);
    EXPECT_EQ(WEXITSTATUS(status), 128 + sig);
    EXPECT_EQ(debris(out), std::vector<std::string>{});
  }
}

}  // namespace
}  // namespace lisar
