#include "fitting/head_pose.h"

#include <ceres/ceres.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <limits>

#include "core/error.h"
#include "core/point_alignment.h"
#include "core/strings.h"
#include "fitting/cost_functions/rigid_point_error.h"

namespace facework {
namespace {

struct FramePose {
  std::optional<Rigid3d> pose;
  double rms = std::numeric_limits<double>::quiet_NaN();
  int used = 0;
};

// Steps 2 and 3 for one frame.
FramePose FitFrame(const std::vector<Eigen::Vector3d>& shape, const std::vector<Eigen::Vector3d>& measured,
                   const std::vector<char>& present, const HeadPoseOptions& options, bool refine) {
  std::vector<int> used;
  for (size_t k = 0; k < shape.size(); ++k) {
    if (present[k]) used.push_back(static_cast<int>(k));
  }
  FramePose out;
  if (static_cast<int>(used.size()) < std::max(3, options.min_beads)) return out;
  Rigid3d pose;
  while (true) {
    std::vector<Eigen::Vector3d> src, dst;
    for (int k : used) src.push_back(shape[k]), dst.push_back(measured[k]);
    const std::optional<Rigid3d> fit = FitRigid(src, dst);
    if (!fit) return out;  // degenerate: the frame is flagged
    pose = *fit;
    double worst = 0.0;
    size_t worst_index = 0;
    for (size_t i = 0; i < used.size(); ++i) {
      const double e = (pose * shape[used[i]] - measured[used[i]]).norm();
      if (e > worst) worst = e, worst_index = i;
    }
    if (worst <= options.outlier_m || static_cast<int>(used.size()) <= std::max(3, options.min_beads)) break;
    used.erase(used.begin() + static_cast<long>(worst_index));
  }
  if (refine) {
    double q[4] = {pose.rotation.x(), pose.rotation.y(), pose.rotation.z(), pose.rotation.w()};
    double t[3] = {pose.translation.x(), pose.translation.y(), pose.translation.z()};
    ceres::Problem problem;
    for (int k : used) {
      problem.AddResidualBlock(RigidPointError::Create(shape[k], measured[k]), new ceres::HuberLoss(options.huber_m), q,
                               t);
    }
    problem.SetManifold(q, new ceres::EigenQuaternionManifold);
    ceres::Solver::Options solver;
    solver.linear_solver_type = ceres::DENSE_QR;
    solver.max_num_iterations = 20;
    solver.num_threads = 1;
    ceres::Solver::Summary summary;
    ceres::Solve(solver, &problem, &summary);
    if (summary.IsSolutionUsable()) {
      pose = Rigid3d(Eigen::Quaterniond(q[3], q[0], q[1], q[2]).normalized(), Eigen::Vector3d(t[0], t[1], t[2]));
    }
  }
  double sum = 0.0;
  for (int k : used) sum += (pose * shape[k] - measured[k]).squaredNorm();
  out.pose = pose;
  out.rms = std::sqrt(sum / used.size());
  out.used = static_cast<int>(used.size());
  return out;
}

}  // namespace

void HeadPoseOptions::Check() const {
  if (min_beads < 3) throw Error(StrCat("head pose: min_beads must be >= 3, got ", min_beads));
  if (!(outlier_m > 0 && huber_m > 0)) throw Error("head pose: outlier and Huber scales must be > 0 m");
  if (reference_iterations < 0) throw Error("head pose: reference_iterations must be >= 0");
}

int64_t HeadPoseTrack::num_flagged() const {
  return std::count_if(world_from_head.begin(), world_from_head.end(), [](const auto& p) { return !p; });
}

HeadPoseTrack EstimateHeadPose(const MarkerSet& beads, const std::vector<int>& rigid_markers,
                               const HeadPoseOptions& options) {
  options.Check();
  if (rigid_markers.size() < 3) {
    throw Error(StrCat("head pose: needs at least 3 rigid beads, got ", rigid_markers.size()));
  }
  const int n = static_cast<int>(rigid_markers.size());
  const int64_t frames = beads.num_frames();
  const auto measured = [&](int64_t f, int k) {
    return beads.IsValid(f, rigid_markers[k]) && !beads.IsFilled(f, rigid_markers[k]);
  };
  // 1. The rigid shape.
  int64_t reference = -1;
  for (int64_t f = 0; f < frames && reference < 0; ++f) {
    bool all = true;
    for (int k = 0; k < n; ++k) all = all && measured(f, k);
    if (all) reference = f;
  }
  if (reference < 0) {
    throw Error(StrCat("head pose: no frame holds all ", n, " rigid beads measured; expected at least one"));
  }
  std::vector<Eigen::Vector3d> shape(n);
  Eigen::Vector3d centre = Eigen::Vector3d::Zero();
  for (int k = 0; k < n; ++k) centre += beads.Position(reference, rigid_markers[k]) / n;
  for (int k = 0; k < n; ++k) shape[k] = beads.Position(reference, rigid_markers[k]) - centre;
  std::vector<std::vector<Eigen::Vector3d>> points(frames, std::vector<Eigen::Vector3d>(n));
  std::vector<std::vector<char>> present(frames, std::vector<char>(n, 0));
  for (int64_t f = 0; f < frames; ++f) {
    for (int k = 0; k < n; ++k) {
      present[f][k] = measured(f, k);
      if (present[f][k]) points[f][k] = beads.Position(f, rigid_markers[k]);
    }
  }
  for (int round = 0; round < options.reference_iterations; ++round) {
    std::vector<Eigen::Vector3d> sum(n, Eigen::Vector3d::Zero());
    std::vector<int> count(n, 0);
    for (int64_t f = 0; f < frames; ++f) {
      const FramePose p = FitFrame(shape, points[f], present[f], options, false);
      if (!p.pose) continue;
      const Rigid3d head_from_world = p.pose->Inverse();
      for (int k = 0; k < n; ++k) {
        if (present[f][k]) sum[k] += head_from_world * points[f][k], ++count[k];
      }
    }
    Eigen::Vector3d mean = Eigen::Vector3d::Zero();
    for (int k = 0; k < n; ++k) {
      if (count[k] > 0) shape[k] = sum[k] / count[k];
      mean += shape[k] / n;
    }
    for (Eigen::Vector3d& x : shape) x -= mean;  // keep the centroid at the origin
  }
  // 2-3. Every frame.
  HeadPoseTrack track;
  track.rigid_markers = rigid_markers;
  track.rigid_in_head = shape;
  track.world_from_head.resize(frames);
  track.rms_m.assign(frames, std::numeric_limits<double>::quiet_NaN());
  track.beads_used.assign(frames, 0);
  for (int64_t f = 0; f < frames; ++f) {
    const FramePose p = FitFrame(shape, points[f], present[f], options, options.refine);
    track.world_from_head[f] = p.pose;
    track.rms_m[f] = p.rms;
    track.beads_used[f] = p.used;
  }
  return track;
}

MarkerSet ToHeadFrame(const MarkerSet& beads, const HeadPoseTrack& pose) {
  FACEWORK_CHECK_EQ(static_cast<int64_t>(pose.world_from_head.size()), beads.num_frames());
  MarkerSet out = beads;
  for (int64_t f = 0; f < beads.num_frames(); ++f) {
    const std::optional<Rigid3d>& p = pose.world_from_head[f];
    for (int m = 0; m < beads.num_markers(); ++m) {
      if (!beads.IsValid(f, m)) continue;
      if (!p) {
        out.SetGap(f, m);
        continue;
      }
      const Eigen::Vector3d x = p->Inverse() * beads.Position(f, m);
      if (beads.IsFilled(f, m)) {
        out.SetFilled(f, m, x);
      } else {
        out.SetMeasured(f, m, x, beads.residual_m(f, m), beads.camera_mask(f, m), beads.reprojection_px(f, m));
      }
    }
  }
  return out;
}

Trajectory HeadPoseTrajectory(const HeadPoseTrack& pose, const TimeBase& time_base) {
  Trajectory t(time_base, {"qw", "qx", "qy", "qz", "tx", "ty", "tz", "rms_m", "beads_used"},
               static_cast<int64_t>(pose.world_from_head.size()));
  for (size_t f = 0; f < pose.world_from_head.size(); ++f) {
    if (!pose.world_from_head[f]) continue;
    const Rigid3d& p = *pose.world_from_head[f];
    const double v[9] = {p.rotation.w(),    p.rotation.x(),    p.rotation.y(), p.rotation.z(),
                         p.translation.x(), p.translation.y(), p.translation.z(), pose.rms_m[f],
                         static_cast<double>(pose.beads_used[f])};
    for (int c = 0; c < 9; ++c) t.Set(static_cast<int64_t>(f), c, v[c]);
  }
  return t;
}

std::optional<Rigid3d> PoseInTrajectory(const Trajectory& t, int64_t f) {
  FACEWORK_CHECK_GE(t.num_channels(), 7);
  if (f < 0 || f >= t.num_frames() || !t.IsValid(f, 0)) return std::nullopt;
  return Rigid3d(Eigen::Quaterniond(t.value(f, 0), t.value(f, 1), t.value(f, 2), t.value(f, 3)).normalized(),
                 Eigen::Vector3d(t.value(f, 4), t.value(f, 5), t.value(f, 6)));
}

}  // namespace facework
