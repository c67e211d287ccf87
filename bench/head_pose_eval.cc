// Evaluates the head pose (issue 5, part 2) against the virtual speaker's
// ground truth, in one process: rotation and translation error per frame of
// ours (Kabsch with outlier rejection, then a Ceres refinement under a Huber
// loss) beside the baseline (Kabsch on every rigid bead, no refinement), from
// the pipeline's own triangulated beads (derived/beads_3d.ftraj: run
// `facework run` on the session first).
//
// Both the world frame (the calibration's) and the head frame (the rigid
// beads' shape) are gauge choices, so each is fixed once for the session:
// the world by the rigid fit of all measured rigid beads onto their true
// positions, the head by the mean offset between our head frame and the true
// one. Errors per frame: the angle of the remaining rotation, and the
// distance between the two head origins.
//   bench_head_pose_eval [--session DIR]
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <string>

#include "core/quantile.h"
#include "capture/marker_set.h"
#include "capture/session.h"
#include "core/error.h"
#include "core/point_alignment.h"
#include "core/trajectory_io.h"
#include "fitting/head_pose.h"

namespace fs = std::filesystem;
using namespace facework;

namespace {

void Report(const char* name, const HeadPoseTrack& track, const MarkerSet& beads, const Trajectory& truth_pose,
            const Trajectory& truth_world) {
  // The world gauge: all measured rigid beads onto the truth.
  std::vector<Eigen::Vector3d> a, b;
  for (int64_t f = 0; f < beads.num_frames(); ++f) {
    for (int m : track.rigid_markers) {
      if (!beads.IsValid(f, m) || beads.IsFilled(f, m)) continue;
      a.push_back(beads.Position(f, m));
      b.emplace_back(truth_world.value(f, 3 * m), truth_world.value(f, 3 * m + 1), truth_world.value(f, 3 * m + 2));
    }
  }
  const std::optional<Rigid3d> fit = FitRigid(a, b);
  if (!fit) throw Error("head pose eval: fewer than 3 measured rigid beads to align to the truth");
  const Rigid3d gt_from_est = *fit;
  // The head gauge: the mean of (ours)^-1 * truth.
  Eigen::Vector4d q_sum = Eigen::Vector4d::Zero();
  Eigen::Vector3d t_sum = Eigen::Vector3d::Zero();
  int n = 0;
  Eigen::Quaterniond first = Eigen::Quaterniond::Identity();
  for (int64_t f = 0; f < beads.num_frames(); ++f) {
    if (!track.world_from_head[f]) continue;
    const Rigid3d offset = (gt_from_est * *track.world_from_head[f]).Inverse() * *PoseInTrajectory(truth_pose, f);
    if (n == 0) first = offset.rotation;
    const Eigen::Quaterniond q =
        offset.rotation.dot(first) < 0 ? Eigen::Quaterniond(-offset.rotation.coeffs()) : offset.rotation;
    q_sum += q.coeffs();
    t_sum += offset.translation;
    ++n;
  }
  const Rigid3d head_offset(Eigen::Quaterniond(q_sum).normalized(), t_sum / std::max(n, 1));
  std::vector<double> rotation_deg, translation_mm;
  for (int64_t f = 0; f < beads.num_frames(); ++f) {
    if (!track.world_from_head[f]) continue;
    const Rigid3d ours = gt_from_est * *track.world_from_head[f] * head_offset;
    const Rigid3d truth = *PoseInTrajectory(truth_pose, f);
    rotation_deg.push_back(ours.rotation.angularDistance(truth.rotation) * 180.0 / M_PI);
    translation_mm.push_back(1000.0 * (ours.translation - truth.translation).norm());
  }
  std::printf("  %-40s %8.4f %8.4f %8.4f   %7.3f %7.3f %7.3f   %lld\n", name, Quantile(rotation_deg, 0.5),
              Quantile(rotation_deg, 0.95),
              rotation_deg.empty() ? NAN : *std::max_element(rotation_deg.begin(), rotation_deg.end()),
              Quantile(translation_mm, 0.5), Quantile(translation_mm, 0.95),
              translation_mm.empty() ? NAN : *std::max_element(translation_mm.begin(), translation_mm.end()),
              static_cast<long long>(track.num_flagged()));
}

}  // namespace

int main(int argc, char** argv) {
  fs::path session_dir = "build/demo/session";
  for (int i = 1; i + 1 < argc; ++i) {
    if (std::string(argv[i]) == "--session") session_dir = argv[++i];
  }
  try {
    const Session session = LoadSession(session_dir);
    const MarkerSet beads = ReadMarkerSetBinary(session.DerivedDir() / "beads_3d");
    const Trajectory truth_pose = ReadTrajectory(session_dir / "ground_truth" / "head_pose.ftraj");
    const Trajectory truth_world = ReadTrajectory(session_dir / "ground_truth" / "beads_world.ftraj");
    std::vector<int> rigid;
    for (const BeadSpec& b : session.beads) {
      if (b.rigid) rigid.push_back(beads.FindMarker(b.id));
    }
    std::printf("head pose on %s: %lld frames, %zu rigid beads\n", session_dir.c_str(),
                static_cast<long long>(beads.num_frames()), rigid.size());
    std::printf("  %-40s   rotation error [deg]          translation error [mm]    flagged\n", "");
    std::printf("  %-40s   median      p95      max    median     p95     max\n", "");
    HeadPoseOptions baseline;
    baseline.outlier_m = 1.0;  // never drops a bead
    baseline.refine = false;
    Report("Kabsch, every rigid bead (baseline)", EstimateHeadPose(beads, rigid, baseline), beads, truth_pose,
           truth_world);
    Report("ours: Kabsch + outliers + Ceres Huber", EstimateHeadPose(beads, rigid, HeadPoseOptions{}), beads,
           truth_pose, truth_world);
    std::printf("  targets: rotation <= 0.1 deg, translation <= 0.3 mm\n");
  } catch (const Error& e) {
    std::fprintf(stderr, "bench_head_pose_eval: %s\n", e.what());
    return 1;
  }
  return 0;
}
