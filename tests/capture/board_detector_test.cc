#include "capture/board_detector.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <memory>
#include <vector>

#include <Eigen/Geometry>
#include <gtest/gtest.h>
#include <opencv2/aruco/charuco.hpp>
#include <opencv2/imgproc.hpp>

#include "capture/board.h"
#include "samples/board_footage.h"
#include "samples/camera_rig.h"
#include "samples/renderer.h"

namespace facework {
namespace {

// The virtual speaker's board at `num_poses` of the generator's poses, as the
// first cameras of its rig render it (each camera with its own look; view p
// of camera c with noise seed 100 c + p).
class RenderedBoardViews {
 public:
  explicit RenderedBoardViews(int num_poses)
      : cameras_(MakeCameraRig(CameraRigOptions{}, 3)),
        board_(DefaultCalibrationBoard()),
        poses_(MakeBoardPoses(board_, num_poses, 4)),
        pattern_(DrawBoardPattern(board_, kPxPerM)),
        corners_(BoardCorners(board_)) {
    for (size_t c = 0; c < 2; ++c) {
      renderers_.push_back(std::make_unique<FaceRenderer>(cameras_[c], CameraLook::Random(11 + c), 12 + c));
    }
  }
  const BoardSpec& board() const { return board_; }
  const Camera& camera(size_t c) const { return cameras_[c]; }
  size_t num_cameras() const { return renderers_.size(); }
  size_t num_poses() const { return poses_.size(); }
  // View p as camera c sees it; *in_view: the inner corners inside the image.
  cv::Mat Render(size_t c, size_t p, int* in_view) const {
    cv::Mat image;
    RenderBoardView(*renderers_[c], board_, pattern_, kPxPerM, poses_[p], 100 * c + p, &image, in_view);
    return image;
  }
  // Where camera c sees corner `id` of view p.
  Eigen::Vector2d Truth(size_t c, size_t p, int id) const { return *cameras_[c].Project(poses_[p] * corners_[id]); }

