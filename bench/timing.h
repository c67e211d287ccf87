#ifndef FACEWORK_BENCH_TIMING_H_
#define FACEWORK_BENCH_TIMING_H_

#include <chrono>

namespace facework {

// Wall-clock seconds that f() takes (steady clock).
template <typename F>
double SecondsOf(F&& f) {
  const auto start = std::chrono::steady_clock::now();
  f();
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

}  // namespace facework

#endif  // FACEWORK_BENCH_TIMING_H_
