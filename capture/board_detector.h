#ifndef FACEWORK_CAPTURE_BOARD_DETECTOR_H_
#define FACEWORK_CAPTURE_BOARD_DETECTOR_H_

#include <string>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "capture/session.h"

namespace facework {

// The inner corners of a calibration board found in one image.
struct BoardObservation {
  std::string view;                       // e.g. "board_07", the image it came from
  int view_index = -1;                    // the board pose (same index in every camera)
  std::vector<int> corner_ids;            // indices into BoardCorners()
  std::vector<Eigen::Vector2d> corners_px;
  size_t size() const { return corner_ids.size(); }
};

// Finds the board's inner corners in an 8-bit grey or BGR image, to sub-pixel
// accuracy. ChArUco: ArUco markers, corners interpolated from them, then
// refined by cv::cornerSubPix on the image (OpenCV 4.6's interpolated
// corners sit about half a pixel off; cornerSubPix converges onto the true
// corner). Chessboard: cv::findChessboardCorners (all corners or none), then
// cornerSubPix. Returns an observation with no corners when the board is not
// found; never throws on image content.
BoardObservation DetectBoard(const cv::Mat& image, const BoardSpec& board);

}  // namespace facework

#endif  // FACEWORK_CAPTURE_BOARD_DETECTOR_H_
