#ifndef FACEWORK_CORE_CAMERA_H_
#define FACEWORK_CORE_CAMERA_H_

#include <array>
#include <optional>
#include <string>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "core/rigid3.h"

namespace facework {

// Intrinsics of OpenCV's pinhole camera with radial/tangential distortion
// (the model of cv::projectPoints and cv::calibrateCamera with five
// coefficients). A point (X, Y, Z) in the camera frame (x right, y down,
// z forward, metres) maps to pixels as
//   x = X/Z, y = Y/Z, r2 = x^2 + y^2,
//   radial = 1 + k1 r2 + k2 r2^2 + k3 r2^3,
//   x' = x radial + 2 p1 x y + p2 (r2 + 2 x^2),
//   y' = y radial + p1 (r2 + 2 y^2) + 2 p2 x y,
//   u = fx x' + cx, v = fy y' + cy.
// Pixel centres are at integer coordinates (OpenCV's convention).
struct CameraIntrinsics {
  // Parameter block order, used by Ceres functors and by serialisation.
  enum Index { kFx = 0, kFy, kCx, kCy, kK1, kK2, kP1, kP2, kK3, kNumParams };
  std::array<double, kNumParams> params{};

  CameraIntrinsics() = default;
  CameraIntrinsics(double fx, double fy, double cx, double cy, double k1 = 0, double k2 = 0,
                   double p1 = 0, double p2 = 0, double k3 = 0)
      : params{fx, fy, cx, cy, k1, k2, p1, p2, k3} {}

