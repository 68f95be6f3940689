// LAS writing and reading: exact round trips for every point format, chunked reading, and
// hand-assembled records (spec byte offsets typed in the test) so the reader and the writer
// cannot share a layout mistake unnoticed.
#include <cmath>
#include <limits>

#include "las_test_util.hpp"
#include "lisar/lidar/io.hpp"
#include "test_support.hpp"

namespace lisar {
namespace {

using test::peek;
using test::readBytes;
using test::TempDir;

// Minor version able to hold a point format.
int minorFor(int pf) { return pf <= 1 ? 0 : pf <= 3 ? 2 : pf <= 5 ? 3 : 4; }

// A deterministic cloud whose coordinates lie exactly on the LAS grid of (scale, offset), with
// every attribute spread over its whole range (extremes included).
PointCloud gridCloud(std::size_t n, int pf, const double scale[3], const double offset[3]) {
  PointCloud c;
  c.resize(n);
  c.enableAllAttributes();
  const bool extended = pf >= 6;
  const bool rgb = pf == 2 || pf == 3 || pf == 5 || pf == 7 || pf == 8 || pf == 10;
  if (rgb) {
    c.red.resize(n);
    c.green.resize(n);
    c.blue.resize(n);
  }
  std::uint64_t state = 12345;
  auto next = [&state] {
    state = state * 6364136223846793005ULL + 1442695040888963407ULL;
    return state >> 33;
  };
  for (std::size_t i = 0; i < n; ++i) {
    std::int32_t q[3];
    for (int a = 0; a < 3; ++a) q[a] = static_cast<std::int32_t>(next() % 2000001) - 1000000;
    if (i == 0) q[0] = std::numeric_limits<std::int32_t>::min();
    if (i == 1) q[1] = std::numeric_limits<std::int32_t>::max();
    c.x[i] = q[0] * scale[0] + offset[0];
    c.y[i] = q[1] * scale[1] + offset[1];
    c.z[i] = q[2] * scale[2] + offset[2];
    c.intensity[i] = static_cast<std::uint16_t>(i == 2 ? 65535 : next() % 65536);
    const int maxReturn = extended ? 15 : 7;
    c.numberOfReturns[i] = static_cast<std::uint8_t>(1 + next() % maxReturn);
    c.returnNumber[i] = static_cast<std::uint8_t>(1 + next() % c.numberOfReturns[i]);
    c.classification[i] = static_cast<std::uint8_t>(next() % (extended ? 256 : 32));
    c.scanAngleDeg[i] = extended ? static_cast<float>(static_cast<int>(next() % 60001) - 30000) *
                                       0.006f
                                 : static_cast<float>(static_cast<int>(next() % 181) - 90);
    if (extended) {  // the reader computes int16 * 0.006 in double, then rounds to float
      c.scanAngleDeg[i] =
          static_cast<float>(std::nearbyint(c.scanAngleDeg[i] / 0.006) * 0.006);
    }
    c.userData[i] = static_cast<std::uint8_t>(next() % 256);
    c.pointSourceId[i] = static_cast<std::uint16_t>(next() % 65536);
    c.gpsTime[i] = 1.0e9 + static_cast<double>(next()) * 1e-6;
    if (rgb) {
      c.red[i] = static_cast<std::uint16_t>(next() % 65536);
      c.green[i] = static_cast<std::uint16_t>(next() % 65536);
      c.blue[i] = static_cast<std::uint16_t>(next() % 65536);
    }
  }
  return c;
}

void expectSameCloud(const PointCloud& a, const PointCloud& b, int pf) {
  ASSERT_EQ(a.size(), b.size());
  EXPECT_EQ(a.x, b.x);
  EXPECT_EQ(a.y, b.y);
  EXPECT_EQ(a.z, b.z);
  EXPECT_EQ(a.intensity, b.intensity);
  EXPECT_EQ(a.returnNumber, b.returnNumber);
  EXPECT_EQ(a.numberOfReturns, b.numberOfReturns);
  EXPECT_EQ(a.classification, b.classification);
  EXPECT_EQ(a.scanAngleDeg, b.scanAngleDeg);
  EXPECT_EQ(a.userData, b.userData);
  EXPECT_EQ(a.pointSourceId, b.pointSourceId);
  if (pf == 0 || pf == 2) {
    EXPECT_TRUE(b.gpsTime.empty());
  } else {
    EXPECT_EQ(a.gpsTime, b.gpsTime);
  }
  EXPECT_EQ(a.red, b.red);
  EXPECT_EQ(a.green, b.green);
  EXPECT_EQ(a.blue, b.blue);
}

class LasRoundTrip : public ::testing::TestWithParam<int> {};

TEST_P(LasRoundTrip, EveryFieldOfEveryPointFormatIsExact) {
  const int pf = GetParam();
  const double scale[3] = {0.001, 0.0025, 0.01};
  const double offset[3] = {500000.0, 5400000.0, -100.0};  // UTM-size coordinates
  PointCloud in = gridCloud(1000, pf, scale, offset);
  if (pf == 0 || pf == 2) in.gpsTime.clear();
  TempDir dir;
  const auto path = dir / "cloud.las";
  LasWriteOptions options;
  options.pointFormat = pf;
  options.versionMinor = minorFor(pf);
  std::copy(scale, scale + 3, options.scale);
  options.offset = std::array<double, 3>{offset[0], offset[1], offset[2]};
  writeLas(path, in, options);

  LasHeaderInfo header;
  PointCloud out;
  readLasChunked(path, 1 << 20, [&](const PointCloud& chunk) { out = chunk; }, {}, &header);
  EXPECT_EQ(header.versionMajor, 1);
  EXPECT_EQ(header.versionMinor, minorFor(pf));
  EXPECT_EQ(header.pointFormat, pf);
  EXPECT_EQ(header.pointCount, 1000u);
  EXPECT_EQ(out.lasPointFormat, pf);
  EXPECT_EQ(out.sourceFormat, "LAS 1." + std::to_string(minorFor(pf)));
  expectSameCloud(in, out, pf);

  // Header bounds are the extremes of the stored values; counts by return match the points.
  EXPECT_EQ(header.min[0], std::numeric_limits<std::int32_t>::min() * scale[0] + offset[0]);
  EXPECT_EQ(header.max[1], std::numeric_limits<std::int32_t>::max() * scale[1] + offset[1]);
  std::array<std::uint64_t, 15> byReturn{};
  for (auto r : in.returnNumber) ++byReturn[r - 1];
  for (int r = 0; r < (pf >= 6 ? 15 : 5); ++r) EXPECT_EQ(header.pointsByReturn[r], byReturn[r]);

  // readPointCloud gives the same cloud as the chunked reader.
  expectSameCloud(in, readPointCloud(path), pf);
}

INSTANTIATE_TEST_SUITE_P(Las, LasRoundTrip, ::testing::Range(0, 11));

TEST(LasWrite, DefaultsAreLas14Format6Or7WithWktFlag) {
  TempDir dir;
  PointCloud c;
  c.x = {1.5, 2.25};
  c.y = {3.0, 4.0};
  c.z = {5.0, 6.125};
  writeLas(dir / "plain.las", c);
  std::string bytes = readBytes(dir / "plain.las");
  EXPECT_EQ(bytes.substr(0, 4), "LASF");
  EXPECT_EQ(bytes[24], 1);
  EXPECT_EQ(bytes[25], 4);
  EXPECT_EQ(peek<std::uint16_t>(bytes, 94), 375);     // header size
  EXPECT_EQ(static_cast<int>(bytes[104]), 6);         // point format
  EXPECT_EQ(peek<std::uint16_t>(bytes, 105), 30);     // record length
  EXPECT_EQ(peek<std::uint16_t>(bytes, 6) & 16, 16);  // global encoding: WKT
  EXPECT_EQ(peek<std::uint32_t>(bytes, 107), 0u);     // legacy count stays 0 for PF 6+
  EXPECT_EQ(peek<std::uint64_t>(bytes, 247), 2u);
  EXPECT_EQ(peek<double>(bytes, 155), 1.0);  // default offset: floor of the minimum
  EXPECT_EQ(peek<double>(bytes, 163), 3.0);
  EXPECT_EQ(bytes.size(), 375u + 2 * 30);
  const PointCloud back = readPointCloud(dir / "plain.las");
  EXPECT_EQ(back.x, c.x);
  EXPECT_EQ(back.z, c.z);
  // Missing attributes are written as single returns of class 0.
  EXPECT_EQ(back.returnNumber, (std::vector<std::uint8_t>{1, 1}));
  EXPECT_EQ(back.numberOfReturns, (std::vector<std::uint8_t>{1, 1}));

  c.red = {1, 2};
  c.green = {3, 4};
  c.blue = {5, 65535};
  writeLas(dir / "rgb.las", c);
  bytes = readBytes(dir / "rgb.las");
  EXPECT_EQ(static_cast<int>(bytes[104]), 7);
  EXPECT_EQ(readPointCloud(dir / "rgb.las").blue, c.blue);
}

TEST(LasWrite, EmptyAndOnePointClouds) {
  TempDir dir;
  PointCloud empty;
  writeLas(dir / "empty.las", empty);
  const PointCloud back = readPointCloud(dir / "empty.las");
  EXPECT_EQ(back.size(), 0u);
  EXPECT_EQ(readBytes(dir / "empty.las").size(), 375u);

  PointCloud one;
  one.x = {654321.987};
  one.y = {5432109.876};
  one.z = {-12.345};
  writeLas(dir / "one.las", one);
  const PointCloud b = readPointCloud(dir / "one.las");
  ASSERT_EQ(b.size(), 1u);
  // Not on the grid: the error is at most half a step of 0.001.
  EXPECT_NEAR(b.x[0], one.x[0], 0.0005 + 1e-9);
  EXPECT_NEAR(b.y[0], one.y[0], 0.0005 + 1e-9);
  EXPECT_NEAR(b.z[0], one.z[0], 0.0005 + 1e-9);
}

TEST(LasWrite, ExtraBytesRoundTripWithTypesNamesAndNoData) {
  TempDir dir;
  PointCloud c;
  c.x = {0, 1, 2};
  c.y = {0, 1, 2};
  c.z = {0, 1, 2};
  ExtraDimension u8{"region_id", "true region", 1, {0, 17, 255}, std::nullopt};
  ExtraDimension i16{"delta", "", 4, {-32768, 0, 32767}, -1.0};
  ExtraDimension f32{"height_above_ground", "metres", 9, {0.5, -2.25, 1e30}, -9999.0};
  ExtraDimension f64{"precise", "", 10, {1.0 / 3.0, 6.02e23, -0.0}, std::nullopt};
  c.extra = {u8, i16, f32, f64};
  writeLas(dir / "extra.las", c);
  LasHeaderInfo header;
  PointCloud back;
  readLasChunked(dir / "extra.las", 2, [&](const PointCloud& chunk) {
    if (back.extra.empty()) back.extra = chunk.extra;
    else
      for (std::size_t e = 0; e < chunk.extra.size(); ++e)
        back.extra[e].values.insert(back.extra[e].values.end(), chunk.extra[e].values.begin(),
                                    chunk.extra[e].values.end());
  }, {}, &header);
  EXPECT_EQ(header.pointRecordLength, 30 + 1 + 2 + 4 + 8);
  EXPECT_EQ(header.extraBytesPerPoint, 15);
  ASSERT_EQ(back.extra.size(), 4u);
  for (std::size_t e = 0; e < 4; ++e) {
    EXPECT_EQ(back.extra[e].name, c.extra[e].name);
    EXPECT_EQ(back.extra[e].description, c.extra[e].description);
    EXPECT_EQ(back.extra[e].lasType, c.extra[e].lasType);
    EXPECT_EQ(back.extra[e].noData, c.extra[e].noData);
  }
  EXPECT_EQ(back.extra[0].values, u8.values);
  EXPECT_EQ(back.extra[1].values, i16.values);
  EXPECT_EQ(back.extra[2].values[0], 0.5);
  EXPECT_EQ(back.extra[2].values[1], -2.25);
  EXPECT_EQ(back.extra[2].values[2], static_cast<double>(1e30f));
  EXPECT_EQ(back.extra[3].values, f64.values);
}

TEST(LasRead, ChunksConcatenateToTheWholeCloud) {
  const double scale[3] = {0.01, 0.01, 0.01};
  const double offset[3] = {0, 0, 0};
  const PointCloud in = gridCloud(1000, 6, scale, offset);
  TempDir dir;
  LasWriteOptions options;
  std::copy(scale, scale + 3, options.scale);
  options.offset = std::array<double, 3>{0, 0, 0};
  writeLas(dir / "c.las", in, options);
  std::vector<std::size_t> sizes;
  PointCloud all;
  readLasChunked(dir / "c.las", 7, [&](const PointCloud& chunk) {
    sizes.push_back(chunk.size());
    all.x.insert(all.x.end(), chunk.x.begin(), chunk.x.end());
    all.gpsTime.insert(all.gpsTime.end(), chunk.gpsTime.begin(), chunk.gpsTime.end());
    all.classification.insert(all.classification.end(), chunk.classification.begin(),
                              chunk.classification.end());
  });
  ASSERT_EQ(sizes.size(), 143u);  // ceil(1000 / 7)
  EXPECT_EQ(sizes.front(), 7u);
  EXPECT_EQ(sizes.back(), 1000u - 142 * 7);
  EXPECT_EQ(all.x, in.x);
  EXPECT_EQ(all.gpsTime, in.gpsTime);
  EXPECT_EQ(all.classification, in.classification);
}

// Records typed in byte by byte from the LAS 1.4 R15 tables.
TEST(LasRead, HandAssembledFormat1And6RecordsDecodeAsTheSpecSays) {
  TempDir dir;
  {
    PointCloud one;
    one.x = {0};
    one.y = {0};
    one.z = {0};
    LasWriteOptions o;
    o.pointFormat = 1;
    o.versionMinor = 2;
    writeLas(dir / "pf1.las", one, o);
  }
  std::string bytes = readBytes(dir / "pf1.las");
  ASSERT_EQ(bytes.size(), 227u + 28);
  test::patch<double>(bytes, 131, 0.5);    // x scale
  test::patch<double>(bytes, 155, 100.0);  // x offset
  unsigned char* p = reinterpret_cast<unsigned char*>(bytes.data()) + 227;
  test::patch<std::int32_t>(bytes, 227 + 0, -7);     // X
  test::patch<std::int32_t>(bytes, 227 + 4, 11);     // Y
  test::patch<std::int32_t>(bytes, 227 + 8, 3);      // Z
  test::patch<std::uint16_t>(bytes, 227 + 12, 513);  // intensity
  p[14] = 0b1'0'011'010;  // edge 1, scan dir 0, number of returns 3, return number 2
  p[15] = 0b101'00110;    // withheld + synthetic flags, class 6
  p[16] = static_cast<unsigned char>(-45);  // scan angle rank
  p[17] = 77;                                // user data
  test::patch<std::uint16_t>(bytes, 227 + 18, 4242);
  test::patch<double>(bytes, 227 + 20, 123456.75);
  test::writeBytes(dir / "pf1.las", bytes);
  PointCloud c = readPointCloud(dir / "pf1.las");
  ASSERT_EQ(c.size(), 1u);
  EXPECT_EQ(c.x[0], -7 * 0.5 + 100.0);
  EXPECT_EQ(c.y[0], 11 * 0.001 + peek<double>(bytes, 163));
  EXPECT_EQ(c.intensity[0], 513);
  EXPECT_EQ(c.returnNumber[0], 2);
  EXPECT_EQ(c.numberOfReturns[0], 3);
  EXPECT_EQ(c.classification[0], 6);
  EXPECT_EQ(c.scanAngleDeg[0], -45.0f);
  EXPECT_EQ(c.userData[0], 77);
  EXPECT_EQ(c.pointSourceId[0], 4242);
  EXPECT_EQ(c.gpsTime[0], 123456.75);

  {
    PointCloud one;
    one.x = {0};
    one.y = {0};
    one.z = {0};
    writeLas(dir / "pf6.las", one);
  }
  bytes = readBytes(dir / "pf6.las");
  ASSERT_EQ(bytes.size(), 375u + 30);
  p = reinterpret_cast<unsigned char*>(bytes.data()) + 375;
  p[14] = 0xC9;  // number of returns 12, return number 9
  p[15] = 0xFF;  // flags, channel, scan direction, edge: ignored
  p[16] = 200;   // class
  p[17] = 5;
  test::patch<std::int16_t>(bytes, 375 + 18, -15000);  // -90 degrees
  test::patch<std::uint16_t>(bytes, 375 + 20, 65535);
  test::patch<double>(bytes, 375 + 22, -1.5);
  test::writeBytes(dir / "pf6.las", bytes);
  c = readPointCloud(dir / "pf6.las");
  EXPECT_EQ(c.returnNumber[0], 9);
  EXPECT_EQ(c.numberOfReturns[0], 12);
  EXPECT_EQ(c.classification[0], 200);
  EXPECT_EQ(c.userData[0], 5);
  EXPECT_EQ(c.scanAngleDeg[0], -90.0f);
  EXPECT_EQ(c.pointSourceId[0], 65535);
  EXPECT_EQ(c.gpsTime[0], -1.5);
}

TEST(LasWrite, CrsGoesIntoTheWktVlrAndComesBack) {
  TempDir dir;
  PointCloud c;
  c.x = {500000};
  c.y = {4000000};
  c.z = {10};
  c.crs = Crs::fromEpsg(32617);
  writeLas(dir / "utm.las", c);
  LasHeaderInfo header;
  readLasChunked(dir / "utm.las", 10, [](const PointCloud& chunk) {
    EXPECT_EQ(chunk.crs.epsg(), 32617);
  }, {}, &header);
  EXPECT_EQ(header.crsSource, "OGC WKT VLR");
  EXPECT_EQ(header.vlrCount, 1u);
  EXPECT_EQ(readPointCloud(dir / "utm.las").crs.epsg(), 32617);
}

TEST(LasWrite, BadValuesAreErrorsNamingThePointAndLeaveNoFile) {
  TempDir dir;
  const auto path = dir / "bad.las";
  const std::string p = path.string();
  PointCloud c;
  c.x = {0, 1, 2, std::nan("")};
  c.y = {0, 1, 2, 3};
  c.z = {0, 1, 2, 3};
  EXPECT_EQ(test::errorOf([&] { writeLas(path, c); }), p + ": point 3: x is nan");
  c.x[3] = 3;
  c.z[2] = 1e12;
  EXPECT_EQ(test::errorOf([&] { writeLas(path, c); }),
            p + ": point 2: z = 1e+12 does not fit a 32-bit LAS integer at scale 0.001 and "
                "offset 0");
  c.z[2] = 2;
  c.enableAllAttributes();
  c.returnNumber[1] = 8;
  LasWriteOptions legacy;
  legacy.pointFormat = 1;
  legacy.versionMinor = 2;
  EXPECT_EQ(test::errorOf([&] { writeLas(path, c, legacy); }),
            p + ": point 1: return number 8 / number of returns 1 does not fit point format 1 (at "
                "most 7)");
  c.returnNumber[1] = 1;
  c.classification[0] = 32;
  EXPECT_EQ(test::errorOf([&] { writeLas(path, c, legacy); }),
            p + ": point 0: classification 32 does not fit point format 1 (at most 31)");
  LasWriteOptions wrong;
  wrong.pointFormat = 6;
  wrong.versionMinor = 2;
  EXPECT_EQ(test::errorOf([&] { writeLas(path, c, wrong); }),
            p + ": point format 6 cannot be written as LAS 1.2 (at most point format 3)");
  c.classification[0] = 0;
  c.extra.push_back({"small", "", 1, {0, 1, 256, 3}, std::nullopt});
  EXPECT_EQ(test::errorOf([&] { writeLas(path, c); }),
            p + ": point 2: extra dimension 'small' = 256 does not fit LAS data type 1");
  c.intensity.resize(2);
  EXPECT_EQ(test::errorOf([&] { writeLas(path, c); }),
            p + ": attribute 'intensity' has 2 values for 4 points");
  // Nothing was left behind: neither the target nor a temporary file.
  EXPECT_TRUE(std::filesystem::is_empty(dir.path()));
}

TEST(LasWrite, FailedRewriteKeepsThePreviousFile) {
  TempDir dir;
  PointCloud good;
  good.x = {1};
  good.y = {2};
  good.z = {3};
  writeLas(dir / "f.las", good);
  const std::string before = readBytes(dir / "f.las");
  PointCloud bad = good;
  bad.y[0] = std::numeric_limits<double>::infinity();
  EXPECT_THROW(writeLas(dir / "f.las", bad), Error);
  EXPECT_EQ(readBytes(dir / "f.las"), before);
}

}  // namespace
}  // namespace lisar
