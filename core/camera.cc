#include "core/camera.h"

namespace facework {

Eigen::Matrix3d CameraIntrinsics::K() const {
  Eigen::Matrix3d k;
  k << fx(), 0, cx(), 0, fy(), cy(), 0, 0, 1;
  return k;
}

std::optional<Eigen::Vector2d> Camera::ProjectFromCamera(
    const Eigen::Vector3d& point_in_camera) const {
  Eigen::Vector2d pixel;
  if (!ProjectCameraPoint(intrinsics.data(), point_in_camera.data(), pixel.data())) {
    return std::nullopt;
  }
  return pixel;
}

std::optional<Eigen::Vector2d> Camera::Project(const Eigen::Vector3d& point_in_world) const {
  return ProjectFromCamera(CameraFromWorld() * point_in_world);
}

Eigen::Vector3d Camera::Unproject(const Eigen::Vector2d& pixel) const {
  Eigen::Vector3d ray;
  UnprojectPixel(intrinsics.data(), pixel.data(), ray.data());
  return ray;
}

Eigen::Vector3d Camera::RayDirectionInWorld(const Eigen::Vector2d& pixel) const {
  return (world_from_camera.rotation * Unproject(pixel)).normalized();
}

bool Camera::InImage(const Eigen::Vector2d& pixel, double margin_px) const {
  return pixel.x() >= -0.5 + margin_px && pixel.y() >= -0.5 + margin_px &&
         pixel.x() < width - 0.5 - margin_px && pixel.y() < height - 0.5 - margin_px;
}

}  // namespace facework
