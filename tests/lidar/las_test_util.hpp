#pragma once
// Helpers for the LAS tests: byte-level file surgery (patch a header field, insert a VLR) so each
// malformed case is built from a valid file the test wrote, and the exact-message check.
#include <gtest/gtest.h>

#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <sstream>
#include <string>

#include "lisar/core/error.hpp"
#include "lisar/lidar/io.hpp"

namespace lisar::test {

inline std::string readBytes(const std::filesystem::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}
inline void writeBytes(const std::filesystem::path& p, const std::string& bytes) {
  std::ofstream out(p, std::ios::binary | std::ios::trunc);
  out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
}
template <class T>
void patch(std::string& bytes, std::size_t offset, T value) {
  std::memcpy(bytes.data() + offset, &value, sizeof value);
}
template <class T>
T peek(const std::string& bytes, std::size_t offset) {
  T v;
  std::memcpy(&v, bytes.data() + offset, sizeof v);
  return v;
}

// Inserts a VLR right after the public header (before any existing VLR) and fixes the VLR count
// and the offset to point data.
inline void insertVlr(std::string& bytes, const std::string& userId, std::uint16_t recordId,
                      const std::string& payload) {
  std::string vlr(54, '\0');
  std::memcpy(vlr.data() + 2, userId.data(), std::min<std::size_t>(16, userId.size()));
  std::memcpy(vlr.data() + 18, &recordId, 2);
  const auto length = static_cast<std::uint16_t>(payload.size());
  std::memcpy(vlr.data() + 20, &length, 2);
  vlr += payload;
  const auto headerSize = peek<std::uint16_t>(bytes, 94);
  bytes.insert(headerSize, vlr);
  patch<std::uint32_t>(bytes, 96, peek<std::uint32_t>(bytes, 96) + vlr.size());
  patch<std::uint32_t>(bytes, 100, peek<std::uint32_t>(bytes, 100) + 1);
}

// A GeoKeyDirectory payload from (key, value) pairs, all values inline.
inline std::string geoKeyDirectory(std::initializer_list<std::pair<int, int>> keys) {
  std::string out;
  auto put = [&out](int v) {
    const auto u = static_cast<std::uint16_t>(v);
    out.append(reinterpret_cast<const char*>(&u), 2);
  };
  put(1);
  put(1);
  put(0);
  put(static_cast<int>(keys.size()));
  for (const auto& [key, value] : keys) {
    put(key);
    put(0);
    put(1);
    put(value);
  }
  return out;
}

// The message of the lisar::Error that f throws ("" and a test failure when none is thrown).
inline std::string errorOf(const std::function<void()>& f) {
  try {
    f();
  } catch (const lisar::Error& e) {
    return e.what();
  }
  ADD_FAILURE() << "expected a lisar::Error";
  return "";
}

}  // namespace lisar::test
