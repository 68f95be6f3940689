#pragma once
// Outputs are written to a temporary file beside the target and renamed into place on commit(),
// so a crash or an error never leaves a half-written output under the final name. A temporary is
// named ".<stem>.tmp<pid>_<n><ext>": unique per process, and the pid tells a later run whether
// its writer is still alive (removeStaleTemporaries). While it exists it is registered with the
// interrupt handler (lisar/core/interrupt.hpp), which removes it on SIGINT/SIGTERM.
#include <cstddef>
#include <cstdint>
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
  // rename temp -> target. Throws lisar::Error naming the target when the temporary is missing
  // or empty (a writer that ignored a failed write: no output format of lisar is empty) or the
  // rename fails; the previous target then stays untouched.
  void commit();

 private:
  std::filesystem::path target_;
  std::filesystem::path temp_;
  int slot_ = -1;  // interrupt registry slot
  bool committed_ = false;
};

// Writes bytes to path atomically; every write, the flush and the close are checked (a full disk
// is an error naming the file, and the previous file stays).
void writeFileAtomic(const std::filesystem::path& path, const std::string& bytes);

// Creates a directory (and parents); throws lisar::Error naming it on failure.
void ensureDirectory(const std::filesystem::path& dir);

// The pid in a temporary name of AtomicOutput (".<stem>.tmp<pid>_<n><ext>"), or -1.
long temporaryOwnerPid(const std::string& fileName);
// Removes, under dir (recursively), the temporaries of AtomicOutput whose process is gone
// (a kill -9 or a power cut leaves them). Returns how many were removed and their bytes.
struct StaleTemporaries {
  std::size_t files = 0;
  std::uintmax_t bytes = 0;
};
StaleTemporaries removeStaleTemporaries(const std::filesystem::path& dir);

}  // namespace lisar
