// libFuzzer target for the LAZ decoder (LASzip VLR, chunk table, the three compressors): every
// input must either read or fail with lisar::Error; crashes, sanitizer reports and allocations
// beyond what the input justifies are bugs. The one- and two-thread decoders must agree.
// Build: CC=clang CXX=clang++ cmake -S . -B build-fuzz -DLISAR_FUZZ=ON -DLISAR_BUILD_BENCH=OFF
// && ninja -C build-fuzz fuzz_laz_reader; run: build-fuzz/fuzz/fuzz_laz_reader fuzz/corpus/laz
// -rss_limit_mb=1024 (seeds: fuzz/corpus/laz, LAZ files lisar wrote from fuzz/corpus/las);
// inputs that crashed go to fuzz/regressions/laz/ and are replayed by tests/lidar.
#include <sys/mman.h>
#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <string>

#include "lisar/core/error.hpp"
#include "lisar/lidar/io.hpp"

namespace {

const std::string& memoryFilePath() {
  static const std::string path = [] {
    const int fd = memfd_create("fuzz_laz", 0);
    return "/proc/self/fd/" + std::to_string(fd);
  }();
  return path;
}

std::uint64_t checksum(const std::string& path, int threads) {
  lisar::ReadOptions options;
  options.threads = threads;
  std::uint64_t sum = 0;
  lisar::readLasRecords(
      path, 1000,
      [&](const std::uint8_t* r, std::size_t n) {
        const lisar::LasHeaderInfo& h = lisar::readLasHeader(path);
        for (std::size_t i = 0; i < n * std::size_t(h.pointRecordLength); ++i)
          sum = sum * 31 + r[i];
      },
      options);
  return sum;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string& path = memoryFilePath();
  const int fd = std::stoi(path.substr(path.rfind('/') + 1));
  if (ftruncate(fd, 0) != 0) return 0;
  if (size && pwrite(fd, data, size, 0) != static_cast<ssize_t>(size)) return 0;
  std::uint64_t one = 0;
  bool ok = false;
  try {
    one = checksum(path, 1);
    ok = true;
  } catch (const lisar::Error&) {
  }
  try {
    const std::uint64_t two = checksum(path, 2);
    if (!ok || two != one) __builtin_trap();  // the decoders must agree, also on failure
  } catch (const lisar::Error&) {
    if (ok) __builtin_trap();
  }
  return 0;
}
