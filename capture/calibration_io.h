#ifndef FACEWORK_CAPTURE_CALIBRATION_IO_H_
#define FACEWORK_CAPTURE_CALIBRATION_IO_H_

#include <array>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "core/camera.h"

namespace facework {

// Reprojection quality of one calibration view (a board pose) in one camera.
struct ViewResidual {
  std::string view;  // e.g. "pose07"
  double rms_px = 0.0;
};

// The calibrated cameras of a session, with their quality figures.
struct CameraCalibration {
  Camera camera;
  std::optional<double> rms_px;     // over all views; absent for ground truth
  std::vector<ViewResidual> views;  // per view, if known
  // One standard deviation of each intrinsic parameter (CameraIntrinsics
  // order), from the bundle adjustment's covariance; absent when unknown.
  // It assumes independent corner errors, so it is a lower bound when a
  // view's corners err together (docs/RESULTS.md, calibration).
  std::optional<std::array<double, CameraIntrinsics::kNumParams>> intrinsics_sd;
};

struct Calibration {
  std::vector<CameraCalibration> cameras;
  const CameraCalibration* Find(const std::string& id) const;
};

// JSON calibration file (docs/formats.md):
//   {"format": "facework-calibration", "format_version": 1,
//    "model": "opencv-pinhole-k1k2p1p2k3",
//    "cameras": [{"id", "width", "height", "fx", "fy", "cx", "cy",
//                 "distortion": [k1, k2, p1, p2, k3],
//                 "world_from_camera": {"rotation_wxyz": [w, x, y, z],
//                                       "translation_m": [x, y, z]},
//                 "rms_px": r, "views": [{"view", "rms_px"}],
//                 "intrinsics_sd": {"fx", "fy", "cx", "cy", "distortion": [5]}}]}
// The distortion order is OpenCV's, so the values paste into cv::Mat
// distCoeffs. Written atomically; read with the session loader's checks.
void WriteCalibration(const Calibration& calibration, const std::filesystem::path& path);
Calibration ReadCalibration(const std::filesystem::path& path);

}  // namespace facework

#endif  // FACEWORK_CAPTURE_CALIBRATION_IO_H_
