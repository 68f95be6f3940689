// Header checks before PCL reads a PCD or PLY file: PCL sizes its buffers from the header's counts
// (POINTS -5 reached vector::_M_default_append), so counts are checked against the file's size
// first and a lying header is one line naming the file and the field.
#include <cstdint>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "lisar/core/error.hpp"
#include "pcl_io.hpp"

namespace lisar::pclio {

namespace {

// A non-negative decimal integer, or -1.
long long countOf(const std::string& word) {
  if (word.empty() || word.size() > 18) return -1;
  long long v = 0;
  for (char ch : word) {
    if (ch < '0' || ch > '9') return -1;
    v = v * 10 + (ch - '0');
  }
  return v;
}

std::uintmax_t fileSize(std::ifstream& in) {
  const auto here = in.tellg();
  in.seekg(0, std::ios::end);
  const auto size = static_cast<std::uintmax_t>(in.tellg());
  in.seekg(here);
  return size;
}

}  // namespace

void checkPcdHeader(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw Error(concat(path.string(), ": cannot open"));
  const std::uintmax_t size = fileSize(in);
  long long width = -1, height = -1, points = -1, pointBytes = 0;
  std::string line, data;
  // Entries of FIELDS, SIZE, TYPE, COUNT (-1: no such line). PCL 1.13 crashes on a header that
  // lacks them (found by fuzz_pcl_readers: a header without DATA), so they are checked here.
  long long fields = -1, sizes = -1, types = -1, counts = -1;
  for (int lines = 0; lines < 64 && std::getline(in, line); ++lines) {
    if (!line.empty() && line.back() == '\r') line.pop_back();
    std::istringstream words(line);
    std::string key;
    words >> key;
    auto count = [&](const char* name) {
      std::string w, extra;
      words >> w;
      const long long v = countOf(w);
      if (v < 0 || (words >> extra))
        throw Error(concat(path.string(), ": PCD header: ", name, " '", w,
                           "' is not a non-negative integer"));
      return v;
    };
    auto entries = [&] {
      long long n = 0;
      for (std::string w; words >> w;) ++n;
      return n;
    };
    if (key.empty() || key[0] == '#') continue;  // comments
    if (key != "VERSION" && key != "FIELDS" && key != "SIZE" && key != "TYPE" && key != "COUNT" &&
        key != "WIDTH" && key != "HEIGHT" && key != "VIEWPOINT" && key != "POINTS" &&
        key != "DATA")  // PCL 1.13 crashes on an unknown header line too
      throw Error(concat(path.string(), ": PCD header: line ", lines + 1, ": unknown key"));
    if (key == "FIELDS")
      fields = entries();
    else if (key == "TYPE")
      types = entries();
    else if (key == "WIDTH")
      width = count("WIDTH");
    else if (key == "HEIGHT")
      height = count("HEIGHT");
    else if (key == "POINTS")
      points = count("POINTS");
    else if (key == "SIZE" || key == "COUNT") {
      // Bytes per point: the sum of SIZE x COUNT (COUNT defaults to 1).
      std::vector<long long> v;
      for (std::string w; words >> w;) v.push_back(countOf(w));
      for (long long x : v)
        if (x < 0 || x > 1 << 20)
          throw Error(concat(path.string(), ": PCD header: bad ", key, " value"));
      (key == "SIZE" ? sizes : counts) = static_cast<long long>(v.size());
      if (key == "SIZE")
        for (long long x : v) pointBytes += x;
    } else if (key == "DATA") {
      words >> data;
      break;
    }
  }
  const std::string where = concat(path.string(), ": PCD header: ");
  if (data.empty()) throw Error(where + "no DATA line (ascii, binary or binary_compressed)");
  if (data != "ascii" && data != "binary" && data != "binary_compressed")
    throw Error(concat(where, "DATA '", data, "' is not ascii, binary or binary_compressed"));
  if (fields <= 0 || sizes != fields || types != fields || (counts >= 0 && counts != fields))
    throw Error(where + "FIELDS, SIZE, TYPE and COUNT must list the same number of fields");
  if (width < 0 || (points < 0 && height < 0))
    throw Error(where + "WIDTH and POINTS (or HEIGHT) are needed");
  if (width >= 0 && height >= 0 && points >= 0 && width * height != points)
    throw Error(concat(path.string(), ": PCD header: POINTS ", points, " is not WIDTH x HEIGHT (",
                       width, " x ", height, ")"));
  const long long n = points >= 0 ? points : (width >= 0 && height >= 0 ? width * height : 0);
  // ASCII: at least two bytes per point ("0\n"); binary: SIZE bytes per point (compressed data
  // can be smaller than that, by at most its compression ratio: PCL's LZF; allow 1000x).
  const double need = data == "ascii"    ? 2.0 * double(n)
                      : data == "binary" ? double(n) * double(pointBytes)
                                         : double(n) * double(pointBytes) / 1000.0;
  if (need > double(size))
    throw Error(concat(path.string(), ": PCD header: ", n, " points need more than the file's ",
                       size, " bytes (truncated file or wrong POINTS)"));
}

void checkPlyHeader(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw Error(concat(path.string(), ": cannot open"));
  const std::uintmax_t size = fileSize(in);
  std::string line;
  double minBytes = 0;  // at least one byte per element in any encoding
  for (int lines = 0; lines < 512 && std::getline(in, line); ++lines) {
    if (!line.empty() && line.back() == '\r') line.pop_back();
    std::istringstream words(line);
    std::string key, name, count;
    words >> key;
    if (key == "end_header") break;
    if (key != "element") continue;
    words >> name >> count;
    const long long v = countOf(count);
    if (v < 0)
      throw Error(concat(path.string(), ": PLY header: element ", name, " count '", count,
                         "' is not a non-negative integer"));
    minBytes += double(v);
  }
  if (minBytes > double(size))
    throw Error(concat(path.string(), ": PLY header: its element counts need more than the file's ",
                       size, " bytes (truncated file or wrong counts)"));
}

}  // namespace lisar::pclio
