// Malformed LAS files: each case is a valid file the test wrote, damaged at one field, and the
// exact one-line message (path, byte offset, problem) the reader must give.
#include <cmath>
#include <limits>

#include "las_test_util.hpp"
#include "lisar/lidar/io.hpp"
#include "test_support.hpp"

namespace lisar {
namespace {

using test::errorOf;
using test::patch;
using test::peek;
using test::readBytes;
using test::writeBytes;


class LasMalformed : public ::testing::Test {
 protected:
  // A valid LAS 1.<minor> file of 10 points (PF 0 for 1.2: 227 + 10 * 20 = 427 bytes).
  std::string validFile(int minor = 2, int pf = 0, std::vector<ExtraDimension> extra = {}) {
    PointCloud c;
    for (int i = 0; i < 10; ++i) {
      c.x.push_back(i);
      c.y.push_back(2 * i);
      c.z.push_back(3 * i);
    }
    for (auto& e : extra) e.values.assign(10, 1.0);
    c.extra = std::move(extra);
    LasWriteOptions o;
    o.versionMinor = minor;
    o.pointFormat = pf;
    writeLas(dir_ / "valid.las", c, o);
    return readBytes(dir_ / "valid.las");
  }
  // Writes the damaged bytes and returns the reader's message for them.
  std::string messageFor(const std::string& bytes, const std::string& name = "bad.las") {
    writeBytes(dir_ / name, bytes);
    return errorOf([&] { readPointCloud(dir_ / name); });
  }
  // The path a message must start with (computed independently of messageFor's side effects).
  std::string p(const std::string& name = "bad.las") const { return (dir_ / name).string(); }

