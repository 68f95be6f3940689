// LAS 1.0-1.4 reader, point formats 0-10. The header and every VLR/EVLR are checked against the
// file size before anything is allocated; points are read in large blocks and decoded with
// memcpy loads by a loop specialised per point format (no per-point virtual calls).
#include <sys/mman.h>

#include <cmath>
#include <cstdio>
#include <limits>
#include <memory>
#include <optional>

#include "las_format.hpp"
#include "laz/laz_source.hpp"
#include "lisar/core/error.hpp"

namespace lisar {
namespace {

using las::load;

struct FileCloser {
  void operator()(std::FILE* f) const { std::fclose(f); }
};
using FilePtr = std::unique_ptr<std::FILE, FileCloser>;

// One extra-bytes dimension as it sits in each record.
struct ExtraLayout {
  int offset = 0;  // from the start of the record
  int type = 0;    // LAS data_type 1-10
  double scale = 1, offset0 = 0;
  bool scaled = false;
};

// Sizes an output array. A fresh large array is reserved first (untouched memory), then marked
// for transparent huge pages before the first write: faulting in ~1 GB for a 20 M-point cloud
// in 4 KiB pages costs more than decoding it (measured: 8 s vs 0.3 s on a VM).
template <class T>
void sizeArray(std::vector<T>& v, std::size_t n) {
  if (v.capacity() < n) {
    std::vector<T>().swap(v);
    v.reserve(n);
#ifdef MADV_HUGEPAGE
    constexpr std::size_t kPage = 4096;
    const auto begin = reinterpret_cast<std::uintptr_t>(v.data());
    const std::uintptr_t first = (begin + kPage - 1) / kPage * kPage;
    const std::uintptr_t last = (begin + n * sizeof(T)) / kPage * kPage;
    if (n * sizeof(T) >= (std::size_t{2} << 20) && last > first)
      madvise(reinterpret_cast<void*>(first), last - first, MADV_HUGEPAGE);  // a hint only
#endif
  }
  v.resize(n);
}

// Points decoded per block: large enough that fread costs little per point, small enough that
// the block stays in cache while it is decoded.
constexpr std::size_t kBlockPoints = 1 << 16;

class LasReader {
 public:
  LasReader(const std::filesystem::path& path, const ReadOptions& options)
      : path_(path), threads_(options.threads), box_(options.box) {
    file_.reset(std::fopen(path.c_str(), "rb"));
    if (!file_) throw Error(concat(path_.string(), ": cannot open file for reading"));
    if (std::fseek(file_.get(), 0, SEEK_END) != 0)
      throw Error(concat(path_.string(), ": cannot seek (not a regular file?)"));
    const long size = std::ftell(file_.get());
    if (size < 0) throw Error(concat(path_.string(), ": cannot determine the file size"));
    fileSize_ = static_cast<std::uint64_t>(size);
    parseHeader();
    parseRecords();
    crs_ = las::crsFromLasRecords(path_, records_, info_.versionMinor, options, &info_.crsSource);
    parseExtraBytes();
    if (compressed_) openLaz();
    seekTo(info_.offsetToPoints);
  }

  const LasHeaderInfo& info() const { return info_; }
  const Crs& crs() const { return crs_; }
  std::uint64_t pointCount() const { return info_.pointCount; }

  // Sets up the arrays of `cloud` that this file provides, sized n.
  void prepare(PointCloud& cloud, std::size_t n) const {
    const int pf = info_.pointFormat;
    sizeArray(cloud.x, n);
    sizeArray(cloud.y, n);
    sizeArray(cloud.z, n);
    sizeArray(cloud.intensity, n);
    sizeArray(cloud.returnNumber, n);
    sizeArray(cloud.numberOfReturns, n);
    sizeArray(cloud.classification, n);
    sizeArray(cloud.scanAngleDeg, n);
    sizeArray(cloud.userData, n);
    sizeArray(cloud.pointSourceId, n);
    if (las::hasGpsTime(pf)) sizeArray(cloud.gpsTime, n);
    if (las::hasRgb(pf)) {
      sizeArray(cloud.red, n);
      sizeArray(cloud.green, n);
      sizeArray(cloud.blue, n);
    }
    if (cloud.extra.size() != extraDims_.size()) cloud.extra = extraDims_;
    for (auto& e : cloud.extra) sizeArray(e.values, n);
    cloud.crs = crs_;
    cloud.sourceFormat = concat("LAS ", info_.versionMajor, ".", info_.versionMinor);
    cloud.lasPointFormat = pf;
  }

