#pragma once
// Small helpers of the renderer: fixed row-range parallelism (deterministic: each range is
// processed in the serial order, ranges never share an output cell) and large zeroed buffers
// backed by transparent huge pages where the kernel allows it (fewer first-touch faults).
#include <sys/mman.h>

#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <exception>
#include <thread>
#include <utility>
#include <vector>

namespace lisar::detail {

inline void adviseHugePages(void* data, std::size_t bytes) {
  constexpr std::uintptr_t kHuge = std::uintptr_t(2) << 20;
  if (bytes < 2 * kHuge) return;
  const auto p = reinterpret_cast<std::uintptr_t>(data);
  const std::uintptr_t b = (p + kHuge - 1) & ~(kHuge - 1), e = (p + bytes) & ~(kHuge - 1);
  if (e > b) madvise(reinterpret_cast<void*>(b), e - b, MADV_HUGEPAGE);  // a hint: errors ignored
}

// v = n copies of value, in fresh memory advised for huge pages before it is first touched.
template <class T>
void assignFresh(std::vector<T>& v, std::size_t n, T value) {
  std::vector<T> fresh;
  fresh.reserve(n);
  adviseHugePages(fresh.data(), n * sizeof(T));
  fresh.resize(n, value);
  v.swap(fresh);
}

// fn(chunk, begin, end) over `chunks` contiguous ranges of [0, n) whose boundaries are multiples
// of `align`; chunk 0 runs on the calling thread. The first exception is rethrown.
template <class Fn>
void parallelRanges(int chunks, std::size_t n, std::size_t align, Fn&& fn) {
  align = std::max<std::size_t>(1, align);
  const std::size_t units = (n + align - 1) / align;
  chunks = int(std::max<std::size_t>(
      1, std::min<std::size_t>(std::size_t(std::max(1, chunks)), std::max<std::size_t>(1, units))));
  auto bound = [&](int c) {
    return std::min(n, units * std::size_t(c) / std::size_t(chunks) * align);
  };
  if (chunks == 1) {
    fn(0, std::size_t(0), n);
    return;
  }
  std::vector<std::exception_ptr> errors(static_cast<std::size_t>(chunks));
  std::vector<std::thread> threads;
  for (int c = 1; c < chunks; ++c)
    threads.emplace_back([&, c] {
      try {
        fn(c, bound(c), bound(c + 1));
      } catch (...) {
        errors[std::size_t(c)] = std::current_exception();
      }
    });
  try {
    fn(0, bound(0), bound(1));
  } catch (...) {
    errors[0] = std::current_exception();
  }
  for (auto& t : threads) t.join();
  for (auto& e : errors)
    if (e) std::rethrow_exception(e);
}

// fn on a thread of its own when `async`, else at once; join() waits and rethrows.
class Background {
 public:
  template <class Fn>
  Background(bool async, Fn&& fn) {
    if (!async) {
      fn();
      return;
    }
    thread_ = std::thread([this, fn = std::forward<Fn>(fn)]() mutable {
      try {
        fn();
      } catch (...) {
        error_ = std::current_exception();
      }
    });
  }
  Background(const Background&) = delete;
  Background& operator=(const Background&) = delete;
  ~Background() {
    if (thread_.joinable()) thread_.join();
  }
  void join() {
    if (thread_.joinable()) thread_.join();
    if (error_) std::rethrow_exception(std::exchange(error_, nullptr));
  }

 private:
  std::thread thread_;
  std::exception_ptr error_;
};

}  // namespace lisar::detail
