// facework calibrate: the rig's intrinsics and extrinsics from the board footage.
#include <algorithm>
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

namespace {

// A principal point less certain than this [px, 1 sd] is worth a warning:
// on the virtual speaker's 60 views it is about 0.1 px, on 14 views 0.2-0.5
// px (docs/RESULTS.md).
constexpr double kUncertainPrincipalPx = 1.0;

}  // namespace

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
                      " too oblique), RMS ", Fixed(result.rms_px, 4),
                      " px; world = camera ", result.reference_camera, " -> ", path.string()));
  if (!result.lens_pass_skipped.empty()) {
    Say(options, StrCat("  warning: the second pass through the lenses was skipped (", result.lens_pass_skipped,
                        "); this is the first pass's calibration"));
  }
  for (const CameraCalibration& c : result.calibration.cameras) {
    const CameraIntrinsics& k = c.camera.intrinsics;
    // Value and, when the adjustment gave one, its standard deviation.
    const auto with_sd = [&](int index) {
      return c.intrinsics_sd ? StrCat(Fixed(k.params[index], 2), " +- ", Fixed((*c.intrinsics_sd)[index], 2))
                             : Fixed(k.params[index], 2);
    };
    Say(options, StrCat("  ", c.camera.id, ": RMS ", Fixed(*c.rms_px, 4), " px over ", c.views.size(), " views, f = ",
                        with_sd(CameraIntrinsics::kFx), " x ", with_sd(CameraIntrinsics::kFy),
                        " px, principal point ", with_sd(CameraIntrinsics::kCx), ", ", with_sd(CameraIntrinsics::kCy),
                        " px"));
    if (c.intrinsics_sd && std::max((*c.intrinsics_sd)[CameraIntrinsics::kCx],
                                    (*c.intrinsics_sd)[CameraIntrinsics::kCy]) > kUncertainPrincipalPx) {
      Say(options, StrCat("  warning: camera ", c.camera.id, ": principal point uncertain by more than ",
                          kUncertainPrincipalPx, " px (1 sd); add board views that fill the image's corners"));
    }
    if (options.verbose) {
      for (const ViewResidual& v : c.views) Say(options, StrCat("    ", v.view, ": ", Fixed(v.rms_px, 4), " px"));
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
