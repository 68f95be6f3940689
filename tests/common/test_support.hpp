#pragma once
// Helpers shared by the test suites: temp directories, the real-data path, running the binary.
#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <string>

namespace lisar::test {

// A fresh directory under the system temp dir, removed at destruction.
class TempDir {
 public:
  TempDir();
  ~TempDir();
  const std::filesystem::path& path() const { return path_; }
  std::filesystem::path operator/(const std::string& name) const { return path_ / name; }

 private:
  std::filesystem::path path_;
};

// The real-data folder from LISAR_DATA, or empty (the test should GTEST_SKIP with a message).
std::filesystem::path dataDir();
#define LISAR_REQUIRE_DATA(var)                                                        \
  const std::filesystem::path var = ::lisar::test::dataDir();                         \
  if (var.empty()) GTEST_SKIP() << "LISAR_DATA is not set: skipping the real-data test"

struct CommandResult {
  int exitCode = -1;
  std::string out, err;
};
// Runs the built lisar binary with the given argument string (shell-quoted by the caller).
CommandResult runLisar(const std::string& args);

// The whole content of a file, byte for byte ("" when it cannot be opened).
std::string readFile(const std::filesystem::path& path);

}  // namespace lisar::test
