// LAS <-> LAZ conversion that keeps the file as it is: the public header, every VLR and EVLR
// and every point record byte for byte; only what compression itself changes differs (the
// LASzip VLR, the compression bit of the point format, the offset to the points, the start of
// the first EVLR).
#include <cstdio>
#include <deque>
#include <future>
#include <thread>

#include "../las_format.hpp"
#include "laz.hpp"
#include "lisar/core/atomic_file.hpp"
#include "lisar/core/error.hpp"

namespace lisar {

namespace {
struct FileCloser {
  void operator()(std::FILE* f) const { std::fclose(f); }
};

std::string readRange(const std::filesystem::path& path, std::FILE* f, std::uint64_t at,
                      std::uint64_t bytes) {
  std::string out(bytes, '\0');
  if (fseeko(f, off_t(at), SEEK_SET) != 0 || std::fread(out.data(), 1, bytes, f) != bytes)
    throw Error(concat(path.string(), ": cannot read ", bytes, " bytes at byte offset ", at));
  return out;
}
}  // namespace

void translateLasFile(const std::filesystem::path& in, const std::filesystem::path& out,
                      bool compress, int threads) {
  const LasHeaderInfo info = readLasHeader(in);  // validates header, VLRs, LASzip VLR, table
  std::unique_ptr<std::FILE, FileCloser> f(std::fopen(in.c_str(), "rb"));
  if (!f) throw Error(concat(in.string(), ": cannot open file for reading"));
  std::string header = readRange(in, f.get(), 0, std::uint64_t(info.headerSize));
  // VLRs as stored, the LASzip VLR left out; the bytes between the VLRs and the points kept.
  std::string vlrs;
  std::uint32_t vlrCount = 0;
  std::uint64_t at = std::uint64_t(info.headerSize);
  for (std::uint32_t i = 0; i < info.vlrCount; ++i) {
    std::string vh = readRange(in, f.get(), at, las::kVlrHeaderSize);
    const auto length =
        las::load<std::uint16_t>(reinterpret_cast<const unsigned char*>(vh.data()) + 20);
    const std::string record = vh + readRange(in, f.get(), at + las::kVlrHeaderSize, length);
    const bool laszip = las::fixedString(reinterpret_cast<const unsigned char*>(vh.data()) + 2,
                                         16) == laz::kLaszipUserId &&
                        las::load<std::uint16_t>(reinterpret_cast<const unsigned char*>(vh.data()) +
                                                 18) == laz::kLaszipRecordId;
    if (!laszip) {
      vlrs += record;
      ++vlrCount;
    }
    at += record.size();
  }
  vlrs += readRange(in, f.get(), at, info.offsetToPoints - at);  // user-defined bytes, if any
  std::string evlrs;
  if (info.evlrCount) {
    std::uint64_t evlrStart = 0;
    std::memcpy(&evlrStart, header.data() + las::hdr::kEvlrStart, 8);
    if (fseeko(f.get(), 0, SEEK_END) != 0) throw Error(concat(in.string(), ": cannot seek"));
    const auto size = std::uint64_t(ftello(f.get()));
    evlrs = readRange(in, f.get(), evlrStart, size - evlrStart);
  }
  const int pf = info.pointFormat;
  const int rl = info.pointRecordLength;
  if (compress && (pf == 4 || pf == 5 || pf == 9 || pf == 10))
    throw Error(concat(out.string(), ": cannot write point format ", pf,
                       " as LAZ: lisar does not compress waveform packets (write .las)"));
  laz::LaszipVlr vlr;
  if (compress) {
    vlr = laz::LaszipVlr::forPointFormat(pf, rl);
    const std::string payload = vlr.serialize();
    std::string record(las::kVlrHeaderSize, '\0');
    auto* p = reinterpret_cast<unsigned char*>(record.data());
    las::putFixedString(p + 2, 16, laz::kLaszipUserId);
    las::store<std::uint16_t>(p + 18, laz::kLaszipRecordId);
    las::store<std::uint16_t>(p + 20, std::uint16_t(payload.size()));
    las::putFixedString(p + 22, 32, "lisar LAZ");
    // The last VLR, before any user-defined bytes that follow the VLRs.
    vlrs.insert(vlrs.size() - (info.offsetToPoints - at), record + payload);
    ++vlrCount;
  }
  auto* h = reinterpret_cast<unsigned char*>(header.data());
  h[las::hdr::kPointFormat] = static_cast<unsigned char>(pf | (compress ? 0x80 : 0));
  las::store<std::uint32_t>(h + las::hdr::kNumberOfVlrs, vlrCount);
  const std::uint64_t offsetToPoints = header.size() + vlrs.size();
  las::store<std::uint32_t>(h + las::hdr::kOffsetToPoints, std::uint32_t(offsetToPoints));

  AtomicOutput output(out);
  std::unique_ptr<std::FILE, FileCloser> o(std::fopen(output.tempPath().c_str(), "wb"));
  if (!o) throw Error(concat(out.string(), ": cannot create ", output.tempPath().string()));
  auto put = [&](const void* data, std::size_t bytes) {
    if (bytes && std::fwrite(data, 1, bytes, o.get()) != bytes)
      throw Error(concat(out.string(), ": write failed (disk full?)"));
  };
  put(header.data(), header.size());
  put(vlrs.data(), vlrs.size());
  std::uint64_t pointBytes = 0;
  std::vector<laz::ChunkEntry> chunks;
  if (compress) {
    const std::int64_t placeholder = -1;
    put(&placeholder, 8);
    const int workers =
        threads > 0 ? threads : int(std::max(1u, std::thread::hardware_concurrency()));
    std::deque<std::future<std::vector<std::uint8_t>>> pending;
    auto writeOldest = [&] {
      const std::vector<std::uint8_t> bytes = pending.front().get();
      pending.pop_front();
      put(bytes.data(), bytes.size());
      chunks[chunks.size() - pending.size() - 1].bytes = bytes.size();
      pointBytes += bytes.size();
    };
    ReadOptions options;
    options.threads = threads;
    readLasRecords(
        in, vlr.chunkSize,
        [&](const std::uint8_t* records, std::size_t n) {
          chunks.push_back({n, 0});
          std::vector<std::uint8_t> copy(records, records + n * std::size_t(rl));
          pending.push_back(std::async(workers > 1 ? std::launch::async : std::launch::deferred,
                                       [copy = std::move(copy), n, vlr, rl] {
                                         std::vector<std::uint8_t> bytes;
                                         laz::ChunkCodec(vlr, rl).encode(copy.data(), n, bytes);
                                         return bytes;
                                       }));
          while (pending.size() > std::size_t(workers > 1 ? 2 * workers : 0)) writeOldest();
        },
        options);
    while (!pending.empty()) writeOldest();
    const std::vector<std::uint8_t> table = laz::encodeChunkTable(chunks, false);
    const std::int64_t tableOffset = std::int64_t(offsetToPoints + 8 + pointBytes);
    put(table.data(), table.size());
    pointBytes += 8 + table.size();
    if (fseeko(o.get(), off_t(offsetToPoints), SEEK_SET) != 0)
      throw Error(concat(out.string(), ": seek failed"));
    put(&tableOffset, 8);
    if (fseeko(o.get(), 0, SEEK_END) != 0) throw Error(concat(out.string(), ": seek failed"));
  } else {
    ReadOptions options;
    options.threads = threads;
    readLasRecords(
        in, 1 << 16,
        [&](const std::uint8_t* records, std::size_t n) {
          put(records, n * std::size_t(rl));
          pointBytes += n * std::size_t(rl);
        },
        options);
  }
  if (info.evlrCount) {
    const std::uint64_t evlrStart = offsetToPoints + pointBytes;
    put(evlrs.data(), evlrs.size());
    if (fseeko(o.get(), las::hdr::kEvlrStart, SEEK_SET) != 0)
      throw Error(concat(out.string(), ": seek failed"));
    put(&evlrStart, 8);
  }
  std::FILE* raw = o.release();
  if (std::fflush(raw) != 0 || std::ferror(raw)) {
    std::fclose(raw);
    throw Error(concat(out.string(), ": write failed (disk full?)"));
  }
  if (std::fclose(raw) != 0) throw Error(concat(out.string(), ": write failed on close"));
  output.commit();
}

}  // namespace lisar
