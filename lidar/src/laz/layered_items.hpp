#pragma once
// Private: the layered chunked compressor (3) for LAS 1.4 point formats 6-10.
#include <vector>

#include "arithmetic.hpp"
#include "laz.hpp"

namespace lisar::laz {

class LayeredCodec {
 public:
  explicit LayeredCodec(const std::vector<LaszipItem>& items) : items_(items) {}
  std::size_t decode(const std::uint8_t*, std::size_t, std::size_t, std::uint8_t*, std::size_t) {
    throw StreamError("layered compression is not implemented yet");
  }
  void encode(const std::uint8_t*, std::size_t, std::size_t, std::vector<std::uint8_t>&) {
    throw StreamError("layered compression is not implemented yet");
  }

 private:
  std::vector<LaszipItem> items_;
};

}  // namespace lisar::laz
