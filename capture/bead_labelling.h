#ifndef FACEWORK_CAPTURE_BEAD_LABELLING_H_
#define FACEWORK_CAPTURE_BEAD_LABELLING_H_

#include <Eigen/Core>
#include <vector>

#include "capture/bead_detector.h"
#include "capture/triangulation.h"
#include "core/camera.h"
#include "core/point_alignment.h"

namespace facework {

// A point triangulated from detections that carry no bead id yet.
struct UnlabelledPoint {
  TriangulatedPoint point;
  int colour = -1;
  std::vector<int> detection;  // per camera: the detection used, or -1
};

struct MultiviewMatchOptions {
  // A pair of same-colour detections is a candidate when each lies this close
  // to the other's epipolar line [px].
  double epipolar_px = 2.0;
  // A third camera confirms a candidate when a same-colour detection lies
  // this close to the candidate's projection [px]; also the triangulation
  // inlier threshold.
  double confirm_px = 2.0;
  // Points seen by fewer cameras are left out: with two views, same-colour
  // beads along one epipolar line are ambiguous.
  int min_views = 3;
  void Check() const;
};

// Finds the beads seen by several cameras without knowing which is which:
// every pair of same-colour detections of two cameras that satisfy the
// epipolar constraint is triangulated and confirmed in the other cameras;
// candidates are then accepted greedily, most views and lowest reprojection
// error first, each detection used at most once. detections[c] are camera
// c's. Deterministic.
std::vector<UnlabelledPoint> MatchUnlabelled(const std::vector<Camera>& cameras,
                                             const std::vector<std::vector<BeadDetection>>& detections,
                                             const MultiviewMatchOptions& options);

struct LayoutRegistrationOptions {
  // Rotations tried as starting points of the ICP (deterministic, spread
  // over SO(3)): the chart's frame may be anything.
  int num_starts = 192;
  int icp_iterations = 30;
  // Fraction of the closest pairs kept in each ICP step (trimmed ICP).
  double trim_fraction = 0.7;
  // After alignment a chart bead and a point of its colour closer than this
  // are paired [m].
  double gate_m = 0.008;
  void Check() const;
};

// A similarity world_from_chart = (scale, rotation, translation) and the
// bead-to-point pairing it gives.
struct LayoutRegistration {
  double scale = 1.0;
  Eigen::Matrix3d rotation = Eigen::Matrix3d::Identity();
  Eigen::Vector3d translation = Eigen::Vector3d::Zero();
  std::vector<int> point_of_bead;  // per chart bead: index of its point, or -1
  int num_paired = 0;
  double rms_m = 0.0;  // of the paired beads after alignment

  Eigen::Vector3d Apply(const Eigen::Vector3d& x_in_chart) const {
    return scale * (rotation * x_in_chart) + translation;
  }
};

// Registers a labelled chart (each bead's nominal position and colour) to
// unlabelled coloured points: trimmed ICP with a similarity (Umeyama 1991)
// where each chart bead pairs with the nearest point of its own colour, from
// num_starts rotations about the centroids, keeping the start that pairs the
// most beads within the gate (then the lowest RMS); the pairing is finally
// a minimum-cost assignment (each point used once). Returns num_paired = 0
// when nothing registers (fewer than 3 points).
LayoutRegistration RegisterLayout(const std::vector<Eigen::Vector3d>& chart_m, const std::vector<int>& chart_colour,
                                  const std::vector<Eigen::Vector3d>& points_m, const std::vector<int>& point_colour,
                                  const LayoutRegistrationOptions& options);

}  // namespace facework

#endif  // FACEWORK_CAPTURE_BEAD_LABELLING_H_
