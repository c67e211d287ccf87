#ifndef FACEWORK_CAPTURE_BOARD_DETECTOR_H_
#define FACEWORK_CAPTURE_BOARD_DETECTOR_H_

#include <string>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "capture/session.h"
#include "core/camera.h"

namespace facework {

// The inner corners of a calibration board found in one image.
struct BoardObservation {
  std::string view;                       // e.g. "board_07", the image it came from
  int view_index = -1;                    // the board pose (same index in every camera)
  std::vector<int> corner_ids;            // indices into BoardCorners()
  std::vector<Eigen::Vector2d> corners_px;
  // Per corner, the covariance of corners_px [px^2] as the refinement
  // estimates it; empty when the detector gives none (chessboards).
  std::vector<Eigen::Matrix2d> corner_covariances_px2;
  size_t size() const { return corner_ids.size(); }
};

// Finds the board's inner corners in an 8-bit grey or BGR image, to sub-pixel
// accuracy. ChArUco: ArUco markers, corners interpolated from them (OpenCV
// 4.6's sit about half a pixel off), then each refined in two steps over a
// cross along the corner's two edges, shaped by the local board-to-image
// homography so that it stays 2 px clear of the markers (a fixed window
// reaches them on small or oblique boards and biases the whole view) and made
// point-symmetric about the corner (unbiased whatever the tone curve): first
// the gradient constraint of cv::cornerSubPix (Förstner & Gülch 1987), then
// the corner's point symmetry, grey levels at p + d and p - d made equal
// (Schöps et al. 2020), which is free of the first step's pixel locking;
// with `lens` (the camera's intrinsics from a first calibration) each mirror
// is taken through the lens, where the edges are straight (without it the
// lens's curvature of the edges shrinks the boards by some 50 ppm).
// Corners whose cross leaves the image or that move > 2 px are dropped; each
// has a covariance (the symmetry fit's, plus the error that edges near a
// pixel axis share along their length, which their scatter cannot show).
// Chessboard: cv::findChessboardCorners (all corners or none), then
// cornerSubPix, no covariance. Returns an observation with no corners when
// the board is not found; never throws on image content.
BoardObservation DetectBoard(const cv::Mat& image, const BoardSpec& board, const CameraIntrinsics* lens = nullptr);

}  // namespace facework

#endif  // FACEWORK_CAPTURE_BOARD_DETECTOR_H_
