// LAS read throughput and peak memory on a generated 20-million-point LAS 1.4 file (point format
// 6, 30-byte records, 600 MB), one core. Usage: bench_las_read [POINTS] [FILE]
// (default 20000000 points in /tmp/lisar_bench_las_read.las; the file is removed at the end).
//
// Rows (median of 3 runs each, file in the page cache after the first):
//   raw fread of the point bytes (baseline: the I/O floor, no decoding),
//   readPointCloud (whole cloud in memory),
//   readLasChunked with 1 M-point chunks (bounded memory).
// Peak RSS per row: VmHWM after resetting it (/proc/self/clear_refs = 5) before the row.
// References: LAStools ~8.5 M points/s, PDAL ~2.6 M points/s (PDAL issue 726); goal >= 20 M/s.
#include <algorithm>
#include <chrono>
#include <ctime>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <functional>
#include <string>
#include <vector>

#include "lisar/lidar/io.hpp"
#include "bench_support.hpp"
using lisar::bench::cpuSeconds;

namespace {

using Clock = std::chrono::steady_clock;

void resetPeakRss() {
  std::ofstream("/proc/self/clear_refs") << "5";
}
double peakRssMiB() {
  std::ifstream status("/proc/self/status");
  std::string line;
  while (std::getline(status, line))
    if (line.rfind("VmHWM:", 0) == 0) return std::stod(line.substr(6)) / 1024.0;
  return 0;
}

// 1 M distinct points written by writeLas, then the records repeated to the requested count
// (the header count and by-return counts patched), so generation needs little memory.
void generate(const std::string& path, std::uint64_t points) {
  const std::size_t block = 1000000;
  lisar::PointCloud c;
  c.resize(block);
  c.enableAllAttributes();
  std::uint64_t s = 42;
  auto next = [&s] {
    s = s * 6364136223846793005ULL + 1442695040888963407ULL;
    return s >> 33;
  };
  for (std::size_t i = 0; i < block; ++i) {
    c.x[i] = 500000 + (next() % 1000000) * 0.001;
    c.y[i] = 5400000 + (next() % 1000000) * 0.001;
    c.z[i] = 100 + (next() % 50000) * 0.001;
    c.intensity[i] = static_cast<std::uint16_t>(next());
    c.numberOfReturns[i] = static_cast<std::uint8_t>(1 + next() % 4);
    c.returnNumber[i] = static_cast<std::uint8_t>(1 + next() % c.numberOfReturns[i]);
    c.classification[i] = static_cast<std::uint8_t>(next() % 7);
    c.gpsTime[i] = 1e8 + i * 1e-5;
  }
  c.crs = lisar::Crs::fromEpsg(32632);
  const std::string seed = path + ".seed.las";
  lisar::writeLas(seed, c);
  std::ifstream in(seed, std::ios::binary);
  std::string bytes((std::istreambuf_iterator<char>(in)), {});
  std::remove(seed.c_str());
  std::uint32_t offset;
  std::memcpy(&offset, bytes.data() + 96, 4);
  std::uint64_t byReturn[15];
  std::memcpy(byReturn, bytes.data() + 255, sizeof byReturn);
  const std::uint64_t copies = (points + block - 1) / block;
  for (auto& r : byReturn) r *= copies;
  const std::uint64_t total = copies * block;
  std::memcpy(bytes.data() + 247, &total, 8);
  std::memcpy(bytes.data() + 255, byReturn, sizeof byReturn);
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out.write(bytes.data(), offset);
  for (std::uint64_t k = 0; k < copies; ++k)
    out.write(bytes.data() + offset, static_cast<std::streamsize>(bytes.size() - offset));
}


struct Row {
  std::string name;
  double medianSeconds = 0, medianCpuSeconds = 0, peakMiB = 0;
};

Row measure(const std::string& name, const std::function<void()>& run) {
  std::vector<double> seconds, cpu;
  double peak = 0;
  for (int r = 0; r < 3; ++r) {
    resetPeakRss();
    const auto t0 = Clock::now();
    const double c0 = cpuSeconds();
    run();
    cpu.push_back(cpuSeconds() - c0);
    seconds.push_back(std::chrono::duration<double>(Clock::now() - t0).count());
    peak = std::max(peak, peakRssMiB());
  }
  std::sort(seconds.begin(), seconds.end());
  std::sort(cpu.begin(), cpu.end());
  return {name, seconds[1], cpu[1], peak};
}

}  // namespace

int main(int argc, char** argv) {
  const std::uint64_t points = argc > 1 ? std::stoull(argv[1]) : 20000000ULL;
  const std::string path = argc > 2 ? argv[2] : "/tmp/lisar_bench_las_read.las";
  std::printf("generating %llu points in %s ...\n", static_cast<unsigned long long>(points),
              path.c_str());
  generate(path, points);
  const lisar::LasHeaderInfo header = lisar::readLasHeader(path);
  const std::uint64_t n = header.pointCount;
  const std::uint64_t recordBytes = n * header.pointRecordLength;

  volatile double sink = 0;
  std::vector<Row> rows;
  rows.push_back(measure("raw fread of the point bytes (baseline)", [&] {
    std::FILE* f = std::fopen(path.c_str(), "rb");
    std::vector<char> buffer(1 << 22);
    std::fseek(f, static_cast<long>(header.offsetToPoints), SEEK_SET);
    std::uint64_t left = recordBytes;
    while (left) {
      const std::size_t got = std::fread(buffer.data(), 1, std::min<std::uint64_t>(left, buffer.size()), f);
      if (got == 0) break;
      sink = sink + buffer[got - 1];
      left -= got;
    }
    std::fclose(f);
  }));
  rows.push_back(measure("readPointCloud (whole cloud)", [&] {
    const lisar::PointCloud c = lisar::readPointCloud(path);
    sink = sink + c.x.back();
  }));
  rows.push_back(measure("readLasChunked (1 M-point chunks)", [&] {
    lisar::readLasChunked(path, 1 << 20, [&](const lisar::PointCloud& c) { sink = sink + c.z[0]; });
  }));

  std::printf("\nLAS read, %llu points of %d bytes (point format %d), one thread\n",
              static_cast<unsigned long long>(n), header.pointRecordLength, header.pointFormat);
  // Wall time and CPU time (user + system of this process): on a shared machine the CPU time
  // is what one core costs; on an idle machine the two agree.
  std::printf("%-40s %9s %11s %9s %11s %8s %13s\n", "variant", "wall s", "M pts/s", "cpu s",
              "M pts/cpu-s", "vs raw", "peak RSS MiB");
  for (const auto& r : rows)
    std::printf("%-40s %9.3f %11.1f %9.3f %11.1f %8.2f %13.0f\n", r.name.c_str(),
                r.medianSeconds, n / r.medianSeconds / 1e6, r.medianCpuSeconds,
                n / r.medianCpuSeconds / 1e6, rows[0].medianSeconds / r.medianSeconds,
                r.peakMiB);
  std::remove(path.c_str());
  return 0;
}
