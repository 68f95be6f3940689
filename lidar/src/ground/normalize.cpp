// Height above ground (see normalize.hpp).
#include "lisar/lidar/normalize.hpp"

#include <atomic>
#include <cmath>

#include "../parallel_rows.hpp"

#include "lisar/core/error.hpp"

namespace lisar {

std::optional<double> groundHeightAt(const RasterF& dtm, double x, double y) {
  if (auto v = sampleBilinear(dtm, x, y)) return v;
  const double fc = dtm.transform.colOf(x), fr = dtm.transform.rowOf(y);
  if (!(fc >= 0 && fr >= 0 && fc < dtm.cols && fr < dtm.rows)) return std::nullopt;
  const float v = dtm.at(int(fc), int(fr));
  if (dtm.isNodata(v)) return std::nullopt;
  return double(v);
}

NormalizeResult normalizeHeights(PointCloud& cloud, const RasterF& dtm,
                                 const NormalizeOptions& options) {
  if (dtm.cols <= 0 || dtm.rows <= 0) throw Error("normalize: the DTM is empty");
  if (!(dtm.transform.t[2] == 0 && dtm.transform.t[4] == 0))
    throw Error("normalize: the DTM is rotated (only north-up rasters are supported)");
  const double v2m = cloud.crs.verticalToMetre();
  const std::size_t n = cloud.size();
  NormalizeResult result;
  result.points = n;
  ExtraDimension* hag = cloud.findExtra("HeightAboveGround");
  if (!hag) {
    cloud.extra.push_back({});
    hag = &cloud.extra.back();
  }
  hag->name = "HeightAboveGround";
  hag->description = "height above ground (m)";
  hag->lasType = 9;
  hag->noData = kHeightAboveGroundNodata;
  hag->values.assign(n, kHeightAboveGroundNodata);
  std::vector<std::uint8_t> keep;
  if (options.replaceZ) keep.assign(n, 1);
  std::atomic<std::size_t> without{0};
  double* values = hag->values.data();
  detail::parallelBlocks(n, options.threads, 1 << 15, [&](std::size_t b, std::size_t e) {
    std::size_t missing = 0;
    for (std::size_t i = b; i < e; ++i) {
      const std::optional<double> g = groundHeightAt(dtm, cloud.x[i], cloud.y[i]);
      if (!g || !std::isfinite(cloud.z[i])) {
        ++missing;
        if (options.replaceZ) keep[i] = 0;
        continue;
      }
      const double dz = cloud.z[i] - *g;
      values[i] = dz * v2m;
      if (options.replaceZ) cloud.z[i] = dz;
    }
    without += missing;
  });
  result.withoutGround = without;
  if (options.replaceZ && result.withoutGround) {
    // Compact every attribute array in place, keeping order.
    auto compact = [&](auto& v) {
      if (v.size() != n) return;
      std::size_t j = 0;
      for (std::size_t i = 0; i < n; ++i)
        if (keep[i]) v[j++] = v[i];
      v.resize(j);
    };
    compact(cloud.x), compact(cloud.y), compact(cloud.z), compact(cloud.intensity);
    compact(cloud.returnNumber), compact(cloud.numberOfReturns), compact(cloud.classification);
    compact(cloud.gpsTime), compact(cloud.scanAngleDeg), compact(cloud.userData);
    compact(cloud.pointSourceId), compact(cloud.red), compact(cloud.green), compact(cloud.blue);
    for (auto& e : cloud.extra) compact(e.values);
    result.removed = result.withoutGround;
  }
  return result;
}

LasWriteOptions sameQuantisation(const LasHeaderInfo& header) {
  LasWriteOptions o;
  if (header.scale[0] > 0 && header.scale[1] > 0 && header.scale[2] > 0) {
    for (int a = 0; a < 3; ++a) o.scale[a] = header.scale[a];
    o.offset = std::array<double, 3>{header.offset[0], header.offset[1], header.offset[2]};
  }
  return o;
}

NormalizeResult normalizeLasFile(const std::filesystem::path& in, const RasterF& dtm,
                                 const std::filesystem::path& out,
                                 const NormalizeOptions& options, const ReadOptions& read,
                                 std::size_t chunkPoints) {
  if (dtm.cols <= 0 || dtm.rows <= 0) throw Error("normalize: the DTM is empty");
  NormalizeResult total;
  LasHeaderInfo header;
  std::optional<LasStreamWriter> writer;
  PointCloud work;
  readLasChunked(
      in, chunkPoints,
      [&](const PointCloud& chunk) {
        work = chunk;
        const NormalizeResult r = normalizeHeights(work, dtm, options);
        total.points += r.points;
        total.withoutGround += r.withoutGround;
        total.removed += r.removed;
        if (!writer) {
          writer.emplace(out, work, sameQuantisation(header));
        }
        writer->append(work);
      },
      read, &header);
  if (!writer) {  // no points: the in-memory path writes the (empty) file with its layout
    PointCloud cloud = readPointCloud(in, read);
    total = normalizeHeights(cloud, dtm, options);
    writeLas(out, cloud);
    return total;
  }
  writer->finish();
  return total;
}

}  // namespace lisar
