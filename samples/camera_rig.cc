#include "samples/camera_rig.h"

#include <cmath>

#include "core/error.h"
#include "core/random.h"
#include "core/strings.h"

namespace facework {

void CameraRigOptions::Check() const {
  if (num_cameras < 1 || num_cameras > 16) {
    throw Error(StrCat("camera rig: --cameras must be in [1, 16], got ", num_cameras));
  }
  if (width < 160 || height < 120 || width > 8192 || height > 8192) {
    throw Error(StrCat("camera rig: --size must be between 160x120 and 8192x8192, got ", width, "x", height));
  }
  if (!(distance_m >= 0.2 && distance_m <= 3.0)) {
    throw Error(StrCat("camera rig: distance must be in [0.2, 3] m, got ", distance_m));
  }
  if (!(horizontal_fov_deg >= 5 && horizontal_fov_deg <= 90)) {
    throw Error(StrCat("camera rig: field of view must be in [5, 90] degrees, got ", horizontal_fov_deg));
  }
}

Rigid3d LookAt(const Eigen::Vector3d& centre, const Eigen::Vector3d& target, double roll_rad) {
  const Eigen::Vector3d z = (target - centre).normalized();
  const Eigen::Vector3d x = z.cross(Eigen::Vector3d::UnitY()).normalized();
  const Eigen::Vector3d y = z.cross(x);
  Eigen::Matrix3d r;
  r.col(0) = x;
  r.col(1) = y;
  r.col(2) = z;
  const Eigen::Matrix3d roll = Eigen::AngleAxisd(roll_rad, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  return Rigid3d(Eigen::Quaterniond(r * roll), centre);
}

std::vector<Camera> MakeCameraRig(const CameraRigOptions& options, uint64_t seed) {
  options.Check();
  Rng rng(seed);
  const Eigen::Vector3d target(0.0, -0.03, 0.01);  // between chin and nose
  std::vector<Camera> cameras;
  const int n = options.num_cameras;
  const double spread_deg = n == 1 ? 0.0 : std::min(50.0, 17.0 * (n - 1));
  for (int i = 0; i < n; ++i) {
    const double azimuth = (n == 1 ? 0.0 : -spread_deg + 2.0 * spread_deg * i / (n - 1)) + rng.Uniform(-3, 3);
    const double elevation = (i % 2 == 0 ? 8.0 : -6.0) + rng.Uniform(-2, 2);
    const double distance = options.distance_m * rng.Uniform(0.94, 1.06);
    const double a = azimuth * M_PI / 180.0, e = elevation * M_PI / 180.0;
    const Eigen::Vector3d centre =
        target + distance * Eigen::Vector3d(std::sin(a) * std::cos(e), std::sin(e), std::cos(a) * std::cos(e));
    Camera camera;
    camera.id = StrCat("cam", i);
    camera.width = options.width;
    camera.height = options.height;
    const double fx = 0.5 * options.width / std::tan(0.5 * options.horizontal_fov_deg * M_PI / 180.0) *
                      rng.Uniform(0.97, 1.03);
    const double fy = fx * (1.0 + rng.Uniform(-0.002, 0.002));
    const double cx = 0.5 * (options.width - 1) + rng.Uniform(-8, 8);
    const double cy = 0.5 * (options.height - 1) + rng.Uniform(-8, 8);
    camera.intrinsics = CameraIntrinsics(fx, fy, cx, cy, rng.Uniform(-0.18, -0.08), rng.Uniform(0.02, 0.15),
                                         rng.Uniform(-8e-4, 8e-4), rng.Uniform(-8e-4, 8e-4), 0.0);
    camera.world_from_camera = LookAt(centre, target + Eigen::Vector3d(rng.Uniform(-0.01, 0.01), rng.Uniform(-0.01, 0.01), 0.0),
                                      rng.Uniform(-2, 2) * M_PI / 180.0);
    cameras.push_back(camera);
  }
  return cameras;
}

}  // namespace facework
