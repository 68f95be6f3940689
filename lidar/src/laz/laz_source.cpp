#include "laz_source.hpp"

#include <fcntl.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <deque>
#include <future>
#include <thread>

#include "arithmetic.hpp"
#include "lisar/core/error.hpp"
#include "pointwise_items.hpp"

namespace lisar::laz {

void readExact(const std::filesystem::path& path, int fd, std::uint64_t offset, void* out,
               std::size_t bytes) {
  auto* p = static_cast<char*>(out);
  std::size_t done = 0;
  while (done < bytes) {
    const ssize_t got = ::pread(fd, p + done, bytes - done, off_t(offset + done));
    if (got <= 0)
      throw Error(concat(path.string(), ": truncated file: reading ", bytes,
                         " bytes at byte offset ", offset, " passes the end of the file"));
    done += std::size_t(got);
  }
}

namespace {

// Bytes read for a chunk table of `count` entries: each entry takes at most ~10 coded bytes.
std::size_t tableReadSize(std::uint32_t count, std::uint64_t available) {
  return std::size_t(std::min<std::uint64_t>(available, 16ull * count + 64));
}

}  // namespace

std::vector<ChunkSpan> locateChunks(const std::filesystem::path& path, int fd, const LaszipVlr& vlr,
                                    const PointDataLayout& layout, bool* tableFound) {
  std::vector<ChunkSpan> chunks;
  *tableFound = false;
  const std::string file = path.string();
  if (layout.pointCount == 0) return chunks;
  if (vlr.compressor == kCompressorPointwise) {
    chunks.push_back(
        {layout.offsetToPoints, layout.pointsEnd - layout.offsetToPoints, layout.pointCount, 0});
    *tableFound = true;  // one stream, its extent known
    return chunks;
  }
  const std::uint64_t dataStart = layout.offsetToPoints + 8;
  if (dataStart > layout.fileSize)
    throw Error(concat(file, ": truncated LAZ file: the 8-byte chunk table offset at byte offset ",
                       layout.offsetToPoints, " passes the end of the file (", layout.fileSize,
                       " bytes)"));
  std::int64_t tableOffset = 0;
  readExact(path, fd, layout.offsetToPoints, &tableOffset, 8);
  auto plausible = [&](std::int64_t at) {
    return at >= std::int64_t(dataStart) && std::uint64_t(at) + 8 <= layout.fileSize;
  };
  if (!plausible(tableOffset) && layout.fileSize >= dataStart + 8) {
    // A writer that could not seek back stores the offset in the file's last 8 bytes.
    std::int64_t tail = 0;
    readExact(path, fd, layout.fileSize - 8, &tail, 8);
    tableOffset = plausible(tail) ? tail : -1;
  }
  const bool variable = vlr.variableChunks();
  if (plausible(tableOffset)) {
    std::uint32_t head[2];
    readExact(path, fd, std::uint64_t(tableOffset), head, 8);
    std::uint32_t count = head[1];
    // Each chunk holds at least one point and one byte: a larger count is a lie (and would
    // make us decode and allocate billions of entries).
    const std::uint64_t maxChunks =
        std::min<std::uint64_t>(layout.pointCount, std::uint64_t(tableOffset) - dataStart);
    if (count > maxChunks)
      throw Error(concat(file, ": chunk table at byte offset ", tableOffset, " lists ", count,
                         " chunks, more than the ", layout.pointCount, " points in ",
                         std::uint64_t(tableOffset) - dataStart, " bytes can fill"));
    if (!variable)  // only the chunks the points need are read
      count = std::uint32_t(
          std::min<std::uint64_t>(count, (layout.pointCount + vlr.chunkSize - 1) / vlr.chunkSize));
    const std::uint64_t available = layout.fileSize - std::uint64_t(tableOffset) - 8;
    std::vector<std::uint8_t> bytes(tableReadSize(count, available));
    readExact(path, fd, std::uint64_t(tableOffset) + 8, bytes.data(), bytes.size());
    std::vector<ChunkEntry> entries;
    try {
      entries = decodeChunkTable(bytes.data(), bytes.size(), count, variable);
    } catch (const StreamError& e) {
      throw Error(concat(file, ": chunk table at byte offset ", tableOffset, " (", count,
                         " chunks): ", e.what()));
    }
    std::uint64_t at = dataStart, first = 0;
    for (std::uint32_t i = 0; i < count && first < layout.pointCount; ++i) {
      ChunkSpan s;
      s.offset = at;
      s.bytes = entries[i].bytes;
      s.points = variable ? entries[i].points
                          : std::min<std::uint64_t>(vlr.chunkSize, layout.pointCount - first);
      s.firstPoint = first;
      if (s.points == 0 || s.bytes == 0)
        throw Error(concat(file, ": chunk table at byte offset ", tableOffset, " gives chunk ", i,
                           " ", s.points, " points in ", s.bytes, " bytes"));
      if (at + s.bytes > std::uint64_t(tableOffset))
        throw Error(concat(file, ": chunk table at byte offset ", tableOffset, " says chunk ", i,
                           " (byte offset ", at, ", ", s.bytes,
                           " bytes) runs past the start of the chunk table"));
      s.points = std::min(s.points, layout.pointCount - first);
      chunks.push_back(s);
      at += s.bytes;
      first += s.points;
    }
    if (first < layout.pointCount)
      throw Error(concat(file, ": chunk table at byte offset ", tableOffset, " covers ", first,
                         " points, the header says ", layout.pointCount));
    *tableFound = true;
    return chunks;
  }
  if (variable)
    throw Error(concat(file,
                       ": this LAZ file has variable-sized chunks but no chunk table "
                       "(the writer was interrupted?); its chunks cannot be found"));
  for (std::uint64_t first = 0; first < layout.pointCount; first += vlr.chunkSize)
    chunks.push_back(
        {0, 0, std::min<std::uint64_t>(vlr.chunkSize, layout.pointCount - first), first});
  chunks.front().offset = dataStart;
  return chunks;
}

std::vector<ChunkSpan> copcChunksInBox(const std::filesystem::path& path, int fd,
                                       const std::string& info, std::uint64_t fileSize,
                                       const std::array<double, 4>& box) {
  const std::string file = path.string();
  if (info.size() != 160)
    throw Error(concat(file, ": COPC info VLR has ", info.size(), " bytes, expected 160"));
  const auto* p = reinterpret_cast<const std::uint8_t*>(info.data());
  const double cx = get<double>(p), cy = get<double>(p + 8), half = get<double>(p + 24);
  const std::uint64_t rootOffset = get<std::uint64_t>(p + 40),
                      rootSize = get<std::uint64_t>(p + 48);
  if (!(half > 0) || !std::isfinite(cx) || !std::isfinite(cy))
    throw Error(concat(file, ": COPC info VLR gives a cube of half size ", half));
  std::vector<ChunkSpan> chunks;
  std::vector<std::pair<std::uint64_t, std::uint64_t>> pages = {{rootOffset, rootSize}};
  std::size_t visited = 0;
  constexpr std::size_t kEntry = 32;
  while (!pages.empty()) {
    const auto [offset, size] = pages.back();
    pages.pop_back();
    if (++visited > 1000000 || size % kEntry != 0 || offset + size > fileSize || offset > fileSize)
      throw Error(concat(file, ": COPC hierarchy page at byte offset ", offset, " (", size,
                         " bytes) is not a whole number of 32-byte entries inside the file"));
    std::vector<std::uint8_t> bytes(static_cast<std::size_t>(size));
    readExact(path, fd, offset, bytes.data(), bytes.size());
    for (std::size_t e = 0; e < bytes.size(); e += kEntry) {
      const std::uint8_t* q = bytes.data() + e;
      const std::int32_t depth = get<std::int32_t>(q), x = get<std::int32_t>(q + 4),
                         y = get<std::int32_t>(q + 8);
      const std::uint64_t at = get<std::uint64_t>(q + 16);
      const std::int32_t byteSize = get<std::int32_t>(q + 24), count = get<std::int32_t>(q + 28);
      if (depth < 0 || depth > 40) continue;
      const double cell = 2 * half / std::ldexp(1.0, depth);
      const double x0 = cx - half + x * cell, y0 = cy - half + y * cell;
      if (x0 > box[2] || x0 + cell < box[0] || y0 > box[3] || y0 + cell < box[1]) continue;
      if (count == -1) {
        pages.push_back({at, std::uint64_t(std::uint32_t(byteSize))});
      } else if (count > 0) {
        if (byteSize <= 0 || at + std::uint64_t(byteSize) > fileSize)
          throw Error(concat(file, ": COPC node ", depth, "-", x, "-", y, "-",
                             get<std::int32_t>(q + 12), " points at bytes ", at, "+", byteSize,
                             " outside the file"));
        chunks.push_back({at, std::uint64_t(byteSize), std::uint64_t(count), 0});
      }
    }
  }
  std::sort(chunks.begin(), chunks.end(),
            [](const ChunkSpan& a, const ChunkSpan& b) { return a.offset < b.offset; });
  std::uint64_t first = 0;
  for (auto& c : chunks) {
    c.firstPoint = first;
    first += c.points;
  }
  return chunks;
}

struct LazPointSource::Impl {
  std::filesystem::path path;
  LaszipVlr vlr;
  PointDataLayout layout;
  std::vector<ChunkSpan> chunks;
  int fd = -1;
  int threads = 1;
  bool sequential = false;  // no chunk table: each chunk starts where the previous ended

