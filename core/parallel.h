#ifndef FACEWORK_CORE_PARALLEL_H_
#define FACEWORK_CORE_PARALLEL_H_

#include <cstdint>
#include <functional>
#include <string>

#include "core/job.h"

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

// Items [0, count) formatted by format(i, &text), which appends item i's
// text (or bytes), on up to num_threads threads in chunks of `chunk` items,
// and appended to *out in item order: the same bytes for any thread count.
// Progress: `job` advances by each chunk's items as it is done (the caller
// calls Begin); cancellable, then *out is unchanged.
void AppendInParallel(int64_t count, int num_threads, JobControl& job,
                      const std::function<void(int64_t, std::string*)>& format, std::string* out,
                      int64_t chunk = 256);

}  // namespace facework

#endif  // FACEWORK_CORE_PARALLEL_H_
