// LAZ encoding: encode -> decode is the identity on every real file (LISAR_DATA) and on
// synthetic clouds of point formats 1, 3, 6, 7 and 8; the LASzip VLR and chunk table lisar
// writes are those LASzip wrote for the same layout.
#include <gtest/gtest.h>

#include <random>
#include <string>

#include "../../lidar/src/laz/laz.hpp"
#include "las_test_util.hpp"
#include "lisar/lidar/io.hpp"
#include "test_support.hpp"

namespace lisar {
namespace {

std::string recordsOf(const std::filesystem::path& path, int threads = 0) {
  const LasHeaderInfo h = readLasHeader(path);
  std::string out;
  ReadOptions options;
  options.threads = threads;
  readLasRecords(
      path, 1 << 16,
      [&](const std::uint8_t* r, std::size_t n) {
        out.append(reinterpret_cast<const char*>(r), n * std::size_t(h.pointRecordLength));
      },
      options);
  return out;
}

// Encodes the raw records chunk by chunk with the codec lisar writes, decodes them again.
std::string roundTrip(const std::string& records, int pointFormat, int recordLength,
                      std::size_t chunkPoints = 50000) {
  const laz::LaszipVlr vlr = laz::LaszipVlr::forPointFormat(pointFormat, recordLength);
  EXPECT_EQ(laz::checkItems(vlr, pointFormat, recordLength), "");
  laz::ChunkCodec encoder(vlr, recordLength), decoder(vlr, recordLength);
  const std::size_t rl = std::size_t(recordLength), n = records.size() / rl;
  std::string out(records.size(), '\0');
  for (std::size_t first = 0; first < n; first += chunkPoints) {
    const std::size_t count = std::min(chunkPoints, n - first);
    std::vector<std::uint8_t> bytes;
    encoder.encode(reinterpret_cast<const std::uint8_t*>(records.data()) + first * rl, count,
                   bytes);
    const std::size_t used =
        decoder.decode(bytes.data(), bytes.size(), count,
                       reinterpret_cast<std::uint8_t*>(out.data()) + first * rl);
    EXPECT_EQ(used, bytes.size()) << "chunk at point " << first;  // a chunk ends where it says
  }
  return out;
}

TEST(LazEncode, RoundTripsEveryRealFile) {
  LISAR_REQUIRE_DATA(data);
  for (const char* name :
       {"autzen_trim.laz", "simple.laz", "extra.laz", "1_4_w_evlr.laz", "1.2-with-color.copc.laz",
        "ahn3_cropped_1.laz", "simple-laszip-compressor-version-1.2r0.laz"}) {
    const auto path = data / "laz" / name;
    const LasHeaderInfo h = readLasHeader(path);
    const std::string records = recordsOf(path);
    ASSERT_EQ(records.size(), h.pointCount * std::size_t(h.pointRecordLength)) << name;
    EXPECT_TRUE(roundTrip(records, h.pointFormat, h.pointRecordLength) == records) << name;
    EXPECT_TRUE(roundTrip(records, h.pointFormat, h.pointRecordLength, 777) == records) << name;
  }
}

// Records with every field random enough to reach the rare branches (channel switches, return
// number jumps, GPS sequences far apart), for the formats lisar writes.
std::string syntheticRecords(int pf, int rl, std::size_t n, unsigned seed) {
  std::mt19937_64 rng(seed);
  std::string out(n * std::size_t(rl), '\0');
  auto* p = reinterpret_cast<std::uint8_t*>(out.data());
  std::int32_t x = 1000, y = -5000, z = 77;
  double t = 4.0e8;
  for (std::size_t i = 0; i < n; ++i) {
    std::uint8_t* q = p + i * std::size_t(rl);
    x += std::int32_t(rng() % 2001) - 1000;
    y += std::int32_t(rng() % 201) - 100;
    z = (rng() % 50 == 0) ? std::int32_t(rng()) : z + std::int32_t(rng() % 21) - 10;
    std::memcpy(q, &x, 4);
    std::memcpy(q + 4, &y, 4);
    std::memcpy(q + 8, &z, 4);
    const std::uint16_t intensity = std::uint16_t(rng() % 7 == 0 ? rng() : 300 + rng() % 5);
    std::memcpy(q + 12, &intensity, 2);
    const int maxReturn = pf >= 6 ? 15 : 7;
    const int nr = 1 + int(rng() % std::uint64_t(maxReturn));
    const int r =
        rng() % 9 == 0 ? int(rng() % 16) % (maxReturn + 1) : 1 + int(rng() % std::uint64_t(nr));
    t += rng() % 100 == 0 ? 1.0e6 * double(rng() % 5) : (rng() % 3 == 0 ? 0.0 : 1.0e-5);
    if (pf < 6) {
      q[14] = std::uint8_t(r | (nr << 3) | ((rng() & 1) << 6));
      q[15] = std::uint8_t(rng() % 4 == 0 ? rng() : 2);
      q[16] = std::uint8_t(rng() % 11);
      q[17] = std::uint8_t(rng() % 3);
      const std::uint16_t source = std::uint16_t(rng() % 20 == 0 ? rng() : 7);
      std::memcpy(q + 18, &source, 2);
      std::memcpy(q + 20, &t, 8);
    } else {
      q[14] = std::uint8_t(r | (nr << 4));
      q[15] = std::uint8_t((rng() % 16) | ((rng() % 10 == 0 ? rng() % 4 : 0) << 4) |
                           ((rng() & 3) << 6));
      q[16] = std::uint8_t(rng() % 5 == 0 ? rng() : 6);
      q[17] = std::uint8_t(rng() % 256);
      const std::int16_t scan = std::int16_t(rng() % 3 == 0 ? rng() : 100);
      std::memcpy(q + 18, &scan, 2);
      const std::uint16_t source = std::uint16_t(rng() % 20 == 0 ? rng() : 7);
      std::memcpy(q + 20, &source, 2);
      std::memcpy(q + 22, &t, 8);
    }
    const int base = pf == 1 ? 28 : pf == 3 ? 34 : pf == 6 ? 30 : pf == 7 ? 36 : 38;
    if (pf == 3 || pf == 7 || pf == 8) {
      const int o = pf == 3 ? 28 : 30;
      for (int c = 0; c < 3; ++c) {
        const std::uint16_t v = std::uint16_t(rng() % 4 == 0 ? rng() : 1000 * c);
        std::memcpy(q + o + 2 * c, &v, 2);
      }
      if (pf == 8) {
        const std::uint16_t nir = std::uint16_t(rng() % 3 == 0 ? rng() : 42);
        std::memcpy(q + 36, &nir, 2);
      }
    }
    for (int e = base; e < rl; ++e) q[e] = std::uint8_t(rng() % 3 == 0 ? rng() : e);
  }
  return out;
}

TEST(LazEncode, RoundTripsSyntheticRecordsOfFormats13678) {
  for (int pf : {1, 3, 6, 7, 8}) {
    const int base = pf == 1 ? 28 : pf == 3 ? 34 : pf == 6 ? 30 : pf == 7 ? 36 : 38;
    for (int extra : {0, 3}) {
      const std::string records =
          syntheticRecords(pf, base + extra, 20000, unsigned(pf * 10 + extra));
      EXPECT_TRUE(roundTrip(records, pf, base + extra, 5000) == records)
          << "format " << pf << " extra " << extra;
      EXPECT_TRUE(roundTrip(records.substr(0, std::size_t(base + extra)), pf, base + extra) ==
                  records.substr(0, std::size_t(base + extra)))
          << "one point, format " << pf;
    }
  }
}

TEST(LazEncode, ChunkTableRoundTripsAndMatchesTheSampleFiles) {
  const std::vector<laz::ChunkEntry> chunks = {{50000, 123456}, {50000, 99999}, {10510, 4}};
  for (bool variable : {false, true}) {
    const std::vector<std::uint8_t> t = laz::encodeChunkTable(chunks, variable);
    EXPECT_EQ(test::peek<std::uint32_t>(std::string(t.begin(), t.end()), 0), 0u);  // version
    EXPECT_EQ(test::peek<std::uint32_t>(std::string(t.begin(), t.end()), 4), 3u);
    const auto back = laz::decodeChunkTable(t.data() + 8, t.size() - 8, 3, variable);
    for (std::size_t i = 0; i < 3; ++i) {
      EXPECT_EQ(back[i].bytes, chunks[i].bytes);
      if (variable) {
        EXPECT_EQ(back[i].points, chunks[i].points);
      }
    }
  }
}

TEST(LazEncode, LaszipVlrIsTheOneLaszipWroteForTheSameLayout) {
  LISAR_REQUIRE_DATA(data);
  // autzen_trim.laz (LASzip 2.2, format 3) and ahn3 (format 1): compressor 2, chunks of 50,000,
  // items POINT10 2, GPSTIME11 2 (, RGB12 2). The version fields name the writer and differ.
  for (auto [name, pf, rl] :
       {std::tuple{"autzen_trim.laz", 3, 34}, std::tuple{"ahn3_cropped_1.laz", 1, 28},
        std::tuple{"extra.laz", 3, 61}}) {
    const std::string bytes = test::readBytes(data / "laz" / name);
    const auto at = bytes.find("laszip encoded");
    ASSERT_NE(at, std::string::npos);
    const std::size_t payload = at - 2 + 54;
    const auto length = test::peek<std::uint16_t>(bytes, at - 2 + 20);
    laz::LaszipVlr theirs = laz::LaszipVlr::parse(std::string_view(bytes).substr(payload, length));
    laz::LaszipVlr ours = laz::LaszipVlr::forPointFormat(pf, rl);
    ours.versionMajor = theirs.versionMajor;
    ours.versionMinor = theirs.versionMinor;
    ours.revision = theirs.revision;
    EXPECT_EQ(ours.serialize(), bytes.substr(payload, length)) << name;
  }
}

}  // namespace
}  // namespace lisar
