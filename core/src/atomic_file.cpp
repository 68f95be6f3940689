#include "lisar/core/atomic_file.hpp"

#include <unistd.h>

#include <atomic>
#include <fstream>
#include <system_error>

#include "lisar/core/error.hpp"

namespace lisar {

namespace {
std::atomic<unsigned> tempCounter{0};
}

AtomicOutput::AtomicOutput(std::filesystem::path target) : target_(std::move(target)) {
  // Keep the extension last: GDAL and OpenEXR pick the format from it.
  const auto name = concat(".", target_.stem().string(), ".tmp", ::getpid(), "_", tempCounter++,
                           target_.extension().string());
  temp_ = target_.parent_path() / name;
}

AtomicOutput::~AtomicOutput() {
  if (!committed_) {
    std::error_code ec;
    std::filesystem::remove(temp_, ec);
  }
}

void AtomicOutput::commit() {
  std::error_code ec;
  std::filesystem::rename(temp_, target_, ec);
  if (ec) throw Error(concat(target_.string(), ": cannot write: ", ec.message()));
  committed_ = true;
}

void writeFileAtomic(const std::filesystem::path& path, const std::string& bytes) {
  AtomicOutput out(path);
  {
    std::ofstream file(out.tempPath(), std::ios::binary);
    if (!file) throw Error(concat(path.string(), ": cannot open for writing"));
    file.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
    if (!file) throw Error(concat(path.string(), ": write failed"));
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

}  // namespace lisar
