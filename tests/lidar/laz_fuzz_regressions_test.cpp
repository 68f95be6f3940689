// Replays fuzz/regressions/laz (inputs that once broke the LAZ decoder) and the LAZ seed corpus:
// each must read or fail with one lisar::Error naming the file, on one thread and on two alike.
#include <gtest/gtest.h>

#include <filesystem>

#include "las_test_util.hpp"
#include "lisar/lidar/io.hpp"

namespace lisar {
namespace {

std::string outcome(const std::filesystem::path& path, int threads) {
  try {
    ReadOptions o;
    o.threads = threads;
    std::size_t n = 0;
    readLasRecords(
        path, 333, [&](const std::uint8_t*, std::size_t k) { n += k; }, o);
    return "read " + std::to_string(n);
  } catch (const Error& e) {
    EXPECT_EQ(std::string(e.what()).rfind(path.string(), 0), 0u) << e.what();
    return e.what();
  }
}

TEST(LazFuzzRegressions, EveryInputReadsOrFailsWithOneMessage) {
  std::size_t files = 0;
  for (const char* folder : {"fuzz/regressions/laz", "fuzz/corpus/laz"}) {
    const auto dir = std::filesystem::path(LISAR_SOURCE_DIR) / folder;
    if (!std::filesystem::exists(dir)) continue;
    for (const auto& entry : std::filesystem::directory_iterator(dir)) {
      if (entry.path().extension() == ".md") continue;
      ++files;
      EXPECT_EQ(outcome(entry.path(), 1), outcome(entry.path(), 2)) << entry.path();
    }
  }
  EXPECT_GT(files, 10u);  // the seed corpus is there
}

}  // namespace
}  // namespace lisar