  // Decodes the next n points into cloud[dst, dst + n).
  void readPoints(std::size_t n, PointCloud& cloud, std::size_t dst) {
    while (n > 0) {
      const std::size_t block = std::min(n, kBlockPoints);
      readRecords(block, buffer_);
      decode(buffer_.data(), block, cloud, dst);
      dst += block;
      n -= block;
    }
  }

  // The next n point records as stored (decompressed for LAZ) into `out`.
  void readRecords(std::size_t n, std::vector<unsigned char>& out) {
    const std::size_t recordLength = static_cast<std::size_t>(info_.pointRecordLength);
    out.resize(n * recordLength);
    const std::size_t got = laz_ ? (laz_->read(n, out.data()), n)
                                 : std::fread(out.data(), recordLength, n, file_.get());
    if (got != n)
      throw Error(concat(path_.string(), ": read failed at point ", nextPoint_ + got,
                         " (byte offset ", info_.offsetToPoints + (nextPoint_ + got) * recordLength,
                         "): the file is shorter than its header says"));
    nextPoint_ += n;
  }

  const std::vector<las::Vlr>& records() const { return records_; }
  std::uint64_t evlrStart() const { return evlrStart_; }

 private:
  [[noreturn]] void fail(const std::string& what) const {
    throw Error(concat(path_.string(), ": ", what));
  }

  void readAt(std::uint64_t offset, void* out, std::size_t bytes) {
    if (offset + bytes > fileSize_)
      fail(concat("truncated file: reading ", bytes, " bytes at byte offset ", offset,
                  " passes the end of the file (", fileSize_, " bytes)"));
    seekTo(offset);
    if (std::fread(out, 1, bytes, file_.get()) != bytes)
      fail(concat("read failed at byte offset ", offset));
  }
  void seekTo(std::uint64_t offset) {
    if (fseeko(file_.get(), static_cast<off_t>(offset), SEEK_SET) != 0)
      fail(concat("cannot seek to byte offset ", offset));
  }

