// facework run: every pipeline step that exists, in order, on one session.
#include <memory>

#include "cli/command.h"

namespace facework {

void AddRunCommand(CLI::App* app) {
  auto options = std::make_shared<CommonOptions>();
  CLI::App* run = app->add_subcommand(
      "run", "Run the whole pipeline on a session: every step that exists so far, in order (today: check, calibrate, track, triangulate, fill, export, fit, pca, analyze)");
  AddCommonOptions(run, options.get(), true);
  run->callback([options]() {
    // Steps join here as they land: train, phase, synthesize, evaluate.
    RunCheck(*options);
    RunCalibrate(*options);
    RunTrack(*options, TrackFlags{});
    RunTriangulate(*options);
    RunFill(*options, FillFlags{});
    RunExport(*options, ExportFlags{});
    RunFit(*options, FitFlags{});
    RunPca(*options, PcaFlags{});
    RunAnalyze(*options, AnalyzeFlags{});
  });
}

}  // namespace facework
