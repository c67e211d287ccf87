#include "fitting/model_tracking.h"

#include <ceres/loss_function.h>
#include <ceres/problem.h>
#include <ceres/solver.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <limits>

#include "capture/assignment.h"
#include "core/error.h"
#include "core/parallel.h"
#include "core/strings.h"
#include "fitting/cost_functions/bead_projection_error.h"

namespace facework {

void ModelTrackingOptions::Check() const {
  if (!(gate_px > 0) || !(refine_gate_px > 0) || !(ambiguity_px >= 0) || !(huber_px > 0)) {
    throw Error("model tracking: gate_px, refine_gate_px and huber_px must be > 0, ambiguity_px >= 0");
  }
  if (!(sigma_rotation_rad > 0) || !(sigma_translation_m > 0) || !(sigma_parameter > 0)) {
    throw Error("model tracking: the temporal prior's standard deviations must be > 0");
  }
  if (!(min_confidence >= 0 && min_confidence <= 1)) {
    throw Error(StrCat("model tracking: min_confidence must be in [0, 1], got ", min_confidence));
  }
  if (max_iterations < 1 || min_observations < 1) {
    throw Error("model tracking: max_iterations and min_observations must be >= 1");
  }
}

ModelTracker::ModelTracker(const ArticulatoryModel& model, std::vector<Camera> cameras, std::vector<int> bead_colour,
                           ModelTrackingOptions options)
    : model_(model), cameras_(std::move(cameras)), bead_colour_(std::move(bead_colour)), options_(options) {
  options_.Check();
  model_.Check();
  FACEWORK_CHECK_EQ(static_cast<int>(bead_colour_.size()), model_.num_beads());
  previous_params_ = Eigen::VectorXd::Zero(model_.num_parameters());
  velocity_params_ = Eigen::VectorXd::Zero(model_.num_parameters());
}

void ModelTracker::Reset(const Rigid3d& world_from_head, const Eigen::VectorXd& params) {
  FACEWORK_CHECK_EQ(params.size(), model_.num_parameters());
  previous_pose_ = world_from_head;
  previous_params_ = params;
  velocity_params_.setZero();
  velocity_translation_.setZero();
  started_ = true;
}

std::vector<std::vector<std::optional<Eigen::Vector2d>>> ModelTracker::Project(const Rigid3d& world_from_head,
                                                                               const Eigen::VectorXd& params) const {
  std::vector<std::vector<std::optional<Eigen::Vector2d>>> out(cameras_.size());
  std::vector<Eigen::Vector3d> world(static_cast<size_t>(model_.num_beads()));
  for (int b = 0; b < model_.num_beads(); ++b) world[static_cast<size_t>(b)] = world_from_head * model_.BeadAt(b, params);
  for (size_t c = 0; c < cameras_.size(); ++c) {
    for (const Eigen::Vector3d& x : world) out[c].push_back(cameras_[c].Project(x));
  }
  return out;
}

std::vector<ModelTracker::Observation> ModelTracker::Associate(
    const Rigid3d& world_from_head, const Eigen::VectorXd& params,
    const std::vector<const std::vector<BeadDetection>*>& detections, double gate_px) const {
  const auto projected = Project(world_from_head, params);
  std::vector<Observation> out;
  const double gate2 = gate_px * gate_px;
  for (size_t c = 0; c < cameras_.size(); ++c) {
    if (detections[c] == nullptr) continue;
    const std::vector<BeadDetection>& found = *detections[c];
    std::vector<AssignmentEdge> edges;
    for (int b = 0; b < model_.num_beads(); ++b) {
      const std::optional<Eigen::Vector2d>& p = projected[c][static_cast<size_t>(b)];
      if (!p) continue;
      double best = std::numeric_limits<double>::infinity(), second = best;
      int best_d = -1;
      for (size_t d = 0; d < found.size(); ++d) {
        if (found[d].colour != bead_colour_[static_cast<size_t>(b)] || found[d].confidence < options_.min_confidence) {
          continue;
        }
        const double d2 = (found[d].centre_px - *p).squaredNorm();
        if (d2 < best) {
          second = best;
          best = d2;
          best_d = static_cast<int>(d);
        } else if (d2 < second) {
          second = d2;
        }
      }
      if (best_d < 0 || best > gate2) continue;
      if (std::sqrt(second) - std::sqrt(best) < options_.ambiguity_px) continue;
      edges.push_back({b, best_d, best});
    }
    const std::vector<int> match = SolveSparseAssignment(model_.num_beads(), static_cast<int>(found.size()), edges);
    for (int b = 0; b < model_.num_beads(); ++b) {
      if (match[static_cast<size_t>(b)] >= 0) {
        out.push_back({static_cast<int>(c), b, found[static_cast<size_t>(match[static_cast<size_t>(b)])].centre_px});
      }
    }
  }
  return out;
}

double ModelTracker::Solve(const std::vector<Observation>& observations, Rigid3d* world_from_head,
                           Eigen::VectorXd* params) const {
  // The frame's base rotation R0 is the previous frame's; the pose block is
  // (delta, t) with x = Exp(delta) R0 y + t.
  const Eigen::Matrix3d r0 = world_from_head->rotation.toRotationMatrix();
  std::vector<Eigen::Vector3d> rotated_mean(static_cast<size_t>(model_.num_beads()));
  std::vector<Eigen::Matrix<double, 3, Eigen::Dynamic>> rotated_loading(static_cast<size_t>(model_.num_beads()));
  std::vector<bool> needed(static_cast<size_t>(model_.num_beads()), false);
  for (const Observation& o : observations) needed[static_cast<size_t>(o.bead)] = true;
  for (int b = 0; b < model_.num_beads(); ++b) {
    if (!needed[static_cast<size_t>(b)]) continue;
    rotated_mean[static_cast<size_t>(b)] = r0 * model_.pca.mean.segment<3>(3 * b);
    rotated_loading[static_cast<size_t>(b)] = r0 * model_.pca.loadings.middleCols<3>(3 * b).transpose();
  }
  double pose[6] = {0, 0, 0, world_from_head->translation.x(), world_from_head->translation.y(),
                    world_from_head->translation.z()};
  Eigen::VectorXd a = *params;
  ceres::HuberLoss huber(options_.huber_px);
  ceres::Problem::Options problem_options;
  problem_options.loss_function_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
  problem_options.enable_fast_removal = false;
  ceres::Problem problem(problem_options);
  for (const Observation& o : observations) {
    problem.AddResidualBlock(new BeadProjectionError(cameras_[static_cast<size_t>(o.camera)],
                                                     rotated_mean[static_cast<size_t>(o.bead)],
                                                     rotated_loading[static_cast<size_t>(o.bead)], o.px,
                                                     std::sqrt(model_.BeadWeight(o.bead))),
                             &huber, pose, a.data());
  }
  problem.AddResidualBlock(new TemporalPrior(previous_pose_.translation, previous_params_, options_.sigma_rotation_rad,
                                             options_.sigma_translation_m, options_.sigma_parameter),
                           nullptr, pose, a.data());
  ceres::Solver::Options solver;
  solver.linear_solver_type = ceres::DENSE_NORMAL_CHOLESKY;
  solver.max_num_iterations = options_.max_iterations;
  solver.num_threads = 1;
  solver.logging_type = ceres::SILENT;
  solver.function_tolerance = 1e-10;
  solver.parameter_tolerance = 1e-10;
  ceres::Solver::Summary summary;
  ceres::Solve(solver, &problem, &summary);
  const Eigen::Vector3d delta(pose[0], pose[1], pose[2]);
  const Rigid3d update = Rigid3d::FromAngleAxis(delta, Eigen::Vector3d::Zero());
  world_from_head->rotation = (update.rotation * world_from_head->rotation).normalized();
  world_from_head->translation = Eigen::Vector3d(pose[3], pose[4], pose[5]);
  *params = a;
  // The RMS of the plain residuals at the solution.
  double sum = 0.0;
  const auto projected = Project(*world_from_head, *params);
  for (const Observation& o : observations) {
    const auto& p = projected[static_cast<size_t>(o.camera)][static_cast<size_t>(o.bead)];
    sum += p ? (*p - o.px).squaredNorm() : options_.gate_px * options_.gate_px;
  }
  return observations.empty() ? 0.0 : std::sqrt(sum / static_cast<double>(observations.size()));
}

ModelFrame ModelTracker::Track(const std::vector<const std::vector<BeadDetection>*>& detections) {
  FACEWORK_CHECK(started_);
  FACEWORK_CHECK_EQ(detections.size(), cameras_.size());
  ModelFrame out;
  out.world_from_head = previous_pose_;
  out.world_from_head.translation += velocity_translation_;
  out.params = previous_params_ + velocity_params_;
  std::vector<Observation> obs = Associate(out.world_from_head, out.params, detections, options_.gate_px);
  if (static_cast<int>(obs.size()) >= options_.min_observations) {
    out.rms_px = Solve(obs, &out.world_from_head, &out.params);
    const std::vector<Observation> refined =
        Associate(out.world_from_head, out.params, detections, options_.refine_gate_px);
    const auto same = [](const std::vector<Observation>& x, const std::vector<Observation>& y) {
      if (x.size() != y.size()) return false;
      for (size_t i = 0; i < x.size(); ++i) {
        if (x[i].camera != y[i].camera || x[i].bead != y[i].bead || x[i].px != y[i].px) return false;
      }
      return true;
    };
    if (!same(obs, refined) && static_cast<int>(refined.size()) >= options_.min_observations) {
      obs = refined;
      out.rms_px = Solve(obs, &out.world_from_head, &out.params);
    }
    out.observations = static_cast<int>(obs.size());
    out.fitted = true;
  }
  velocity_translation_ = out.world_from_head.translation - previous_pose_.translation;
  velocity_params_ = out.params - previous_params_;
  if (!out.fitted) {
    velocity_translation_.setZero();
    velocity_params_.setZero();
  }
  previous_pose_ = out.world_from_head;
  previous_params_ = out.params;
  return out;
}

std::vector<ModelStart> RunStarts(std::vector<int64_t> run_begins, int64_t num_frames,
                                  const std::function<std::optional<Rigid3d>(int64_t)>& pose_at,
                                  const Eigen::MatrixXd& params) {
  FACEWORK_CHECK_EQ(params.rows(), num_frames);
  run_begins.push_back(0);
  std::sort(run_begins.begin(), run_begins.end());
  run_begins.erase(std::unique(run_begins.begin(), run_begins.end()), run_begins.end());
  std::vector<ModelStart> starts;
  for (size_t i = 0; i < run_begins.size(); ++i) {
    const int64_t end = i + 1 < run_begins.size() ? std::min(run_begins[i + 1], num_frames) : num_frames;
    for (int64_t f = std::max<int64_t>(run_begins[i], 0); f < end; ++f) {
      const std::optional<Rigid3d> pose = pose_at(f);
      if (pose && params.row(f).allFinite()) {
        starts.push_back({f, *pose, params.row(f).transpose()});
        break;
      }
    }
  }
  return starts;
}

std::vector<ModelFrame> TrackModelOverFrames(const ArticulatoryModel& model, const std::vector<Camera>& cameras,
                                             const std::vector<int>& bead_colour,
                                             const std::vector<CameraDetections>& detections, int64_t num_frames,
                                             const std::vector<ModelStart>& starts,
                                             const ModelTrackingOptions& options, JobControl& job) {
  FACEWORK_CHECK_EQ(detections.size(), cameras.size());
  const FrameDetections in_memory = [&](int camera, int64_t frame, std::vector<BeadDetection>* out) {
    const std::vector<BeadDetection>* found = detections[static_cast<size_t>(camera)].Find(frame);
    if (found == nullptr) return false;
    *out = *found;
    return true;
  };
  return TrackModelOverFrames(model, cameras, bead_colour, in_memory, num_frames, starts, options, job);
}

std::vector<ModelFrame> TrackModelOverFrames(const ArticulatoryModel& model, const std::vector<Camera>& cameras,
                                             const std::vector<int>& bead_colour, const FrameDetections& detections,
                                             int64_t num_frames, const std::vector<ModelStart>& starts,
                                             const ModelTrackingOptions& options, JobControl& job) {
  options.Check();
  std::vector<ModelFrame> out(static_cast<size_t>(num_frames));
  // The runs [begin, end) from each start (in frame order, one per frame)
  // to the next; frames before the first are left unfitted.
  std::vector<const ModelStart*> run_starts;
  for (const ModelStart& s : starts) {
    if (s.frame < 0 || s.frame >= num_frames) continue;
    if (!run_starts.empty()) {
      FACEWORK_CHECK_MSG(run_starts.back()->frame <= s.frame, "model tracking starts must come in frame order");
      if (run_starts.back()->frame == s.frame) continue;  // the first of a frame's starts counts
    }
    run_starts.push_back(&s);
  }
  const int64_t first = run_starts.empty() ? num_frames : run_starts.front()->frame;
  for (int64_t f = 0; f < first; ++f) out[static_cast<size_t>(f)].params = Eigen::VectorXd::Zero(model.num_parameters());
  job.Begin("model-based tracking", num_frames);
  job.Advance(first);
  const int64_t runs = static_cast<int64_t>(run_starts.size());
  ParallelFor(0, runs, ResolveNumThreads(options.num_threads), [&](int64_t r) {
    ModelTracker tracker(model, cameras, bead_colour, options);
    const ModelStart& start = *run_starts[static_cast<size_t>(r)];
    const int64_t end = r + 1 < runs ? run_starts[static_cast<size_t>(r + 1)]->frame : num_frames;
    tracker.Reset(start.world_from_head, start.params);
    std::vector<std::vector<BeadDetection>> found(cameras.size());
    std::vector<const std::vector<BeadDetection>*> frame(cameras.size());
    for (int64_t f = start.frame; f < end; ++f) {
      for (size_t c = 0; c < cameras.size(); ++c) {
        frame[c] = detections(static_cast<int>(c), f, &found[c]) ? &found[c] : nullptr;
      }
      out[static_cast<size_t>(f)] = tracker.Track(frame);
      job.Advance();
    }
  });
  return out;
}

Trajectory ModelParameterTrajectory(const ArticulatoryModel& model, const std::vector<ModelFrame>& frames,
                                    const TimeBase& time_base) {
  Trajectory t(time_base, model.pca.names, static_cast<int64_t>(frames.size()));
  for (size_t f = 0; f < frames.size(); ++f) {
    if (!frames[f].fitted) continue;
    for (int k = 0; k < model.num_parameters(); ++k) t.Set(static_cast<int64_t>(f), k, frames[f].params[k]);
  }
  return t;
}

Trajectory ModelPoseTrajectory(const std::vector<ModelFrame>& frames, const TimeBase& time_base) {
  Trajectory t(time_base, {"qw", "qx", "qy", "qz", "tx", "ty", "tz", "observations", "rms_px"},
               static_cast<int64_t>(frames.size()));
  for (size_t f = 0; f < frames.size(); ++f) {
    const ModelFrame& m = frames[f];
    if (!m.fitted) continue;
    const Eigen::Quaterniond& q = m.world_from_head.rotation;
    const double v[9] = {q.w(),
                         q.x(),
                         q.y(),
                         q.z(),
                         m.world_from_head.translation.x(),
                         m.world_from_head.translation.y(),
                         m.world_from_head.translation.z(),
                         static_cast<double>(m.observations),
                         m.rms_px};
    for (int c = 0; c < 9; ++c) t.Set(static_cast<int64_t>(f), c, v[c]);
  }
  return t;
}

}  // namespace facework
