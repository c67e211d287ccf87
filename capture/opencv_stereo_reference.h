#ifndef FACEWORK_CAPTURE_OPENCV_STEREO_REFERENCE_H_
#define FACEWORK_CAPTURE_OPENCV_STEREO_REFERENCE_H_

#include <filesystem>
#include <optional>

#include "capture/calibration_io.h"
#include "capture/rig_calibration.h"

namespace facework {

// OpenCV's sample stereo calibration set as Debian's opencv-doc installs it:
// 13 pairs left01..09,11..14.jpg / right*.jpg, 640 x 480, a 9 x 6 inner-corner
// chessboard of 25 mm squares.
BoardSpec OpenCvStereoBoard();
std::filesystem::path OpenCvStereoDir();  // /usr/share/doc/opencv-doc/examples/data

// Detects the board in every pair and keeps the pairs where both images show
// all corners, as cameras "left" and "right" with matching view indices.
// Returns nullopt when the folder holds no such images.
std::optional<std::vector<CameraViews>> LoadOpenCvStereoViews(const std::filesystem::path& dir);

// The peer: cv::calibrateCamera for each camera, then cv::stereoCalibrate
// refining intrinsics, distortion (k3 fixed) and the extrinsics on the same
// corners. OpenCV's RMS is sqrt(mean |e|^2) over all corner observations, as
// RigCalibrationResult::rms_px.
struct OpenCvStereoResult {
  Calibration calibration;  // world = the left camera
  double rms_px = 0.0;
};
OpenCvStereoResult StereoCalibrateWithOpenCv(const BoardSpec& board, const std::vector<CameraViews>& views);

}  // namespace facework

#endif  // FACEWORK_CAPTURE_OPENCV_STEREO_REFERENCE_H_
