#ifndef FACEWORK_CLI_COMMAND_H_
#define FACEWORK_CLI_COMMAND_H_

#include <string>

#include <CLI/CLI.hpp>

#include "cli/progress_bar.h"
#include "core/job.h"

namespace facework {

// The options every step takes, with the same meaning everywhere.
struct CommonOptions {
  std::string session;  // --session DIR: the session folder (steps that read one)
  std::string out;      // --out DIR: where to write instead of <session>/derived
  int threads = 0;      // --threads N: 0 = all cores; results never depend on it
  bool quiet = false;   // --quiet: no progress bar, no summary
  bool verbose = false; // --verbose: more detail in the summary
};

// Adds --threads, --quiet and --verbose to a step, and --session/--out when
// the step reads a session.
void AddCommonOptions(CLI::App* step, CommonOptions* options, bool reads_session);

// A JobControl wired to a progress bar on stderr (when it is a terminal and
// not --quiet).
class StepJob {
 public:
  explicit StepJob(const CommonOptions& options)
      : bar_(!options.quiet && StderrIsTerminal()), job_(bar_.Callback()) {}
  JobControl& job() { return job_; }
  void Finish() { bar_.Finish(); }

 private:
  ProgressBar bar_;
  JobControl job_;
};

// Prints a summary line on stdout unless --quiet.
void Say(const CommonOptions& options, const std::string& line);

// Registration of each group of steps (one file each).
void AddSynthCommands(CLI::App* app);
void AddCheckCommand(CLI::App* app);
void AddCalibrateCommand(CLI::App* app);
void AddRunCommand(CLI::App* app);

// The steps, shared by their own command and `run`.
void RunCheck(const CommonOptions& options);
void RunCalibrate(const CommonOptions& options);

}  // namespace facework

#endif  // FACEWORK_CLI_COMMAND_H_
