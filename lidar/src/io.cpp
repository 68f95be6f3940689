// readPointCloud / writePointCloud: the format is decided by the file's first bytes (falling back
// on the extension), so a misnamed file is still read correctly.
#include <algorithm>
#include <cctype>
#include <fstream>

#include "las_format.hpp"
#include "lisar/core/error.hpp"
#include "lisar/lidar/io.hpp"
#include "pcl_io.hpp"

namespace lisar {
namespace {

enum class Format { Las, Laz, Pcd, Ply, Unknown };

std::string lowerExtension(const std::filesystem::path& path) {
  std::string ext = path.extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(),
                 [](unsigned char ch) { return static_cast<char>(std::tolower(ch)); });
  return ext;
}

Format detect(const std::filesystem::path& path) {
  std::error_code ec;
  if (!std::filesystem::exists(path, ec))
    throw Error(concat(path.string(), ": no such file"));
  if (std::filesystem::is_directory(path, ec))
    throw Error(concat(path.string(), ": is a directory, not a point-cloud file"));
  std::ifstream in(path, std::ios::binary);
  if (!in) throw Error(concat(path.string(), ": cannot open file for reading"));
  char head[16] = {};
  in.read(head, sizeof head);
  const std::size_t got = static_cast<std::size_t>(in.gcount());
  if (got == 0) throw Error(concat(path.string(), ": file is empty (0 bytes)"));
  const std::string_view start(head, got);
  const std::string ext = lowerExtension(path);
  if (start.substr(0, 4) == "LASF") return ext == ".laz" ? Format::Laz : Format::Las;
  if (start.substr(0, 4) == "ply\n" || start.substr(0, 5) == "ply\r\n") return Format::Ply;
  // A PCD file starts with comment lines ("# .PCD v0.7") or directly with VERSION/FIELDS.
  if (start.substr(0, 1) == "#" || start.substr(0, 7) == "VERSION" || start.substr(0, 6) == "FIELDS")
    if (ext == ".pcd" || start.find("PCD") != std::string_view::npos ||
        start.substr(0, 7) == "VERSION" || start.substr(0, 6) == "FIELDS")
      return Format::Pcd;
  if (ext == ".pcd") return Format::Pcd;
  if (ext == ".ply") return Format::Ply;
  if (ext == ".laz") return Format::Laz;
  if (ext == ".las")  // a .las file without the signature: let the reader say what is wrong
    return Format::Las;
  return Format::Unknown;
}

}  // namespace

bool isLasFile(const std::filesystem::path& path) {
  try {
    const Format f = detect(path);
    return f == Format::Las || f == Format::Laz;
  } catch (const Error&) {
    return false;
  }
}

PointCloud readPointCloud(const std::filesystem::path& path, const ReadOptions& options) {
  const Format format = detect(path);
  switch (format) {
    case Format::Las:
    case Format::Laz:  // the reader tells LAZ from LAS by the header
      return las::readLasFile(path, options);
    case Format::Pcd:
    case Format::Ply: {
      PointCloud cloud = format == Format::Pcd ? pclio::readPcd(path) : pclio::readPly(path);
      if (options.crsOverride) cloud.crs = *options.crsOverride;  // PCD/PLY carry no CRS
      return cloud;
    }
    case Format::Unknown:
      break;
  }
  throw Error(concat(path.string(),
                     ": unknown point-cloud format (not LAS, PCD or PLY by content or extension)"));
}

void writePointCloud(const std::filesystem::path& path, const PointCloud& cloud) {
  const std::string ext = lowerExtension(path);
  if (ext == ".las" || ext == ".laz") return writeLas(path, cloud);  // .laz: compressed
  if (ext == ".pcd") return pclio::writePcd(path, cloud);
  if (ext == ".ply") return pclio::writePly(path, cloud);
  throw Error(concat(path.string(), ": unknown output extension '", ext,
                     "' (use .las, .laz, .pcd or .ply)"));
}

}  // namespace lisar
