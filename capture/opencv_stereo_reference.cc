#include "capture/opencv_stereo_reference.h"

#include <opencv2/calib3d.hpp>
#include <opencv2/core/eigen.hpp>
#include <opencv2/imgcodecs.hpp>

#include "capture/board.h"
#include "core/error.h"

namespace facework {

BoardSpec OpenCvStereoBoard() {
  BoardSpec board;
  board.type = BoardSpec::Type::kChessboard;
  board.squares_x = 10;
  board.squares_y = 7;
  board.square_size_m = 0.025;
  return board;
}

std::filesystem::path OpenCvStereoDir() { return "/usr/share/doc/opencv-doc/examples/data"; }

std::optional<std::vector<CameraViews>> LoadOpenCvStereoViews(const std::filesystem::path& dir) {
  const BoardSpec board = OpenCvStereoBoard();
  const size_t all = BoardCorners(board).size();
  std::vector<CameraViews> cameras = {{"left", 640, 480, {}}, {"right", 640, 480, {}}};
  int view = 0;
  for (const int i : {1, 2, 3, 4, 5, 6, 7, 8, 9, 11, 12, 13, 14}) {  // there is no pair 10
    BoardObservation obs[2];
    bool complete = true;
    for (int c = 0; c < 2; ++c) {
      char name[32];
      std::snprintf(name, sizeof(name), "%s%02d.jpg", c == 0 ? "left" : "right", i);
      const std::filesystem::path path = dir / name;
      if (!std::filesystem::exists(path)) return std::nullopt;
      obs[c] = DetectBoard(cv::imread(path.string()), board);
      obs[c].view = name;
      obs[c].view_index = view;
      complete = complete && obs[c].size() == all;
    }
    if (!complete) continue;
    for (int c = 0; c < 2; ++c) cameras[c].observations.push_back(obs[c]);
    ++view;
  }
  return cameras;
}

OpenCvStereoResult StereoCalibrateWithOpenCv(const BoardSpec& board, const std::vector<CameraViews>& views) {
  FACEWORK_CHECK_EQ(views.size(), 2u);
  FACEWORK_CHECK_EQ(views[0].observations.size(), views[1].observations.size());
  const std::vector<Eigen::Vector3d> corners = BoardCorners(board);
  std::vector<std::vector<cv::Point3f>> object;
  std::vector<std::vector<cv::Point2f>> image[2];
  for (size_t v = 0; v < views[0].observations.size(); ++v) {
    std::vector<cv::Point3f> obj;
    for (const int id : views[0].observations[v].corner_ids) {
      obj.emplace_back(static_cast<float>(corners[id].x()), static_cast<float>(corners[id].y()), 0.0f);
    }
    object.push_back(obj);
    for (int c = 0; c < 2; ++c) {
      const BoardObservation& o = views[c].observations[v];
      FACEWORK_CHECK_MSG(o.corner_ids == views[0].observations[v].corner_ids, "pairs must hold the same corners");
      std::vector<cv::Point2f> img;
      for (const Eigen::Vector2d& p : o.corners_px) img.emplace_back(static_cast<float>(p.x()), static_cast<float>(p.y()));
      image[c].push_back(img);
    }
  }
  const cv::Size size(views[0].width, views[0].height);
  cv::Mat k[2], d[2];
  for (int c = 0; c < 2; ++c) {
    std::vector<cv::Mat> r, t;
    cv::calibrateCamera(object, image[c], size, k[c], d[c], r, t, cv::CALIB_FIX_K3);
  }
  cv::Mat rotation, translation, e, f;
  OpenCvStereoResult result;
  result.rms_px = cv::stereoCalibrate(object, image[0], image[1], k[0], d[0], k[1], d[1], size, rotation, translation,
                                      e, f, cv::CALIB_USE_INTRINSIC_GUESS | cv::CALIB_FIX_K3,
                                      cv::TermCriteria(cv::TermCriteria::COUNT + cv::TermCriteria::EPS, 300, 1e-12));
  for (int c = 0; c < 2; ++c) {
    Camera camera;
    camera.id = views[c].camera_id;
    camera.width = size.width;
    camera.height = size.height;
    camera.intrinsics = CameraIntrinsics(k[c].at<double>(0, 0), k[c].at<double>(1, 1), k[c].at<double>(0, 2),
                                         k[c].at<double>(1, 2), d[c].at<double>(0), d[c].at<double>(1),
                                         d[c].at<double>(2), d[c].at<double>(3), 0.0);
    if (c == 1) {
      Eigen::Matrix3d r;
      Eigen::Vector3d t;
      cv::cv2eigen(rotation, r);
      cv::cv2eigen(translation, t);
      camera.world_from_camera = Rigid3d(Eigen::Quaterniond(r), t).Inverse();  // R, T map left to right
    }
    result.calibration.cameras.push_back({camera, result.rms_px, {}, std::nullopt});
  }
  return result;
}

}  // namespace facework
