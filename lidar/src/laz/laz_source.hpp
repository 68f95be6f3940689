#pragma once
// Private: streaming access to the point records of a LAZ file. Chunks are located through the
// chunk table (or, when the writer never wrote one, by decoding them one after the other),
// then decoded ahead of the reader on worker threads: at most two chunks per thread are held.
#include <array>
#include <cstdint>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "laz.hpp"

namespace lisar::laz {

struct ChunkSpan {
  std::uint64_t offset = 0;      // file offset of the chunk's first byte
  std::uint64_t bytes = 0;       // compressed size (0: unknown, no chunk table)
  std::uint64_t points = 0;      // points in the chunk
  std::uint64_t firstPoint = 0;  // index of its first point in the file
};

struct PointDataLayout {
  std::uint64_t fileSize = 0;
  std::uint64_t offsetToPoints = 0;
  std::uint64_t pointsEnd = 0;  // first EVLR, else the end of the file
  std::uint64_t pointCount = 0;
  int recordLength = 0;
};

// Where each chunk lies. Throws lisar::Error naming the file on a chunk table that cannot be
// right (chunks past the table, fewer points than the header says). `tableFound` says whether
// the file has a chunk table (false: chunks of unknown size, found by decoding).
std::vector<ChunkSpan> locateChunks(const std::filesystem::path& path, int fd, const LaszipVlr& vlr,
                                    const PointDataLayout& layout, bool* tableFound);

// COPC: the point chunks of the octree nodes whose cube meets the x-y box [xmin, ymin, xmax,
// ymax] (native units), found through the hierarchy EVLR pages; `info` is the payload of the
// "copc" info VLR (record 1). Sorted by file offset; firstPoint counts within the selection.
std::vector<ChunkSpan> copcChunksInBox(const std::filesystem::path& path, int fd,
                                       const std::string& info, std::uint64_t fileSize,
                                       const std::array<double, 4>& box);

class LazPointSource {
 public:
  // threads: decoding threads (0: all cores). `chunks` as locateChunks found them, or a subset
  // (COPC nodes); points are delivered in the order of `chunks`.
  LazPointSource(const std::filesystem::path& path, const LaszipVlr& vlr,
                 const PointDataLayout& layout, std::vector<ChunkSpan> chunks, int threads);
  ~LazPointSource();
  LazPointSource(const LazPointSource&) = delete;
  LazPointSource& operator=(const LazPointSource&) = delete;

  // The next n records (n * recordLength bytes) into out.
  void read(std::size_t n, std::uint8_t* out);
  std::uint64_t pointsInChunks() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// Reads exactly `bytes` at `offset` (pread); throws lisar::Error naming the file.
void readExact(const std::filesystem::path& path, int fd, std::uint64_t offset, void* out,
               std::size_t bytes);

}  // namespace lisar::laz
