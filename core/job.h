#ifndef FACEWORK_CORE_JOB_H_
#define FACEWORK_CORE_JOB_H_

#include <atomic>
#include <cstdint>
#include <functional>
#include <mutex>
#include <string>

namespace facework {

// Progress of a long step as the user sees it.
struct JobProgress {
  std::string stage;  // what is being done, e.g. "rendering cam2"
  int64_t done = 0;   // units finished in this stage
  int64_t total = 0;  // units in this stage (0 if unknown)
};

// The handle a long step (a pipeline step, a render, a training loop) gets
// from whoever runs it: the CLI draws a progress bar from it, the GUI forwards
// it to a worker-thread signal and sets the cancel flag from a button.
//
// Thread-safe: Advance() and ThrowIfCancelled() may be called from the
// worker threads of ParallelFor. The callback is invoked under a lock, at most
// once per Advance() call, from whichever thread advanced.
class JobControl {
 public:
  using Callback = std::function<void(const JobProgress&)>;

  JobControl() = default;
  explicit JobControl(Callback callback) : callback_(std::move(callback)) {}

  // Starts a new stage of `total` units (0 if unknown).
  void Begin(const std::string& stage, int64_t total);
  // Marks `units` more done; throws facework::Cancelled if cancellation was
  // requested, so loops stop at their next unit.
  void Advance(int64_t units = 1);

  // Asks the job to stop; it throws Cancelled at its next check.
  void RequestCancel() { cancelled_ = true; }
  bool IsCancelled() const { return cancelled_; }
  void ThrowIfCancelled() const;

  JobProgress progress() const;

 private:
  Callback callback_;
  mutable std::mutex mutex_;
  JobProgress progress_;
  std::atomic<bool> cancelled_{false};
};

// A JobControl that reports nowhere, for callers that pass none.
JobControl& NullJob();

}  // namespace facework

#endif  // FACEWORK_CORE_JOB_H_