  void parseHeader() {
    unsigned char h[las::kHeaderSize14] = {};
    if (fileSize_ < 4 || (readAt(0, h, 4), std::memcmp(h, "LASF", 4) != 0))
      fail("not a LAS file (no 'LASF' signature at byte offset 0)");
    if (fileSize_ < las::kHeaderSize12)
      fail(concat("truncated LAS file: it ends at byte offset ", fileSize_, ", inside the ",
                  las::kHeaderSize12, "-byte public header"));
    readAt(0, h, las::kHeaderSize12);
    info_.versionMajor = h[las::hdr::kVersionMajor];
    info_.versionMinor = h[las::hdr::kVersionMinor];
    if (info_.versionMajor != 1 || info_.versionMinor > 4)
      fail(concat("unsupported LAS version ", info_.versionMajor, ".", info_.versionMinor,
                  " (byte offset 24); lisar reads LAS 1.0-1.4"));
    const int minimum = las::minimumHeaderSize(info_.versionMinor);
    const std::string version = concat("LAS 1.", info_.versionMinor);
    if (fileSize_ < static_cast<std::uint64_t>(minimum))
      fail(concat("truncated LAS file: it ends at byte offset ", fileSize_, ", inside the ",
                  minimum, "-byte ", version, " header"));
    if (minimum > las::kHeaderSize12)
      readAt(las::kHeaderSize12, h + las::kHeaderSize12, minimum - las::kHeaderSize12);

    info_.fileSourceId = load<std::uint16_t>(h + las::hdr::kFileSourceId);
    info_.globalEncoding = load<std::uint16_t>(h + las::hdr::kGlobalEncoding);
    info_.systemId = las::fixedString(h + las::hdr::kSystemId, 32);
    info_.generatingSoftware = las::fixedString(h + las::hdr::kGeneratingSoftware, 32);
    info_.creationDay = load<std::uint16_t>(h + las::hdr::kCreationDay);
    info_.creationYear = load<std::uint16_t>(h + las::hdr::kCreationYear);
    info_.headerSize = load<std::uint16_t>(h + las::hdr::kHeaderSize);
    if (info_.headerSize < minimum)
      fail(concat("header size ", info_.headerSize, " (byte offset 94) is smaller than the ",
                  minimum, " bytes ", version, " requires"));
    if (static_cast<std::uint64_t>(info_.headerSize) > fileSize_)
      fail(concat("header size ", info_.headerSize, " (byte offset 94) is larger than the file (",
                  fileSize_, " bytes)"));
    info_.offsetToPoints = load<std::uint32_t>(h + las::hdr::kOffsetToPoints);
    if (info_.offsetToPoints < static_cast<std::uint64_t>(info_.headerSize))
      fail(concat("offset to point data ", info_.offsetToPoints,
                  " (byte offset 96) lies inside the ", info_.headerSize, "-byte header"));
    if (info_.offsetToPoints > fileSize_)
      fail(concat("offset to point data ", info_.offsetToPoints,
                  " (byte offset 96) is past the end of the file (", fileSize_, " bytes)"));
    info_.vlrCount = load<std::uint32_t>(h + las::hdr::kNumberOfVlrs);

    const int formatByte = h[las::hdr::kPointFormat];
    // Bit 7 marks LASzip compression (bit 6 was an older marker for the same).
    compressed_ = (formatByte & 0xC0) != 0;
    info_.pointFormat = formatByte & 0x3f;
    if (info_.pointFormat > las::kMaxPointFormat)
      fail(concat("point format ", formatByte,
                  " (byte offset 104) is not a LAS point format (0-10)"));
    info_.pointRecordLength = load<std::uint16_t>(h + las::hdr::kRecordLength);
    const int needed = las::kPointFormatSize[info_.pointFormat];
    if (info_.pointRecordLength < needed)
      fail(concat("point record length ", info_.pointRecordLength,
                  " (byte offset 105) is shorter than point format ", info_.pointFormat,
                  " needs (", needed, " bytes)"));
    info_.extraBytesPerPoint = info_.pointRecordLength - needed;

    std::uint64_t count = load<std::uint32_t>(h + las::hdr::kLegacyPointCount);
    for (int r = 0; r < 5; ++r)
      info_.pointsByReturn[r] = load<std::uint32_t>(h + las::hdr::kLegacyPointsByReturn + 4 * r);
    if (info_.versionMinor >= 4) {
      const std::uint64_t count64 = load<std::uint64_t>(h + las::hdr::kPointCount);
      if (count64 != 0 || count == 0) {
        count = count64;
        for (int r = 0; r < 15; ++r)
          info_.pointsByReturn[r] = load<std::uint64_t>(h + las::hdr::kPointsByReturn + 8 * r);
      }
      evlrStart_ = load<std::uint64_t>(h + las::hdr::kEvlrStart);
      info_.evlrCount = load<std::uint32_t>(h + las::hdr::kNumberOfEvlrs);
    }
    info_.pointCount = count;
    // The points must fit between the point-data offset and the end of the file (or the first
    // EVLR): this is what bounds every allocation that depends on the count.
    const std::uint64_t room = fileSize_ - info_.offsetToPoints;
    const std::uint64_t capacity = room / static_cast<std::uint64_t>(info_.pointRecordLength);
    // (A compressed file's count is checked against its chunk table in openLaz.)
    if (!compressed_ && count > capacity)
      fail(concat("header says ", count, " points of ", info_.pointRecordLength,
                  " bytes from byte offset ", info_.offsetToPoints,
                  ", but the file ends at byte offset ", fileSize_, " and can hold only ",
                  capacity, " points"));

    static const char* const axes[3] = {"x", "y", "z"};
    for (int a = 0; a < 3; ++a) {
      info_.scale[a] = load<double>(h + las::hdr::kScale + 8 * a);
      info_.offset[a] = load<double>(h + las::hdr::kOffset + 8 * a);
      info_.max[a] = load<double>(h + las::hdr::kMaxX + 16 * a);
      info_.min[a] = load<double>(h + las::hdr::kMinX + 16 * a);
      if (!std::isfinite(info_.scale[a]) || info_.scale[a] == 0.0)
        fail(concat(axes[a], " scale factor (byte offset ", las::hdr::kScale + 8 * a, ") is ",
                    info_.scale[a], "; it must be a finite non-zero number"));
      if (!std::isfinite(info_.offset[a]))
        fail(concat(axes[a], " offset (byte offset ", las::hdr::kOffset + 8 * a, ") is ",
                    info_.offset[a], "; it must be finite"));
    }
  }

