// libFuzzer target for the PCD and PLY point-cloud readers and the PLY mesh reader (issue 20):
// every input must read or fail with lisar::Error. A header whose counts lie (POINTS -5 reached
// vector::_M_default_append before) must be an error naming the file, never a library exception
// or an allocation beyond what the file can hold. The input is written to a .pcd and a .ply file
// (the readers pick the format by extension). Run: build-fuzz/fuzz/fuzz_pcl_readers
// fuzz/corpus/pcl -rss_limit_mb=1024. Crashes found stay in fuzz/regressions/pcl/ (PCL 1.13
// dereferenced null on a PCD header without DATA and on an unknown header line: now refused by
// lidar/src/pcl_header_check.cpp; tests/e2e/faults_test.cpp reads both).
#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <fstream>
#include <string>

#include "lisar/core/error.hpp"
#include "lisar/lidar/io.hpp"
#include "lisar/mesh/ply_io.hpp"

namespace {
std::string scratch(const char* ext) {
  return "/dev/shm/fuzz_pcl_" + std::to_string(::getpid()) + ext;
}
}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static const std::string pcd = scratch(".pcd"), ply = scratch(".ply");
  for (const std::string* path : {&pcd, &ply}) {
    {
      std::ofstream out(*path, std::ios::binary | std::ios::trunc);
      out.write(reinterpret_cast<const char*>(data), static_cast<std::streamsize>(size));
    }
    try {
      lisar::readPointCloud(*path);
    } catch (const lisar::Error&) {
    }
  }
  try {
    lisar::readPly(ply);  // the mesh reader
  } catch (const lisar::Error&) {
  }
  return 0;
}
