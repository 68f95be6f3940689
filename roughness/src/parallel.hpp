#pragma once
// A minimal parallel loop for the roughness stage: the machine has few cores, work is split
// into blocks taken from a shared counter (regions differ in size).
#include <algorithm>
#include <atomic>
#include <cstddef>
#include <exception>
#include <mutex>
#include <thread>
#include <vector>

namespace lisar::roughness::detail {

inline int threadCount(int requested) {
  if (requested > 0) return requested;
  return std::max(1u, std::thread::hardware_concurrency());
}

// Calls body(begin, end, worker) over [0, n) in blocks; the first exception is rethrown.
template <class Body>
void parallelFor(std::size_t n, int threads, std::size_t block, Body&& body) {
  threads = std::max(1, std::min<int>(threads, int((n + block - 1) / std::max<std::size_t>(block, 1))));
  if (threads <= 1) {
    if (n > 0) body(std::size_t(0), n, 0);
    return;
  }
  std::atomic<std::size_t> next{0};
  std::exception_ptr error;
  std::mutex errorMutex;
  auto run = [&](int worker) {
    try {
      for (;;) {
        const std::size_t begin = next.fetch_add(block);
        if (begin >= n) break;
        body(begin, std::min(n, begin + block), worker);
      }
    } catch (...) {
      std::lock_guard lock(errorMutex);
      if (!error) error = std::current_exception();
      next = n;
    }
  };
  std::vector<std::thread> pool;
  for (int t = 1; t < threads; ++t) pool.emplace_back(run, t);
  run(0);
  for (auto& t : pool) t.join();
  if (error) std::rethrow_exception(error);
}

}  // namespace lisar::roughness::detail
