#pragma once
// Point-cloud files: LAS 1.0-1.4 (our reader, point formats 0-10), LAS 1.4 writing (formats 6/7
// with an extra-bytes VLR), PCD and PLY through PCL. Every reading error is a lisar::Error whose
// message starts with the file's path and names the byte offset or point index.
#include <array>
#include <filesystem>
#include <functional>
#include <optional>

#include "lisar/lidar/point_cloud.hpp"

namespace lisar {

struct ReadOptions {
  std::optional<Crs> crsOverride;  // --crs from the user; used when the file has no CRS
  bool forceCrs = false;           // use crsOverride even when the file has one
};

// Reads any supported format (by content, falling back on the extension).
PointCloud readPointCloud(const std::filesystem::path& path, const ReadOptions& options = {});

// LAS header summary without reading the points (for `info`).
struct LasHeaderInfo {
  int versionMajor = 1, versionMinor = 2;
  int pointFormat = 0;
  int pointRecordLength = 0;
  std::uint64_t pointCount = 0;
  std::array<std::uint64_t, 15> pointsByReturn{};
  double scale[3]{}, offset[3]{}, min[3]{}, max[3]{};
  std::string systemId, generatingSoftware;
};

// Streams a LAS file in chunks of at most chunkPoints points: `sink` receives each chunk (a
// PointCloud holding only that chunk's points; crs set). Memory stays bounded by the chunk.
void readLasChunked(const std::filesystem::path& path, std::size_t chunkPoints,
                    const std::function<void(const PointCloud& chunk)>& sink,
                    const ReadOptions& options = {}, LasHeaderInfo* header = nullptr);

struct LasWriteOptions {
  int pointFormat = -1;  // -1: 7 when the cloud has RGB, else 6
  double scale[3] = {0.001, 0.001, 0.001};
  std::optional<std::array<double, 3>> offset;  // default: the minimum, rounded
  std::string generatingSoftware = "lisar";
};

// Writes LAS 1.4 (point format 6 or 7, OGC WKT CRS VLR, extra-bytes VLR for cloud.extra),
// atomically (temporary file, then rename).
void writeLas(const std::filesystem::path& path, const PointCloud& cloud,
              const LasWriteOptions& options = {});

// Writes by extension: .las (LAS 1.4), .pcd / .ply (through PCL; x y z + intensity/class).
void writePointCloud(const std::filesystem::path& path, const PointCloud& cloud);

}  // namespace lisar
