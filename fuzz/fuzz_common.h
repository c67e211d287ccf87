#ifndef FACEWORK_FUZZ_FUZZ_COMMON_H_
#define FACEWORK_FUZZ_FUZZ_COMMON_H_

// Shared by the libFuzzer targets of fuzz/: each feeds arbitrary bytes to one
// parser. A facework::Error is the expected answer to bad input; anything
// else (a crash, a sanitizer report, an uncaught InternalError or
// std::exception, a hang) is a bug and stops the fuzzer.

#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <string_view>

#include "core/error.h"

namespace facework::fuzz {

inline std::string_view Bytes(const uint8_t* data, size_t size) {
  return std::string_view(reinterpret_cast<const char*>(data), size);
}

// Aborts with a message: libFuzzer saves the input that got here.
[[noreturn]] inline void Fail(const char* what) {
  std::fprintf(stderr, "fuzz invariant violated: %s\n", what);
  std::abort();
}

}  // namespace facework::fuzz

#endif  // FACEWORK_FUZZ_FUZZ_COMMON_H_
