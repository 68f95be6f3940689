// libFuzzer target for the LAS reader: every input must either read or fail with lisar::Error;
// crashes, sanitizer reports, and allocations beyond what the input justifies are bugs.
// Build: CC=clang CXX=clang++ cmake -S . -B build-fuzz -DLISAR_FUZZ=ON && ninja -C build-fuzz
// fuzz_las_reader; run: build-fuzz/fuzz/fuzz_las_reader fuzz/corpus/las -rss_limit_mb=512
// (seed corpus: fuzz/make_corpus.py; crashes found go to fuzz/regressions/ and stay there).
#include <sys/mman.h>
#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <string>

#include "lisar/core/error.hpp"
#include "lisar/lidar/io.hpp"

namespace {

// One in-memory file reused for every input (no disk traffic), opened by path like a real file.
const std::string& memoryFilePath() {
  static const std::string path = [] {
    const int fd = memfd_create("fuzz_las", 0);
    return "/proc/self/fd/" + std::to_string(fd);
  }();
  return path;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string& path = memoryFilePath();
  const int fd = std::stoi(path.substr(path.rfind('/') + 1));
  if (ftruncate(fd, 0) != 0) return 0;
  if (size && pwrite(fd, data, size, 0) != static_cast<ssize_t>(size)) return 0;
  try {
    std::size_t points = 0;
    lisar::readLasChunked(path, 7, [&](const lisar::PointCloud& c) { points += c.size(); });
    const lisar::PointCloud whole = lisar::readPointCloud(path);
    if (whole.size() != points) __builtin_trap();  // the two readers must agree
  } catch (const lisar::Error&) {
    // Expected for malformed input.
  }
  return 0;
}
