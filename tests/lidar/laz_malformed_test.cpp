// Bad LAZ input: each case is built from a LAZ file the test writes, and must give one message
// naming the file and the chunk (or the VLR), never a crash.
#include <gtest/gtest.h>

#include "las_test_util.hpp"
#include "lisar/lidar/io.hpp"
#include "test_support.hpp"

namespace lisar {
namespace {

using test::errorOf;
using test::peek;
using test::readBytes;
using test::writeBytes;

class LazMalformed : public ::testing::Test {
 protected:
  // 120,000 points (three chunks), format 6.
  std::string validLaz() {
    PointCloud c;
    const std::size_t n = 120000;
    c.resize(n);
    c.enableAllAttributes();
    for (std::size_t i = 0; i < n; ++i) {
      c.x[i] = double(i % 1000) * 0.01;
      c.y[i] = double(i / 1000) * 0.01;
      c.z[i] = double(i % 37) * 0.1;
      c.intensity[i] = std::uint16_t(i % 300);
      c.returnNumber[i] = 1;
      c.numberOfReturns[i] = 1;
      c.gpsTime[i] = 1000.0 + double(i) * 1e-4;
    }
    LasWriteOptions o;
    o.creationDay = 1;
    o.creationYear = 2024;
    writeLas(dir_ / "good.laz", c, o);
    return readBytes(dir_ / "good.laz");
  }
  std::string messageFor(const std::string& bytes) {
    writeBytes(dir_ / "bad.laz", bytes);
    return errorOf([&] { readPointCloud(dir_ / "bad.laz"); });
  }
  std::string p() const { return (dir_ / "bad.laz").string(); }
  test::TempDir dir_;
};

TEST_F(LazMalformed, WrittenFileReadsBack) {
  const std::string bytes = validLaz();
  EXPECT_EQ(bytes[104], char(0x86));
  EXPECT_EQ(readPointCloud(dir_ / "good.laz").size(), 120000u);
}

TEST_F(LazMalformed, TruncatedInAChunk) {
  std::string bytes = validLaz();
  const auto offsetToPoints = peek<std::uint32_t>(bytes, 96);
  const auto table = peek<std::int64_t>(bytes, offsetToPoints);
  bytes.resize(std::size_t(table) - 100);  // inside the last chunk; the table gone with it
  const std::string m = messageFor(bytes);
  EXPECT_EQ(m.rfind(p() + ": chunk 2 (points 100000-119999", 0), 0u) << m;
}

TEST_F(LazMalformed, LyingChunkTable) {
  std::string bytes = validLaz();
  const auto offsetToPoints = peek<std::uint32_t>(bytes, 96);
  // A chunk table offset pointing into the points: the table decoded there cannot be right.
  test::patch<std::int64_t>(bytes, offsetToPoints, std::int64_t(offsetToPoints) + 40);
  const std::string m = messageFor(bytes);
  EXPECT_EQ(m.rfind(p() + ": ", 0), 0u) << m;
  EXPECT_NE(m.find("chunk"), std::string::npos) << m;
}

TEST_F(LazMalformed, CorruptLaszipVlrAndUnknownItem) {
  std::string bytes = validLaz();
  const auto at = bytes.find("laszip encoded") - 2;
  std::string b = bytes;
  test::patch<std::uint16_t>(b, at + 54, 9);  // compressor 9
  EXPECT_EQ(messageFor(b), p() + ": corrupt LASzip VLR at byte offset " + std::to_string(at) +
                               ": LASzip VLR names compressor 9 (known: 1 point-wise, 2 "
                               "point-wise chunked, 3 layered chunked)");
  b = bytes;
  test::patch<std::uint16_t>(b, at + 54 + 34, 99);  // first item type 99
  EXPECT_EQ(messageFor(b), p() + ": LASzip VLR at byte offset " + std::to_string(at) +
                               ": item 0 (unknown version 3): unknown LAZ item (type 99)");
  b = bytes;
  test::patch<std::uint16_t>(b, at + 54 + 34, 13);  // wave packets
  EXPECT_EQ(messageFor(b), p() + ": LASzip VLR at byte offset " + std::to_string(at) +
                               ": item 0 (WAVEPACKET14 version 3): waveform packets are not "
                               "supported by lisar's LAZ decoder");
}

TEST_F(LazMalformed, NothingHalfWrittenOnAFailedTranslate) {
  std::string bytes = validLaz();
  bytes.resize(bytes.size() - 2000);
  writeBytes(dir_ / "bad.laz", bytes);
  EXPECT_FALSE(
      errorOf([&] { translateLasFile(dir_ / "bad.laz", dir_ / "out.las", false); }).empty());
  EXPECT_FALSE(std::filesystem::exists(dir_ / "out.las"));
}

}  // namespace
}  // namespace lisar
