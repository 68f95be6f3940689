#include "lisar/core/progress.hpp"

#include <unistd.h>

#include <cstdio>
#include <cstdlib>

namespace lisar {

namespace {
bool gQuiet = std::getenv("LISAR_QUIET") != nullptr;
}

void Progress::setQuiet(bool quiet) { gQuiet = quiet; }

Progress::Progress(std::string label, std::uint64_t total)
    : label_(std::move(label)),
      total_(total),
      tty_(::isatty(2) != 0),
      start_(std::chrono::steady_clock::now()) {}

Progress::~Progress() { finish(); }

void Progress::update(std::uint64_t done) {
  done_ = done > total_ ? total_ : done;
  draw(false);
}

void Progress::finish() {
  if (finished_) return;
  done_ = total_;
  draw(true);
  if (!gQuiet && tty_) std::fputc('\n', stderr);
  finished_ = true;
}

void Progress::draw(bool force) {
  if (gQuiet) return;
  const int permille = total_ ? static_cast<int>(1000 * done_ / total_) : 1000;
  const int step = tty_ ? 5 : 100;
  if (!force && permille / step == lastPermille_ / step) return;
  if (force && permille == lastPermille_) return;
  lastPermille_ = permille;
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
  const double eta = permille > 0 ? seconds * (1000.0 - permille) / permille : 0.0;
  constexpr int width = 30;
  const int filled = permille * width / 1000;
  std::string bar(filled, '#');
  bar.resize(width, '.');
  std::fprintf(stderr, "%s%-14s [%s] %5.1f%%  %.1fs elapsed, %.1fs left%s", tty_ ? "\r" : "",
               label_.c_str(), bar.c_str(), permille / 10.0, seconds, eta, tty_ ? "" : "\n");
  std::fflush(stderr);
}

}  // namespace lisar
