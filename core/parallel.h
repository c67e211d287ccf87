#ifndef FACEWORK_CORE_PARALLEL_H_
#define FACEWORK_CORE_PARALLEL_H_

#include <cstdint>
#include <functional>

namespace facework {

// Threads to use for `requested`: requested itself when > 0, otherwise the
// machine's hardware concurrency (at least 1).
int ResolveNumThreads(int requested);

// Calls fn(i) for every i in [begin, end) on up to num_threads threads
// (num_threads <= 0: all cores). Items are handed out one at a time, so the
// order differs between runs, but each call must only write its own outputs:
// results are then identical for any thread count. If calls throw, the
// remaining items are skipped and the exception of the lowest index that
// threw is rethrown on the calling thread, so errors too are deterministic
// for a given input.
void ParallelFor(int64_t begin, int64_t end, int num_threads,
                 const std::function<void(int64_t)>& fn);

}  // namespace facework

#endif  // FACEWORK_CORE_PARALLEL_H_
