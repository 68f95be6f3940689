#include "lisar/core/output_lock.hpp"

#include <fcntl.h>
#include <sys/file.h>
#include <unistd.h>

#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <string>

#include "lisar/core/atomic_file.hpp"
#include "lisar/core/error.hpp"

namespace lisar {

OutputLock::OutputLock(const std::filesystem::path& dir) {
  ensureDirectory(dir);
  const std::filesystem::path file = dir / ".lisar.lock";
  fd_ = ::open(file.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
  if (fd_ < 0)
    throw Error(concat(dir.string(), ": cannot lock the output folder: ", std::strerror(errno)));
  if (::flock(fd_, LOCK_EX | LOCK_NB) != 0) {
    const int err = errno;
    char text[32] = {};
    const ssize_t n = ::pread(fd_, text, sizeof text - 1, 0);
    ::close(fd_);
    fd_ = -1;
    if (err == EWOULDBLOCK) {
      const std::string holder =
          n > 0 ? concat(" (pid ", std::strtol(text, nullptr, 10), ")") : std::string();
      throw Error(concat(dir.string(), ": another lisar", holder,
                         " is writing this output folder; wait for it to finish or use another "
                         "output folder"));
    }
    throw Error(concat(dir.string(), ": cannot lock the output folder: ", std::strerror(err)));
  }
  const std::string pid = std::to_string(::getpid()) + "\n";
  if (::ftruncate(fd_, 0) == 0) {
    const ssize_t ignored = ::pwrite(fd_, pid.data(), pid.size(), 0);
    (void)ignored;  // the pid is only for the message of a second writer
  }
}

OutputLock::~OutputLock() {
  if (fd_ >= 0) ::close(fd_);  // releases the flock
}

}  // namespace lisar