  // LAZ: the LASzip VLR says how the points are coded; the chunk table where they are.
  void openLaz() {
    if (!laszipVlr_)
      fail("the point format byte (byte offset 104) marks the points as LAZ-compressed, but the "
           "file has no 'laszip encoded' VLR (record 22204)");
    const laz::LaszipVlr& vlr = *laszipVlr_;
    if (const std::string why = laz::checkItems(vlr, info_.pointFormat, info_.pointRecordLength);
        !why.empty())
      fail(concat("LASzip VLR at byte offset ", laszipVlrOffset_, ": ", why));
    laz::PointDataLayout layout;
    layout.fileSize = fileSize_;
    layout.offsetToPoints = info_.offsetToPoints;
    layout.pointsEnd =
        info_.evlrCount && evlrStart_ > info_.offsetToPoints ? evlrStart_ : fileSize_;
    layout.pointCount = info_.pointCount;
    layout.recordLength = info_.pointRecordLength;
    bool tableFound = false;
    std::vector<laz::ChunkSpan> chunks =
        laz::locateChunks(path_, fileno(file_.get()), vlr, layout, &tableFound);
    if (box_)
      for (const auto& r : records_)
        if (r.userId == "copc" && r.recordId == 1 && !r.extended) {
          // COPC: only the octree nodes that meet the box are decoded.
          chunks = laz::copcChunksInBox(path_, fileno(file_.get()), r.data, fileSize_, *box_);
          info_.pointCount = 0;
          for (const auto& c : chunks) info_.pointCount += c.points;
          break;
        }
    info_.compressor = vlr.compressor;
    info_.lazChunkSize = vlr.chunkSize;
    info_.lazChunkCount = vlr.compressor == laz::kCompressorPointwise ? 0 : chunks.size();
    info_.lazChunkTable = tableFound;
    laz_ = std::make_unique<laz::LazPointSource>(path_, vlr, layout, std::move(chunks), threads_);
  }

