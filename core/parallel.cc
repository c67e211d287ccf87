#include "core/parallel.h"

#include <algorithm>
#include <atomic>
#include <exception>
#include <limits>
#include <mutex>
#include <system_error>
#include <thread>
#include <vector>

namespace facework {

int ResolveNumThreads(int requested) {
  if (requested > 0) return requested;
  return std::max(1u, std::thread::hardware_concurrency());
}

void ParallelFor(int64_t begin, int64_t end, int num_threads,
                 const std::function<void(int64_t)>& fn) {
  if (end <= begin) return;
  const int64_t count = end - begin;
  const int threads = static_cast<int>(std::min<int64_t>(ResolveNumThreads(num_threads), count));
  if (threads == 1) {
    for (int64_t i = begin; i < end; ++i) fn(i);
    return;
  }
  std::atomic<int64_t> next{begin};
  std::atomic<bool> failed{false};
  std::mutex mutex;
  int64_t failed_index = std::numeric_limits<int64_t>::max();
  std::exception_ptr failure;
  auto worker = [&]() {
    while (!failed.load(std::memory_order_relaxed)) {
      const int64_t i = next.fetch_add(1);
      if (i >= end) return;
      try {
        fn(i);
      } catch (...) {
        std::lock_guard<std::mutex> lock(mutex);
        if (i < failed_index) {
          failed_index = i;
          failure = std::current_exception();
        }
        failed = true;
      }
    }
  };
  std::vector<std::thread> pool;
  pool.reserve(static_cast<size_t>(threads - 1));
  try {
    for (int t = 1; t < threads; ++t) pool.emplace_back(worker);
  } catch (const std::system_error&) {
    // No more threads to be had: carry on with those that started.
  }
  worker();
  for (std::thread& thread : pool) thread.join();
  if (failure) std::rethrow_exception(failure);
}

void AppendInParallel(int64_t count, int num_threads, JobControl& job,
                      const std::function<void(int64_t, std::string*)>& format, std::string* out, int64_t chunk) {
  if (count <= 0) return;
  chunk = std::max<int64_t>(chunk, 1);
  const int64_t chunks = (count + chunk - 1) / chunk;
  std::vector<std::string> parts(static_cast<size_t>(chunks));
  ParallelFor(0, chunks, num_threads, [&](int64_t k) {
    job.ThrowIfCancelled();
    const int64_t end = std::min(count, (k + 1) * chunk);
    for (int64_t i = k * chunk; i < end; ++i) format(i, &parts[static_cast<size_t>(k)]);
    job.Advance(end - k * chunk);
  });
  size_t total = out->size();
  for (const std::string& part : parts) total += part.size();
  out->reserve(total);
  for (const std::string& part : parts) out->append(part);
}

}  // namespace facework