  test::TempDir dir_;
};

TEST_F(LasMalformed, TheValidBaseFileReads) {
  const std::string bytes = validFile();
  ASSERT_EQ(bytes.size(), 427u);
  writeBytes(dir_ / "ok.las", bytes);
  EXPECT_EQ(readPointCloud(dir_ / "ok.las").size(), 10u);
}

TEST_F(LasMalformed, TruncatedInsideTheHeader) {
  EXPECT_EQ(messageFor(validFile().substr(0, 100)),
            p() + ": truncated LAS file: it ends at byte offset 100, inside the 227-byte public "
                  "header");
  EXPECT_EQ(messageFor(validFile(4, 6).substr(0, 300)),
            p() + ": truncated LAS file: it ends at byte offset 300, inside the 375-byte LAS 1.4 "
                  "header");
  EXPECT_EQ(messageFor(std::string("LAS")), p() + ": not a LAS file (no 'LASF' signature at byte "
                                                  "offset 0)");
}

TEST_F(LasMalformed, TruncatedInsideThePoints) {
  EXPECT_EQ(messageFor(validFile().substr(0, 397)),
            p() + ": header says 10 points of 20 bytes from byte offset 227, but the file ends "
                  "at byte offset 397 and can hold only 8 points");
}

TEST_F(LasMalformed, PointCountLargerThanTheFileCanHoldIsRefusedBeforeAllocating) {
  std::string bytes = validFile();
  patch<std::uint32_t>(bytes, 107, 4000000000u);
  EXPECT_EQ(messageFor(bytes),
            p() + ": header says 4000000000 points of 20 bytes from byte offset 227, but the "
                  "file ends at byte offset 427 and can hold only 10 points");
  bytes = validFile(4, 6);  // 375 + 10 * 30 = 675 bytes
  patch<std::uint64_t>(bytes, 247, std::uint64_t{1} << 62);
  EXPECT_EQ(messageFor(bytes),
            p() + ": header says 4611686018427387904 points of 30 bytes from byte offset 375, "
                  "but the file ends at byte offset 675 and can hold only 10 points");
}

TEST_F(LasMalformed, HeaderSizeDisagreesWithTheFile) {
  std::string bytes = validFile();
  patch<std::uint16_t>(bytes, 94, 200);
  EXPECT_EQ(messageFor(bytes), p() + ": header size 200 (byte offset 94) is smaller than the 227 "
                                     "bytes LAS 1.2 requires");
  patch<std::uint16_t>(bytes, 94, 60000);
  EXPECT_EQ(messageFor(bytes), p() + ": header size 60000 (byte offset 94) is larger than the "
                                     "file (427 bytes)");
  bytes = validFile();
  patch<std::uint32_t>(bytes, 96, 100);
  EXPECT_EQ(messageFor(bytes), p() + ": offset to point data 100 (byte offset 96) lies inside "
                                     "the 227-byte header");
  patch<std::uint32_t>(bytes, 96, 5000);
  EXPECT_EQ(messageFor(bytes), p() + ": offset to point data 5000 (byte offset 96) is past the "
                                     "end of the file (427 bytes)");
}

TEST_F(LasMalformed, VlrRunningPastTheEnd) {
  std::string bytes = validFile();
  test::insertVlr(bytes, "lisar_test", 1, std::string(10, 'v'));  // 491 bytes, points at 291
  ASSERT_EQ(bytes.size(), 491u);
  patch<std::uint16_t>(bytes, 227 + 20, 60000);
  EXPECT_EQ(messageFor(bytes),
            p() + ": VLR 0 at byte offset 227 runs past the end of the file (60000 payload bytes "
                  "would end at byte offset 60281, the file has 491 bytes)");
  patch<std::uint16_t>(bytes, 227 + 20, 100);
  EXPECT_EQ(messageFor(bytes),
            p() + ": VLR 0 at byte offset 227 runs past the start of point data (100 payload "
                  "bytes would end at byte offset 381, points start at byte offset 291)");
  // More VLRs announced than there is room for before the end of the file.
  bytes = validFile();
  bytes.resize(227 + 30);
  patch<std::uint32_t>(bytes, 107, 0);
  patch<std::uint32_t>(bytes, 100, 1);
  EXPECT_EQ(messageFor(bytes),
            p() + ": VLR 0 at byte offset 227 runs past the end of the file (its 54-byte header "
                  "would end at byte offset 281, the file has 257 bytes)");
}

TEST_F(LasMalformed, EvlrRunningPastTheEnd) {
  std::string bytes = validFile(4, 6);  // 675 bytes
  patch<std::uint64_t>(bytes, 235, 675);
  patch<std::uint32_t>(bytes, 243, 1);
  EXPECT_EQ(messageFor(bytes),
            p() + ": EVLR 0 at byte offset 675 runs past the end of the file (its 60-byte header "
                  "would end at byte offset 735, the file has 675 bytes)");
  std::string evlr(60, '\0');
  const std::uint64_t length = 1000;
  std::memcpy(evlr.data() + 20, &length, 8);
  EXPECT_EQ(messageFor(bytes + evlr),
            p() + ": EVLR 0 at byte offset 675 runs past the end of the file (header says 1000 "
                  "payload bytes, the file has 0 after the record header)");
  patch<std::uint64_t>(bytes, 235, 400);
  EXPECT_EQ(messageFor(bytes + evlr),
            p() + ": start of the first EVLR 400 (byte offset 235) is not between the end of the "
                  "point data (byte offset 675) and the end of the file (735 bytes)");
}

TEST_F(LasMalformed, ZeroNanAndInfiniteScaleOrOffset) {
  std::string bytes = validFile();
  patch<double>(bytes, 131, 0.0);
  EXPECT_EQ(messageFor(bytes), p() + ": x scale factor (byte offset 131) is 0; it must be a "
                                     "finite non-zero number");
  bytes = validFile();
  patch<double>(bytes, 139, std::nan(""));
  EXPECT_EQ(messageFor(bytes), p() + ": y scale factor (byte offset 139) is nan; it must be a "
                                     "finite non-zero number");
  bytes = validFile();
  patch<double>(bytes, 171, std::numeric_limits<double>::infinity());
  EXPECT_EQ(messageFor(bytes), p() + ": z offset (byte offset 171) is inf; it must be finite");
}

TEST_F(LasMalformed, RecordShorterThanTheFormatNeeds) {
  std::string bytes = validFile();
  patch<std::uint16_t>(bytes, 105, 18);
  EXPECT_EQ(messageFor(bytes), p() + ": point record length 18 (byte offset 105) is shorter than "
                                     "point format 0 needs (20 bytes)");
  bytes = validFile(4, 7);
  patch<std::uint16_t>(bytes, 105, 30);
  EXPECT_EQ(messageFor(bytes), p() + ": point record length 30 (byte offset 105) is shorter than "
                                     "point format 7 needs (36 bytes)");
}

TEST_F(LasMalformed, UnknownFormatVersionAndLaz) {
  std::string bytes = validFile();
  bytes[104] = 11;
  EXPECT_EQ(messageFor(bytes),
            p() + ": point format 11 (byte offset 104) is not a LAS point format (0-10)");
  bytes[104] = static_cast<char>(0x80);  // format 0, compressed
  EXPECT_EQ(messageFor(bytes), p() + ": the point format byte (byte offset 104) marks the points "
                                     "as LAZ-compressed, but the file has no 'laszip encoded' VLR "
                                     "(record 22204)");
  bytes = validFile();
  bytes[24] = 2;
  bytes[25] = 0;
  EXPECT_EQ(messageFor(bytes),
            p() + ": unsupported LAS version 2.0 (byte offset 24); lisar reads LAS 1.0-1.4");
  bytes = validFile();
  test::insertVlr(bytes, "laszip encoded", 22204, std::string(34, '\0'));
  EXPECT_EQ(messageFor(bytes), p() + ": VLR 0 at byte offset 227 is a 'laszip encoded' VLR, but "
                                     "the point format byte (byte offset 104) does not mark the "
                                     "points as compressed");
  // A LAS file named .laz is read by its content.
  writeBytes(dir_ / "cloud.laz", validFile());
  writeBytes(dir_ / "cloud.las", validFile());
  EXPECT_EQ(readPointCloud(dir_ / "cloud.laz").x, readPointCloud(dir_ / "cloud.las").x);
}

TEST_F(LasMalformed, ExtraBytesDescriptorsMustFitTheRecord) {
  std::string bytes = validFile(4, 6, {{"a", "", 1, {}, std::nullopt}});  // record 31 bytes
  ASSERT_EQ(peek<std::uint16_t>(bytes, 105), 31);
  const std::size_t descriptor = 375 + 54;  // the only VLR's payload
  bytes[descriptor + 2] = 10;  // data type double: 8 bytes
  EXPECT_EQ(messageFor(bytes), p() + ": extra-bytes descriptor 0 ('a', VLR at byte offset 375) "
                                     "ends at byte 38 of the point record, but records have "
                                     "only 31 bytes");
  bytes[descriptor + 2] = 99;
  EXPECT_EQ(messageFor(bytes), p() + ": extra-bytes descriptor 0 (VLR at byte offset 375) has "
                                     "unknown data type 99");
}

TEST_F(LasMalformed, MissingEmptyAndUnknownFiles) {
  EXPECT_EQ(errorOf([&] { readPointCloud(dir_ / "missing.las"); }),
            p("missing.las") + ": no such file");
  EXPECT_EQ(messageFor(""), p() + ": file is empty (0 bytes)");
  EXPECT_EQ(messageFor("hello world", "notes.txt"),
            p("notes.txt") + ": unknown point-cloud format (not LAS, PCD or PLY by content or extension)");
  EXPECT_EQ(messageFor("hello world"), p() + ": not a LAS file (no 'LASF' signature at byte "
                                             "offset 0)");
  EXPECT_EQ(errorOf([&] { readPointCloud(dir_.path()); }),
            dir_.path().string() + ": is a directory, not a point-cloud file");
  // The chunked reader gives the same messages.
  writeBytes(dir_ / "short.las", validFile().substr(0, 397));
  EXPECT_EQ(errorOf([&] { readLasChunked(dir_ / "short.las", 4, [](const PointCloud&) {}); }),
            p("short.las") + ": header says 10 points of 20 bytes from byte offset 227, but the file ends "
                  "at byte offset 397 and can hold only 8 points");
}

TEST_F(LasMalformed, TrailingBytesAfterThePointsAreAllowed) {
  // Count smaller than the room: legal (padding, EVLRs of older writers); reads the count.
  std::string bytes = validFile() + std::string(7, '\0');
  patch<std::uint32_t>(bytes, 107, 9);
  writeBytes(dir_ / "pad.las", bytes);
  EXPECT_EQ(readPointCloud(dir_ / "pad.las").size(), 9u);
}

}  // namespace
}  // namespace lisar
