#pragma once
// A progress bar on stderr for long work. Draws in place on a terminal; elsewhere (CI logs) it
// prints a line every 10%. Silent when LISAR_QUIET is set or quiet(true) was called.
#include <chrono>
#include <cstdint>
#include <string>

namespace lisar {

class Progress {
 public:
  Progress(std::string label, std::uint64_t total);
  ~Progress();
  void add(std::uint64_t n = 1) { update(done_ + n); }
  void update(std::uint64_t done);
  void finish();
  static void setQuiet(bool quiet);

 private:
  void draw(bool force);
  std::string label_;
  std::uint64_t total_;
  std::uint64_t done_ = 0;
  int lastPermille_ = -1;
  bool finished_ = false;
  bool tty_;
  std::chrono::steady_clock::time_point start_;
};

}  // namespace lisar
