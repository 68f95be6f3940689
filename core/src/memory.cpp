#include "lisar/core/memory.hpp"

#include <sys/resource.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <limits>
#include <sstream>

#include "lisar/core/error.hpp"

namespace lisar {

namespace {

constexpr std::uint64_t kUnlimited = std::numeric_limits<std::uint64_t>::max();

// "123", "64K", "600M", "2G" -> bytes; kUnlimited when unparsable or "max".
std::uint64_t parseBytes(const std::string& text) {
  if (text.empty() || text == "max") return kUnlimited;
  char* end = nullptr;
  const double v = std::strtod(text.c_str(), &end);
  if (end == text.c_str() || !(v >= 0)) return kUnlimited;
  double scale = 1;
  switch (*end) {
    case 'k':
    case 'K':
      scale = 1024.0;
      break;
    case 'm':
    case 'M':
      scale = 1024.0 * 1024;
      break;
    case 'g':
    case 'G':
      scale = 1024.0 * 1024 * 1024;
      break;
    default:
      break;
  }
  return static_cast<std::uint64_t>(std::min(v * scale, 1.8e19));
}

std::uint64_t firstNumberIn(const std::string& path) {
  std::ifstream in(path);
  std::string word;
  if (!(in >> word)) return kUnlimited;
  return parseBytes(word);
}

std::uint64_t memAvailable() {
  std::ifstream in("/proc/meminfo");
  std::string key, unit;
  std::uint64_t kb = 0;
  while (in >> key >> kb >> unit)
    if (key == "MemAvailable:") return kb * 1024;
  return kUnlimited;
}

std::uint64_t cgroupHeadroom() {
  // cgroup v2: /proc/self/cgroup holds "0::/path".
  std::ifstream in("/proc/self/cgroup");
  std::string line;
  while (std::getline(in, line)) {
    if (line.rfind("0::", 0) != 0) continue;
    const std::string dir = "/sys/fs/cgroup" + line.substr(3);
    const std::uint64_t max = firstNumberIn(dir + "/memory.max");
    if (max == kUnlimited) return kUnlimited;
    const std::uint64_t current = firstNumberIn(dir + "/memory.current");
    return current == kUnlimited || current >= max ? 0 : max - current;
  }
  return kUnlimited;
}

std::uint64_t rlimitHeadroom(int resource) {
  struct rlimit limit {};
  if (getrlimit(resource, &limit) != 0 || limit.rlim_cur == RLIM_INFINITY) return kUnlimited;
  // The address space in use (VmSize) counts against RLIMIT_AS.
  std::ifstream in("/proc/self/status");
  std::string key;
  std::uint64_t used = 0;
  for (std::string line; std::getline(in, line);)
    if (line.rfind("VmSize:", 0) == 0) std::istringstream(line.substr(7)) >> used, used *= 1024;
  return limit.rlim_cur > used ? limit.rlim_cur - used : 0;
}

}  // namespace

std::uint64_t availableMemoryBytes() {
  std::uint64_t bytes = memAvailable();
  bytes = std::min(bytes, cgroupHeadroom());
  bytes = std::min(bytes, rlimitHeadroom(RLIMIT_AS));
  if (const char* env = std::getenv("LISAR_MEMORY_LIMIT")) bytes = std::min(bytes, parseBytes(env));
  return bytes;
}

std::string formatBytes(double bytes) {
  const char* units[] = {"bytes", "kB", "MB", "GB", "TB", "PB"};
  int u = 0;
  while (bytes >= 1000 && u < 5) bytes /= 1000, ++u;
  char buf[48];
  std::snprintf(buf, sizeof buf, u == 0 ? "%.0f %s" : "%.3g %s", bytes, units[u]);
  return buf;
}

void requireMemory(double bytes, const std::string& what, const std::string& hint) {
  const std::uint64_t available = availableMemoryBytes();
  if (bytes >= 0 && bytes <= double(available)) return;
  throw Error(concat(what, " needs about ", std::isfinite(bytes) ? formatBytes(bytes) : "unbounded",
                     " of memory, ", formatBytes(double(available)), " is available; ", hint));
}

}  // namespace lisar
