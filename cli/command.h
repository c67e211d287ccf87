#ifndef FACEWORK_CLI_COMMAND_H_
#define FACEWORK_CLI_COMMAND_H_

#include <filesystem>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

#include "cli/progress_bar.h"
#include "core/job.h"

namespace facework {

struct Session;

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

// x with `digits` decimals, for summary lines.
std::string Fixed(double x, int digits);

// Registration of each group of steps (one file each).
void AddSynthCommands(CLI::App* app);
void AddCheckCommand(CLI::App* app);
void AddCalibrateCommand(CLI::App* app);
void AddRunCommand(CLI::App* app);
void AddLabelsCommands(CLI::App* app);  // labels convert, labels compare
void AddExportCommands(CLI::App* app);  // export units
void AddCaptureCommands(CLI::App* app);  // track, triangulate, fill, export
void AddFittingCommands(CLI::App* app);  // fit, pca, analyze
void AddHmmCommands(CLI::App* app);  // train, phase, align, synthesize, evaluate (corpus folders)

// The steps, shared by their own command and `run`.
void RunCheck(const CommonOptions& options);
void RunCalibrate(const CommonOptions& options);
struct TrackFlags {
  bool roi = false;                  // --roi
  bool truncate = false;             // --truncate-to-shortest
  bool no_phase_correction = false;  // --no-phase-correction
  bool discard_edits = false;        // --discard-edits: track again over hand corrections
  std::string hand_labels;           // --hand-labels FILE: start from a frame labelled by hand
};
void RunTrack(const CommonOptions& options, const TrackFlags& flags);
void RunTriangulate(const CommonOptions& options);

struct FillFlags {
  int max_gap = 10;            // --max-gap: spline fill [frames]
  int max_pattern_gap = 100;   // --max-pattern-gap [frames]
  std::vector<std::string> patterns;  // --pattern TARGET:DONOR
};
void RunFill(const CommonOptions& options, const FillFlags& flags);

struct ExportFlags {
  std::string format = "c3d";  // --format c3d|trc|csv
  std::string name;            // --name: file name (default beads.<format>)
  bool raw = false;            // --raw: before gap filling
  bool trc_filled = false;     // --trc-filled: TRC with the filled samples as plain values
};
void RunExport(const CommonOptions& options, const ExportFlags& flags);
// The `export` step, created on first use: by itself it writes the 3-D beads
// (--format c3d|trc|csv); its subcommands export other things (`units`).
CLI::App* ExportCommand(CLI::App* app);

struct FitFlags {
  std::string mesh;  // --mesh FILE (.obj or .wfm); default MediaPipe's canonical face
};
void RunFit(const CommonOptions& options, const FitFlags& flags);
struct PcaFlags {
  std::string recipe;  // --recipe FILE
  std::string phones;  // --phones FILE: phone classes for recipes that select frames by class
};
void RunPca(const CommonOptions& options, const PcaFlags& flags);
struct AnalyzeFlags {
  bool no_meshes = false;  // --no-meshes: skip mesh/frame_*.obj
};
void RunAnalyze(const CommonOptions& options, const AnalyzeFlags& flags);

// Where a step writes: --out, or the session's derived folder.
std::filesystem::path OutputDir(const CommonOptions& options, const Session& session);
// The calibration a step reads: --out's calibration.json if there is one,
// else the session's own calibration file, else derived/calibration.json
// (an Error when none exists).
std::filesystem::path CalibrationPath(const CommonOptions& options, const Session& session);

}  // namespace facework

#endif  // FACEWORK_CLI_COMMAND_H_
