// The LAZ container: LASzip VLR, chunk table, and the per-chunk codec over the item codecs.
#include "laz.hpp"

#include <cstring>
#include <stdexcept>

#include "arithmetic.hpp"
#include "layered_items.hpp"
#include "pointwise_items.hpp"

namespace lisar::laz {

const char* itemName(std::uint16_t type) {
  switch (type) {
    case kByte:
      return "BYTE";
    case 1:
      return "SHORT";
    case 2:
      return "INT";
    case 3:
      return "LONG";
    case 4:
      return "FLOAT";
    case 5:
      return "DOUBLE";
    case kPoint10:
      return "POINT10";
    case kGpsTime11:
      return "GPSTIME11";
    case kRgb12:
      return "RGB12";
    case kWavePacket13:
      return "WAVEPACKET13";
    case kPoint14:
      return "POINT14";
    case kRgb14:
      return "RGB14";
    case kRgbNir14:
      return "RGBNIR14";
    case kWavePacket14:
      return "WAVEPACKET14";
    case kByte14:
      return "BYTE14";
    default:
      return "unknown";
  }
}

namespace {
constexpr std::size_t kVlrFixedSize = 34;  // bytes before the item list
constexpr std::size_t kItemSize = 6;
}  // namespace

LaszipVlr LaszipVlr::parse(std::string_view payload) {
  const auto* p = reinterpret_cast<const std::uint8_t*>(payload.data());
  if (payload.size() < kVlrFixedSize)
    throw std::runtime_error("LASzip VLR has " + std::to_string(payload.size()) +
                             " bytes, fewer than the 34 of its fixed part");
  LaszipVlr v;
  v.compressor = get<std::uint16_t>(p);
  v.coder = get<std::uint16_t>(p + 2);
  v.versionMajor = p[4];
  v.versionMinor = p[5];
  v.revision = get<std::uint16_t>(p + 6);
  v.options = get<std::uint32_t>(p + 8);
  v.chunkSize = get<std::uint32_t>(p + 12);
  v.specialEvlrCount = get<std::int64_t>(p + 16);
  v.specialEvlrOffset = get<std::int64_t>(p + 24);
  const std::uint16_t n = get<std::uint16_t>(p + 32);
  if (payload.size() != kVlrFixedSize + kItemSize * n)
    throw std::runtime_error("LASzip VLR lists " + std::to_string(n) + " items (" +
                             std::to_string(kVlrFixedSize + kItemSize * n) + " bytes) but has " +
                             std::to_string(payload.size()) + " bytes");
  for (std::uint16_t i = 0; i < n; ++i) {
    const std::uint8_t* q = p + kVlrFixedSize + kItemSize * i;
    v.items.push_back(
        {get<std::uint16_t>(q), get<std::uint16_t>(q + 2), get<std::uint16_t>(q + 4)});
  }
  if (v.compressor < kCompressorPointwise || v.compressor > kCompressorLayeredChunked)
    throw std::runtime_error("LASzip VLR names compressor " + std::to_string(v.compressor) +
                             " (known: 1 point-wise, 2 point-wise chunked, 3 layered chunked)");
  if (v.coder != 0)
    throw std::runtime_error("LASzip VLR names coder " + std::to_string(v.coder) +
                             " (only 0, arithmetic, exists)");
  if (v.compressor != kCompressorPointwise && v.chunkSize == 0)
    throw std::runtime_error("LASzip VLR gives chunk size 0");
  return v;
}

std::string LaszipVlr::serialize() const {
  std::string out(kVlrFixedSize + kItemSize * items.size(), '\0');
  auto* p = reinterpret_cast<std::uint8_t*>(out.data());
  put(p, compressor);
  put(p + 2, coder);
  p[4] = versionMajor;
  p[5] = versionMinor;
  put(p + 6, revision);
  put(p + 8, options);
  put(p + 12, chunkSize);
  put(p + 16, specialEvlrCount);
  put(p + 24, specialEvlrOffset);
  put(p + 32, std::uint16_t(items.size()));
  for (std::size_t i = 0; i < items.size(); ++i) {
    std::uint8_t* q = p + kVlrFixedSize + kItemSize * i;
    put(q, items[i].type);
    put(q + 2, items[i].size);
    put(q + 4, items[i].version);
  }
  return out;
}

LaszipVlr LaszipVlr::forPointFormat(int pf, int recordLength) {
  static constexpr int kBase[11] = {20, 28, 26, 34, 57, 63, 30, 36, 38, 59, 67};
  LaszipVlr v;
  v.chunkSize = kDefaultChunkSize;
  // LASzip 3.4 r3 writes these version fields; readers only use the compressor and items.
  v.versionMajor = 3;
  v.versionMinor = 4;
  v.revision = 3;
  const int extra = recordLength - kBase[pf];
  if (pf >= 6) {
    v.compressor = kCompressorLayeredChunked;
    v.items.push_back({kPoint14, 30, 3});
    if (pf == 7 || pf == 9) v.items.push_back({kRgb14, 6, 3});
    if (pf == 8 || pf == 10) v.items.push_back({kRgbNir14, 8, 3});
    if (pf >= 9) v.items.push_back({kWavePacket14, 29, 3});
    if (extra > 0) v.items.push_back({kByte14, std::uint16_t(extra), 3});
  } else {
    v.compressor = kCompressorPointwiseChunked;
    v.items.push_back({kPoint10, 20, 2});
    if (pf == 1 || pf >= 3) v.items.push_back({kGpsTime11, 8, 2});
    if (pf == 2 || pf == 3 || pf == 5) v.items.push_back({kRgb12, 6, 2});
    if (pf >= 4) v.items.push_back({kWavePacket13, 29, 1});
    if (extra > 0) v.items.push_back({kByte, std::uint16_t(extra), 2});
  }
  return v;
}

std::string checkItems(const LaszipVlr& vlr, int pointFormat, int recordLength) {
  const bool layered = vlr.compressor == kCompressorLayeredChunked;
  int total = 0;
  for (std::size_t i = 0; i < vlr.items.size(); ++i) {
    const LaszipItem& it = vlr.items[i];
    const std::string what = std::string("item ") + std::to_string(i) + " (" + itemName(it.type) +
                             " version " + std::to_string(it.version) + ")";
    int size = -1;
    bool known = false;
    switch (it.type) {
      case kPoint10:
        size = 20;
        known = !layered && (it.version == 1 || it.version == 2);
        break;
      case kGpsTime11:
        size = 8;
        known = !layered && (it.version == 1 || it.version == 2);
        break;
      case kRgb12:
        size = 6;
        known = !layered && (it.version == 1 || it.version == 2);
        break;
      case kByte:
        size = it.size;
        known = !layered && (it.version == 1 || it.version == 2);
        break;
      case kPoint14:
        size = 30;
        known = layered && it.version == 3;
        break;
      case kRgb14:
        size = 6;
        known = layered && it.version == 3;
        break;
      case kRgbNir14:
        size = 8;
        known = layered && it.version == 3;
        break;
      case kByte14:
        size = it.size;
        known = layered && it.version == 3;
        break;
      case kWavePacket13:
      case kWavePacket14:
        return what + ": waveform packets are not supported by lisar's LAZ decoder";
      default:
        return what + ": unknown LAZ item (type " + std::to_string(it.type) + ")";
    }
    if (!known)
      return what + ": this item version does not exist for compressor " +
             std::to_string(vlr.compressor);
    if (it.size != size || size <= 0)
      return what + " has size " + std::to_string(it.size) + ", expected " + std::to_string(size);
    if ((it.type == kPoint10 || it.type == kPoint14) && i != 0)
      return what + " must be the first item";
    total += it.size;
  }
  if (vlr.items.empty() || (vlr.items[0].type != kPoint10 && vlr.items[0].type != kPoint14))
    return "the LASzip VLR's first item is not POINT10 or POINT14";
  if ((vlr.items[0].type == kPoint14) != (pointFormat >= 6))
    return std::string("the LASzip VLR's ") + itemName(vlr.items[0].type) +
           " items do not fit point format " + std::to_string(pointFormat);
  if (total != recordLength)
    return "the LASzip items add up to " + std::to_string(total) +
           " bytes per point, but the point record length is " + std::to_string(recordLength);
  return {};
}

std::vector<ChunkEntry> decodeChunkTable(const std::uint8_t* data, std::size_t size,
                                         std::uint32_t count, bool withPointCounts) {
  std::vector<ChunkEntry> chunks;
  if (count == 0) return chunks;
  Decoder dec;
  dec.init(data, size);
  IntegerCoder ic(32, 2);
  ChunkEntry prev;
  for (std::uint32_t i = 0; i < count; ++i) {
    ChunkEntry e;
    if (withPointCounts) e.points = std::uint32_t(ic.code(dec, std::int32_t(prev.points), 0, 0));
    e.bytes = std::uint32_t(ic.code(dec, std::int32_t(prev.bytes), 0, 1));
    chunks.push_back(e);
    prev = e;
  }
  return chunks;
}

std::vector<std::uint8_t> encodeChunkTable(const std::vector<ChunkEntry>& chunks,
                                           bool withPointCounts) {
  std::vector<std::uint8_t> out(8, 0);
  put(out.data() + 4, std::uint32_t(chunks.size()));
  if (chunks.empty()) return out;
  Encoder enc(&out);
  IntegerCoder ic(32, 2);
  ChunkEntry prev;
  for (const ChunkEntry& e : chunks) {
    if (withPointCounts) ic.code(enc, std::int32_t(prev.points), std::int32_t(e.points), 0);
    ic.code(enc, std::int32_t(prev.bytes), std::int32_t(e.bytes), 1);
    prev = e;
  }
  enc.done();
  return out;
}

struct ChunkCodec::Impl {
  int recordLength = 0;
  bool layered = false;
  std::vector<std::unique_ptr<ItemCodec>> items;  // point-wise
  std::vector<int> offsets;                       // byte offset of each item in a record
  std::unique_ptr<LayeredCodec> layeredCodec;
};

ChunkCodec::ChunkCodec(const LaszipVlr& vlr, int recordLength) : impl_(std::make_unique<Impl>()) {
  Impl& m = *impl_;
  m.recordLength = recordLength;
  m.layered = vlr.compressor == kCompressorLayeredChunked;
  if (m.layered) {
    m.layeredCodec = std::make_unique<LayeredCodec>(vlr.items);
    return;
  }
  int offset = 0;
  for (const LaszipItem& it : vlr.items) {
    std::unique_ptr<ItemCodec> c;
    const bool v1 = it.version == 1;
    switch (it.type) {
      case kPoint10:
        c = v1 ? std::unique_ptr<ItemCodec>(std::make_unique<Point10V1>())
               : std::make_unique<Point10V2>();
        break;
      case kGpsTime11:
        c = v1 ? std::unique_ptr<ItemCodec>(std::make_unique<GpsTime11V1>())
               : std::make_unique<GpsTime11V2>();
        break;
      case kRgb12:
        c = v1 ? std::unique_ptr<ItemCodec>(std::make_unique<Rgb12V1>())
               : std::make_unique<Rgb12V2>();
        break;
      default:
        c = v1 ? std::unique_ptr<ItemCodec>(std::make_unique<ByteV1>(it.size))
               : std::make_unique<ByteV2>(it.size);
        break;
    }
    m.items.push_back(std::move(c));
    m.offsets.push_back(offset);
    offset += it.size;
  }
}

ChunkCodec::~ChunkCodec() = default;

std::size_t ChunkCodec::decode(const std::uint8_t* data, std::size_t size, std::size_t count,
                               std::uint8_t* out) {
  Impl& m = *impl_;
  if (count == 0) return 0;
  const std::size_t rl = std::size_t(m.recordLength);
  if (m.layered) return m.layeredCodec->decode(data, size, count, out, rl);
  if (size < rl) throw StreamError("compressed data ends inside the chunk's first point");
  std::memcpy(out, data, rl);
  for (std::size_t i = 0; i < m.items.size(); ++i) m.items[i]->init(out + m.offsets[i]);
  Decoder dec;
  dec.init(data + rl, size - rl);
  const std::size_t n = m.items.size();
  for (std::size_t p = 1; p < count; ++p) {
    std::uint8_t* rec = out + p * rl;
    for (std::size_t i = 0; i < n; ++i) m.items[i]->decode(dec, rec + m.offsets[i]);
  }
  return rl + dec.consumed(data + rl);
}

void ChunkCodec::encode(const std::uint8_t* records, std::size_t count,
                        std::vector<std::uint8_t>& out) {
  Impl& m = *impl_;
  if (count == 0) return;
  const std::size_t rl = std::size_t(m.recordLength);
  if (m.layered) return m.layeredCodec->encode(records, count, rl, out);
  out.insert(out.end(), records, records + rl);
  for (std::size_t i = 0; i < m.items.size(); ++i) m.items[i]->init(records + m.offsets[i]);
  Encoder enc(&out);
  const std::size_t n = m.items.size();
  for (std::size_t p = 1; p < count; ++p) {
    const std::uint8_t* rec = records + p * rl;
    for (std::size_t i = 0; i < n; ++i) m.items[i]->encode(enc, rec + m.offsets[i]);
  }
  enc.done();
}

}  // namespace lisar::laz
