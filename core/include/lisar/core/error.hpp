#pragma once
// User errors (bad files, bad options) are lisar::Error and reach the user as one line.
// Internal invariants use LISAR_CHECK, which names the source location: a failed CHECK is a bug.
#include <sstream>
#include <stdexcept>
#include <string>

namespace lisar {

class Error : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// Builds a message from streamable parts: throw Error(concat(path, ": offset ", off, ": ..."))
template <class... Parts>
std::string concat(const Parts&... parts) {
  std::ostringstream out;
  (out << ... << parts);
  return out.str();
}

[[noreturn]] void checkFailed(const char* expr, const char* file, int line, const std::string& msg);

}  // namespace lisar

#define LISAR_CHECK(cond)                                          \
  do {                                                             \
    if (!(cond)) ::lisar::checkFailed(#cond, __FILE__, __LINE__, ""); \
  } while (0)
#define LISAR_CHECK_MSG(cond, msg)                                    \
  do {                                                                \
    if (!(cond)) ::lisar::checkFailed(#cond, __FILE__, __LINE__, msg); \
  } while (0)
