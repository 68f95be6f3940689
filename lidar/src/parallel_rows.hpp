#pragma once
// The lidar module's parallel loop (defined in synth/raycast.cpp, shared with the synthetic
// city): rows (or blocks) are taken from a shared counter by up to `threads` threads (0: all
// cores); the first exception is rethrown. Callers make each row's work independent of the
// others, so results never depend on the thread count.
#include <algorithm>
#include <cstddef>
#include <functional>

namespace lisar::synth {
int threadCount(int requested);
void parallelRows(int rows, int threads, const std::function<void(int row)>& fn);
}  // namespace lisar::synth

namespace lisar::detail {

// fn(begin, end) over [0, n) in blocks of `block` items.
inline void parallelBlocks(std::size_t n, int threads, std::size_t block,
                           const std::function<void(std::size_t, std::size_t)>& fn) {
  const std::size_t blocks = (n + block - 1) / block;
  if (blocks <= 1) {
    if (n) fn(0, n);
    return;
  }
  synth::parallelRows(int(blocks), threads, [&](int b) {
    const std::size_t begin = std::size_t(b) * block;
    fn(begin, std::min(n, begin + block));
  });
}

}  // namespace lisar::detail
