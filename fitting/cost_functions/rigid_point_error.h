#ifndef FACEWORK_FITTING_COST_FUNCTIONS_RIGID_POINT_ERROR_H_
#define FACEWORK_FITTING_COST_FUNCTIONS_RIGID_POINT_ERROR_H_

#include <ceres/autodiff_cost_function.h>

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace facework {

// Residual of one rigid bead [m]: r = q * x_in_head + t - x_in_world, with
// the world_from_head rotation as a unit quaternion (Eigen order x, y, z, w).
class RigidPointError {
 public:
  RigidPointError(const Eigen::Vector3d& in_head, const Eigen::Vector3d& in_world)
      : in_head_(in_head), in_world_(in_world) {}

  template <typename T>
  bool operator()(const T* q, const T* t, T* residual) const {
    const Eigen::Map<const Eigen::Quaternion<T>> rotation(q);
    const Eigen::Map<const Eigen::Matrix<T, 3, 1>> translation(t);
    Eigen::Map<Eigen::Matrix<T, 3, 1>> r(residual);
    r = rotation * in_head_.cast<T>() + translation - in_world_.cast<T>();
    return true;
  }

  static ceres::CostFunction* Create(const Eigen::Vector3d& in_head, const Eigen::Vector3d& in_world) {
    return new ceres::AutoDiffCostFunction<RigidPointError, 3, 4, 3>(new RigidPointError(in_head, in_world));
  }

 private:
  const Eigen::Vector3d in_head_;
  const Eigen::Vector3d in_world_;
};

}  // namespace facework

#endif  // FACEWORK_FITTING_COST_FUNCTIONS_RIGID_POINT_ERROR_H_
