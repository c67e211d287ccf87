// A synthetic camera rig shared by the capture tests.
#ifndef FACEWORK_TESTS_CAPTURE_TEST_RIG_H_
#define FACEWORK_TESTS_CAPTURE_TEST_RIG_H_

#include <cmath>
#include <string>
#include <vector>

#include "core/camera.h"

namespace facework {

// Four cameras 0.6 m from the origin, spread over 80 degrees, looking at it,
// with some distortion.
inline std::vector<Camera> MakeRig() {
  std::vector<Camera> cameras;
  for (int c = 0; c < 4; ++c) {
    const double yaw = (-40.0 + 80.0 * c / 3.0) * M_PI / 180.0;
    Camera camera;
    camera.id = "cam" + std::to_string(c);
    camera.width = 640;
    camera.height = 480;
    camera.intrinsics = CameraIntrinsics(900, 900, 320, 240, -0.1, 0.05, 0.001, -0.001, 0.0);
    const Eigen::Vector3d centre(0.6 * std::sin(yaw), 0.05 * (c % 2), 0.6 * std::cos(yaw));
    // Camera z towards the origin, y down.
    const Eigen::Vector3d z = (-centre).normalized();
    const Eigen::Vector3d x = Eigen::Vector3d::UnitY().cross(z).normalized();
    const Eigen::Vector3d y = z.cross(x);
    Eigen::Matrix3d world_from_camera;
    world_from_camera << x, y, z;
    camera.world_from_camera = Rigid3d(Eigen::Quaterniond(world_from_camera), centre);
    cameras.push_back(camera);
  }
  return cameras;
}

}  // namespace facework

#endif  // FACEWORK_TESTS_CAPTURE_TEST_RIG_H_
