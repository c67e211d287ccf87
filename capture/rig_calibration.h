#ifndef FACEWORK_CAPTURE_RIG_CALIBRATION_H_
#define FACEWORK_CAPTURE_RIG_CALIBRATION_H_

#include <optional>
#include <string>
#include <vector>

#include "capture/board_detector.h"
#include "capture/calibration_io.h"
#include "capture/session.h"
#include "core/job.h"
#include "core/rigid3.h"

namespace facework {

// One camera's detected boards. Observations with the same view_index in
// different cameras are the same physical board pose (synchronised footage).
struct CameraViews {
  std::string camera_id;
  int width = 0;
  int height = 0;
  std::vector<BoardObservation> observations;
};

struct RigCalibrationOptions {
  int min_corners_per_view = 6;   // views with fewer corners are not used
  int min_views_per_camera = 3;   // for a camera's own intrinsics
  bool fix_k3 = true;             // the sixth-order radial term stays 0
  double huber_px = 1.0;          // robust loss of the first adjustment
  // After the robust adjustment, residuals above max(outlier_px,
  // 4 x the robust RMS) are dropped and the rig is adjusted again without a
  // robust loss (the maximum-likelihood estimate on the inliers).
  double outlier_px = 2.0;
  // A camera's view whose RMS (after the robust pass) exceeds both this many
  // times the camera's median view RMS and bad_view_floor_px is dropped
  // whole: its corners are off together (blur, a bad interpolation), which
  // per-corner rejection cannot see. A camera keeps at least
  // min_views_per_camera views. 0 disables. 2 was the better of 2, 2.5 and 3
  // on two sample sessions (docs/RESULTS.md).
  double bad_view_ratio = 2.0;
  double bad_view_floor_px = 0.3;
  // A camera's view where the board (as the robust adjustment places it) is
  // more oblique than this, the angle between its normal and the ray to its
  // centre, is dropped whole: foreshortened corners are located worst, and
  // their errors lean together across the view (docs/RESULTS.md). The most
  // oblique go first; a camera keeps at least min_views_per_camera views.
  // 90 disables.
  double max_obliquity_deg = 60.0;
  // Weight each corner by the covariance its detector estimated
  // (BoardObservation::corner_covariances_px2; views without one keep
  // weight 1), scaled so that a corner of median precision has weight 1. The
  // outlier and bad-view tests then see whitened residuals.
  bool use_corner_covariances = true;
  // CalibrateSession: after a first calibration, detect the boards again
  // with each camera's lens (DetectBoard's `lens`: the corners' symmetry
  // taken where the edges are straight) and calibrate again from those.
  bool lens_pass = true;
  int max_iterations = 200;
  int threads = 0;                // 0: all cores
  void Check() const;
};

struct RigCalibrationResult {
  // The cameras in the frame of the reference camera (world = that camera's
  // frame), with the RMS reprojection error per camera and per view.
  Calibration calibration;
  std::string reference_camera;
  // Per view index: the board's pose in the world, if any camera saw it.
  std::vector<std::optional<Rigid3d>> world_from_board;
  double rms_px = 0.0;          // over all inlier corners: sqrt(mean |e|^2)
  int num_corners = 0;          // corner observations used
  int num_outliers = 0;         // corners dropped by the residual test after the robust pass
  int num_dropped_views = 0;    // camera views dropped whole (bad_view_ratio)
  int num_oblique_views = 0;    // camera views dropped whole (max_obliquity_deg)
  // Before the bundle adjustment: OpenCV's per-camera calibrateCamera and
  // the extrinsics chained through shared views (the baseline).
  Calibration initial;
  // CalibrateSession: why the second pass through the lenses was given up
  // (the result is then the first pass's); empty when it ran or was not asked.
  std::string lens_pass_skipped;
};

// Calibrates a rig from board observations: each camera's intrinsics and its
// views' board poses from OpenCV's calibrateCamera (Zhang's method); the
// extrinsics chained breadth-first from the reference camera (the one with
// most views) through board poses seen by two cameras, averaging over shared
// views; then one Ceres bundle adjustment over all intrinsics, distortion,
// camera poses and board poses (Huber loss), outlier rejection and a final
// least-squares adjustment.
// Throws facework::Error when a camera has too few usable views, or when the
// view graph leaves cameras unconnected to the reference (naming them).
RigCalibrationResult CalibrateRig(const BoardSpec& board, const std::vector<CameraViews>& cameras,
                                  const RigCalibrationOptions& options, JobControl& job);

// Detects the board in every camera's calibration footage of a session
// (parallel over `threads` threads, 0: all cores), through each camera's
// lens when `lenses` holds it. Cameras without footage are an error naming
// them; an unreadable image or video is an error naming the file.
std::vector<CameraViews> DetectSessionBoards(const Session& session, int threads, JobControl& job,
                                             const Calibration* lenses = nullptr);

// DetectSessionBoards, then CalibrateRig; with options.lens_pass, both again
// through the first calibration's lenses, unless that second calibration
// fails (RigCalibrationResult::lens_pass_skipped says why).
RigCalibrationResult CalibrateSession(const Session& session, const RigCalibrationOptions& options,
                                      JobControl& job);

}  // namespace facework

#endif  // FACEWORK_CAPTURE_RIG_CALIBRATION_H_
