// PCD and PLY through PCL, and readPointCloud's choice of format by content.
#include <cmath>

#include "las_test_util.hpp"
#include "lisar/lidar/io.hpp"
#include "test_support.hpp"

namespace lisar {
namespace {

using test::errorOf;
using test::writeBytes;

PointCloud sample() {
  PointCloud c;
  // UTM-size coordinates that float32 could not hold: the files carry float64.
  c.x = {500000.125, 500001.25, 499999.0625};
  c.y = {5400000.5, 5400001.75, 5399999.375};
  c.z = {12.5, -3.25, 100.0};
  c.intensity = {0, 1000, 65535};
  c.classification = {2, 6, 255};
  c.returnNumber = {1, 2, 1};
  c.numberOfReturns = {1, 2, 3};
  c.gpsTime = {1.5, 2.25, 1e9};
  c.red = {0, 0x1200, 0xff00};
  c.green = {0x3400, 0, 0xff00};
  c.blue = {0x5600, 0xab00, 0};
  return c;
}

void expectSame(const PointCloud& a, const PointCloud& b) {
  EXPECT_EQ(a.x, b.x);
  EXPECT_EQ(a.y, b.y);
  EXPECT_EQ(a.z, b.z);
  EXPECT_EQ(a.intensity, b.intensity);
  EXPECT_EQ(a.classification, b.classification);
  EXPECT_EQ(a.returnNumber, b.returnNumber);
  EXPECT_EQ(a.numberOfReturns, b.numberOfReturns);
  EXPECT_EQ(a.gpsTime, b.gpsTime);
}

// 8-bit colour files: 0xAB00 goes out as 0xAB and comes back as 0xAB * 257 = 0xABAB.
std::vector<std::uint16_t> eightBit(const std::vector<std::uint16_t>& v) {
  std::vector<std::uint16_t> out;
  for (auto c : v) out.push_back(static_cast<std::uint16_t>((c >> 8) * 257));
  return out;
}

TEST(PclIo, PcdRoundTripKeepsDoublesAndAttributes) {
  test::TempDir dir;
  const PointCloud in = sample();
  writePointCloud(dir / "c.pcd", in);
  const PointCloud out = readPointCloud(dir / "c.pcd");
  EXPECT_EQ(out.sourceFormat, "PCD");
  expectSame(in, out);
  EXPECT_EQ(out.red, eightBit(in.red));
  EXPECT_EQ(out.green, eightBit(in.green));
  EXPECT_EQ(out.blue, eightBit(in.blue));
  EXPECT_TRUE(out.crs.empty());
}

TEST(PclIo, PlyRoundTripKeepsDoublesAndAttributes) {
  test::TempDir dir;
  const PointCloud in = sample();
  writePointCloud(dir / "c.ply", in);
  const PointCloud out = readPointCloud(dir / "c.ply");
  EXPECT_EQ(out.sourceFormat, "PLY");
  expectSame(in, out);
  EXPECT_EQ(out.blue, eightBit(in.blue));
}

TEST(PclIo, AsciiPcdWithFloatFieldsAndAnExtraField) {
  test::TempDir dir;
  writeBytes(dir / "a.pcd",
             "# .PCD v0.7 - Point Cloud Data file format\nVERSION 0.7\nFIELDS x y z intensity "
             "curvature\nSIZE 4 4 4 4 4\nTYPE F F F F F\nCOUNT 1 1 1 1 1\nWIDTH 2\nHEIGHT 1\n"
             "VIEWPOINT 0 0 0 1 0 0 0\nPOINTS 2\nDATA ascii\n1.5 2.5 3.5 7 0.25\n-1 -2 -3 9.6 "
             "0.5\n");
  ReadOptions options;
  options.crsOverride = Crs::fromEpsg(32633);
  const PointCloud c = readPointCloud(dir / "a.pcd", options);
  ASSERT_EQ(c.size(), 2u);
  EXPECT_EQ(c.x, (std::vector<double>{1.5, -1}));
  EXPECT_EQ(c.z, (std::vector<double>{3.5, -3}));
  EXPECT_EQ(c.intensity, (std::vector<std::uint16_t>{7, 10}));  // rounded
  ASSERT_EQ(c.extra.size(), 1u);
  EXPECT_EQ(c.extra[0].name, "curvature");
  EXPECT_EQ(c.extra[0].values, (std::vector<double>{0.25, 0.5}));
  EXPECT_EQ(c.crs.epsg(), 32633);  // PCD has no CRS: --crs applies
}

TEST(PclIo, NanOrInfCoordinatesAreRejectedWithThePointIndex) {
  test::TempDir dir;
  writeBytes(dir / "nan.pcd",
             "VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH 3\nHEIGHT 1\n"
             "POINTS 3\nDATA ascii\n1 2 3\n4 nan 6\n7 8 9\n");
  EXPECT_EQ(errorOf([&] { readPointCloud(dir / "nan.pcd"); }),
            (dir / "nan.pcd").string() +
                ": point 1: y is nan (PCD coordinates must be finite)");
  // Binary little-endian PLY with an infinite z in the third vertex.
  std::string ply =
      "ply\nformat binary_little_endian 1.0\nelement vertex 3\nproperty float x\nproperty float "
      "y\nproperty float z\nend_header\n";
  const float values[9] = {0, 0, 0, 1, 1, 1, 2, 2, INFINITY};
  ply.append(reinterpret_cast<const char*>(values), sizeof values);
  writeBytes(dir / "inf.ply", ply);
  EXPECT_EQ(errorOf([&] { readPointCloud(dir / "inf.ply"); }),
            (dir / "inf.ply").string() + ": point 2: z is inf (PLY coordinates must be finite)");
  // Writing refuses them too, and leaves no file.
  PointCloud bad = sample();
  bad.x[1] = std::nan("");
  EXPECT_EQ(errorOf([&] { writePointCloud(dir / "out.pcd", bad); }),
            (dir / "out.pcd").string() + ": point 1: x is nan");
  EXPECT_FALSE(std::filesystem::exists(dir / "out.pcd"));
}

TEST(PclIo, BrokenFilesAreOneLineErrors) {
  test::TempDir dir;
  writeBytes(dir / "b.pcd", "VERSION 0.7\nFIELDS x y z\nSIZE 4 4\nWIDTH banana\n");
  EXPECT_EQ(
      errorOf([&] { readPointCloud(dir / "b.pcd"); }),
      (dir / "b.pcd").string() + ": PCD header: WIDTH 'banana' is not a non-negative integer");
  writeBytes(dir / "b.ply", "ply\nformat ascii 1.0\nelement vertex 2\nproperty float x\n"
                            "end_header\n1\n");
  const std::string message = errorOf([&] { readPointCloud(dir / "b.ply"); });
  EXPECT_EQ(message.rfind((dir / "b.ply").string() + ": ", 0), 0u) << message;
}

TEST(IoDispatch, FormatComesFromTheContentNotTheName) {
  test::TempDir dir;
  const PointCloud in = sample();
  writeLas(dir / "real.las", in);
  std::filesystem::copy_file(dir / "real.las", dir / "misnamed.pcd");
  EXPECT_EQ(readPointCloud(dir / "misnamed.pcd").sourceFormat, "LAS 1.4");
  writePointCloud(dir / "real.pcd", in);
  std::filesystem::copy_file(dir / "real.pcd", dir / "cloud.xyz");
  EXPECT_EQ(readPointCloud(dir / "cloud.xyz").sourceFormat, "PCD");
  writePointCloud(dir / "real.ply", in);
  std::filesystem::copy_file(dir / "real.ply", dir / "cloud.bin");
  EXPECT_EQ(readPointCloud(dir / "cloud.bin").sourceFormat, "PLY");
  // writePointCloud goes by extension; .las gets LAS 1.4.
  writePointCloud(dir / "w.LAS", in);
  const PointCloud las = readPointCloud(dir / "w.LAS");
  ASSERT_EQ(las.size(), in.size());
  for (std::size_t i = 0; i < in.size(); ++i) EXPECT_NEAR(las.x[i], in.x[i], 0.0005 + 1e-9);  // 0.001 grid
  EXPECT_EQ(errorOf([&] { writePointCloud(dir / "w.xyz", in); }),
            (dir / "w.xyz").string() + ": unknown output extension '.xyz' (use .las, .laz, .pcd or .ply)");
  // .laz is LAS 1.4 compressed: the same points as the .las.
  writePointCloud(dir / "w.laz", in);
  const PointCloud laz = readPointCloud(dir / "w.laz");
  ASSERT_EQ(laz.size(), in.size());
  for (std::size_t i = 0; i < in.size(); ++i) EXPECT_EQ(laz.x[i], las.x[i]);
}

}  // namespace
}  // namespace lisar
