#pragma once
// SIGINT and SIGTERM: the temporaries of the outputs being written (AtomicOutput registers each)
// are removed, a line says so, and the process exits 130 (SIGINT) or 143 (SIGTERM), the shell's
// codes for a signal. Finished outputs are never touched: each is complete or absent.
namespace lisar {

// Installs the handlers (once; later calls do nothing).
void installInterruptCleanup();

namespace detail {
// A path to remove on interrupt; returns its slot (-1 when the registry is full: the file is
// then only removed by the next run's stale-temporary sweep).
int registerTemporary(const char* path);
void unregisterTemporary(int slot);
}  // namespace detail

}  // namespace lisar
