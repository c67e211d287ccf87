#ifndef FACEWORK_CORE_RIGID3_H_
#define FACEWORK_CORE_RIGID3_H_

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace facework {

// A rigid transform b_from_a: x_in_b = rotation * x_in_a + translation.
// Named target_from_source everywhere (head_from_world, world_from_camera).
struct Rigid3d {
  Eigen::Quaterniond rotation = Eigen::Quaterniond::Identity();
  Eigen::Vector3d translation = Eigen::Vector3d::Zero();

  Rigid3d() = default;
  Rigid3d(const Eigen::Quaterniond& r, const Eigen::Vector3d& t) : rotation(r), translation(t) {}

  Eigen::Vector3d operator*(const Eigen::Vector3d& x) const { return rotation * x + translation; }
  // (c_from_b * b_from_a) = c_from_a.
  Rigid3d operator*(const Rigid3d& b_from_a) const {
    return Rigid3d(rotation * b_from_a.rotation, rotation * b_from_a.translation + translation);
  }
  Rigid3d Inverse() const {
    const Eigen::Quaterniond r_inv = rotation.conjugate();
    return Rigid3d(r_inv, -(r_inv * translation));
  }
  // The 3x4 matrix [R | t].
  Eigen::Matrix<double, 3, 4> ToMatrix() const {
    Eigen::Matrix<double, 3, 4> m;
    m.leftCols<3>() = rotation.toRotationMatrix();
    m.col(3) = translation;
    return m;
  }
  // From an angle-axis vector (radians times unit axis) and a translation.
  static Rigid3d FromAngleAxis(const Eigen::Vector3d& angle_axis, const Eigen::Vector3d& t) {
    const double angle = angle_axis.norm();
    if (angle < 1e-300) return Rigid3d(Eigen::Quaterniond::Identity(), t);
    return Rigid3d(Eigen::Quaterniond(Eigen::AngleAxisd(angle, angle_axis / angle)), t);
  }
};

// Angle of the rotation between two poses [rad], and the distance between
// their translations; the usual pose-error pair.
inline double RotationErrorRad(const Rigid3d& a, const Rigid3d& b) {
  return a.rotation.angularDistance(b.rotation);
}

}  // namespace facework

#endif  // FACEWORK_CORE_RIGID3_H_
