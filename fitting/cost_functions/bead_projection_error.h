#ifndef FACEWORK_FITTING_COST_FUNCTIONS_BEAD_PROJECTION_ERROR_H_
#define FACEWORK_FITTING_COST_FUNCTIONS_BEAD_PROJECTION_ERROR_H_

#include <ceres/cost_function.h>
#include <ceres/jet.h>
#include <ceres/rotation.h>

#include <Eigen/Core>

#include "core/camera.h"

namespace facework {

// Reprojection residual of one model bead in one camera [px], for
// analysis-by-synthesis tracking:
//   y = mean_b + L_b^T a                (the bead in the head frame, model)
//   x = Exp(delta) * (R0 * y) + t       (world; R0 the frame's base rotation)
//   r = s (Project(camera, x) - observed)
// s is the square root of the bead's weight (ArticulatoryModel::bead_weight),
// so that the squared residual carries the weight.
// Parameter blocks: pose = (delta [rad, angle-axis], t [m]) and the K
// articulatory parameters a. Jacobians are exact: Jets of dimension 9 over
// (delta, t, R0 y) give d r / d pose and d r / d(R0 y), which the chain rule
// takes to d r / d a = d r / d(R0 y) * R0 L_b^T. `rotated_loading` (3 x K,
// R0 L_b^T) and the camera must outlive the cost function. A point behind
// the camera makes the evaluation fail (Ceres then shortens the step).
class BeadProjectionError : public ceres::CostFunction {
 public:
  BeadProjectionError(const Camera& camera, const Eigen::Vector3d& rotated_mean,
                      const Eigen::Matrix<double, 3, Eigen::Dynamic>& rotated_loading,
                      const Eigen::Vector2d& observed_px, double scale = 1.0)
      : camera_(camera),
        rotated_mean_(rotated_mean),
        rotated_loading_(rotated_loading),
        observed_px_(observed_px),
        scale_(scale) {
    set_num_residuals(2);
    mutable_parameter_block_sizes()->push_back(6);
    mutable_parameter_block_sizes()->push_back(static_cast<int32_t>(rotated_loading.cols()));
    const Eigen::Matrix3d r = camera.CameraFromWorld().rotation.toRotationMatrix();
    for (int i = 0; i < 9; ++i) camera_from_world_r_[i] = r(i / 3, i % 3);
    for (int i = 0; i < 3; ++i) camera_from_world_t_[i] = camera.CameraFromWorld().translation[i];
  }

  bool Evaluate(double const* const* parameters, double* residuals, double** jacobians) const override {
    using Jet = ceres::Jet<double, 9>;
    const double* pose = parameters[0];
    const Eigen::Index k = rotated_loading_.cols();
    const Eigen::Map<const Eigen::VectorXd> a(parameters[1], k);
    const Eigen::Vector3d z = rotated_mean_ + rotated_loading_ * a;
    Jet delta[3], zj[3], x[3];
    for (int i = 0; i < 3; ++i) {
      delta[i] = Jet(pose[i], i);
      zj[i] = Jet(z[i], 6 + i);
    }
    ceres::AngleAxisRotatePoint(delta, zj, x);
    for (int i = 0; i < 3; ++i) x[i] += Jet(pose[3 + i], 3 + i);
    Jet xc[3];
    for (int i = 0; i < 3; ++i) {
      xc[i] = Jet(camera_from_world_t_[i]);
      for (int j = 0; j < 3; ++j) xc[i] += camera_from_world_r_[3 * i + j] * x[j];
    }
    Jet params[CameraIntrinsics::kNumParams];
    for (int i = 0; i < CameraIntrinsics::kNumParams; ++i) params[i] = Jet(camera_.intrinsics.params[i]);
    Jet pixel[2];
    if (!ProjectCameraPoint(params, xc, pixel)) return false;
    residuals[0] = scale_ * (pixel[0].a - observed_px_.x());
    residuals[1] = scale_ * (pixel[1].a - observed_px_.y());
    if (jacobians == nullptr) return true;
    if (jacobians[0] != nullptr) {
      for (int r = 0; r < 2; ++r) {
        for (int j = 0; j < 6; ++j) jacobians[0][6 * r + j] = scale_ * pixel[r].v[j];
      }
    }
    if (jacobians[1] != nullptr) {
      for (int r = 0; r < 2; ++r) {
        const Eigen::RowVector3d dz = scale_ * pixel[r].v.segment<3>(6).transpose();
        Eigen::Map<Eigen::RowVectorXd>(jacobians[1] + r * k, k) = dz * rotated_loading_;
      }
    }
    return true;
  }

 private:
  const Camera& camera_;
  const Eigen::Vector3d rotated_mean_;
  const Eigen::Matrix<double, 3, Eigen::Dynamic>& rotated_loading_;
  const Eigen::Vector2d observed_px_;
  const double scale_;
  double camera_from_world_r_[9];
  double camera_from_world_t_[3];
};

// The temporal prior of model-based tracking: residuals
//   (delta / sigma_rotation, (t - t_prev) / sigma_translation, (a - a_prev) / sigma_parameter)
// over the pose block (delta, t) and the parameter block a. delta is the
// rotation from the previous frame's (the base rotation R0 is the previous
// frame's), so its prior mean is zero.
class TemporalPrior : public ceres::CostFunction {
 public:
  TemporalPrior(const Eigen::Vector3d& previous_t, const Eigen::VectorXd& previous_a, double sigma_rotation_rad,
                double sigma_translation_m, double sigma_parameter)
      : previous_t_(previous_t),
        previous_a_(previous_a),
        inv_rotation_(1.0 / sigma_rotation_rad),
        inv_translation_(1.0 / sigma_translation_m),
        inv_parameter_(1.0 / sigma_parameter) {
    set_num_residuals(static_cast<int>(6 + previous_a.size()));
    mutable_parameter_block_sizes()->push_back(6);
    mutable_parameter_block_sizes()->push_back(static_cast<int32_t>(previous_a.size()));
  }

  bool Evaluate(double const* const* parameters, double* residuals, double** jacobians) const override {
    const int k = static_cast<int>(previous_a_.size());
    const int n = 6 + k;
    for (int i = 0; i < 3; ++i) residuals[i] = parameters[0][i] * inv_rotation_;
    for (int i = 0; i < 3; ++i) residuals[3 + i] = (parameters[0][3 + i] - previous_t_[i]) * inv_translation_;
    for (int i = 0; i < k; ++i) residuals[6 + i] = (parameters[1][i] - previous_a_[i]) * inv_parameter_;
    if (jacobians == nullptr) return true;
    if (jacobians[0] != nullptr) {
      std::fill(jacobians[0], jacobians[0] + n * 6, 0.0);
      for (int i = 0; i < 6; ++i) jacobians[0][i * 6 + i] = i < 3 ? inv_rotation_ : inv_translation_;
    }
    if (jacobians[1] != nullptr) {
      std::fill(jacobians[1], jacobians[1] + n * k, 0.0);
      for (int i = 0; i < k; ++i) jacobians[1][(6 + i) * k + i] = inv_parameter_;
    }
    return true;
  }

 private:
  const Eigen::Vector3d previous_t_;
  const Eigen::VectorXd previous_a_;
  const double inv_rotation_, inv_translation_, inv_parameter_;
};

}  // namespace facework

#endif  // FACEWORK_FITTING_COST_FUNCTIONS_BEAD_PROJECTION_ERROR_H_
