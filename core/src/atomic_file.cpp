#include "lisar/core/atomic_file.hpp"

#include <signal.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <memory>
#include <system_error>

#include "lisar/core/error.hpp"
#include "lisar/core/interrupt.hpp"

namespace lisar {

namespace {
std::atomic<unsigned> tempCounter{0};
}

AtomicOutput::AtomicOutput(std::filesystem::path target) : target_(std::move(target)) {
  // Keep the extension last: GDAL and OpenEXR pick the format from it.
  const auto name = concat(".", target_.stem().string(), ".tmp", ::getpid(), "_", tempCounter++,
                           target_.extension().string());
  temp_ = target_.parent_path() / name;
  slot_ = detail::registerTemporary(temp_.c_str());
}

AtomicOutput::~AtomicOutput() {
  detail::unregisterTemporary(slot_);
  if (!committed_) {
    std::error_code ec;
    std::filesystem::remove(temp_, ec);
  }
}

void AtomicOutput::commit() {
  std::error_code ec;
  const auto size = std::filesystem::file_size(temp_, ec);
  if (ec) throw Error(concat(target_.string(), ": cannot write: ", ec.message()));
  if (size == 0)
    throw Error(concat(target_.string(), ": cannot write: nothing was written (disk full?)"));
  std::filesystem::rename(temp_, target_, ec);
  if (ec) throw Error(concat(target_.string(), ": cannot write: ", ec.message()));
  committed_ = true;
}

void writeFileAtomic(const std::filesystem::path& path, const std::string& bytes) {
  AtomicOutput out(path);
  {
    struct Closer {
      void operator()(std::FILE* f) const { std::fclose(f); }
    };
    std::unique_ptr<std::FILE, Closer> file(std::fopen(out.tempPath().c_str(), "wb"));
    if (!file)
      throw Error(concat(path.string(), ": cannot open for writing: ", std::strerror(errno)));
    if (std::fwrite(bytes.data(), 1, bytes.size(), file.get()) != bytes.size() ||
        std::fflush(file.get()) != 0)
      throw Error(concat(path.string(), ": write failed: ", std::strerror(errno)));
    if (std::fclose(file.release()) != 0)
      throw Error(concat(path.string(), ": write failed on close: ", std::strerror(errno)));
  }
  out.commit();
}

void ensureDirectory(const std::filesystem::path& dir) {
  if (dir.empty()) return;
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (ec || !std::filesystem::is_directory(dir))
    throw Error(concat(dir.string(), ": cannot create directory: ", ec.message()));
}

long temporaryOwnerPid(const std::string& name) {
  if (name.size() < 2 || name[0] != '.') return -1;
  const auto at = name.rfind(".tmp");
  if (at == std::string::npos || at == 0) return -1;
  std::size_t i = at + 4, digits = 0;
  long pid = 0;
  while (i < name.size() && name[i] >= '0' && name[i] <= '9' && digits < 10)
    pid = pid * 10 + (name[i++] - '0'), ++digits;
  if (digits == 0 || i >= name.size() || name[i] != '_') return -1;
  std::size_t counter = 0;
  for (++i; i < name.size() && name[i] >= '0' && name[i] <= '9'; ++i) ++counter;
  if (counter == 0 || (i < name.size() && name[i] != '.')) return -1;
  return pid;
}

StaleTemporaries removeStaleTemporaries(const std::filesystem::path& dir) {
  StaleTemporaries stale;
  std::error_code ec;
  if (!std::filesystem::is_directory(dir, ec)) return stale;
  namespace fs = std::filesystem;
  for (auto it =
           fs::recursive_directory_iterator(dir, fs::directory_options::skip_permission_denied, ec);
       !ec && it != fs::recursive_directory_iterator(); it.increment(ec)) {
    if (!it->is_regular_file(ec)) continue;
    const long pid = temporaryOwnerPid(it->path().filename().string());
    if (pid <= 0 || pid == ::getpid()) continue;
    // Alive (or another user's): keep it. ESRCH: nobody has that pid any more.
    if (::kill(static_cast<pid_t>(pid), 0) == 0 || errno != ESRCH) continue;
    const auto bytes = it->file_size(ec);
    if (fs::remove(it->path(), ec)) {
      ++stale.files;
      stale.bytes += ec ? 0 : bytes;
    }
  }
  return stale;
}

}  // namespace lisar
