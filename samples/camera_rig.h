#ifndef FACEWORK_SAMPLES_CAMERA_RIG_H_
#define FACEWORK_SAMPLES_CAMERA_RIG_H_

#include <cstdint>
#include <vector>

#include "core/camera.h"

namespace facework {

struct CameraRigOptions {
  int num_cameras = 4;
  int width = 640;
  int height = 480;
  double distance_m = 0.50;  // camera centre to the lower face
  // Horizontal field of view; 29 x 22 cm at 50 cm for 640 x 480 frames.
  double horizontal_fov_deg = 32.0;
  void Check() const;
};

// Places synchronised cameras on an arc in front of the speaker (azimuths
// spread over about +-50 degrees, alternating elevations, a little roll),
// aimed at the lower face, with realistic lens intrinsics: principal point a
// few pixels off centre, fx/fy within 0.2 %, barrel distortion k1 in
// [-0.18, -0.08], k2 in [0.02, 0.15] and small tangential terms. Camera ids
// are "cam0", "cam1", ...; world = head frame at rest.
std::vector<Camera> MakeCameraRig(const CameraRigOptions& options, uint64_t seed);

// A camera at `centre` looking at `target`, image x to the right of the
// view with world +y up (the camera's y axis points down).
Rigid3d LookAt(const Eigen::Vector3d& centre, const Eigen::Vector3d& target, double roll_rad = 0.0);

}  // namespace facework

#endif  // FACEWORK_SAMPLES_CAMERA_RIG_H_
