#ifndef FACEWORK_CORE_ERROR_H_
#define FACEWORK_CORE_ERROR_H_

#include <stdexcept>
#include <string>

#include "core/strings.h"

namespace facework {

// A problem with something the user gave us: a file, an option, a label, a
// session. The message is one line that names the thing, the place and what
// was expected, e.g.
//   session.json: /cameras/1/fps: expected a number > 0, got 0
// The CLI prints it and exits with status 1; the GUI shows it in a dialog.
class Error : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// A broken invariant inside facework: a bug, never the user's fault. Thrown by
// FACEWORK_CHECK*. The CLI exits with status 2 on it. Libraries never abort.
class InternalError : public std::logic_error {
 public:
  using std::logic_error::logic_error;
};

// Thrown from inside a long job when the user asked to cancel it.
class Cancelled : public std::runtime_error {
 public:
  Cancelled() : std::runtime_error("cancelled") {}
};

namespace internal {
[[noreturn]] void ThrowCheckFailure(const char* file, int line, const char* condition,
                                    const std::string& message);
}  // namespace internal

}  // namespace facework

// Invariant checks that throw facework::InternalError instead of aborting.
#define FACEWORK_CHECK(condition)                                                \
  do {                                                                           \
    if (!(condition)) {                                                          \
      ::facework::internal::ThrowCheckFailure(__FILE__, __LINE__, #condition, ""); \
    }                                                                            \
  } while (false)

// As FACEWORK_CHECK, with extra context: FACEWORK_CHECK_MSG(n > 0, "n=", n).
#define FACEWORK_CHECK_MSG(condition, ...)                                    \
  do {                                                                        \
    if (!(condition)) {                                                       \
      ::facework::internal::ThrowCheckFailure(__FILE__, __LINE__, #condition, \
                                              ::facework::StrCat(__VA_ARGS__)); \
    }                                                                         \
  } while (false)

#define FACEWORK_CHECK_OP_(a, op, b)                                                  \
  do {                                                                                \
    const auto& facework_check_a_ = (a);                                              \
    const auto& facework_check_b_ = (b);                                              \
    if (!(facework_check_a_ op facework_check_b_)) {                                  \
      ::facework::internal::ThrowCheckFailure(                                        \
          __FILE__, __LINE__, #a " " #op " " #b,                                      \
          ::facework::StrCat("(", facework_check_a_, " vs ", facework_check_b_, ")")); \
    }                                                                                 \
  } while (false)

#define FACEWORK_CHECK_EQ(a, b) FACEWORK_CHECK_OP_(a, ==, b)
#define FACEWORK_CHECK_NE(a, b) FACEWORK_CHECK_OP_(a, !=, b)
#define FACEWORK_CHECK_LT(a, b) FACEWORK_CHECK_OP_(a, <, b)
#define FACEWORK_CHECK_LE(a, b) FACEWORK_CHECK_OP_(a, <=, b)
#define FACEWORK_CHECK_GT(a, b) FACEWORK_CHECK_OP_(a, >, b)
#define FACEWORK_CHECK_GE(a, b) FACEWORK_CHECK_OP_(a, >=, b)

#endif  // FACEWORK_CORE_ERROR_H_
