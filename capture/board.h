#ifndef FACEWORK_CAPTURE_BOARD_H_
#define FACEWORK_CAPTURE_BOARD_H_

#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>
#include <opencv2/aruco/charuco.hpp>

#include "capture/session.h"

namespace facework {

// The OpenCV ArUco dictionary named in a board spec ("DICT_4X4_50", ...).
// Throws facework::Error naming the dictionary when OpenCV has none by that name.
cv::Ptr<cv::aruco::Dictionary> BoardDictionary(const BoardSpec& board);

// The OpenCV ChArUco board of a spec (the spec must be of type kCharuco).
cv::Ptr<cv::aruco::CharucoBoard> CreateCharucoBoard(const BoardSpec& board);

// The board's inner chessboard corners in the board frame [m]: origin at the
// outer corner of the first square, x along squares_x, y along squares_y,
// z = 0 on the printed face. Ordered row by row, as OpenCV numbers ChArUco
// corners and as findChessboardCorners returns them for a pattern of
// (squares_x - 1) x (squares_y - 1).
std::vector<Eigen::Vector3d> BoardCorners(const BoardSpec& board);

// The printed pattern (8-bit grey, 255 white) at px_per_m, without margin.
cv::Mat DrawBoardPattern(const BoardSpec& board, double px_per_m);

}  // namespace facework

#endif  // FACEWORK_CAPTURE_BOARD_H_