  double fx() const { return params[kFx]; }
  double fy() const { return params[kFy]; }
  double cx() const { return params[kCx]; }
  double cy() const { return params[kCy]; }
  // The 3x3 camera matrix K.
  Eigen::Matrix3d K() const;
  const double* data() const { return params.data(); }
  double* data() { return params.data(); }
};

// Applies the distortion of CameraIntrinsics to normalised coordinates (x, y).
template <typename T>
void DistortNormalized(const T* params, const T& x, const T& y, T* xd, T* yd) {
  using I = CameraIntrinsics;
  const T r2 = x * x + y * y;
  const T radial = T(1) + r2 * (params[I::kK1] + r2 * (params[I::kK2] + r2 * params[I::kK3]));
  const T xy = x * y;
  *xd = x * radial + T(2) * params[I::kP1] * xy + params[I::kP2] * (r2 + T(2) * x * x);
  *yd = y * radial + params[I::kP1] * (r2 + T(2) * y * y) + T(2) * params[I::kP2] * xy;
}

// Projects a point in the camera frame to pixels; templated so that Ceres cost
// functors can use it with Jets. Returns false (pixel untouched) when the
// point is not in front of the camera.
template <typename T>
bool ProjectCameraPoint(const T* params, const T* point_in_camera, T* pixel) {
  using I = CameraIntrinsics;
  if (!(point_in_camera[2] > T(0))) return false;
  const T x = point_in_camera[0] / point_in_camera[2];
  const T y = point_in_camera[1] / point_in_camera[2];
  T xd, yd;
  DistortNormalized(params, x, y, &xd, &yd);
  pixel[0] = params[I::kFx] * xd + params[I::kCx];
  pixel[1] = params[I::kFy] * yd + params[I::kCy];
  return true;
}

// Projects a world point through camera_from_world, given as a unit
// quaternion in Eigen's storage order (x, y, z, w; what Ceres's
// EigenQuaternionManifold parameterises) and a translation.
template <typename T>
bool ProjectWorldPoint(const T* params, const T* camera_from_world_rotation,
                       const T* camera_from_world_translation, const T* point_in_world,
                       T* pixel) {
  const Eigen::Map<const Eigen::Quaternion<T>> q(camera_from_world_rotation);
  const Eigen::Map<const Eigen::Matrix<T, 3, 1>> t(camera_from_world_translation);
  const Eigen::Map<const Eigen::Matrix<T, 3, 1>> x(point_in_world);
  const Eigen::Matrix<T, 3, 1> x_in_camera = q * x + t;
  return ProjectCameraPoint(params, x_in_camera.data(), pixel);
}

// Inverts the distortion: finds normalised (x, y) with Distort(x, y) = (xd, yd)
// by Newton's method from (xd, yd), with a fixed number of iterations so that
// it is differentiable with Jets. Converges to 1e-12 for the distortion of
// real lenses inside the image; far outside, where the model folds over, the
// result is the nearest stationary point and should not be trusted.
template <typename T>
void UndistortNormalized(const T* params, const T& xd, const T& yd, T* x, T* y,
                         int iterations = 20) {
  using I = CameraIntrinsics;
  T u = xd;
  T v = yd;
  for (int i = 0; i < iterations; ++i) {
    T fu, fv;
    DistortNormalized(params, u, v, &fu, &fv);
    const T r2 = u * u + v * v;
    const T k1 = params[I::kK1], k2 = params[I::kK2], k3 = params[I::kK3];
    const T p1 = params[I::kP1], p2 = params[I::kP2];
    const T radial = T(1) + r2 * (k1 + r2 * (k2 + r2 * k3));
    const T dradial = k1 + r2 * (T(2) * k2 + T(3) * k3 * r2);  // d radial / d r2
    // Jacobian of (fu, fv) with respect to (u, v).
    const T j00 = radial + T(2) * u * u * dradial + T(2) * p1 * v + T(6) * p2 * u;
    const T j01 = T(2) * u * v * dradial + T(2) * p1 * u + T(2) * p2 * v;
    const T j10 = T(2) * u * v * dradial + T(2) * p1 * u + T(2) * p2 * v;
    const T j11 = radial + T(2) * v * v * dradial + T(6) * p1 * v + T(2) * p2 * u;
    const T det = j00 * j11 - j01 * j10;
    const T ru = fu - xd;
    const T rv = fv - yd;
    u -= (j11 * ru - j01 * rv) / det;
    v -= (-j10 * ru + j00 * rv) / det;
  }
  *x = u;
  *y = v;
}

// Maps a pixel to the normalised ray (x, y, 1) in the camera frame.
template <typename T>
void UnprojectPixel(const T* params, const T* pixel, T* ray_in_camera) {
  using I = CameraIntrinsics;
  const T xd = (pixel[0] - params[I::kCx]) / params[I::kFx];
  const T yd = (pixel[1] - params[I::kCy]) / params[I::kFy];
  UndistortNormalized(params, xd, yd, &ray_in_camera[0], &ray_in_camera[1]);
  ray_in_camera[2] = T(1);
}

// A calibrated camera: intrinsics, image size and its pose in the world.
struct Camera {
  std::string id;
  int width = 0;
  int height = 0;
  CameraIntrinsics intrinsics;
  Rigid3d world_from_camera;

  Rigid3d CameraFromWorld() const { return world_from_camera.Inverse(); }
  Eigen::Vector3d Centre() const { return world_from_camera.translation; }

  // Pixel of a world point, or nullopt when it is not in front of the camera.
  // The pixel may lie outside the image; see InImage().
  std::optional<Eigen::Vector2d> Project(const Eigen::Vector3d& point_in_world) const;
  std::optional<Eigen::Vector2d> ProjectFromCamera(const Eigen::Vector3d& point_in_camera) const;
  // Unit-depth ray (x, y, 1) in the camera frame through a pixel.
  Eigen::Vector3d Unproject(const Eigen::Vector2d& pixel) const;
  // Unit direction in the world of the ray through a pixel.
  Eigen::Vector3d RayDirectionInWorld(const Eigen::Vector2d& pixel) const;
  // True when the pixel lies inside the image, whose pixels span
  // [-0.5, width - 0.5) x [-0.5, height - 0.5).
  bool InImage(const Eigen::Vector2d& pixel, double margin_px = 0.0) const;
};

}  // namespace facework

#endif  // FACEWORK_CORE_CAMERA_H_
