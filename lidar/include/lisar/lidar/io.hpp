#pragma once
// Point-cloud files: LAS 1.0-1.4 (our reader, point formats 0-10), LAS 1.4 writing (formats 6/7
// with an extra-bytes VLR), PCD and PLY through PCL. Every reading error is a lisar::Error whose
// message starts with the file's path and names the byte offset or point index.
//
// Units: a PointCloud keeps the file's NATIVE coordinates (after LAS scale and offset). When the
// CRS is in feet or US survey feet, x/y/z stay in feet; multiply by cloud.crs.horizontalToMetre()
// (x, y) and cloud.crs.verticalToMetre() (z) to get metres (0.3048 for international feet,
// 1200/3937 for US survey feet). `lisar info` prints the bounds both ways.
//
// CRS of a LAS file, first match wins:
//   1. ReadOptions::crsOverride when forceCrs is set;
//   2. the OGC WKT VLR (LASF_Projection 2112) of a LAS 1.4 file;
//   3. the GeoTIFF GeoKeyDirectory (34735): ProjectedCSType (3072) or, for a geographic model,
//      GeographicType (2048) as an EPSG code (with VerticalCSType 4096 when present, as a
//      compound EPSG:h+v); when the code is user-defined (32767), the WKT VLR if there is one;
//   4. a WKT VLR in a LAS 1.0-1.3 file without usable GeoKeys;
//   5. ReadOptions::crsOverride; else no CRS (local stages still work).
// LAS records not kept in PointCloud: classification flags (synthetic/key-point/withheld),
// scanner channel, scan direction, edge of flight line, NIR, waveform packets.
// Scan angles: PF 0-5 store whole degrees, PF 6-10 steps of 0.006 degree, so writing a PF 0-5
// cloud as PF 6/7 moves a scan angle by at most 0.003 degree (17 is not a multiple of 0.006).
#include <array>
#include <filesystem>
#include <functional>
#include <memory>
#include <optional>

#include "lisar/lidar/point_cloud.hpp"

