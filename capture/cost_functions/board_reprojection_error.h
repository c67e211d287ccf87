#ifndef FACEWORK_CAPTURE_COST_FUNCTIONS_BOARD_REPROJECTION_ERROR_H_
#define FACEWORK_CAPTURE_COST_FUNCTIONS_BOARD_REPROJECTION_ERROR_H_

#include <ceres/autodiff_cost_function.h>
#include <Eigen/Core>
#include <Eigen/Geometry>

#include "core/camera.h"

namespace facework {

// Reprojection residual of one board corner seen by one camera, whitened by
// the square root of the observation's information W (W^T W = Sigma^-1 up to
// a common scale; the identity leaves it in px):
//   r = W (Project(intrinsics, camera_from_world * (world_from_board * corner))
//          - observed_px),
// with both poses as a unit quaternion (Eigen order x, y, z, w) and a
// translation [m], and the nine OpenCV intrinsics of CameraIntrinsics.
class BoardReprojectionError {
 public:
  BoardReprojectionError(const Eigen::Vector3d& corner_in_board, const Eigen::Vector2d& observed_px,
                         const Eigen::Matrix2d& sqrt_information = Eigen::Matrix2d::Identity())
      : corner_in_board_(corner_in_board), observed_px_(observed_px), sqrt_information_(sqrt_information) {}

  template <typename T>
  bool operator()(const T* intrinsics, const T* camera_q, const T* camera_t, const T* board_q,
                  const T* board_t, T* residual) const {
    const Eigen::Map<const Eigen::Quaternion<T>> q_board(board_q);
    const Eigen::Map<const Eigen::Matrix<T, 3, 1>> t_board(board_t);
    const Eigen::Matrix<T, 3, 1> in_world = q_board * corner_in_board_.cast<T>() + t_board;
    const Eigen::Map<const Eigen::Quaternion<T>> q_camera(camera_q);
    const Eigen::Map<const Eigen::Matrix<T, 3, 1>> t_camera(camera_t);
    const Eigen::Matrix<T, 3, 1> in_camera = q_camera * in_world + t_camera;
    T pixel[2];
    if (!ProjectCameraPoint(intrinsics, in_camera.data(), pixel)) return false;
    const T ex = pixel[0] - T(observed_px_.x());
    const T ey = pixel[1] - T(observed_px_.y());
    residual[0] = T(sqrt_information_(0, 0)) * ex + T(sqrt_information_(0, 1)) * ey;
    residual[1] = T(sqrt_information_(1, 0)) * ex + T(sqrt_information_(1, 1)) * ey;
    return true;
  }

  static ceres::CostFunction* Create(const Eigen::Vector3d& corner_in_board, const Eigen::Vector2d& observed_px,
                                     const Eigen::Matrix2d& sqrt_information = Eigen::Matrix2d::Identity()) {
    return new ceres::AutoDiffCostFunction<BoardReprojectionError, 2, CameraIntrinsics::kNumParams, 4, 3, 4, 3>(
        new BoardReprojectionError(corner_in_board, observed_px, sqrt_information));
  }

 private:
  const Eigen::Vector3d corner_in_board_;
  const Eigen::Vector2d observed_px_;
  const Eigen::Matrix2d sqrt_information_;
};

}  // namespace facework

#endif  // FACEWORK_CAPTURE_COST_FUNCTIONS_BOARD_REPROJECTION_ERROR_H_