 private:
  static constexpr double kPxPerM = 8000.0;
  std::vector<Camera> cameras_;
  BoardSpec board_;
  std::vector<Rigid3d> poses_;
  cv::Mat pattern_;
  std::vector<Eigen::Vector3d> corners_;
  std::vector<std::unique_ptr<FaceRenderer>> renderers_;
};

// The virtual speaker's board in front of one of its cameras, rendered at the
// generator's poses; the detected ChArUco corners must sit on the true
// projections, without a shared shift, and carry a covariance; and be better
// than cv::cornerSubPix with a fixed window started from the same ArUco
// interpolation (the previous detector). The bounds are the symmetry
// refinement's: the gradient constraint alone gave median 0.040 px, 95th
// percentile 0.33 px and a worst view bias of 0.13 px here.
TEST(DetectBoard, CharucoCornersOnRenderedViews) {
  const RenderedBoardViews views_of(10);
  const BoardSpec& board = views_of.board();
  std::vector<double> errors, biases, baseline;
  int views = 0;
  const cv::Ptr<cv::aruco::CharucoBoard> charuco = CreateCharucoBoard(board);
  for (size_t c = 0; c < views_of.num_cameras(); ++c) {
    for (size_t p = 0; p < views_of.num_poses(); ++p) {
      int in_view = 0;
      const cv::Mat image = views_of.Render(c, p, &in_view);
      const BoardObservation o = DetectBoard(image, board);
      ASSERT_EQ(o.corner_covariances_px2.size(), o.size());
      EXPECT_LE(static_cast<int>(o.size()), in_view);
      if (o.size() < 6) continue;
      ++views;
      Eigen::Vector2d mean = Eigen::Vector2d::Zero();
      for (size_t k = 0; k < o.size(); ++k) {
        const Eigen::Vector2d truth = views_of.Truth(c, p, o.corner_ids[k]);
        errors.push_back((o.corners_px[k] - truth).norm());
        mean += (o.corners_px[k] - truth) / static_cast<double>(o.size());
        const Eigen::Matrix2d& cov = o.corner_covariances_px2[k];
        EXPECT_GT(cov.determinant(), 0.0);
        EXPECT_LT(std::sqrt(cov.trace()), 1.0);
      }
      biases.push_back(mean.norm());
      cv::Mat grey;
      cv::cvtColor(image, grey, cv::COLOR_BGR2GRAY);
      std::vector<int> marker_ids, ids;
      std::vector<std::vector<cv::Point2f>> markers;
      std::vector<cv::Point2f> start;
      cv::aruco::detectMarkers(grey, charuco->dictionary, markers, marker_ids);
      cv::aruco::interpolateCornersCharuco(markers, marker_ids, grey, charuco, start, ids);
      cv::cornerSubPix(grey, start, cv::Size(5, 5), cv::Size(-1, -1),
                       cv::TermCriteria(cv::TermCriteria::EPS + cv::TermCriteria::COUNT, 60, 1e-3));
      for (size_t k = 0; k < start.size(); ++k) {
        const Eigen::Vector2d truth = views_of.Truth(c, p, ids[k]);
        baseline.push_back((Eigen::Vector2d(start[k].x, start[k].y) - truth).norm());
      }
    }
  }
  ASSERT_GE(views, 10);
  std::sort(errors.begin(), errors.end());
  std::sort(biases.begin(), biases.end());
  std::sort(baseline.begin(), baseline.end());
  EXPECT_LT(errors[errors.size() / 2], 0.02) << "median corner error [px]";
  EXPECT_LT(errors[errors.size() * 95 / 100], 0.06) << "95th percentile corner error [px]";
  EXPECT_LT(errors[errors.size() / 2], baseline[baseline.size() / 2]);
  EXPECT_LT(errors[errors.size() * 95 / 100], baseline[baseline.size() * 95 / 100]);
  std::printf("corner error [px]: median %.3f, p95 %.3f (cornerSubPix %.3f, %.3f); worst view bias %.3f\n",
              errors[errors.size() / 2], errors[errors.size() * 95 / 100], baseline[baseline.size() / 2],
              baseline[baseline.size() * 95 / 100], biases.back());
  EXPECT_LT(biases.back(), 0.04) << "worst mean error of a view [px]";
}

// The same rendered views detected without and with the camera's lens: the
// lens's distortion curves the edges, which shrinks the boards when the
// corners' symmetry is taken in the image; through the lens it is not. The
// boards' scale error is the corners' error regressed on their offset from
// the view's centre, pooled over views.
TEST(DetectBoard, ThroughTheLensTheBoardsKeepTheirScale) {
  const RenderedBoardViews views_of(10);
  ASSERT_LT(views_of.camera(0).intrinsics.params[CameraIntrinsics::kK1], -0.05) << "a lens that bends the edges";
  double num[2] = {0, 0}, den[2] = {0, 0};
  for (size_t c = 0; c < views_of.num_cameras(); ++c) {
    const CameraIntrinsics& lens = views_of.camera(c).intrinsics;
    for (size_t p = 0; p < views_of.num_poses(); ++p) {
      int in_view = 0;
      const cv::Mat image = views_of.Render(c, p, &in_view);
      for (int with_lens = 0; with_lens < 2; ++with_lens) {
        const BoardObservation o = DetectBoard(image, views_of.board(), with_lens ? &lens : nullptr);
        if (o.size() < 6) continue;
        std::vector<Eigen::Vector2d> truth;
        Eigen::Vector2d centre = Eigen::Vector2d::Zero();
        for (size_t k = 0; k < o.size(); ++k) {
          truth.push_back(views_of.Truth(c, p, o.corner_ids[k]));
          centre += truth.back() / static_cast<double>(o.size());
        }
        for (size_t k = 0; k < o.size(); ++k) {
          num[with_lens] += (o.corners_px[k] - truth[k]).dot(truth[k] - centre);
          den[with_lens] += (truth[k] - centre).squaredNorm();
        }
      }
    }
  }
  ASSERT_GT(den[0], 0.0);
  ASSERT_GT(den[1], 0.0);
  const double without = num[0] / den[0], with = num[1] / den[1];
  std::printf("boards' scale error: %+.1f ppm in the image, %+.1f ppm through the lens\n", 1e6 * without, 1e6 * with);
  EXPECT_LT(without, -1.5e-5) << "the bend this test is about";
  EXPECT_LT(std::abs(with), 1e-5);
}

// A lens that is far off (a first calibration gone wrong, or one that folds
// inside the image) bends the mirrors by pixels: those corners are dropped,
// never read outside the image nor returned as NaN.
TEST(DetectBoard, AWrongLensDropsCornersSafely) {
  const RenderedBoardViews views_of(3);
  const CameraIntrinsics& lens = views_of.camera(0).intrinsics;
  for (size_t p = 0; p < views_of.num_poses(); ++p) {
    int in_view = 0;
    const cv::Mat image = views_of.Render(0, p, &in_view);
    const BoardObservation right = DetectBoard(image, views_of.board(), &lens);
    ASSERT_GE(right.size(), 20u) << "view " << p;
    for (const double k1 : {-3.0, 5.0}) {
      CameraIntrinsics wrong = lens;
      wrong.params[CameraIntrinsics::kK1] = k1;
      const BoardObservation o = DetectBoard(image, views_of.board(), &wrong);
      EXPECT_LT(2 * o.size(), right.size()) << "k1 " << k1 << ", view " << p;
      for (const Eigen::Vector2d& c : o.corners_px) EXPECT_TRUE(c.allFinite());
    }
  }
}

// A board square to the camera with its edges along the pixel axes, and the
// same board rolled by 30 degrees: the gradient constraints of the aligned
// edges scatter least, yet their corners must carry the larger covariance
// (their pixels share one sub-pixel phase, whose error does not average out).
TEST(DetectBoard, AxisAlignedEdgesCarryLargerCovariance) {
  const Camera camera = MakeCameraRig(CameraRigOptions{}, 3)[0];
  const BoardSpec board = DefaultCalibrationBoard();
  const double px_per_m = 8000.0;
  const cv::Mat pattern = DrawBoardPattern(board, px_per_m);
  const FaceRenderer renderer(camera, CameraLook::Random(11), 12);
  const Eigen::Vector3d centre(0.5 * board.squares_x * board.square_size_m,
                               0.5 * board.squares_y * board.square_size_m, 0);
  std::vector<double> median_sd_px;
  for (const double roll_deg : {0.0, 30.0}) {
    // Board x along image x, y down, the printed side (-z) towards the camera.
    const Eigen::Quaterniond rotation(Eigen::AngleAxisd(roll_deg * M_PI / 180, Eigen::Vector3d::UnitZ()));
    const Rigid3d camera_from_board(rotation, Eigen::Vector3d(0, 0, 0.5) - rotation * centre);
    cv::Mat image;
    int in_view = 0;
    RenderBoardView(renderer, board, pattern, px_per_m, camera.world_from_camera * camera_from_board, 7, &image,
                    &in_view);
    const BoardObservation o = DetectBoard(image, board);
    ASSERT_GE(o.size(), 20u) << "roll " << roll_deg;
    std::vector<double> sds;
    for (const Eigen::Matrix2d& cov : o.corner_covariances_px2) sds.push_back(std::sqrt(0.5 * cov.trace()));
    std::sort(sds.begin(), sds.end());
    median_sd_px.push_back(sds[sds.size() / 2]);
  }
  EXPECT_GT(median_sd_px[0], 2.0 * median_sd_px[1])
      << "aligned " << median_sd_px[0] << " px, rolled " << median_sd_px[1] << " px";
}

TEST(DetectBoard, Empty) {
  const BoardSpec board = DefaultCalibrationBoard();
  EXPECT_EQ(DetectBoard(cv::Mat(), board).size(), 0u);
  const BoardObservation blank = DetectBoard(cv::Mat(480, 640, CV_8UC3, cv::Scalar(128, 128, 128)), board);
  EXPECT_EQ(blank.size(), 0u);
  EXPECT_TRUE(blank.corner_covariances_px2.empty());
}

}  // namespace
}  // namespace facework
