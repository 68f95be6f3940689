#pragma once
// Outputs are written to a temporary file beside the target and renamed into place on commit(),
// so a crash or an error never leaves a half-written output under the final name.
#include <filesystem>
#include <string>

namespace lisar {

class AtomicOutput {
 public:
  explicit AtomicOutput(std::filesystem::path target);
  ~AtomicOutput();  // removes the temporary file unless committed
  AtomicOutput(const AtomicOutput&) = delete;
  AtomicOutput& operator=(const AtomicOutput&) = delete;

  const std::filesystem::path& tempPath() const { return temp_; }
  const std::filesystem::path& target() const { return target_; }
  void commit();  // rename temp -> target (throws lisar::Error on failure)

 private:
  std::filesystem::path target_;
  std::filesystem::path temp_;
  bool committed_ = false;
};

// Writes bytes to path atomically.
void writeFileAtomic(const std::filesystem::path& path, const std::string& bytes);

// Creates a directory (and parents); throws lisar::Error naming it on failure.
void ensureDirectory(const std::filesystem::path& dir);

}  // namespace lisar