  struct Decoded {
    std::vector<std::uint8_t> records;
    std::uint64_t end = 0;  // file offset after the chunk
  };
  std::deque<std::future<Decoded>> pending;
  std::size_t nextToStart = 0;
  Decoded current;
  std::size_t currentChunk = 0, consumedPoints = 0;  // of `current`
  bool haveCurrent = false;
  std::unique_ptr<ChunkCodec> inlineCodec;  // single-threaded decoding

  Decoded decodeChunk(std::size_t index, ChunkCodec& codec) const {
    const ChunkSpan& s = chunks[index];
    const std::size_t rl = std::size_t(layout.recordLength);
    Decoded d;
    d.records.resize(std::size_t(s.points) * rl);
    std::uint64_t size = s.bytes;
    if (size == 0)  // unknown: a window that any real chunk fits in
      size = std::min<std::uint64_t>(layout.pointsEnd - std::min(s.offset, layout.pointsEnd),
                                     2 * s.points * rl + 4096);
    std::vector<std::uint8_t> bytes(static_cast<std::size_t>(size));
    if (s.offset + size > layout.fileSize) bytes.resize(std::size_t(layout.fileSize - s.offset));
    readExact(path, fd, s.offset, bytes.data(), bytes.size());
    try {
      const std::size_t used =
          codec.decode(bytes.data(), bytes.size(), std::size_t(s.points), d.records.data());
      d.end = s.offset + used;
    } catch (const StreamError& e) {
      throw Error(concat(path.string(), ": chunk ", index, " (points ", s.firstPoint, "-",
                         s.firstPoint + s.points - 1, ", byte offset ", s.offset, ", ",
                         s.bytes ? concat(s.bytes, " bytes") : std::string("no chunk table"),
                         "): ", e.what()));
    }
    return d;
  }

