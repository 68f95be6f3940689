#include "lisar/mesh/ply_io.hpp"

#include <bit>
#include <cmath>
#include <cstring>
#include <fstream>
#include <limits>
#include <sstream>
#include <string>
#include <vector>

#include "lisar/core/atomic_file.hpp"
#include "lisar/core/error.hpp"

namespace lisar {

namespace {

enum class PlyType { Int8, UInt8, Int16, UInt16, Int32, UInt32, Float32, Float64 };

bool parseType(const std::string& name, PlyType& type) {
  static const std::pair<const char*, PlyType> names[] = {
      {"char", PlyType::Int8},      {"int8", PlyType::Int8},       {"uchar", PlyType::UInt8},
      {"uint8", PlyType::UInt8},    {"short", PlyType::Int16},     {"int16", PlyType::Int16},
      {"ushort", PlyType::UInt16},  {"uint16", PlyType::UInt16},   {"int", PlyType::Int32},
      {"int32", PlyType::Int32},    {"uint", PlyType::UInt32},     {"uint32", PlyType::UInt32},
      {"float", PlyType::Float32},  {"float32", PlyType::Float32}, {"double", PlyType::Float64},
      {"float64", PlyType::Float64}};
  for (const auto& [n, t] : names)
    if (name == n) {
      type = t;
      return true;
    }
  return false;
}

std::size_t typeSize(PlyType type) {
  switch (type) {
    case PlyType::Int8:
    case PlyType::UInt8:
      return 1;
    case PlyType::Int16:
    case PlyType::UInt16:
      return 2;
    case PlyType::Int32:
    case PlyType::UInt32:
    case PlyType::Float32:
      return 4;
    case PlyType::Float64:
      return 8;
  }
  return 0;
}

struct PlyProperty {
  std::string name;
  bool isList = false;
  PlyType countType = PlyType::UInt8;
  PlyType valueType = PlyType::Float32;
};

struct PlyElement {
  std::string name;
  std::size_t count = 0;
  std::vector<PlyProperty> properties;
};

enum class PlyFormat { Ascii, BinaryLittle, BinaryBig };

// Reads typed values from the body, in any of the three encodings; errors name the file and the
// element and index being read.
class BodyReader {
 public:
  BodyReader(std::istream& in, PlyFormat format, const std::string& file)
      : in_(in), format_(format), file_(file) {}

  void setContext(const std::string& element, std::size_t index) {
    element_ = &element;
    index_ = index;
  }

  double read(PlyType type) {
    if (format_ == PlyFormat::Ascii) return readAscii(type);
    unsigned char bytes[8];
    const std::size_t n = typeSize(type);
    if (!in_.read(reinterpret_cast<char*>(bytes), static_cast<std::streamsize>(n)))
      fail("unexpected end of file");
    const bool swap =
        (format_ == PlyFormat::BinaryBig) == (std::endian::native == std::endian::little);
    if (swap)
      for (std::size_t i = 0; i < n / 2; ++i) std::swap(bytes[i], bytes[n - 1 - i]);
    switch (type) {
      case PlyType::Int8:
        return static_cast<double>(static_cast<std::int8_t>(bytes[0]));
      case PlyType::UInt8:
        return bytes[0];
      case PlyType::Int16:
        return decode<std::int16_t>(bytes);
      case PlyType::UInt16:
        return decode<std::uint16_t>(bytes);
      case PlyType::Int32:
        return decode<std::int32_t>(bytes);
      case PlyType::UInt32:
        return decode<std::uint32_t>(bytes);
      case PlyType::Float32:
        return decode<float>(bytes);
      case PlyType::Float64:
        return decode<double>(bytes);
    }
    return 0.0;
  }

  [[noreturn]] void fail(const std::string& what) const {
    throw Error(
        concat(file_, ": ", element_ ? *element_ : std::string("body"), " ", index_, ": ", what));
  }

 private:
  template <class T>
  static double decode(const unsigned char* bytes) {
    T value;
    std::memcpy(&value, bytes, sizeof(T));
    return static_cast<double>(value);
  }

