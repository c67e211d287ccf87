#ifndef FACEWORK_CLI_PROGRESS_BAR_H_
#define FACEWORK_CLI_PROGRESS_BAR_H_

#include <chrono>
#include <cstdio>
#include <mutex>
#include <string>

#include "core/job.h"

namespace facework {

// Draws a job's progress on stderr: "stage [#####.....] done/total rate/s
// ETA m:ss". Drawn only when enabled (stderr is a terminal and not --quiet),
// only once a stage has run for half a second (so quick steps stay silent),
// and at most ten times a second. Thread-safe (JobControl serialises calls).
class ProgressBar {
 public:
  explicit ProgressBar(bool enabled);
  ~ProgressBar();

  // The callback to give to a JobControl.
  JobControl::Callback Callback();
  // Ends the current line, if one was drawn.
  void Finish();

  // "done/total" line for the given state, exposed for tests.
  static std::string Format(const JobProgress& progress, double elapsed_s, int width);

 private:
  void Update(const JobProgress& progress);

  bool enabled_;
  std::string stage_;
  std::chrono::steady_clock::time_point stage_start_;
  std::chrono::steady_clock::time_point last_draw_;
  bool drawn_ = false;
};

// True when stderr is a terminal.
bool StderrIsTerminal();

}  // namespace facework

#endif  // FACEWORK_CLI_PROGRESS_BAR_H_
