// The simulate stage's files: EXR channels, PNG quicklook stretch, metadata keys (grid contract),
// and the `lisar simulate` command end to end (PLY in, DIR out, errors naming the key).
#include "lisar/simulate/outputs.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <fstream>

#include "lisar/core/error.hpp"
#include "lisar/core/json_options.hpp"
#include "lisar/core/raster.hpp"
#include "lisar/mesh/ply_io.hpp"
#include "test_support.hpp"

namespace lisar {
namespace {

TriangleMesh squarePlane(double x0, double y0, double size) {
  TriangleMesh mesh;
  mesh.vertices = {{x0, y0, 0}, {x0 + size, y0, 0}, {x0 + size, y0 + size, 0}, {x0, y0 + size, 0}};
  mesh.faces = {{0, 1, 2}, {0, 2, 3}};
  return mesh;
}

TEST(Outputs, ExrPngAndMetadataFollowTheContract) {
  test::TempDir dir;
  SarImage image;
  SarGrid grid;
  grid.rows = 2;
  grid.cols = 3;
  grid.azimuth0M = 10.5;
  grid.range0M = -4.25;
  image.allocate(grid);
  for (int i = 0; i < 6; ++i) image.intensity[i] = std::pow(10.f, float(i) / 10.f);  // 0..5 dB
  image.single = image.intensity;
  SensorConfig sensor;
  sensor.incidenceDeg = 40;
  RenderStats stats;
  stats.renderer = "test renderer";
  writeSimulationOutputs(dir.path(), image, sensor, stats);

  const ExrImage exr = readExr(dir / "image.exr");
  EXPECT_EQ(exr.cols, 3);
  EXPECT_EQ(exr.rows, 2);
  for (const char* name :
       {"intensity", "single", "double", "shadow", "layover", "incidence", "height", "count"})
    EXPECT_NO_THROW(exr.channel(name)) << name;
  EXPECT_FLOAT_EQ(exr.channel("intensity")[4], std::pow(10.f, 0.4f));
  EXPECT_TRUE(std::isnan(exr.channel("height")[0]));

  const nlohmann::json meta = readJsonFile((dir / "metadata.json").string());
  EXPECT_EQ(meta["grid"]["rows"], 2);
  EXPECT_EQ(meta["grid"]["cols"], 3);
  EXPECT_EQ(meta["grid"]["azimuth0_m"], 10.5);
  EXPECT_EQ(meta["grid"]["range0_m"], -4.25);
  EXPECT_EQ(meta["grid"]["azimuth_spacing_m"], 1.0);
  EXPECT_EQ(meta["grid"]["range_spacing_m"], 1.0);
  EXPECT_EQ(meta["renderer"], "test renderer");
  EXPECT_EQ(meta["sensor"]["incidence_deg"], 40.0);
  EXPECT_TRUE(meta.contains("axes") && meta.contains("units") && meta.contains("version"));
  // 6 values from 0 to 5 dB: the 2nd percentile is the lowest (0 dB), the 99.5th the highest.
  EXPECT_NEAR(meta["quicklook"]["min_db"].get<double>(), 0.0, 1e-6);
  EXPECT_NEAR(meta["quicklook"]["max_db"].get<double>(), 4.0, 1e-6);  // index floor(0.995*5)=4
  const RasterF png = readRasterF(dir / "quicklook.png");
  EXPECT_EQ(png.cols, 3);
  EXPECT_EQ(png.at(0, 0), 0.f);
  EXPECT_EQ(png.at(1, 1), 255.f);  // 4 dB and above: white
  EXPECT_EQ(png.at(1, 0), std::round(255.f / 4));
}

TEST(Cli, SimulateWritesTheImageAndRejectsBadSensorFiles) {
  if (!std::filesystem::exists(LISAR_BINARY)) GTEST_SKIP() << "lisar binary not built";
  test::TempDir dir;
  TriangleMesh mesh = squarePlane(513000, 5403000, 50);
  mesh.material = {0, 1};
  writePly(dir / "plane.ply", mesh);
  std::ofstream(dir / "sensor.json") << R"({"incidence_deg": 30, "speckle": false,
      "double_bounce": false, "materials": [{"k": 0.2, "b": 0}, {"k": 0.2, "b": 0}]})";
  const auto out = dir / "out";
  const auto run = test::runLisar("simulate " + (dir / "plane.ply").string() + " --sensor " +
                                  (dir / "sensor.json").string() + " -o " + out.string());
  ASSERT_EQ(run.exitCode, 0) << run.err;
  const ExrImage exr = readExr(out / "image.exr");
  const nlohmann::json meta = readJsonFile((out / "metadata.json").string());
  EXPECT_EQ(meta["grid"]["rows"], exr.rows);
  EXPECT_EQ(meta["grid"]["cols"], exr.cols);
  // Pixel (0, 0) centre half a pixel inside the scene's first corner: a0 = f.P = y.
  EXPECT_NEAR(meta["grid"]["azimuth0_m"].get<double>(), 5403000.5, 1e-6);
  EXPECT_NEAR(meta["grid"]["range0_m"].get<double>(), 513000 * 0.5 + 0.5, 1e-6);
  double sum = 0;
  for (float v : exr.channel("intensity")) sum += v;
  EXPECT_NEAR(sum, 0.2 * 50 * 50, 0.005 * 0.2 * 50 * 50);
  EXPECT_TRUE(std::filesystem::exists(out / "quicklook.png"));

  std::ofstream(dir / "bad.json") << R"({"incidence_deg": 90})";
  const auto bad = test::runLisar("simulate " + (dir / "plane.ply").string() + " --sensor " +
                                  (dir / "bad.json").string() + " -o " + (dir / "o2").string());
  EXPECT_EQ(bad.exitCode, 1);
  EXPECT_EQ(bad.err, "lisar: " + (dir / "bad.json").string() +
                         ": key 'incidence_deg': 90 is out of range (0 < incidence_deg < 90)\n");
  EXPECT_FALSE(std::filesystem::exists(dir / "o2" / "image.exr"));
}

}  // namespace
}  // namespace lisar
