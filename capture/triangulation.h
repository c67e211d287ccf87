#ifndef FACEWORK_CAPTURE_TRIANGULATION_H_
#define FACEWORK_CAPTURE_TRIANGULATION_H_

#include <Eigen/Core>
#include <cstdint>
#include <optional>
#include <vector>

#include "core/camera.h"

namespace facework {

// One camera's sighting of a point: the camera's index in the rig and the
// pixel (OpenCV convention, distorted, as detected).
struct PointObservation {
  int camera = -1;
  Eigen::Vector2d pixel_px = Eigen::Vector2d::Zero();
  double confidence = 1.0;  // the detection's (BeadDetection::confidence)
};

struct TriangulationOptions {
  // A view is an inlier when its reprojection error is below this [px].
  double inlier_threshold_px = 2.0;
  // Fewer inlier views than this and there is no point.
  int min_views = 2;
  // Two views whose rays meet at less than this angle [deg] do not fix depth;
  // such a point is rejected.
  double min_triangulation_angle_deg = 2.0;
  // Gauss-Newton iterations of the nonlinear refinement (0: DLT only).
  int refine_iterations = 8;
  // Views less confident than this (mostly beads partly hidden, whose
  // centroid is off) are left out when at least min_views others remain;
  // they are then in neither mask. 0 uses every view.
  double min_confidence = 0.3;
  void Check() const;
};

// A triangulated point and its quality.
struct TriangulatedPoint {
  Eigen::Vector3d position_m = Eigen::Vector3d::Zero();  // world frame
  double reprojection_rms_px = 0.0;                      // over the inlier views
  double ray_residual_m = 0.0;                           // RMS distance of the inlier rays to the point
  uint32_t inlier_mask = 0;                              // bit c: camera c was used
  uint32_t outlier_mask = 0;                             // bit c: camera c saw it but disagreed
  int num_inliers() const;
};

// Triangulates one point from its observations in several calibrated
// cameras (Hartley & Zisserman 2003, sec. 12.2 and 12.5):
//   1. linear: the DLT on undistorted normalised coordinates, each row
//      scaled so that all views weigh alike;
//   2. nonlinear: Gauss-Newton on the pixel reprojection error through the
//      full distortion model, from the DLT point;
//   3. robust: when some view's error exceeds the inlier threshold, every
//      pair of views is triangulated, the pair whose point has most inliers
//      (then the lowest error) is kept and the point re-estimated from its
//      inliers. With n views this is n(n-1)/2 trials: exhaustive, so the
//      result is deterministic.
// Returns nullopt when fewer than min_views views agree, when the point is
// behind a camera, or when the inlier rays meet at too small an angle.
// Observations must name distinct cameras (InternalError otherwise).
std::optional<TriangulatedPoint> TriangulatePoint(const std::vector<Camera>& cameras,
                                                  const std::vector<PointObservation>& observations,
                                                  const TriangulationOptions& options);

// The linear (DLT) step alone, for the given views; nullopt when degenerate.
std::optional<Eigen::Vector3d> TriangulateLinear(const std::vector<Camera>& cameras,
                                                 const std::vector<PointObservation>& observations);

// Gauss-Newton refinement of a point on its pixel reprojection error in the
// given views. Returns the refined point (the input if a step fails).
Eigen::Vector3d RefinePoint(const std::vector<Camera>& cameras, const std::vector<PointObservation>& observations,
                            const Eigen::Vector3d& initial_m, int iterations);

}  // namespace facework

#endif  // FACEWORK_CAPTURE_TRIANGULATION_H_
