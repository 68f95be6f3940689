#pragma once
// A minimal parallel loop for the roughness stage: the machine has few cores, work is split
// into blocks taken from a shared counter (regions differ in size).
#include <sys/mman.h>

#include <algorithm>
#include <atomic>
#include <cstdlib>
#include <new>
#include <cstddef>
#include <exception>
#include <mutex>
#include <thread>
#include <utility>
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

// Calls body(chunk, begin, end) for `chunks` contiguous, equal chunks of [0, n) (static: the
// same split whatever thread runs a chunk, so that per-chunk results combined in chunk order
// are independent of the thread count); the first exception is rethrown.
template <class Body>
void forChunks(std::size_t n, std::size_t chunks, int threads, Body&& body) {
  chunks = std::max<std::size_t>(1, chunks);
  parallelFor(chunks, threads, 1, [&](std::size_t b, std::size_t e, int) {
    for (std::size_t c = b; c < e; ++c) body(c, n * c / chunks, n * (c + 1) / chunks);
  });
}

// The number of static chunks for n items: enough for load balance, at least 64 K items each.
inline std::size_t chunkCount(std::size_t n, int threads) {
  return std::clamp<std::size_t>(n >> 16, 1, std::size_t(std::max(1, threads)) * 8);
}

// An allocator for the per-point arrays (tens of MB): elements are default-initialized (no
// zeroing pass before the parallel pass that writes every element), and blocks from 4 MB on
// are 2 MB-aligned and advised as transparent huge pages (a page fault per 2 MB, not per 4 KB:
// on a virtual machine the faults of a fresh 40 MB array cost more than filling it).
template <class T>
struct BigAllocator {
  using value_type = T;
  BigAllocator() = default;
  template <class U>
  BigAllocator(const BigAllocator<U>&) noexcept {}
  T* allocate(std::size_t n) {
    const std::size_t bytes = n * sizeof(T);
    constexpr std::size_t kHuge = std::size_t(2) << 20;
    void* p = nullptr;
    if (bytes >= 2 * kHuge) {
      p = std::aligned_alloc(kHuge, (bytes + kHuge - 1) / kHuge * kHuge);
      if (p) madvise(p, (bytes + kHuge - 1) / kHuge * kHuge, MADV_HUGEPAGE);
    } else {
      p = std::malloc(std::max<std::size_t>(bytes, 1));
    }
    if (!p) throw std::bad_alloc();
    return static_cast<T*>(p);
  }
  void deallocate(T* p, std::size_t) noexcept { std::free(p); }
  template <class U>
  void construct(U* p) noexcept {
    ::new (static_cast<void*>(p)) U;  // default-initialization: no zeroing
  }
  template <class U, class... Args>
  void construct(U* p, Args&&... args) {
    ::new (static_cast<void*>(p)) U(std::forward<Args>(args)...);
  }
  template <class U>
  bool operator==(const BigAllocator<U>&) const noexcept { return true; }
};
template <class T>
using BigVector = std::vector<T, BigAllocator<T>>;

}  // namespace lisar::roughness::detail