namespace lisar {

struct ReadOptions {
  std::optional<Crs> crsOverride;  // --crs from the user; used when the file has no CRS
  bool forceCrs = false;           // use crsOverride even when the file has one
  int threads = 0;                 // LAZ decoding threads (0: all cores)
  // Only the points with xmin <= x <= xmax and ymin <= y <= ymax (native units). In a COPC
  // file only the octree nodes that meet the box are decoded (through its hierarchy).
  std::optional<std::array<double, 4>> box;  // xmin, ymin, xmax, ymax
};

// Reads any supported format (by content, falling back on the extension).
PointCloud readPointCloud(const std::filesystem::path& path, const ReadOptions& options = {});

// Whether readPointCloud would read `path` as LAS or LAZ (so readLasChunked streams it), by the
// same content test.
// False for a missing file (readPointCloud then says what is wrong).
bool isLasFile(const std::filesystem::path& path);

// LAS header summary without reading the points (for `info`).
struct LasHeaderInfo {
  int versionMajor = 1, versionMinor = 2;
  int pointFormat = 0;
  int pointRecordLength = 0;
  std::uint64_t pointCount = 0;
  std::array<std::uint64_t, 15> pointsByReturn{};
  double scale[3]{}, offset[3]{}, min[3]{}, max[3]{};
  std::string systemId, generatingSoftware;
  int headerSize = 0;
  std::uint64_t offsetToPoints = 0;
  std::uint32_t vlrCount = 0, evlrCount = 0;
  std::uint16_t globalEncoding = 0, fileSourceId = 0, creationDay = 0, creationYear = 0;
  int extraBytesPerPoint = 0;  // record length minus what the point format needs
  std::string crsSource;       // "OGC WKT VLR", "GeoKeys", "--crs" or "none"
  // LAZ (0: uncompressed LAS): LASzip compressor 1 point-wise, 2 point-wise chunked, 3 layered
  // chunked; chunk size in points (0xFFFFFFFF: variable), chunks found, and whether the file
  // has a chunk table (without one its chunks are found by decoding them in order).
  int compressor = 0;
  std::uint32_t lazChunkSize = 0;
  std::uint64_t lazChunkCount = 0;
  bool lazChunkTable = false;
};

// Reads and checks the header, VLRs and EVLRs of a LAS file (not the points).
LasHeaderInfo readLasHeader(const std::filesystem::path& path, const ReadOptions& options = {});

// Streams a LAS file in chunks of at most chunkPoints points: `sink` receives each chunk (a
// PointCloud holding only that chunk's points; crs set). Memory stays bounded by the chunk.
void readLasChunked(const std::filesystem::path& path, std::size_t chunkPoints,
                    const std::function<void(const PointCloud& chunk)>& sink,
                    const ReadOptions& options = {}, LasHeaderInfo* header = nullptr);

// Streams the point records of a LAS or LAZ file as stored (LAZ decompressed), at most
// chunkPoints at a time: sink(records, count) with count * pointRecordLength bytes.
void readLasRecords(const std::filesystem::path& path, std::size_t chunkPoints,
                    const std::function<void(const std::uint8_t* records, std::size_t count)>& sink,
                    const ReadOptions& options = {}, LasHeaderInfo* header = nullptr);

struct LasWriteOptions {
  int pointFormat = -1;   // -1: 7 when the cloud has RGB, else 6; any of 0-10 the version allows
  int versionMinor = 4;   // 1.x: 0-4 (1.0/1.1: PF 0-1, 1.2: 0-3, 1.3: 0-5, 1.4: 0-10)
  double scale[3] = {0.001, 0.001, 0.001};
  std::optional<std::array<double, 3>> offset;  // default: the minimum, rounded
  std::string generatingSoftware = "lisar";
  std::string systemId = "lisar";
  // Creation date in the header; 0: today (UTC). A fixed date makes the bytes reproducible.
  std::uint16_t creationDay = 0, creationYear = 0;
  bool adjustedGpsTime = false;  // global encoding bit 0 (GPS time is adjusted standard time)
  int threads = 0;               // LAZ compression threads (0: all cores)
};

// A path ending in .laz is written as LAZ (LASzip compressor 2 for formats 0-5, 3 for 6-10,
// chunks of 50,000 points, compressed on `threads` threads).
// Writes LAS 1.4 (point format 6 or 7, OGC WKT CRS VLR, extra-bytes VLR for cloud.extra),
// atomically (temporary file, then rename). Older versions/formats on request (tests, interop).
// Errors (lisar::Error naming the file and point index): NaN/Inf coordinates, coordinates that
// do not fit int32 at the scale, attributes that do not fit the format (return number > 7 in
// PF 0-5, classification > 31 in PF 0-5, ...), non-positive or non-finite scale.
void writeLas(const std::filesystem::path& path, const PointCloud& cloud,
              const LasWriteOptions& options = {});

// Streaming LAS writer: the header layout comes from `layout` (its crs, the names, types and
// noData of its extra dimensions, and RGB presence for the default point format 7; its point
// values are ignored); points are appended chunk by chunk (each chunk with the same extra
// dimensions in the same order; missing standard attributes are written as 0, returns as 1/1),
// and finish() writes the counts and bounds into the header and renames the temporary file
// onto `path`. Memory stays bounded by one chunk. Without finish() (an exception) nothing is
// left under `path`. Offset: options.offset, else the floor of the first chunk's minimum (later
// points must fit int32 at the scale around it, else a lisar::Error naming the point index).
// The same validation and error messages as writeLas (which is this writer on one chunk).
class LasStreamWriter {
 public:
  LasStreamWriter(const std::filesystem::path& path, const PointCloud& layout,
                  const LasWriteOptions& options = {});
  ~LasStreamWriter();
  LasStreamWriter(const LasStreamWriter&) = delete;
  LasStreamWriter& operator=(const LasStreamWriter&) = delete;
  void append(const PointCloud& chunk);
  void finish();
  std::uint64_t pointCount() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// LAS <-> LAZ keeping the file: the public header, every VLR and EVLR and every point record
// byte for byte, except what compression changes (the LASzip VLR, added as the last VLR or
// removed; bit 7 of the point format; the offset to the points; the start of the first EVLR).
// compress: write LAZ (LASzip compressor 2 or 3, chunks of 50,000 points), else LAS. Atomic.
void translateLasFile(const std::filesystem::path& in, const std::filesystem::path& out,
                      bool compress, int threads = 0);

// Writes by extension: .las (LAS 1.4), .pcd / .ply (through PCL; x y z + intensity/class).
void writePointCloud(const std::filesystem::path& path, const PointCloud& cloud);

}  // namespace lisar
