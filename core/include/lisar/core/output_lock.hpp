#pragma once
// One writer per output folder: an exclusive flock(2) on DIR/.lisar.lock, held for the life of
// the object (the kernel drops it when the process dies, so a killed run never leaves the folder
// locked). A second writer fails at once with a message naming the holder's pid.
#include <filesystem>

namespace lisar {

class OutputLock {
 public:
  // Creates dir when missing. Throws lisar::Error naming the folder when another process holds it.
  explicit OutputLock(const std::filesystem::path& dir);
  ~OutputLock();
  OutputLock(const OutputLock&) = delete;
  OutputLock& operator=(const OutputLock&) = delete;

 private:
  int fd_ = -1;
};

}  // namespace lisar
