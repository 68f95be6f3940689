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
//
// LAZ rows (usage: bench_las_read [POINTS] [FILE] [LAZ_POINTS], default 4 M): a scan-line
// cloud (airborne-like: neighbours close, GPS time rising, 1-4 returns) written as LAS point
// formats 1, 3 and 6, then per format, on 1 and 2 threads: encode = LAS -> LAZ (translateLasFile:
// read records, compress chunks, write), decode = readLasRecords of the LAZ (records only).
// Targets: decode >= 4 M points/s on one core, >= 1.8x that on two; encode >= 2 M points/s.
#include <algorithm>
#include <chrono>
#include <ctime>
#include <cstdio>
#include <cmath>
#include <cstring>
#include <filesystem>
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

  // ---- LAZ ----
  const std::uint64_t lazPoints = argc > 3 ? std::stoull(argv[3]) : 4000000ULL;
  lisar::PointCloud c;
  c.resize(lazPoints);
  c.enableAllAttributes();
  c.red.resize(lazPoints);
  c.green.resize(lazPoints);
  c.blue.resize(lazPoints);
  std::uint64_t s = 7;
  auto next = [&s] {
    s = s * 6364136223846793005ULL + 1442695040888963407ULL;
    return s >> 33;
  };
  for (std::size_t i = 0, pulse = 0; i < lazPoints; ++pulse) {
    const int returns = 1 + int(next() % 4 == 0 ? next() % 4 : 0);
    const double x = 500000 + double(pulse % 2000) * 0.25 + (next() % 100) * 0.001;
    const double y = 5400000 + double(pulse / 2000) * 0.5 + (next() % 100) * 0.001;
    for (int r = 1; r <= returns && i < lazPoints; ++r, ++i) {
      c.x[i] = x;
      c.y[i] = y;
      c.z[i] = 300 + std::sin(double(pulse % 2000) * 0.01) * 20 - r * 3 + (next() % 300) * 0.001;
      c.intensity[i] = std::uint16_t(200 + next() % 60);
      c.returnNumber[i] = std::uint8_t(r);
      c.numberOfReturns[i] = std::uint8_t(returns);
      c.classification[i] = std::uint8_t(r == returns ? 2 : 5);
      c.gpsTime[i] = 1e8 + double(pulse) * 1e-5;
      c.scanAngleDeg[i] = float(int(pulse % 2000) / 50 - 20);
      c.red[i] = c.green[i] = c.blue[i] = std::uint16_t(next() % 4 == 0 ? next() : 30000);
    }
  }
  c.crs = lisar::Crs::fromEpsg(32632);
  std::vector<std::pair<std::string, Row>> laz;
  for (int pf : {1, 3, 6}) {
    const std::string las = path + ".pf" + std::to_string(pf) + ".las";
    const std::string lz = path + ".pf" + std::to_string(pf) + ".laz";
    lisar::LasWriteOptions o;
    o.pointFormat = pf;
    o.versionMinor = pf >= 6 ? 4 : 2;
    lisar::writeLas(las, c, o);
    for (int threads : {1, 2}) {
      const std::string t = " (" + std::to_string(threads) + " thread" + (threads > 1 ? "s)" : ")");
      laz.push_back({"encode", measure("LAZ encode, format " + std::to_string(pf) + t,
                                       [&] { lisar::translateLasFile(las, lz, true, threads); })});
    }
    for (int threads : {1, 2}) {
      const std::string t = " (" + std::to_string(threads) + " thread" + (threads > 1 ? "s)" : ")");
      lisar::ReadOptions ro;
      ro.threads = threads;
      laz.push_back({"decode", measure("LAZ decode, format " + std::to_string(pf) + t, [&] {
                       lisar::readLasRecords(lz, 1 << 16, [&](const std::uint8_t* r, std::size_t) {
                         sink = sink + r[0];
                       }, ro);
                     })});
    }
    const double ratio = double(std::filesystem::file_size(lz)) / double(std::filesystem::file_size(las));
    std::printf("format %d: LAS %.1f MB, LAZ %.1f MB (%.1f%%)\n", pf,
                double(std::filesystem::file_size(las)) / 1e6,
                double(std::filesystem::file_size(lz)) / 1e6, 100 * ratio);
    std::remove(las.c_str());
    std::remove(lz.c_str());
  }
  std::printf("\nLAZ, %llu points (scan-line cloud), 1 and 2 threads; 'vs 1 thread' = speed-up\n",
              static_cast<unsigned long long>(lazPoints));
  std::printf("%-40s %9s %11s %9s %11s %12s %13s\n", "variant", "wall s", "M pts/s", "cpu s",
              "M pts/cpu-s", "vs 1 thread", "peak RSS MiB");
  for (std::size_t i = 0; i < laz.size(); ++i) {
    const Row& r = laz[i].second;
    const Row& one = laz[i % 2 == 0 ? i : i - 1].second;
    std::printf("%-40s %9.3f %11.2f %9.3f %11.2f %12.2f %13.0f\n", r.name.c_str(),
                r.medianSeconds, double(lazPoints) / r.medianSeconds / 1e6, r.medianCpuSeconds,
                double(lazPoints) / r.medianCpuSeconds / 1e6, one.medianSeconds / r.medianSeconds,
                r.peakMiB);
  }
  return 0;
}
