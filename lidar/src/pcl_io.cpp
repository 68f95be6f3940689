// PCD and PLY point clouds through PCL's I/O. Every PCL include of lisar's I/O lives here so the
// heavy headers compile once. Files go through pcl::PCLPointCloud2 so any field layout is read.
#include <pcl/PCLPointCloud2.h>
#include <pcl/console/print.h>
#include <pcl/io/pcd_io.h>
#include <pcl/io/ply_io.h>

#include <cmath>
#include <cstring>
#include <mutex>

#include "lisar/core/atomic_file.hpp"
#include "lisar/core/error.hpp"
#include "pcl_io.hpp"

namespace lisar::pclio {
namespace {

using Field = pcl::PCLPointField;

void quietPcl() {
  // PCL prints its own errors to the console; lisar reports one line of its own instead.
  static std::once_flag once;
  std::call_once(once, [] { pcl::console::setVerbosityLevel(pcl::console::L_ALWAYS); });
}

int fieldSize(std::uint8_t datatype) {
  switch (datatype) {
    case Field::INT8: case Field::UINT8: return 1;
    case Field::INT16: case Field::UINT16: return 2;
    case Field::INT32: case Field::UINT32: case Field::FLOAT32: return 4;
    case Field::FLOAT64: return 8;
    default: return 0;
  }
}

double loadAs(const std::uint8_t* p, std::uint8_t datatype) {
  auto get = [p](auto tag) {
    decltype(tag) v;
    std::memcpy(&v, p, sizeof v);
    return static_cast<double>(v);
  };
  switch (datatype) {
    case Field::INT8: return get(std::int8_t{});
    case Field::UINT8: return get(std::uint8_t{});
    case Field::INT16: return get(std::int16_t{});
    case Field::UINT16: return get(std::uint16_t{});
    case Field::INT32: return get(std::int32_t{});
    case Field::UINT32: return get(std::uint32_t{});
    case Field::FLOAT32: return get(float{});
    default: return get(double{});
  }
}

template <class T>
T clampTo(double v) {
  if (!(v > 0)) return 0;  // NaN and negatives
  const double hi = static_cast<double>(std::numeric_limits<T>::max());
  return static_cast<T>(v >= hi ? hi : std::nearbyint(v));
}

PointCloud fromPcl(const std::filesystem::path& path, const pcl::PCLPointCloud2& in,
                   const char* format) {
  const std::size_t n = static_cast<std::size_t>(in.width) * in.height;
  const std::size_t step = in.point_step;
  if (n > 0 && (step == 0 || in.data.size() < n * step))
    throw Error(concat(path.string(), ": ", format, " data holds ", in.data.size(),
                       " bytes, fewer than ", n, " points of ", step, " bytes need"));
  auto find = [&](std::initializer_list<const char*> names) -> const Field* {
    for (const char* name : names)
      for (const auto& f : in.fields)
        if (f.name == name && fieldSize(f.datatype) > 0 && f.offset + fieldSize(f.datatype) <= step)
          return &f;
    return nullptr;
  };
  const Field* fx = find({"x"});
  const Field* fy = find({"y"});
  const Field* fz = find({"z"});
  if (!fx || !fy || !fz)
    throw Error(concat(path.string(), ": ", format, " file has no numeric x, y, z fields"));
  PointCloud cloud;
  cloud.sourceFormat = format;
  cloud.resize(n);
  const std::uint8_t* data = in.data.data();
  const Field* xyz[3] = {fx, fy, fz};
  std::vector<double>* out[3] = {&cloud.x, &cloud.y, &cloud.z};
  static const char* const axes[3] = {"x", "y", "z"};
  for (int a = 0; a < 3; ++a) {
    for (std::size_t i = 0; i < n; ++i) {
      const double v = loadAs(data + i * step + xyz[a]->offset, xyz[a]->datatype);
      if (!std::isfinite(v))
        throw Error(concat(path.string(), ": point ", i, ": ", axes[a], " is ", v, " (", format,
                           " coordinates must be finite)"));
      (*out[a])[i] = v;
    }
  }
  std::vector<const Field*> used = {fx, fy, fz};
  auto column = [&](const Field* f, auto& dst) {
    using T = typename std::decay_t<decltype(dst)>::value_type;
    used.push_back(f);
    dst.resize(n);
    for (std::size_t i = 0; i < n; ++i) {
      const double v = loadAs(data + i * step + f->offset, f->datatype);
      if constexpr (std::is_floating_point_v<T>)
        dst[i] = static_cast<T>(v);
      else
        dst[i] = clampTo<T>(v);
    }
  };
  if (const Field* f = find({"intensity"})) column(f, cloud.intensity);
  if (const Field* f = find({"classification", "label"})) column(f, cloud.classification);
  if (const Field* f = find({"return_number", "returnnumber"})) column(f, cloud.returnNumber);
  if (const Field* f = find({"number_of_returns", "numberofreturns"}))
    column(f, cloud.numberOfReturns);
  if (const Field* f = find({"gps_time", "gpstime"})) column(f, cloud.gpsTime);
  if (const Field* f = find({"point_source_id"})) column(f, cloud.pointSourceId);
  if (const Field* f = find({"scan_angle"})) column(f, cloud.scanAngleDeg);
  if (const Field* f = find({"user_data"})) column(f, cloud.userData);
  const Field* rgb = find({"rgb", "rgba"});
  const Field* r = find({"red"});
  const Field* g = find({"green"});
  const Field* b = find({"blue"});
  if (rgb && fieldSize(rgb->datatype) == 4) {
    used.push_back(rgb);
    cloud.red.resize(n);
    cloud.green.resize(n);
    cloud.blue.resize(n);
    for (std::size_t i = 0; i < n; ++i) {
      std::uint32_t packed;
      std::memcpy(&packed, data + i * step + rgb->offset, 4);
      // 8-bit channels become LAS's 16-bit range (x 257 maps 255 to 65535).
      cloud.red[i] = static_cast<std::uint16_t>(((packed >> 16) & 0xff) * 257);
      cloud.green[i] = static_cast<std::uint16_t>(((packed >> 8) & 0xff) * 257);
      cloud.blue[i] = static_cast<std::uint16_t>((packed & 0xff) * 257);
    }
  } else if (r && g && b) {
    const bool eightBit = fieldSize(r->datatype) == 1;
    column(r, cloud.red);
    column(g, cloud.green);
    column(b, cloud.blue);
    if (eightBit)
      for (std::size_t i = 0; i < n; ++i) {
        cloud.red[i] = static_cast<std::uint16_t>(cloud.red[i] * 257);
        cloud.green[i] = static_cast<std::uint16_t>(cloud.green[i] * 257);
        cloud.blue[i] = static_cast<std::uint16_t>(cloud.blue[i] * 257);
      }
  }
  // Every other one-value numeric field is kept as an extra dimension.
  for (const auto& f : in.fields) {
    if (fieldSize(f.datatype) == 0 || f.count != 1 || f.offset + fieldSize(f.datatype) > step)
      continue;
    if (std::find(used.begin(), used.end(), &f) != used.end() || f.name.empty() ||
        f.name == "_" || f.name.size() > 32)
      continue;
    ExtraDimension e;
    e.name = f.name;
    e.lasType = f.datatype == Field::FLOAT32 ? 9 : 10;
    e.values.resize(n);
    for (std::size_t i = 0; i < n; ++i) e.values[i] = loadAs(data + i * step + f.offset, f.datatype);
    cloud.extra.push_back(std::move(e));
  }
  return cloud;
}

// Appends one field to a PCLPointCloud2 layout.
void addField(pcl::PCLPointCloud2& out, const std::string& name, std::uint8_t datatype) {
  Field f;
  f.name = name;
  f.offset = out.point_step;
  f.datatype = datatype;
  f.count = 1;
  out.fields.push_back(f);
  out.point_step += fieldSize(datatype);
}

pcl::PCLPointCloud2 toPcl(const PointCloud& c, bool packedRgb) {
  pcl::PCLPointCloud2 out;
  const std::size_t n = c.size();
  out.width = static_cast<std::uint32_t>(n);
  out.height = 1;
  out.is_dense = true;
  out.point_step = 0;
  // Double precision keeps UTM-size coordinates exact (float32 would lose half a metre).
  addField(out, "x", Field::FLOAT64);
  addField(out, "y", Field::FLOAT64);
  addField(out, "z", Field::FLOAT64);
  if (!c.intensity.empty()) addField(out, "intensity", Field::UINT16);
  if (!c.classification.empty()) addField(out, "classification", Field::UINT8);
  if (!c.returnNumber.empty()) addField(out, "return_number", Field::UINT8);
  if (!c.numberOfReturns.empty()) addField(out, "number_of_returns", Field::UINT8);
  if (!c.gpsTime.empty()) addField(out, "gps_time", Field::FLOAT64);
  const bool rgb = !c.red.empty() && !c.green.empty() && !c.blue.empty();
  if (rgb && packedRgb) addField(out, "rgb", Field::FLOAT32);
  if (rgb && !packedRgb) {
    addField(out, "red", Field::UINT8);
    addField(out, "green", Field::UINT8);
    addField(out, "blue", Field::UINT8);
  }
  out.row_step = out.point_step * out.width;
  out.data.resize(static_cast<std::size_t>(out.row_step));
  for (std::size_t i = 0; i < n; ++i) {
    std::uint8_t* p = out.data.data() + i * out.point_step;
    for (const auto& f : out.fields) {
      std::uint8_t* q = p + f.offset;
      auto put = [q](auto v) { std::memcpy(q, &v, sizeof v); };
      if (f.name == "x") put(c.x[i]);
      else if (f.name == "y") put(c.y[i]);
      else if (f.name == "z") put(c.z[i]);
      else if (f.name == "intensity") put(c.intensity[i]);
      else if (f.name == "classification") put(c.classification[i]);
      else if (f.name == "return_number") put(c.returnNumber[i]);
      else if (f.name == "number_of_returns") put(c.numberOfReturns[i]);
      else if (f.name == "gps_time") put(c.gpsTime[i]);
      else if (f.name == "red") put(static_cast<std::uint8_t>(c.red[i] >> 8));
      else if (f.name == "green") put(static_cast<std::uint8_t>(c.green[i] >> 8));
      else if (f.name == "blue") put(static_cast<std::uint8_t>(c.blue[i] >> 8));
      else if (f.name == "rgb")
        put(static_cast<std::uint32_t>((c.red[i] >> 8) << 16 | (c.green[i] >> 8) << 8 |
                                       (c.blue[i] >> 8)));
    }
  }
  return out;
}

void checkFinite(const std::filesystem::path& path, const PointCloud& c) {
  const std::vector<double>* axes[3] = {&c.x, &c.y, &c.z};
  static const char* const names[3] = {"x", "y", "z"};
  for (std::size_t i = 0; i < c.size(); ++i)
    for (int a = 0; a < 3; ++a)
      if (!std::isfinite((*axes[a])[i]))
        throw Error(concat(path.string(), ": point ", i, ": ", names[a], " is ", (*axes[a])[i]));
}

// PCL's reader; a library exception (a bad_alloc or length_error from a count the header check
// let through) becomes one line naming the file.
template <class Read>
int readChecked(const std::filesystem::path& path, Read&& read) {
  try {
    return read();
  } catch (const std::bad_alloc&) {
    throw Error(concat(path.string(), ": the header's counts need more memory than there is"));
  } catch (const std::exception& e) {
    throw Error(concat(path.string(), ": PCL cannot read this file: ", e.what()));
  }
}

}  // namespace

PointCloud readPcd(const std::filesystem::path& path) {
  quietPcl();
  pcl::PCLPointCloud2 data;
  pcl::PCDReader reader;
  checkPcdHeader(path);
  if (readChecked(path, [&] { return reader.read(path.string(), data); }) < 0)
    throw Error(concat(path.string(), ": PCL cannot read this PCD file (bad header or data)"));
  return fromPcl(path, data, "PCD");
}

PointCloud readPly(const std::filesystem::path& path) {
  quietPcl();
  pcl::PCLPointCloud2 data;
  pcl::PLYReader reader;
  checkPlyHeader(path);
  if (readChecked(path, [&] { return reader.read(path.string(), data); }) < 0)
    throw Error(concat(path.string(), ": PCL cannot read this PLY file (bad header or data)"));
  return fromPcl(path, data, "PLY");
}

void writePcd(const std::filesystem::path& path, const PointCloud& cloud) {
  quietPcl();
  checkFinite(path, cloud);
  AtomicOutput out(path);
  pcl::PCDWriter writer;
  if (writer.writeBinary(out.tempPath().string(), toPcl(cloud, true)) < 0)
    throw Error(concat(path.string(), ": PCL failed to write the PCD file"));
  out.commit();
}

void writePly(const std::filesystem::path& path, const PointCloud& cloud) {
  quietPcl();
  checkFinite(path, cloud);
  AtomicOutput out(path);
  pcl::PLYWriter writer;
  if (writer.writeBinary(out.tempPath().string(), toPcl(cloud, false)) < 0)
    throw Error(concat(path.string(), ": PCL failed to write the PLY file"));
  out.commit();
}

}  // namespace lisar::pclio
