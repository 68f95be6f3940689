// End to end: lisar ground -> dtm -> normalize on a synthetic scene with known truth, the
// contract (every point, input order, class 2 / non-ground), errors, a partial DTM, autzen.
#include <cmath>

#include "lisar/core/error.hpp"
#include "lisar/core/raster.hpp"
#include "lisar/lidar/dtm.hpp"
#include "lisar/lidar/ground.hpp"
#include "lisar/lidar/ground_testscene.hpp"
#include "lisar/lidar/io.hpp"
#include "lisar/lidar/normalize.hpp"
#include "test_support.hpp"

namespace lisar {
namespace {

struct Scene {
  PointCloud cloud;
  std::vector<std::uint8_t> truth;
};

// 100 m x 80 m, gentle slope, two buildings; written with every class 1 (unclassified).
Scene writeScene(const std::filesystem::path& path) {
  GroundTestScene s;
  s.width = 100;
  s.depth = 80;
  s.slopeX = 0.05;
  s.originX = 513000;
  s.originY = 5403000;
  s.boxes = {{20, 20, 40, 45, 9}, {60, 30, 85, 50, 14}};
  Scene scene{makeGroundTestScene(s), {}};
  scene.truth = groundTruthOf(scene.cloud);
  for (auto& c : scene.cloud.classification) c = 1;
  scene.cloud.crs = Crs::fromEpsg(32632);
  writeLas(path, scene.cloud);
  return scene;
}

TEST(GroundE2e, GroundDtmNormalizeChain) {
  test::TempDir dir;
  const Scene scene = writeScene(dir / "in.las");
  const auto in = (dir / "in.las").string(), out = (dir / "ground.las").string();
  const test::CommandResult g = test::runLisar("ground " + in + " -o " + out);
  ASSERT_EQ(g.exitCode, 0) << g.err;
  EXPECT_NE(g.out.find("method smrf"), std::string::npos) << g.out;  // auto: no class 2
  const PointCloud classified = readPointCloud(out);
  ASSERT_EQ(classified.size(), scene.cloud.size());
  std::vector<std::uint8_t> ground(classified.size());
  for (std::size_t i = 0; i < classified.size(); ++i) {
    ASSERT_NEAR(classified.x[i], scene.cloud.x[i], 1e-3) << "order changed at " << i;
    ASSERT_NEAR(classified.z[i], scene.cloud.z[i], 1e-3);
    const int c = classified.classification[i];
    ASSERT_TRUE(c == 2 || c == 1) << c;
    ground[i] = c == 2;
  }
  const GroundErrors e = compareGround(scene.truth, ground);
  EXPECT_LT(e.typeI(), 0.01);
  EXPECT_LT(e.typeII(), 0.01);

  const auto dtmPath = (dir / "dtm.tif").string();
  const test::CommandResult d = test::runLisar("dtm " + out + " -o " + dtmPath);
  ASSERT_EQ(d.exitCode, 0) << d.err;
  const RasterF dtm = readRasterF(dtmPath);
  EXPECT_FALSE(dtm.crsWkt.empty());
  EXPECT_DOUBLE_EQ(dtm.transform.worldX(0, 0), 513000.0);
  EXPECT_EQ(dtm.cols, 100);
  // Under the first building (TIN-filled) and in the open: the plane 100 + 0.05 x.
  for (const auto& [x, y] : {std::pair{30.0, 32.0}, std::pair{72.0, 40.0}, std::pair{50.0, 10.0}}) {
    const auto v = sampleBilinear(dtm, 513000 + x, 5403000 + y);
    ASSERT_TRUE(v.has_value());
    EXPECT_NEAR(*v, 100 + 0.05 * x, 0.05) << x << "," << y;
  }

  const auto normPath = (dir / "norm.las").string();
  const test::CommandResult n =
      test::runLisar("normalize " + out + " --dtm " + dtmPath + " -o " + normPath);
  ASSERT_EQ(n.exitCode, 0) << n.err;
  const PointCloud norm = readPointCloud(normPath);
  ASSERT_EQ(norm.size(), scene.cloud.size());
  const ExtraDimension* hag = norm.findExtra("HeightAboveGround");
  ASSERT_NE(hag, nullptr);
  std::size_t negative = 0, nonGround = 0;
  for (std::size_t i = 0; i < norm.size(); ++i) {
    ASSERT_NEAR(norm.z[i], scene.cloud.z[i], 1e-3);  // z kept
    const double expected = scene.truth[i] ? 0.0 : (norm.z[i] - 100 - 0.05 * (norm.x[i] - 513000));
    ASSERT_NEAR(hag->values[i], expected, 0.2) << i;
    if (!scene.truth[i]) negative += hag->values[i] < -0.2, ++nonGround;
  }
  EXPECT_EQ(negative, 0u);
  EXPECT_GT(nonGround, 1000u);
}

TEST(GroundE2e, ClassMethodWithoutGroundAndBadMethodAreOneLineErrors) {
  test::TempDir dir;
  writeScene(dir / "in.las");
  const auto in = (dir / "in.las").string(), out = (dir / "o.las").string();
  test::CommandResult r = test::runLisar("ground " + in + " -o " + out + " --method class");
  EXPECT_EQ(r.exitCode, 1);
  EXPECT_EQ(r.err,
            "lisar: ground: --method class: the cloud has no class-2 (ground) points; use smrf\n");
  EXPECT_FALSE(std::filesystem::exists(out));
  r = test::runLisar("ground " + in + " -o " + out + " --method csf");
  EXPECT_EQ(r.exitCode, 1);
  EXPECT_EQ(r.err,
            "lisar: ground: unknown method 'csf' (expected auto, class, smrf or pmf)\n");
  r = test::runLisar("ground " + in + " -o " + out + " --no-such-flag");
  EXPECT_NE(r.exitCode, 0);
  r = test::runLisar("dtm " + in + " -o " + (dir / "d.tif").string());
  EXPECT_EQ(r.exitCode, 1);
  EXPECT_EQ(r.err,
            "lisar: dtm: the cloud has no ground points (class 2, 9 or 11); classify it first with "
            "`lisar ground`\n");
  EXPECT_FALSE(std::filesystem::exists(dir / "d.tif"));
}

TEST(GroundE2e, DtmCoveringPartOfTheCloudGivesNodataAndAWarning) {
  test::TempDir dir;
  Scene scene = writeScene(dir / "in.las");
  for (std::size_t i = 0; i < scene.cloud.size(); ++i)
    scene.cloud.classification[i] = scene.truth[i] ? 2 : 6;
  // A DTM of the western half only (x < 513050).
  PointCloud west = scene.cloud;
  for (std::size_t i = 0; i < west.size(); ++i)
    if (west.x[i] >= 513050) west.classification[i] = 6;
  RasterF dtm = buildDtm(west, {});
  std::vector<float> cropped;
  const int keepCols = 50;
  RasterF half(keepCols, dtm.rows, kDtmNodata);
  half.transform = dtm.transform;
  half.crsWkt = dtm.crsWkt;
  half.nodata = kDtmNodata;
  for (int r = 0; r < dtm.rows; ++r)
    for (int c = 0; c < keepCols; ++c) half.at(c, r) = dtm.at(c, r);
  writeDtm(dir / "half.tif", half, "metre");
  writeLas(dir / "classified.las", scene.cloud);
  const test::CommandResult n =
      test::runLisar("normalize " + (dir / "classified.las").string() + " --dtm " +
                     (dir / "half.tif").string() + " -o " + (dir / "n.las").string());
  ASSERT_EQ(n.exitCode, 0) << n.err;
  std::size_t east = 0;
  for (double x : scene.cloud.x) east += x >= 513050;
  EXPECT_NE(n.err.find(concat("warning: ", east, " of ", scene.cloud.size(), " points")),
            std::string::npos)
      << n.err;
  const PointCloud norm = readPointCloud(dir / "n.las");
  const ExtraDimension* hag = norm.findExtra("HeightAboveGround");
  ASSERT_NE(hag, nullptr);
  for (std::size_t i = 0; i < norm.size(); ++i)
    if (norm.x[i] >= 513050)
      ASSERT_EQ(hag->values[i], kHeightAboveGroundNodata);
    else
      ASSERT_NE(hag->values[i], kHeightAboveGroundNodata);
}

TEST(GroundE2e, AutzenSmrfAgainstItsOwnGroundClass) {
  LISAR_REQUIRE_DATA(data);
  test::TempDir dir;
  const auto in = (data / "las" / "autzen_trim.las").string();
  const test::CommandResult g =
      test::runLisar("ground " + in + " --method smrf -o " + (dir / "g.las").string());
  ASSERT_EQ(g.exitCode, 0) << g.err;
  const PointCloud source = readPointCloud(in), out = readPointCloud(dir / "g.las");
  ASSERT_EQ(out.size(), 110000u);
  std::vector<std::uint8_t> reference(source.size()), ground(source.size());
  for (std::size_t i = 0; i < source.size(); ++i) {
    reference[i] = source.classification[i] == 2;
    ground[i] = out.classification[i] == 2;
    ASSERT_TRUE(ground[i] || out.classification[i] == 1);
  }
  // autzen's own class 1 holds many points on the ground itself (about 47 000 within 0.1 m of
  // its class-2 DTM), so only the reference's clear objects (>= 0.5 m above it) count for
  // Type II here. Measured: Type I 0.02 %, Type II on clear objects 15 %.
  PointCloud heights = source;
  normalizeHeights(heights, buildDtm(source, {}, &reference));
  const std::vector<double>& hag = heights.findExtra("HeightAboveGround")->values;
  std::vector<std::uint8_t> clear(source.size());
  for (std::size_t i = 0; i < source.size(); ++i) clear[i] = reference[i] || hag[i] >= 0.5;
  EXPECT_LT(compareGround(reference, ground).typeI(), 0.005);
  EXPECT_LT(compareGround(reference, ground, clear).typeII(), 0.2);
  // The DTM is in feet (the cloud's units), with its CRS.
  const test::CommandResult d = test::runLisar("dtm " + (dir / "g.las").string() + " -o " +
                                               (dir / "dtm.tif").string());
  ASSERT_EQ(d.exitCode, 0) << d.err;
  EXPECT_NE(d.out.find("z in foot"), std::string::npos) << d.out;
  const RasterF dtm = readRasterF(dir / "dtm.tif");
  EXPECT_NEAR(dtm.transform.cellWidth(), 1 / 0.3048, 1e-9);
}

}  // namespace
}  // namespace lisar
