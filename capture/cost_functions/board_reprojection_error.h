#ifndef FACEWORK_CAPTURE_COST_FUNCTIONS_BOARD_REPROJECTION_ERROR_H_
#define FACEWORK_CAPTURE_COST_FUNCTIONS_BOARD_REPROJECTION_ERROR_H_

#include <ceres/autodiff_cost_function.h>
#include <Eigen/Core>
#include <Eigen/Geometry>

#include "core/camera.h"

namespace facework {

// Reprojection residual of one board corner seen by one camera [px]:
//   r = Project(intrinsics, camera_from_world * (world_from_board * corner))
//       - observed_px,
// with both poses as a unit quaternion (Eigen order x, y, z, w) and a
// translation [m], and the nine OpenCV intrinsics of CameraIntrinsics.
class BoardReprojectionError {
 public:
  BoardReprojectionError(const Eigen::Vector3d& corner_in_board, const Eigen::Vector2d& observed_px)
      : corner_in_board_(corner_in_board), observed_px_(observed_px) {}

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
    residual[0] = pixel[0] - T(observed_px_.x());
    residual[1] = pixel[1] - T(observed_px_.y());
    return true;
  }

  static ceres::CostFunction* Create(const Eigen::Vector3d& corner_in_board, const Eigen::Vector2d& observed_px) {
    return new ceres::AutoDiffCostFunction<BoardReprojectionError, 2, CameraIntrinsics::kNumParams, 4, 3, 4, 3>(
        new BoardReprojectionError(corner_in_board, observed_px));
  }

 private:
  const Eigen::Vector3d corner_in_board_;
  const Eigen::Vector2d observed_px_;
};

}  // namespace facework

#endif  // FACEWORK_CAPTURE_COST_FUNCTIONS_BOARD_REPROJECTION_ERROR_H_
