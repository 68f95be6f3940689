#include "lisar/core/interrupt.hpp"

#include <signal.h>
#include <unistd.h>

#include <atomic>
#include <cstdlib>
#include <cstring>

namespace lisar {

namespace {

// Fixed slots of malloc'ed paths: the handler may only read them and call unlink/write/_exit
// (async-signal-safe); registering and unregistering are lock-free.
constexpr int kSlots = 1024;
std::atomic<char*> slots[kSlots];

void writeText(const char* text) {
  const ssize_t ignored = ::write(STDERR_FILENO, text, std::strlen(text));
  (void)ignored;
}

extern "C" void onInterrupt(int sig) {
  int removed = 0;
  for (auto& slot : slots)
    if (char* path = slot.exchange(nullptr)) removed += ::unlink(path) == 0;
  writeText(sig == SIGINT ? "\nlisar: interrupted (SIGINT)" : "\nlisar: terminated (SIGTERM)");
  writeText(removed ? ": temporary files removed, finished outputs kept\n"
                    : ": finished outputs kept\n");
  ::_exit(128 + sig);
}

}  // namespace

void installInterruptCleanup() {
  static std::atomic<bool> installed{false};
  if (installed.exchange(true)) return;
  struct sigaction action {};
  action.sa_handler = onInterrupt;
  sigemptyset(&action.sa_mask);
  sigaddset(&action.sa_mask, SIGINT);
  sigaddset(&action.sa_mask, SIGTERM);
  sigaction(SIGINT, &action, nullptr);
  sigaction(SIGTERM, &action, nullptr);
}

namespace detail {

int registerTemporary(const char* path) {
  char* copy = ::strdup(path);
  if (!copy) return -1;
  for (int i = 0; i < kSlots; ++i) {
    char* expected = nullptr;
    if (slots[i].compare_exchange_strong(expected, copy)) return i;
  }
  std::free(copy);
  return -1;
}

void unregisterTemporary(int slot) {
  if (slot < 0 || slot >= kSlots) return;
  // The handler may have taken it already (then it is exiting and this never runs).
  std::free(slots[slot].exchange(nullptr));
}

}  // namespace detail

}  // namespace lisar
