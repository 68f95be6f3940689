#include "lisar/core/error.hpp"

#include <cstdio>
#include <cstdlib>

namespace lisar {

void checkFailed(const char* expr, const char* file, int line, const std::string& msg) {
  std::fprintf(stderr, "lisar: internal error: CHECK(%s) failed at %s:%d %s\n", expr, file, line,
               msg.c_str());
  std::abort();
}

}  // namespace lisar
