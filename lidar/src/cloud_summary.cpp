#include "lisar/lidar/cloud_summary.hpp"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <fstream>
#include <limits>
#include <string_view>

namespace lisar {
namespace {

constexpr std::size_t kSummaryChunk = 1 << 20;

struct Accumulator {
  CloudSummary& s;
  std::array<double, 3> lo{std::numeric_limits<double>::infinity(),
                           std::numeric_limits<double>::infinity(),
                           std::numeric_limits<double>::infinity()};
  std::array<double, 3> hi{-lo[0], -lo[1], -lo[2]};
  double gpsLo = std::numeric_limits<double>::infinity(), gpsHi = -gpsLo;
  // Counts per byte value in flat arrays (a map lookup per point would dominate).
  std::array<std::uint64_t, 256> rn{}, nr{}, cls{};
  bool anyReturns = false, anyClasses = false, anyGps = false;
  const LasHeaderInfo* header = nullptr;  // for the outside-bounds count

  void add(const PointCloud& c) {
    const std::vector<double>* axes[3] = {&c.x, &c.y, &c.z};
    for (int a = 0; a < 3; ++a) {
      const auto [mn, mx] = std::minmax_element(axes[a]->begin(), axes[a]->end());
      if (mn == axes[a]->end()) continue;
      lo[a] = std::min(lo[a], *mn);
      hi[a] = std::max(hi[a], *mx);
    }
    if (!c.returnNumber.empty()) {
      anyReturns = true;
      for (auto v : c.returnNumber) ++rn[v];
    }
    if (!c.numberOfReturns.empty())
      for (auto v : c.numberOfReturns) ++nr[v];
    if (c.hasReturns())
      for (std::size_t i = 0; i < c.size(); ++i)
        s.badReturnNumbers += c.returnNumber[i] == 0 || c.returnNumber[i] > c.numberOfReturns[i];
    if (header) {
      double lo3[3], hi3[3];
      for (int a = 0; a < 3; ++a) {
        lo3[a] = header->min[a] - 0.5 * std::abs(header->scale[a]);
        hi3[a] = header->max[a] + 0.5 * std::abs(header->scale[a]);
      }
      for (std::size_t i = 0; i < c.size(); ++i)
        s.outsideHeaderBounds += c.x[i] < lo3[0] || c.x[i] > hi3[0] || c.y[i] < lo3[1] ||
                                 c.y[i] > hi3[1] || c.z[i] < lo3[2] || c.z[i] > hi3[2];
    }
    if (!c.classification.empty()) {
      anyClasses = true;
      for (auto v : c.classification) ++cls[v];
    }
    if (!c.gpsTime.empty()) {
      anyGps = true;
      const auto [mn, mx] = std::minmax_element(c.gpsTime.begin(), c.gpsTime.end());
      gpsLo = std::min(gpsLo, *mn);
      gpsHi = std::max(gpsHi, *mx);
    }
    s.pointCount += c.size();
    if (s.extraDimensions.empty())
      for (const auto& e : c.extra) s.extraDimensions.push_back(e.name);
  }

  void finish() {
    auto toMap = [](const std::array<std::uint64_t, 256>& counts) {
      std::map<int, std::uint64_t> m;
      for (int v = 0; v < 256; ++v)
        if (counts[v]) m[v] = counts[v];
      return m;
    };
    if (anyReturns) {
      s.returnNumbers = toMap(rn);
      s.numberOfReturns = toMap(nr);
    }
    if (anyClasses) s.classes = toMap(cls);
    if (anyGps && s.pointCount) s.gpsTimeRange = std::array<double, 2>{gpsLo, gpsHi};
    if (s.pointCount == 0) return;
    s.min = lo;
    s.max = hi;
    if (s.crs.isGeographic()) return;  // degrees: no metre bounds or area
    const double h = s.crs.horizontalToMetre(), v = s.crs.verticalToMetre();
    s.minMetres = std::array<double, 3>{lo[0] * h, lo[1] * h, lo[2] * v};
    s.maxMetres = std::array<double, 3>{hi[0] * h, hi[1] * h, hi[2] * v};
    const double area = (hi[0] - lo[0]) * h * (hi[1] - lo[1]) * h;
    if (area > 0) {
      s.areaM2 = area;
      s.densityPerM2 = static_cast<double>(s.pointCount) / area;
    }
  }
};

bool startsWithLasf(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  char sig[4] = {};
  in.read(sig, 4);
  return in.gcount() == 4 && std::string_view(sig, 4) == "LASF";
}

}  // namespace

CloudSummary summarizePointCloud(const std::filesystem::path& path, const ReadOptions& options) {
  CloudSummary s;
  s.path = path;
  Accumulator acc{s};
  if (startsWithLasf(path)) {
    LasHeaderInfo header = readLasHeader(path, options);
    acc.header = &header;
    bool crsSeen = false;
    readLasChunked(path, kSummaryChunk, [&](const PointCloud& chunk) {
      if (!crsSeen) {
        s.crs = chunk.crs;
        crsSeen = true;
      }
      acc.add(chunk);
    }, options, &header);
    s.format = header.compressor ? "LAZ" : "LAS";
    s.crsSource = header.crsSource;
    if (!crsSeen) {  // no points: the CRS still comes from the header records
      s.crs = readPointCloud(path, options).crs;
    }
    s.lasHeader = header;
  } else {
    // readPointCloud decides the format (and gives the LAZ / unknown-format errors).
    const PointCloud cloud = readPointCloud(path, options);
    s.format = cloud.sourceFormat;
    s.crs = cloud.crs;
    s.crsSource = cloud.crs.empty() ? "none" : "--crs";
    acc.add(cloud);
  }
  acc.finish();
  return s;
}

}  // namespace lisar