  void parseRecords() {
    std::uint64_t at = static_cast<std::uint64_t>(info_.headerSize);
    for (std::uint32_t i = 0; i < info_.vlrCount; ++i) {
      if (at + las::kVlrHeaderSize > fileSize_)
        fail(concat("VLR ", i, " at byte offset ", at,
                    " runs past the end of the file (its 54-byte header would end at byte offset ",
                    at + las::kVlrHeaderSize, ", the file has ", fileSize_, " bytes)"));
      unsigned char vh[las::kVlrHeaderSize];
      readAt(at, vh, sizeof vh);
      const std::uint64_t length = load<std::uint16_t>(vh + 20);
      const std::uint64_t end = at + las::kVlrHeaderSize + length;
      if (end > fileSize_)
        fail(concat("VLR ", i, " at byte offset ", at, " runs past the end of the file (", length,
                    " payload bytes would end at byte offset ", end, ", the file has ", fileSize_,
                    " bytes)"));
      if (end > info_.offsetToPoints)
        fail(concat("VLR ", i, " at byte offset ", at, " runs past the start of point data (",
                    length, " payload bytes would end at byte offset ", end,
                    ", points start at byte offset ", info_.offsetToPoints, ")"));
      las::Vlr vlr;
      vlr.userId = las::fixedString(vh + 2, 16);
      vlr.recordId = load<std::uint16_t>(vh + 18);
      vlr.description = las::fixedString(vh + 22, 32);
      vlr.data.resize(length);
      if (length) readAt(at + las::kVlrHeaderSize, vlr.data.data(), length);
      vlr.fileOffset = at;
      if (vlr.userId == laz::kLaszipUserId && vlr.recordId == las::kRecordLaszip) {
        if (!compressed_)
          fail(concat("VLR ", i, " at byte offset ", at,
                      " is a 'laszip encoded' VLR, but the point format byte (byte offset 104) "
                      "does not mark the points as compressed"));
        try {
          laszipVlr_ = laz::LaszipVlr::parse(vlr.data);
        } catch (const std::runtime_error& e) {
          fail(concat("corrupt LASzip VLR at byte offset ", at, ": ", e.what()));
        }
        laszipVlrOffset_ = at;
      }
      records_.push_back(std::move(vlr));
      at = end;
    }
    if (info_.evlrCount == 0) return;
    const std::uint64_t pointsEnd =
        compressed_ ? info_.offsetToPoints
                    : info_.offsetToPoints +
                          info_.pointCount * static_cast<std::uint64_t>(info_.pointRecordLength);
    if (evlrStart_ < pointsEnd || evlrStart_ > fileSize_)
      fail(concat("start of the first EVLR ", evlrStart_,
                  " (byte offset 235) is not between the end of the point data (byte offset ",
                  pointsEnd, ") and the end of the file (", fileSize_, " bytes)"));
    at = evlrStart_;
    for (std::uint32_t i = 0; i < info_.evlrCount; ++i) {
      if (at + las::kEvlrHeaderSize > fileSize_)
        fail(concat("EVLR ", i, " at byte offset ", at,
                    " runs past the end of the file (its 60-byte header would end at byte offset ",
                    at + las::kEvlrHeaderSize, ", the file has ", fileSize_, " bytes)"));
      unsigned char vh[las::kEvlrHeaderSize];
      readAt(at, vh, sizeof vh);
      const std::uint64_t length = load<std::uint64_t>(vh + 20);
      if (length > fileSize_ - at - las::kEvlrHeaderSize)
        fail(concat("EVLR ", i, " at byte offset ", at, " runs past the end of the file (header says ",
                    length, " payload bytes, the file has ", fileSize_ - at - las::kEvlrHeaderSize,
                    " after the record header)"));
      las::Vlr vlr;
      vlr.userId = las::fixedString(vh + 2, 16);
      vlr.recordId = load<std::uint16_t>(vh + 18);
      vlr.description = las::fixedString(vh + 28, 32);
      vlr.extended = true;
      vlr.fileOffset = at;
      // Only the records lisar interprets are copied (a waveform EVLR may be huge).
      if (vlr.userId == "LASF_Projection" || vlr.userId == "LASF_Spec") {
        vlr.data.resize(length);
        if (length) readAt(at + las::kEvlrHeaderSize, vlr.data.data(), length);
      }
      records_.push_back(std::move(vlr));
      at += las::kEvlrHeaderSize + length;
    }
  }