  double readAscii(PlyType type) {
    std::string token;
    if (!(in_ >> token)) fail("unexpected end of file");
    try {
      std::size_t used = 0;
      const double value = std::stod(token, &used);
      if (used != token.size()) throw std::invalid_argument("trailing");
      if (type != PlyType::Float32 && type != PlyType::Float64 && value != std::floor(value))
        fail(concat("'", token, "' is not an integer"));
      return value;
    } catch (const std::logic_error&) {
      fail(concat("'", token, "' is not a number"));
    }
  }

  std::istream& in_;
  PlyFormat format_;
  const std::string& file_;
  const std::string* element_ = nullptr;
  std::size_t index_ = 0;
};

// Splits the WKT onto one header line: PLY headers are line based.
std::string oneLine(std::string text) {
  for (char& c : text)
    if (c == '\n' || c == '\r') c = ' ';
  return text;
}

template <class T>
void putBinary(std::string& out, T value) {
  // Little endian on every host.
  unsigned char bytes[sizeof(T)];
  std::memcpy(bytes, &value, sizeof(T));
  if constexpr (std::endian::native == std::endian::big)
    for (std::size_t i = 0; i < sizeof(T) / 2; ++i) std::swap(bytes[i], bytes[sizeof(T) - 1 - i]);
  out.append(reinterpret_cast<const char*>(bytes), sizeof(T));
}

}  // namespace

TriangleMesh readPly(const std::filesystem::path& path) {
  const std::string file = path.string();
  std::ifstream in(path, std::ios::binary);
  if (!in) throw Error(concat(file, ": cannot open"));

  // --- header ---
  std::string line;
  if (!std::getline(in, line) || (line != "ply" && line != "ply\r"))
    throw Error(concat(file, ": not a PLY file (missing 'ply' magic)"));
  PlyFormat format = PlyFormat::Ascii;
  bool haveFormat = false;
  std::vector<PlyElement> elements;
  TriangleMesh mesh;
  int lineNo = 1;
  bool ended = false;
  while (std::getline(in, line)) {
    ++lineNo;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    std::istringstream words(line);
    std::string keyword;
    words >> keyword;
    auto bad = [&](const std::string& what) {
      return Error(concat(file, ": header line ", lineNo, ": ", what));
    };
    if (keyword.empty()) continue;
    if (keyword == "end_header") {
      ended = true;
      break;
    }
    if (keyword == "comment" || keyword == "obj_info") {
      const std::string prefix = "comment crs ";
      if (line.rfind(prefix, 0) == 0) mesh.crsWkt = line.substr(prefix.size());
      continue;
    }
    if (keyword == "format") {
      std::string name, version;
      words >> name >> version;
      if (name == "ascii")
        format = PlyFormat::Ascii;
      else if (name == "binary_little_endian")
        format = PlyFormat::BinaryLittle;
      else if (name == "binary_big_endian")
        format = PlyFormat::BinaryBig;
      else
        throw bad(concat("unknown format '", name, "'"));
      haveFormat = true;
    } else if (keyword == "element") {
      PlyElement element;
      long long count = -1;
      if (!(words >> element.name >> count) || count < 0)
        throw bad("expected 'element <name> <count>'");
      element.count = static_cast<std::size_t>(count);
      elements.push_back(element);
    } else if (keyword == "property") {
      if (elements.empty()) throw bad("property before any element");
      PlyProperty property;
      std::string type;
      words >> type;
      if (type == "list") {
        std::string countType, valueType;
        words >> countType >> valueType >> property.name;
        property.isList = true;
        if (!parseType(countType, property.countType) || !parseType(valueType, property.valueType))
          throw bad(concat("unknown list type '", countType, " ", valueType, "'"));
        if (property.countType == PlyType::Float32 || property.countType == PlyType::Float64)
          throw bad("list count type must be an integer type");
      } else {
        words >> property.name;
        if (!parseType(type, property.valueType)) throw bad(concat("unknown type '", type, "'"));
      }
      if (property.name.empty()) throw bad("property without a name");
      elements.back().properties.push_back(property);
    } else {
      throw bad(concat("unknown keyword '", keyword, "'"));
    }
  }
  if (!ended) throw Error(concat(file, ": header has no end_header"));
  if (!haveFormat) throw Error(concat(file, ": header has no format line"));

  // --- body ---
  BodyReader reader(in, format, file);
  std::size_t vertexCount = 0;
  bool haveVertices = false;
  for (const PlyElement& element : elements) {
    const bool isVertex = element.name == "vertex";
    const bool isFace = element.name == "face";
    int xi = -1, yi = -1, zi = -1, groundAt = -1, indicesAt = -1, materialAt = -1, roughnessAt = -1,
        dominantAt = -1;
    for (int i = 0; i < static_cast<int>(element.properties.size()); ++i) {
      const auto& p = element.properties[i];
      if (isVertex && !p.isList) {
        if (p.name == "x") xi = i;
        if (p.name == "y") yi = i;
        if (p.name == "z") zi = i;
        if (p.name == "ground_z") groundAt = i;
      }
      if (isFace) {
        if (p.isList && (p.name == "vertex_indices" || p.name == "vertex_index")) indicesAt = i;
        if (!p.isList && p.name == "material") materialAt = i;
        if (!p.isList && p.name == "roughness") roughnessAt = i;
        if (!p.isList && p.name == "dominant") dominantAt = i;
      }
    }
    if (isVertex) {
      if (xi < 0 || yi < 0 || zi < 0)
        throw Error(concat(file, ": vertex element lacks an x, y or z property"));
      if (element.count > std::numeric_limits<std::uint32_t>::max())
        throw Error(concat(file, ": too many vertices (", element.count, ")"));
      mesh.vertices.reserve(element.count);
      if (groundAt >= 0) mesh.groundZ.reserve(element.count);
      haveVertices = true;
      vertexCount = element.count;
    }
    if (isFace) {
      if (!haveVertices) throw Error(concat(file, ": face element before the vertex element"));
      if (indicesAt < 0) throw Error(concat(file, ": face element lacks a vertex_indices list"));
      mesh.faces.reserve(element.count);
    }
    std::vector<double> scalars(element.properties.size());
    std::vector<std::uint32_t> polygon;
    for (std::size_t index = 0; index < element.count; ++index) {
      reader.setContext(element.name, index);
      for (std::size_t pi = 0; pi < element.properties.size(); ++pi) {
        const PlyProperty& p = element.properties[pi];
        if (!p.isList) {
          scalars[pi] = reader.read(p.valueType);
          continue;
        }
        const double countValue = reader.read(p.countType);
        if (countValue < 0) reader.fail("negative list length");
        const auto count = static_cast<std::size_t>(countValue);
        const bool keep = isFace && static_cast<int>(pi) == indicesAt;
        if (keep) polygon.clear();
        for (std::size_t k = 0; k < count; ++k) {
          const double v = reader.read(p.valueType);
          if (!keep) continue;
          if (!(v >= 0) || v >= static_cast<double>(vertexCount))
            reader.fail(concat("vertex index ", v, " out of range (", vertexCount, " vertices)"));
          polygon.push_back(static_cast<std::uint32_t>(v));
        }
      }
      if (isVertex) {
        const std::array<double, 3> p{scalars[xi], scalars[yi], scalars[zi]};
        if (!std::isfinite(p[0]) || !std::isfinite(p[1]) || !std::isfinite(p[2]))
          reader.fail("coordinate is not finite");
        mesh.vertices.push_back(p);
        if (groundAt >= 0) mesh.groundZ.push_back(scalars[groundAt]);  // NaN: unknown
      } else if (isFace) {
        if (polygon.size() < 3)
          reader.fail(concat("polygon has ", polygon.size(), " vertices (need at least 3)"));
        // Fan triangulation; every triangle of the polygon inherits its attributes.
        for (std::size_t k = 1; k + 1 < polygon.size(); ++k) {
          mesh.faces.push_back({polygon[0], polygon[k], polygon[k + 1]});
          if (materialAt >= 0)
            mesh.material.push_back(static_cast<std::int32_t>(scalars[materialAt]));
          if (roughnessAt >= 0) mesh.roughness.push_back(static_cast<float>(scalars[roughnessAt]));
          if (dominantAt >= 0) mesh.dominant.push_back(static_cast<float>(scalars[dominantAt]));
        }
      }
    }
  }
  if (!haveVertices) throw Error(concat(file, ": no vertex element"));
  return mesh;
}

void writePly(const std::filesystem::path& path, const TriangleMesh& mesh, PlyEncoding encoding) {
  const std::string file = path.string();
  const std::size_t nf = mesh.faces.size();
  auto checkAttribute = [&](std::size_t size, const char* name) {
    if (size != 0 && size != nf)
      throw Error(
          concat(file, ": face attribute '", name, "' has ", size, " values for ", nf, " faces"));
  };
  checkAttribute(mesh.material.size(), "material");
  checkAttribute(mesh.roughness.size(), "roughness");
  checkAttribute(mesh.dominant.size(), "dominant");
  if (!mesh.groundZ.empty() && mesh.groundZ.size() != mesh.vertices.size())
    throw Error(concat(file, ": vertex attribute 'ground_z' has ", mesh.groundZ.size(),
                       " values for ", mesh.vertices.size(), " vertices"));
  for (std::size_t i = 0; i < mesh.vertices.size(); ++i)
    for (double c : mesh.vertices[i])
      if (!std::isfinite(c))
        throw Error(concat(file, ": vertex ", i, ": coordinate is not finite"));
  for (std::size_t i = 0; i < nf; ++i)
    for (std::uint32_t v : mesh.faces[i])
      if (v >= mesh.vertices.size())
        throw Error(concat(file, ": face ", i, ": vertex index ", v, " out of range (",
                           mesh.vertices.size(), " vertices)"));

  const bool binary = encoding == PlyEncoding::Binary;
  std::string out;
  out.reserve(256 + mesh.vertices.size() * 24 + nf * 25);
  out += "ply\n";
  out += binary ? "format binary_little_endian 1.0\n" : "format ascii 1.0\n";
  out += "comment written by lisar\n";
  if (!mesh.crsWkt.empty()) out += "comment crs " + oneLine(mesh.crsWkt) + "\n";
  out += concat("element vertex ", mesh.vertices.size(), "\n");
  out += "property double x\nproperty double y\nproperty double z\n";
  const bool ground = !mesh.groundZ.empty();
  if (ground) out += "property double ground_z\n";
  out += concat("element face ", nf, "\n");
  out += "property list uchar int vertex_indices\n";
  if (!mesh.material.empty()) out += "property int material\n";
  if (!mesh.roughness.empty()) out += "property float roughness\n";
  if (!mesh.dominant.empty()) out += "property float dominant\n";
  out += "end_header\n";

  if (binary) {
    for (std::size_t i = 0; i < mesh.vertices.size(); ++i) {
      for (double c : mesh.vertices[i]) putBinary(out, c);
      if (ground) putBinary(out, mesh.groundZ[i]);
    }
    for (std::size_t i = 0; i < nf; ++i) {
      out.push_back(char(3));
      for (std::uint32_t v : mesh.faces[i]) putBinary(out, static_cast<std::int32_t>(v));
      if (!mesh.material.empty()) putBinary(out, mesh.material[i]);
      if (!mesh.roughness.empty()) putBinary(out, mesh.roughness[i]);
      if (!mesh.dominant.empty()) putBinary(out, mesh.dominant[i]);
    }
  } else {
    std::ostringstream text;
    text.precision(17);  // round-trips doubles exactly
    for (std::size_t i = 0; i < mesh.vertices.size(); ++i) {
      const auto& v = mesh.vertices[i];
      text << v[0] << ' ' << v[1] << ' ' << v[2];
      if (ground) text << ' ' << mesh.groundZ[i];
      text << '\n';
    }
    for (std::size_t i = 0; i < nf; ++i) {
      const auto& f = mesh.faces[i];
      text << "3 " << f[0] << ' ' << f[1] << ' ' << f[2];
      if (!mesh.material.empty()) text << ' ' << mesh.material[i];
      text.precision(9);  // round-trips floats
      if (!mesh.roughness.empty()) text << ' ' << mesh.roughness[i];
      if (!mesh.dominant.empty()) text << ' ' << mesh.dominant[i];
      text.precision(17);
      text << '\n';
    }
    out += text.str();
  }
  writeFileAtomic(path, out);
}

}  // namespace lisar
