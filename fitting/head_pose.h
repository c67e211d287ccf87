#ifndef FACEWORK_FITTING_HEAD_POSE_H_
#define FACEWORK_FITTING_HEAD_POSE_H_

#include <Eigen/Core>
#include <optional>
#include <vector>

#include "capture/marker_set.h"
#include "core/rigid3.h"
#include "core/time_base.h"
#include "core/trajectory.h"

namespace facework {

struct HeadPoseOptions {
  int min_beads = 3;  // fewer rigid beads seen: the frame is flagged, no pose
  // After the first fit, the worst bead is dropped while its residual
  // exceeds this and more than min_beads remain [m].
  double outlier_m = 0.0015;
  double huber_m = 0.0003;       // robust loss scale of the Ceres refinement [m]
  int reference_iterations = 3;  // generalised Procrustes rounds for the rigid shape
  bool refine = true;            // step 3 (off: Kabsch alone, the baseline)
  void Check() const;
};

// The head's rigid motion over a session.
struct HeadPoseTrack {
  // The rigid beads' shape in the head frame [m] (centroid at the origin, axes
  // those of the world at the reference frame), one per rigid bead.
  std::vector<int> rigid_markers;  // indices into the marker set
  std::vector<Eigen::Vector3d> rigid_in_head;
  // Per frame: world_from_head, or nullopt when the frame is flagged.
  std::vector<std::optional<Rigid3d>> world_from_head;
  std::vector<double> rms_m;    // residual of the used rigid beads (NaN if flagged)
  std::vector<int> beads_used;  // rigid beads used (0 if flagged)
  int64_t num_flagged() const;
};

// Head pose per frame from the rigid beads (forehead, nose bridge, temples):
//   1. the rigid shape: the beads at the first frame where all are measured,
//      refined by generalised Procrustes over all frames (each frame aligned
//      to the shape, the shape re-estimated as the mean);
//   2. per frame, Kabsch (Umeyama 1991 without scale) from the shape to the
//      measured rigid beads (filled samples are not used), dropping the worst
//      bead while its residual exceeds outlier_m;
//   3. a Ceres refinement of the pose under a Huber loss.
// Frames with fewer than min_beads usable rigid beads are flagged (nullopt),
// never an error. An Error when fewer than 3 rigid markers are given or no
// frame holds them all.
HeadPoseTrack EstimateHeadPose(const MarkerSet& beads, const std::vector<int>& rigid_markers,
                               const HeadPoseOptions& options);

// Every marker in the head frame: x_head = world_from_head^-1 x_world. Samples
// of flagged frames become gaps; filled flags are kept.
MarkerSet ToHeadFrame(const MarkerSet& beads, const HeadPoseTrack& pose);

// The pose track as a trajectory (the layout of the virtual speaker's
// ground_truth/head_pose.ftraj plus quality): channels qw qx qy qz (the
// world_from_head rotation), tx ty tz [m], rms_m and beads_used; flagged
// frames invalid.
Trajectory HeadPoseTrajectory(const HeadPoseTrack& pose, const TimeBase& time_base);

// world_from_head at a frame of a trajectory whose first seven channels are
// qw qx qy qz tx ty tz (quaternion normalised), or nullopt when the frame is
// out of range or invalid.
std::optional<Rigid3d> PoseInTrajectory(const Trajectory& trajectory, int64_t frame);

}  // namespace facework

#endif  // FACEWORK_FITTING_HEAD_POSE_H_
