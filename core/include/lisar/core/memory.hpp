#pragma once
// Limits in bytes against the memory there is: a stage estimates its peak before allocating and
// refuses with what it would need, what is available and which option makes it fit.
#include <cstdint>
#include <string>

namespace lisar {

// Bytes this process may still allocate: the least of MemAvailable (/proc/meminfo), the cgroup's
// memory.max - memory.current, RLIMIT_AS / RLIMIT_DATA headroom, and the environment variable
// LISAR_MEMORY_LIMIT (bytes, or with a K/M/G suffix; for tests and shared machines).
std::uint64_t availableMemoryBytes();

// "1.5 GB", "320 MB", "12 kB".
std::string formatBytes(double bytes);

// Throws lisar::Error "<what> needs about X of memory, Y is available; <hint>" when `bytes`
// exceeds the available memory (non-finite or negative estimates count as too large).
void requireMemory(double bytes, const std::string& what, const std::string& hint);

}  // namespace lisar
