// LAZ decoding against real files (LISAR_DATA): every file's point records equal its LAS twin's
// byte for byte; header counts and bounds as the LAS twin's.
#include <gtest/gtest.h>

#include <array>
#include <map>
#include <set>
#include <string>
#include <tuple>

#include "las_test_util.hpp"
#include "lisar/lidar/io.hpp"
#include "test_support.hpp"

namespace lisar {
namespace {

std::string recordsOf(const std::filesystem::path& path, int threads = 0,
                      std::size_t chunk = 1 << 16, LasHeaderInfo* info = nullptr) {
  LasHeaderInfo h = readLasHeader(path);
  std::string out;
  ReadOptions options;
  options.threads = threads;
  readLasRecords(
      path, chunk,
      [&](const std::uint8_t* r, std::size_t n) {
        out.append(reinterpret_cast<const char*>(r), n * std::size_t(h.pointRecordLength));
      },
      options, info);
  return out;
}

void expectTwins(const std::filesystem::path& laz, const std::filesystem::path& las) {
  LasHeaderInfo hz, hs;
  const std::string a = recordsOf(laz, 0, 1 << 16, &hz);
  const std::string b = recordsOf(las, 0, 1 << 16, &hs);
  EXPECT_GT(hz.compressor, 0);
  EXPECT_EQ(hs.compressor, 0);
  EXPECT_EQ(hz.pointCount, hs.pointCount);
  EXPECT_EQ(hz.pointFormat, hs.pointFormat);
  ASSERT_EQ(a.size(), b.size());
  ASSERT_EQ(a.size(), hs.pointCount * std::size_t(hs.pointRecordLength));
  if (a != b) {
    std::size_t i = 0;
    while (a[i] == b[i]) ++i;
    FAIL() << laz << ": first differing byte " << i << " (point "
           << i / std::size_t(hs.pointRecordLength) << ", byte "
           << i % std::size_t(hs.pointRecordLength) << " of the record)";
  }
}

TEST(LazDecode, AutzenTrimEqualsItsLasTwin) {
  LISAR_REQUIRE_DATA(data);
  expectTwins(data / "laz" / "autzen_trim.laz", data / "las" / "autzen_trim.las");
}
TEST(LazDecode, SimpleEqualsItsLasTwin) {
  LISAR_REQUIRE_DATA(data);
  expectTwins(data / "laz" / "simple.laz", data / "las" / "simple.las");
}

TEST(LazDecode, ExtraBytesEqualsTheLasRecordsOfItsOwnHeader) {
  LISAR_REQUIRE_DATA(data);
  // extra.laz has no LAS twin in the data folder; its 61-byte records hold simple.las's 34
  // bytes followed by 27 extra bytes (BYTE item).
  LasHeaderInfo h;
  const std::string z = recordsOf(data / "laz" / "extra.laz", 0, 1 << 16, &h);
  const std::string s = recordsOf(data / "las" / "simple.las");
  ASSERT_EQ(h.pointRecordLength, 61);
  ASSERT_EQ(z.size(), 1065u * 61);
  for (std::size_t i = 0; i < 1065; ++i)
    ASSERT_EQ(z.substr(i * 61, 34), s.substr(i * 34, 34)) << "point " << i;
}

TEST(LazDecode, CompressorOneItemVersionOneEqualsSimpleLas) {
  LISAR_REQUIRE_DATA(data);
  expectTwins(data / "laz" / "simple-laszip-compressor-version-1.2r0.laz",
              data / "las" / "simple.las");
}

TEST(LazDecode, Ahn3CountsClassesAndThreadsAgree) {
  LISAR_REQUIRE_DATA(data);
  const auto path = data / "laz" / "ahn3_cropped_1.laz";
  LasHeaderInfo h;
  const std::string one = recordsOf(path, 1, 1 << 16, &h);
  EXPECT_EQ(h.compressor, 2);
  EXPECT_EQ(h.lazChunkSize, 50000u);
  EXPECT_EQ(h.lazChunkCount, 13u);
  EXPECT_EQ(h.crsSource, "none");
  ASSERT_EQ(one.size(), 640510u * 28);
  EXPECT_EQ(recordsOf(path, 2, 7777), one);  // two threads, reads across chunk boundaries
  const PointCloud c = readPointCloud(path);
  ASSERT_EQ(c.size(), 640510u);
  std::map<int, std::size_t> classes;
  for (auto v : c.classification) ++classes[v];
  std::set<int> seen;
  for (auto& [k, n] : classes) seen.insert(k);
  EXPECT_EQ(seen, (std::set<int>{1, 2, 6, 9, 26}));
  // Points within the header's bounds (the decoder got every coordinate right or none).
  for (std::size_t i = 0; i < c.size(); i += 997) {
    ASSERT_GE(c.x[i], h.min[0] - 1e-9);
    ASSERT_LE(c.x[i], h.max[0] + 1e-9);
    ASSERT_GE(c.z[i], h.min[2] - 1e-9);
    ASSERT_LE(c.z[i], h.max[2] + 1e-9);
  }
}

TEST(LazDecode, LayeredFormat6WithEvlrsEqualsItsLasTwin) {
  LISAR_REQUIRE_DATA(data);
  expectTwins(data / "laz" / "1_4_w_evlr.laz", data / "las" / "1_4_w_evlr.las");
  const LasHeaderInfo h = readLasHeader(data / "laz" / "1_4_w_evlr.laz");
  EXPECT_EQ(h.compressor, 3);
  EXPECT_EQ(h.evlrCount, 1u);
}

TEST(LazDecode, CopcReadsAsLaz14Format7) {
  LISAR_REQUIRE_DATA(data);
  const auto path = data / "laz" / "1.2-with-color.copc.laz";
  LasHeaderInfo h;
  const std::string z = recordsOf(path, 0, 1 << 16, &h);
  EXPECT_EQ(h.compressor, 3);
  EXPECT_EQ(h.lazChunkSize, 0xFFFFFFFFu);  // variable-sized chunks (one per octree node)
  EXPECT_EQ(h.pointFormat, 7);
  ASSERT_EQ(z.size(), 1065u * 36);
  // The COPC file holds simple.las's points (reordered by the octree, scaled to 0.01): every
  // point's colour and GPS time is one of simple.las's.
  const PointCloud copc = readPointCloud(path);
  const PointCloud simple = readPointCloud(data / "las" / "simple.las");
  std::multiset<std::tuple<double, int, int, int>> a, b;
  for (std::size_t i = 0; i < copc.size(); ++i)
    a.insert({copc.gpsTime[i], copc.red[i], copc.green[i], copc.blue[i]});
  for (std::size_t i = 0; i < simple.size(); ++i)
    b.insert({simple.gpsTime[i], simple.red[i], simple.green[i], simple.blue[i]});
  EXPECT_EQ(a, b);
}

TEST(LazDecode, CopcBoxReadDecodesOnlyTheNodesThatMeetTheBox) {
  LISAR_REQUIRE_DATA(data);
  const auto path = data / "laz" / "1.2-with-color.copc.laz";
  const PointCloud all = readPointCloud(path);
  ReadOptions o;
  o.box = std::array<double, 4>{635619.85, 848899.70, 636800.0, 850200.0};  // the SW corner
  const LasHeaderInfo selected = readLasHeader(path, o);  // points in the nodes that meet it
  const PointCloud box = readPointCloud(path, o);
  std::multiset<std::tuple<double, double, double>> expected, got;
  for (std::size_t i = 0; i < all.size(); ++i)
    if (all.x[i] >= (*o.box)[0] && all.x[i] <= (*o.box)[2] && all.y[i] >= (*o.box)[1] &&
        all.y[i] <= (*o.box)[3])
      expected.insert({all.x[i], all.y[i], all.z[i]});
  for (std::size_t i = 0; i < box.size(); ++i) got.insert({box.x[i], box.y[i], box.z[i]});
  EXPECT_EQ(got, expected);
  EXPECT_GT(expected.size(), 0u);
  EXPECT_LT(selected.pointCount, all.size());  // not every node was decoded
  EXPECT_GE(selected.pointCount, box.size());
  // readLasChunked with the same box gives the same points.
  std::size_t streamed = 0;
  readLasChunked(
      path, 100, [&](const PointCloud& c) { streamed += c.size(); }, o);
  EXPECT_EQ(streamed, box.size());
}

}  // namespace
}  // namespace lisar