  void startMore() {
    while (!sequential && threads > 1 && nextToStart < chunks.size() &&
           pending.size() < std::size_t(2 * threads)) {
      const std::size_t index = nextToStart++;
      pending.push_back(std::async(std::launch::async, [this, index] {
        ChunkCodec codec(vlr, layout.recordLength);
        return decodeChunk(index, codec);
      }));
    }
  }

  void nextChunk() {
    if (sequential || threads <= 1) {
      if (!inlineCodec) inlineCodec = std::make_unique<ChunkCodec>(vlr, layout.recordLength);
      const std::size_t index = haveCurrent ? currentChunk + 1 : 0;
      if (sequential && index > 0) chunks[index].offset = current.end;
      current = decodeChunk(index, *inlineCodec);
      currentChunk = index;
    } else {
      startMore();
      current = pending.front().get();
      pending.pop_front();
      currentChunk = haveCurrent ? currentChunk + 1 : 0;
      startMore();
    }
    haveCurrent = true;
    consumedPoints = 0;
  }
};

LazPointSource::LazPointSource(const std::filesystem::path& path, const LaszipVlr& vlr,
                               const PointDataLayout& layout, std::vector<ChunkSpan> chunks,
                               int threads)
    : impl_(std::make_unique<Impl>()) {
  Impl& m = *impl_;
  m.path = path;
  m.vlr = vlr;
  m.layout = layout;
  m.chunks = std::move(chunks);
  m.sequential = !m.chunks.empty() && m.chunks.front().bytes == 0;
  m.threads = threads > 0 ? threads : int(std::max(1u, std::thread::hardware_concurrency()));
  m.fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (m.fd < 0) throw Error(concat(path.string(), ": cannot open file for reading"));
}

LazPointSource::~LazPointSource() {
  for (auto& f : impl_->pending)  // let running decoders finish before the file is closed
    if (f.valid()) f.wait();
  if (impl_->fd >= 0) ::close(impl_->fd);
}

std::uint64_t LazPointSource::pointsInChunks() const {
  std::uint64_t n = 0;
  for (const auto& c : impl_->chunks) n += c.points;
  return n;
}

void LazPointSource::read(std::size_t n, std::uint8_t* out) {
  Impl& m = *impl_;
  const std::size_t rl = std::size_t(m.layout.recordLength);
  while (n > 0) {
    if (!m.haveCurrent || m.consumedPoints == m.chunks[m.currentChunk].points) {
      if (m.haveCurrent && m.currentChunk + 1 >= m.chunks.size())
        throw Error(concat(m.path.string(), ": read past the last LAZ chunk"));
      m.nextChunk();
    }
    const std::size_t left = std::size_t(m.chunks[m.currentChunk].points - m.consumedPoints);
    const std::size_t take = std::min(n, left);
    std::memcpy(out, m.current.records.data() + m.consumedPoints * rl, take * rl);
    out += take * rl;
    m.consumedPoints += take;
    n -= take;
  }
}

}  // namespace lisar::laz
