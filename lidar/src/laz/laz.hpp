#pragma once
// Private: the LAZ container (LASzip compressed-data specification): the "laszip encoded" VLR,
// the chunk table, and ChunkCodec, which turns one chunk's bytes into raw LAS point records and
// back. Compressors: 1 point-wise (one stream for all points), 2 point-wise chunked, 3 layered
// chunked (LAS 1.4 formats 6-10, every field in its own stream).
#include <cstdint>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

namespace lisar::laz {

enum ItemType : std::uint16_t {
  kByte = 0,
  kPoint10 = 6,
  kGpsTime11 = 7,
  kRgb12 = 8,
  kWavePacket13 = 9,
  kPoint14 = 10,
  kRgb14 = 11,
  kRgbNir14 = 12,
  kWavePacket14 = 13,
  kByte14 = 14,
};
const char* itemName(std::uint16_t type);

inline constexpr std::uint16_t kCompressorPointwise = 1, kCompressorPointwiseChunked = 2,
                               kCompressorLayeredChunked = 3;
inline constexpr std::uint32_t kVariableChunkSize = 0xFFFFFFFFu;
inline constexpr std::uint32_t kDefaultChunkSize = 50000;
inline constexpr const char* kLaszipUserId = "laszip encoded";
inline constexpr std::uint16_t kLaszipRecordId = 22204;

struct LaszipItem {
  std::uint16_t type = 0, size = 0, version = 0;
};

struct LaszipVlr {
  std::uint16_t compressor = 0, coder = 0;
  std::uint8_t versionMajor = 0, versionMinor = 0;
  std::uint16_t revision = 0;
  std::uint32_t options = 0, chunkSize = 0;
  std::int64_t specialEvlrCount = -1, specialEvlrOffset = -1;
  std::vector<LaszipItem> items;

  bool variableChunks() const { return chunkSize == kVariableChunkSize; }
  // Parses the VLR payload; throws lisar::Error-free std::runtime_error text on malformed data
  // (the caller adds the file name).
  static LaszipVlr parse(std::string_view payload);
  std::string serialize() const;
  // What lisar's encoder writes for a point format and record length (extra bytes as BYTE).
  static LaszipVlr forPointFormat(int pointFormat, int recordLength);
};

// Empty when the items can code records of this format and length, else why not.
std::string checkItems(const LaszipVlr& vlr, int pointFormat, int recordLength);

struct ChunkEntry {
  std::uint64_t points = 0;  // points in the chunk
  std::uint64_t bytes = 0;   // compressed bytes
};

// The chunk table payload after its 8-byte header (version, count). Throws StreamError.
std::vector<ChunkEntry> decodeChunkTable(const std::uint8_t* data, std::size_t size,
                                         std::uint32_t count, bool withPointCounts);
// The whole chunk table (header included).
std::vector<std::uint8_t> encodeChunkTable(const std::vector<ChunkEntry>& chunks,
                                           bool withPointCounts);

// Codes chunks of one file's records; one instance per thread (it holds the models).
class ChunkCodec {
 public:
  ChunkCodec(const LaszipVlr& vlr, int recordLength);
  ~ChunkCodec();
  ChunkCodec(const ChunkCodec&) = delete;
  ChunkCodec& operator=(const ChunkCodec&) = delete;

  // Decodes `count` records from a chunk's bytes into out (count * recordLength bytes);
  // returns the bytes the chunk took. Throws StreamError on data that ends early or is corrupt.
  std::size_t decode(const std::uint8_t* data, std::size_t size, std::size_t count,
                     std::uint8_t* out);
  // Appends the compressed chunk of `count` records to out.
  void encode(const std::uint8_t* records, std::size_t count, std::vector<std::uint8_t>& out);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace lisar::laz