  void parseExtraBytes() {
    for (const auto& r : records_) {
      if (r.userId != "LASF_Spec" || r.recordId != las::kRecordExtraBytes) continue;
      if (r.data.size() % las::kExtraBytesDescriptorSize != 0)
        fail(concat("extra-bytes VLR at byte offset ", r.fileOffset, " has ", r.data.size(),
                    " bytes, not a multiple of the 192-byte descriptor"));
      int offset = las::kPointFormatSize[info_.pointFormat];
      const int recordEnd = info_.pointRecordLength;
      for (std::size_t d = 0; d * las::kExtraBytesDescriptorSize < r.data.size(); ++d) {
        const auto* p = reinterpret_cast<const unsigned char*>(r.data.data()) +
                        d * las::kExtraBytesDescriptorSize;
        const int type = p[las::eb::kDataType];
        const int options = p[las::eb::kOptions];
        int size = 0;
        if (type == 0) {
          size = options;  // undocumented bytes: options holds their count
        } else if (type <= 10) {
          size = las::eb::typeSize(type);
        } else if (type <= 30) {  // deprecated 2- and 3-element arrays of types 1-10
          size = las::eb::typeSize((type - 11) % 10 + 1) * ((type - 11) / 10 + 2);
        } else {
          fail(concat("extra-bytes descriptor ", d, " (VLR at byte offset ", r.fileOffset,
                      ") has unknown data type ", type));
        }
        const std::string name = las::fixedString(p + las::eb::kName, 32);
        if (offset + size > recordEnd)
          fail(concat("extra-bytes descriptor ", d, " ('", name, "', VLR at byte offset ",
                      r.fileOffset, ") ends at byte ", offset + size,
                      " of the point record, but records have only ", recordEnd, " bytes"));
        if (type >= 1 && type <= 10) {
          ExtraLayout layout;
          layout.offset = offset;
          layout.type = type;
          const bool hasScale = options & las::eb::kOptScale;
          const bool hasOffset = options & las::eb::kOptOffset;
          if (hasScale) layout.scale = load<double>(p + las::eb::kScale);
          if (hasOffset) layout.offset0 = load<double>(p + las::eb::kOffset);
          layout.scaled = hasScale || hasOffset;
          ExtraDimension dim;
          dim.name = name;
          dim.description = las::fixedString(p + las::eb::kDescription, 32);
          // Scaled integers become doubles in memory, so writing them back loses nothing.
          dim.lasType = layout.scaled ? 10 : static_cast<std::uint8_t>(type);
          if (options & las::eb::kOptNoData) {
            const unsigned char* nd = p + las::eb::kNoData;
            double raw = las::eb::isFloat(type)    ? load<double>(nd)
                         : las::eb::isSigned(type) ? static_cast<double>(load<std::int64_t>(nd))
                                                   : static_cast<double>(load<std::uint64_t>(nd));
            dim.noData = layout.scaled ? raw * layout.scale + layout.offset0 : raw;
          }
          extraLayout_.push_back(layout);
          extraDims_.push_back(std::move(dim));
        }
        offset += size;
      }
    }
  }

  void decode(const unsigned char* buf, std::size_t n, PointCloud& c, std::size_t dst) const {
    switch (info_.pointFormat) {
      case 0: decodeAs<0>(buf, n, c, dst); break;
      case 1: decodeAs<1>(buf, n, c, dst); break;
      case 2: decodeAs<2>(buf, n, c, dst); break;
      case 3: decodeAs<3>(buf, n, c, dst); break;
      case 4: decodeAs<4>(buf, n, c, dst); break;
      case 5: decodeAs<5>(buf, n, c, dst); break;
      case 6: decodeAs<6>(buf, n, c, dst); break;
      case 7: decodeAs<7>(buf, n, c, dst); break;
      case 8: decodeAs<8>(buf, n, c, dst); break;
      case 9: decodeAs<9>(buf, n, c, dst); break;
      default: decodeAs<10>(buf, n, c, dst); break;
    }
    for (std::size_t e = 0; e < extraLayout_.size(); ++e)
      decodeExtra(extraLayout_[e], buf, n, c.extra[e].values.data() + dst);
  }

