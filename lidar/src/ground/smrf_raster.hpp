#pragma once
// Private: SMRF as a raster built from point chunks, so one implementation serves the
// in-memory filter (one chunk: the whole cloud) and the streaming one (lidar/src/ground/
// stream.cpp: pass 1 adds chunks to the minimum surface, the raster work runs once, pass 2
// classifies chunk by chunk). The grid is aligned to multiples of the cell in the cloud's
// native coordinates (column floor(x / cell), row floor(y / cell)), so the same points give
// the same cells whatever the extent of the file they come in (tiles, crops).
#include <cstdint>
#include <vector>

#include "lisar/lidar/ground.hpp"

namespace lisar::detail {

class SmrfRaster {
 public:
  SmrfRaster(const SmrfOptions& options, double horizontalToMetre, double verticalToMetre);
  // Optional: the expected extent (native units, e.g. a LAS header's bounds) so that pass 1
  // allocates once. Points outside it still work (the raster grows).
  void expect(double minX, double minY, double maxX, double maxY);
  // Pass 1: lowest candidate per cell.
  void addMinimum(const PointCloud& chunk, const std::vector<std::uint8_t>& candidates);
  bool empty() const { return used_ == 0; }
  // The raster work: inpainting, progressive opening, provisional surface, slope.
  void build();
  // Pass 2: ground[i] = 1 when candidate i lies within threshold + scalar * slope of the
  // current reference surface (the provisional surface, or the last mean pass).
  void classify(const PointCloud& chunk, const std::vector<std::uint8_t>& candidates,
                std::vector<std::uint8_t>& ground) const;
  // Mean refinement (SmrfOptions::meanPasses): beginMean, addMean for every chunk with its
  // ground of the current reference, endMean (false when no cell has ground: reference kept).
  void beginMean();
  void addMean(const PointCloud& chunk, const std::vector<std::uint8_t>& ground);
  bool endMean();

 private:
  bool usable(const PointCloud& c, const std::vector<std::uint8_t>& cand, std::size_t i) const;
  void grow(std::int64_t c0, std::int64_t r0, std::int64_t c1, std::int64_t r1);
  std::size_t cellOf(double x, double y) const;

  SmrfOptions o_;
  double h2m_, v2m_, cellNative_;
  int threads_;
  // Pass 1: window of absolute cells [c0_, c0_ + cols_) x [r0_, r0_ + rows_), native z.
  std::int64_t c0_ = 0, r0_ = 0;
  int cols_ = 0, rows_ = 0;
  std::vector<double> zmin_;
  std::int64_t minC_ = 0, minR_ = 0, maxC_ = -1, maxR_ = -1;
  double minZ_ = 0, zRef_ = 0;
  std::size_t used_ = 0;
  // After build: the candidates' cell range.
  std::int64_t gc0_ = 0, gr0_ = 0;
  int gcols_ = 0, grows_ = 0;
  std::vector<float> zMinGrid_, reference_, slope_;
  std::vector<double> meanSum_;
  std::vector<std::uint32_t> meanCount_;
};

}  // namespace lisar::detail
