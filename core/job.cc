#include "core/job.h"

#include "core/error.h"

namespace facework {

void JobControl::Begin(const std::string& stage, int64_t total) {
  ThrowIfCancelled();
  std::lock_guard<std::mutex> lock(mutex_);
  progress_ = JobProgress{stage, 0, total};
  if (callback_) callback_(progress_);
}

void JobControl::Advance(int64_t units) {
  ThrowIfCancelled();
  std::lock_guard<std::mutex> lock(mutex_);
  progress_.done += units;
  if (callback_) callback_(progress_);
}

void JobControl::ThrowIfCancelled() const {
  if (cancelled_) throw Cancelled();
}

JobProgress JobControl::progress() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return progress_;
}

JobControl& NullJob() {
  // One per thread, so that a cancel on one caller's null job cannot leak.
  thread_local JobControl job;
  return job;
}

}  // namespace facework
