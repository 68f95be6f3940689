// Streaming ground classification of a LAS file (see classifyGroundLasFile in ground.hpp): the
// same decisions as classifyGround, taken on counts gathered in pass 1.
#include <algorithm>
#include <cmath>
#include <optional>

#include "lisar/core/error.hpp"
#include "lisar/lidar/ground.hpp"
#include "lisar/lidar/normalize.hpp"
#include "smrf_raster.hpp"

namespace lisar {

GroundFileResult classifyGroundLasFile(const std::filesystem::path& in,
                                       const std::filesystem::path& out,
                                       const GroundOptions& options, const ReadOptions& read,
                                       bool compare, std::size_t chunkPoints) {
  if (options.method == GroundMethod::Pmf)
    throw Error("ground: pmf needs the whole cloud in memory (use classifyGround)");
  GroundFileResult result;
  LasHeaderInfo header;
  std::optional<detail::SmrfRaster> raster;
  std::vector<std::uint8_t> candidates, ground;
  std::size_t classGround = 0;
  const bool maybeSmrf = options.method != GroundMethod::Class;
  // Pass 1: counts and the minimum surface.
  readLasChunked(
      in, chunkPoints,
      [&](const PointCloud& chunk) {
        candidates = groundCandidates(chunk, options.allReturns);
        result.points += chunk.size();
        result.candidates += std::size_t(std::count(candidates.begin(), candidates.end(), 1));
        if (chunk.hasClassification())
          classGround += std::size_t(std::count(chunk.classification.begin(),
                                                chunk.classification.end(), std::uint8_t(2)));
        if (!maybeSmrf) return;
        if (!raster) {
          raster.emplace(options.smrf, chunk.crs.horizontalToMetre(),
                         chunk.crs.verticalToMetre());
          // The header's bounds only pre-size the raster when the points justify its cells
          // (a lying header must not decide an allocation; the points grow it anyway).
          const double cell = options.smrf.cell / chunk.crs.horizontalToMetre();
          const double cells =
              (header.max[0] - header.min[0]) / cell * ((header.max[1] - header.min[1]) / cell);
          bool holdsChunk = true;  // and when they hold the first chunk's points
          for (std::size_t i = 0; i < chunk.size() && holdsChunk; ++i)
            holdsChunk = !(std::isfinite(chunk.x[i]) && std::isfinite(chunk.y[i])) ||
                         (chunk.x[i] >= header.min[0] && chunk.x[i] <= header.max[0] &&
                          chunk.y[i] >= header.min[1] && chunk.y[i] <= header.max[1]);
          if (holdsChunk && cells <= 16.0 * double(header.pointCount) + 1e6)
            raster->expect(header.min[0], header.min[1], header.max[0], header.max[1]);
        }
        raster->addMinimum(chunk, candidates);
      },
      read, &header);
  if (result.points == 0) throw Error("ground: the cloud has no points");
  GroundMethod method = options.method;
  if (method == GroundMethod::Auto) {
    const bool enough = classGround >= options.minClassPoints &&
                        double(classGround) >= options.minClassFraction * double(result.points);
    method = enough ? GroundMethod::Class : GroundMethod::Smrf;
  }
  result.methodUsed = method;
  const bool smrf = method == GroundMethod::Smrf;
  if (method == GroundMethod::Class && classGround == 0)
    throw Error("ground: --method class: the cloud has no class-2 (ground) points; use smrf");
  if (smrf && result.candidates == 0)
    throw Error(
        "ground: no ground candidates (no last or only returns outside the noise classes 7 "
        "and 18); try --all-returns");
  const bool filter = smrf && raster && !raster->empty();
  if (filter) {
    raster->build();
    for (int pass = 0; pass < options.smrf.meanPasses; ++pass) {
      raster->beginMean();
      readLasChunked(
          in, chunkPoints,
          [&](const PointCloud& chunk) {
            candidates = groundCandidates(chunk, options.allReturns);
            raster->classify(chunk, candidates, ground);
            raster->addMean(chunk, ground);
          },
          read);
      if (!raster->endMean()) break;
    }
  }
  // Last pass: classify and write.
  std::optional<LasStreamWriter> writer;
  PointCloud work;
  readLasChunked(
      in, chunkPoints,
      [&](const PointCloud& chunk) {
        if (smrf) {
          candidates = groundCandidates(chunk, options.allReturns);
          if (filter)
            raster->classify(chunk, candidates, ground);
          else
            ground.assign(chunk.size(), 0);
        } else {
          ground.resize(chunk.size());
          for (std::size_t i = 0; i < chunk.size(); ++i) ground[i] = chunk.classification[i] == 2;
        }
        result.groundCount += std::size_t(std::count(ground.begin(), ground.end(), 1));
        if (compare) {
          std::vector<std::uint8_t> reference(chunk.size(), 0);
          if (chunk.hasClassification())
            for (std::size_t i = 0; i < chunk.size(); ++i)
              reference[i] = chunk.classification[i] == 2;
          const GroundErrors e = compareGround(reference, ground);
          result.comparison.referenceGround += e.referenceGround;
          result.comparison.referenceObject += e.referenceObject;
          result.comparison.groundRejected += e.groundRejected;
          result.comparison.objectAccepted += e.objectAccepted;
        }
        work = chunk;
        applyGroundClasses(work, ground);
        if (!writer) writer.emplace(out, work, sameQuantisation(header));
        writer->append(work);
      },
      read);
  writer->finish();
  return result;
}

}  // namespace lisar