  template <int PF>
  void decodeAs(const unsigned char* buf, std::size_t n, PointCloud& c, std::size_t dst) const {
    const std::size_t stride = static_cast<std::size_t>(info_.pointRecordLength);
    const double sx = info_.scale[0], sy = info_.scale[1], sz = info_.scale[2];
    const double ox = info_.offset[0], oy = info_.offset[1], oz = info_.offset[2];
    double* x = c.x.data() + dst;
    double* y = c.y.data() + dst;
    double* z = c.z.data() + dst;
    std::uint16_t* intensity = c.intensity.data() + dst;
    std::uint8_t* rn = c.returnNumber.data() + dst;
    std::uint8_t* nr = c.numberOfReturns.data() + dst;
    std::uint8_t* cls = c.classification.data() + dst;
    float* scan = c.scanAngleDeg.data() + dst;
    std::uint8_t* user = c.userData.data() + dst;
    std::uint16_t* source = c.pointSourceId.data() + dst;
    constexpr bool kGps = PF != 0 && PF != 2;
    constexpr bool kRgb = PF == 2 || PF == 3 || PF == 5 || PF == 7 || PF == 8 || PF == 10;
    constexpr int kRgbAt = PF == 2 ? 20 : (PF == 3 || PF == 5) ? 28 : 30;
    double* gps = kGps ? c.gpsTime.data() + dst : nullptr;
    std::uint16_t* red = kRgb ? c.red.data() + dst : nullptr;
    std::uint16_t* green = kRgb ? c.green.data() + dst : nullptr;
    std::uint16_t* blue = kRgb ? c.blue.data() + dst : nullptr;
    for (std::size_t i = 0; i < n; ++i) {
      const unsigned char* p = buf + i * stride;
      x[i] = load<std::int32_t>(p) * sx + ox;
      y[i] = load<std::int32_t>(p + 4) * sy + oy;
      z[i] = load<std::int32_t>(p + 8) * sz + oz;
      intensity[i] = load<std::uint16_t>(p + 12);
      if constexpr (PF < 6) {
        const std::uint8_t bits = p[14];
        rn[i] = bits & 7u;
        nr[i] = (bits >> 3) & 7u;
        cls[i] = p[15] & 31u;  // the top 3 bits are the synthetic/key-point/withheld flags
        scan[i] = static_cast<float>(static_cast<std::int8_t>(p[16]));
        user[i] = p[17];
        source[i] = load<std::uint16_t>(p + 18);
        if constexpr (kGps) gps[i] = load<double>(p + 20);
      } else {
        const std::uint8_t bits = p[14];
        rn[i] = bits & 15u;
        nr[i] = bits >> 4;
        cls[i] = p[16];
        user[i] = p[17];
        scan[i] = static_cast<float>(load<std::int16_t>(p + 18) * las::kExtendedScanAngleStep);
        source[i] = load<std::uint16_t>(p + 20);
        gps[i] = load<double>(p + 22);
      }
      if constexpr (kRgb) {
        red[i] = load<std::uint16_t>(p + kRgbAt);
        green[i] = load<std::uint16_t>(p + kRgbAt + 2);
        blue[i] = load<std::uint16_t>(p + kRgbAt + 4);
      }
    }
  }

  void decodeExtra(const ExtraLayout& l, const unsigned char* buf, std::size_t n,
                   double* out) const {
    const std::size_t stride = static_cast<std::size_t>(info_.pointRecordLength);
    const unsigned char* p = buf + l.offset;
    auto run = [&](auto tag) {
      using T = decltype(tag);
      for (std::size_t i = 0; i < n; ++i) out[i] = static_cast<double>(load<T>(p + i * stride));
    };
    switch (l.type) {
      case 1: run(std::uint8_t{}); break;
      case 2: run(std::int8_t{}); break;
      case 3: run(std::uint16_t{}); break;
      case 4: run(std::int16_t{}); break;
      case 5: run(std::uint32_t{}); break;
      case 6: run(std::int32_t{}); break;
      case 7: run(std::uint64_t{}); break;
      case 8: run(std::int64_t{}); break;
      case 9: run(float{}); break;
      default: run(double{}); break;
    }
    if (l.scaled)
      for (std::size_t i = 0; i < n; ++i) out[i] = out[i] * l.scale + l.offset0;
  }

