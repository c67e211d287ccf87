#include "capture/board_detector.h"

#include <opencv2/aruco/charuco.hpp>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>

#include "capture/board.h"

namespace facework {

BoardObservation DetectBoard(const cv::Mat& image, const BoardSpec& board) {
  BoardObservation obs;
  if (image.empty()) return obs;
  cv::Mat grey;
  if (image.channels() == 3) {
    cv::cvtColor(image, grey, cv::COLOR_BGR2GRAY);
  } else {
    grey = image;
  }
  std::vector<cv::Point2f> corners;
  std::vector<int> ids;
  if (board.type == BoardSpec::Type::kCharuco) {
    const cv::Ptr<cv::aruco::CharucoBoard> charuco = CreateCharucoBoard(board);
    std::vector<int> marker_ids;
    std::vector<std::vector<cv::Point2f>> markers;
    cv::aruco::detectMarkers(grey, charuco->dictionary, markers, marker_ids);
    if (marker_ids.empty()) return obs;
    cv::aruco::interpolateCornersCharuco(markers, marker_ids, grey, charuco, corners, ids);
  } else {
    const cv::Size pattern(board.squares_x - 1, board.squares_y - 1);
    if (!cv::findChessboardCorners(grey, pattern, corners,
                                   cv::CALIB_CB_ADAPTIVE_THRESH | cv::CALIB_CB_NORMALIZE_IMAGE)) {
      return obs;
    }
    for (int i = 0; i < static_cast<int>(corners.size()); ++i) ids.push_back(i);
  }
  if (corners.empty()) return obs;
  // A window well inside a square at any reasonable scale.
  cv::cornerSubPix(grey, corners, cv::Size(5, 5), cv::Size(-1, -1),
                   cv::TermCriteria(cv::TermCriteria::EPS + cv::TermCriteria::COUNT, 60, 1e-3));
  for (size_t i = 0; i < corners.size(); ++i) {
    obs.corner_ids.push_back(ids[i]);
    obs.corners_px.emplace_back(corners[i].x, corners[i].y);
  }
  return obs;
}

}  // namespace facework
