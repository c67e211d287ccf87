// facework calibrate: the rig's intrinsics and extrinsics from the board footage.
#include <filesystem>
#include <memory>

#include "capture/rig_calibration.h"
#include "capture/session.h"
#include "cli/command.h"
#include "core/strings.h"

namespace facework {

std::filesystem::path OutputDir(const CommonOptions& options, const Session& session) {
  return options.out.empty() ? session.DerivedDir() : std::filesystem::path(options.out);
}

void RunCalibrate(const CommonOptions& options) {
  const Session session = LoadSession(options.session);
  RigCalibrationOptions calibration;
  calibration.threads = options.threads;
  StepJob step(options);
  const RigCalibrationResult result = CalibrateSession(session, calibration, step.job());
  step.Finish();
  const std::filesystem::path path = OutputDir(options, session) / "calibration.json";
  WriteCalibration(result.calibration, path);
  Say(options, StrCat("calibrate: ", result.calibration.cameras.size(), " cameras, ", result.num_corners,
                      " corners (", result.num_outliers, " outliers dropped; views dropped whole: ",
                      result.num_dropped_views, " off together, ", result.num_oblique_views,
                      " too oblique), RMS ", result.rms_px,
                      " px; world = camera ", result.reference_camera, " -> ", path.string()));
  for (const CameraCalibration& c : result.calibration.cameras) {
    Say(options, StrCat("  ", c.camera.id, ": RMS ", *c.rms_px, " px over ", c.views.size(), " views, f = ",
                        c.camera.intrinsics.fx(), " x ", c.camera.intrinsics.fy(), " px"));
    if (options.verbose) {
      for (const ViewResidual& v : c.views) Say(options, StrCat("    ", v.view, ": ", v.rms_px, " px"));
    }
  }
}

void AddCalibrateCommand(CLI::App* app) {
  auto options = std::make_shared<CommonOptions>();
  CLI::App* calibrate = app->add_subcommand(
      "calibrate", "Calibrate the cameras from the board footage (OpenCV init + Ceres bundle adjustment)");
  AddCommonOptions(calibrate, options.get(), true);
  calibrate->callback([options]() { RunCalibrate(*options); });
}

}  // namespace facework