  std::filesystem::path path_;
  FilePtr file_;
  std::uint64_t fileSize_ = 0;
  std::uint64_t evlrStart_ = 0;
  LasHeaderInfo info_;
  std::vector<las::Vlr> records_;
  std::vector<ExtraLayout> extraLayout_;
  std::vector<ExtraDimension> extraDims_;
  Crs crs_;
  std::vector<unsigned char> buffer_;
  std::uint64_t nextPoint_ = 0;
  int threads_ = 0;
  std::optional<std::array<double, 4>> box_;
  bool compressed_ = false;
  std::optional<laz::LaszipVlr> laszipVlr_;
  std::uint64_t laszipVlrOffset_ = 0;
  std::unique_ptr<laz::LazPointSource> laz_;
};

}  // namespace

// Drops the points outside the x-y box (every attribute array compacted alike).
static void keepInBox(PointCloud& c, const std::array<double, 4>& box) {
  const std::size_t n = c.size();
  std::vector<std::size_t> keep;
  for (std::size_t i = 0; i < n; ++i)
    if (c.x[i] >= box[0] && c.x[i] <= box[2] && c.y[i] >= box[1] && c.y[i] <= box[3])
      keep.push_back(i);
  if (keep.size() == n) return;
  auto compact = [&](auto& v) {
    if (v.size() != n) return;
    for (std::size_t k = 0; k < keep.size(); ++k) v[k] = v[keep[k]];
    v.resize(keep.size());
  };
  compact(c.x), compact(c.y), compact(c.z), compact(c.intensity), compact(c.returnNumber);
  compact(c.numberOfReturns), compact(c.classification), compact(c.gpsTime);
  compact(c.scanAngleDeg), compact(c.userData), compact(c.pointSourceId);
  compact(c.red), compact(c.green), compact(c.blue);
  for (auto& e : c.extra) compact(e.values);
}

namespace las {

PointCloud readLasFile(const std::filesystem::path& path, const ReadOptions& options,
                       LasHeaderInfo* header) {
  LasReader reader(path, options);
  PointCloud cloud;
  const std::size_t n = static_cast<std::size_t>(reader.pointCount());
  reader.prepare(cloud, n);
  reader.readPoints(n, cloud, 0);
  if (header) *header = reader.info();
  if (options.box) keepInBox(cloud, *options.box);
  return cloud;
}

}  // namespace las

LasHeaderInfo readLasHeader(const std::filesystem::path& path, const ReadOptions& options) {
  return LasReader(path, options).info();
}

void readLasRecords(const std::filesystem::path& path, std::size_t chunkPoints,
                    const std::function<void(const std::uint8_t* records, std::size_t count)>& sink,
                    const ReadOptions& options, LasHeaderInfo* header) {
  if (chunkPoints == 0) throw Error(concat(path.string(), ": chunk size must be at least 1 point"));
  LasReader reader(path, options);
  if (header) *header = reader.info();
  std::vector<unsigned char> buffer;
  std::uint64_t left = reader.pointCount();
  while (left > 0) {
    const std::size_t n = static_cast<std::size_t>(std::min<std::uint64_t>(left, chunkPoints));
    reader.readRecords(n, buffer);
    sink(buffer.data(), n);
    left -= n;
  }
}

void readLasChunked(const std::filesystem::path& path, std::size_t chunkPoints,
                    const std::function<void(const PointCloud& chunk)>& sink,
                    const ReadOptions& options, LasHeaderInfo* header) {
  if (chunkPoints == 0) throw Error(concat(path.string(), ": chunk size must be at least 1 point"));
  LasReader reader(path, options);
  if (header) *header = reader.info();
  PointCloud chunk;
  std::uint64_t left = reader.pointCount();
  while (left > 0) {
    const std::size_t n = static_cast<std::size_t>(std::min<std::uint64_t>(left, chunkPoints));
    reader.prepare(chunk, n);
    reader.readPoints(n, chunk, 0);
    if (options.box) keepInBox(chunk, *options.box);
    sink(chunk);
    left -= n;
  }
}

}  // namespace lisar
