#include "capture/rig_calibration.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <functional>
#include <limits>
#include <map>
#include <memory>
#include <queue>
#include <set>

#include <ceres/ceres.h>
#include <opencv2/calib3d.hpp>
#include <opencv2/core/eigen.hpp>

#include "capture/board.h"
#include "capture/cost_functions/board_reprojection_error.h"
#include "capture/media_reader.h"
#include "core/error.h"
#include "core/parallel.h"
#include "core/strings.h"

namespace facework {
namespace {

// A pose as Ceres parameter blocks: quaternion (x, y, z, w) and translation.
struct PoseBlock {
  double q[4] = {0, 0, 0, 1};
  double t[3] = {0, 0, 0};
  PoseBlock() = default;
  explicit PoseBlock(const Rigid3d& pose) {
    const Eigen::Quaterniond r = pose.rotation.normalized();
    q[0] = r.x(), q[1] = r.y(), q[2] = r.z(), q[3] = r.w();
    for (int i = 0; i < 3; ++i) t[i] = pose.translation[i];
  }
  Rigid3d ToRigid() const {
    return Rigid3d(Eigen::Quaterniond(q[3], q[0], q[1], q[2]).normalized(), Eigen::Vector3d(t[0], t[1], t[2]));
  }
};

Rigid3d FromRvecTvec(const cv::Mat& rvec, const cv::Mat& tvec) {
  cv::Mat r;
  cv::Rodrigues(rvec, r);
  Eigen::Matrix3d rotation;
  cv::cv2eigen(r, rotation);
  Eigen::Vector3d t;
  cv::cv2eigen(tvec, t);
  return Rigid3d(Eigen::Quaterniond(rotation), t);
}

// Mean of rigid transforms: normalised sum of sign-aligned quaternions, mean translation.
Rigid3d MeanPose(const std::vector<Rigid3d>& poses) {
  FACEWORK_CHECK(!poses.empty());
  Eigen::Vector4d q_sum = Eigen::Vector4d::Zero();
  Eigen::Vector3d t_sum = Eigen::Vector3d::Zero();
  const Eigen::Vector4d first = poses[0].rotation.coeffs();
  for (const Rigid3d& p : poses) {
    Eigen::Vector4d q = p.rotation.coeffs();
    if (q.dot(first) < 0) q = -q;
    q_sum += q;
    t_sum += p.translation;
  }
  q_sum.normalize();
  return Rigid3d(Eigen::Quaterniond(q_sum[3], q_sum[0], q_sum[1], q_sum[2]), t_sum / static_cast<double>(poses.size()));
}

struct CameraState {
  CameraIntrinsics intrinsics;
  std::map<int, Rigid3d> camera_from_board;  // per usable view index, from calibrateCamera
  std::map<int, const BoardObservation*> views;
  std::optional<Rigid3d> camera_from_world;
};

struct Residual {
  int camera;
  int view;
  Eigen::Vector3d corner;
  Eigen::Vector2d observed;
  Eigen::Matrix2d sqrt_information = Eigen::Matrix2d::Identity();
};

}  // namespace

void RigCalibrationOptions::Check() const {
  if (min_corners_per_view < 4) throw Error(StrCat("calibration: min corners per view must be >= 4, got ", min_corners_per_view));
  if (min_views_per_camera < 1) throw Error(StrCat("calibration: min views per camera must be >= 1, got ", min_views_per_camera));
  if (!(huber_px > 0) || !(outlier_px > 0)) throw Error("calibration: the Huber and outlier thresholds must be > 0");
  if (max_iterations < 1) throw Error("calibration: max iterations must be >= 1");
  if (!(bad_view_ratio == 0 || bad_view_ratio >= 1) || !(bad_view_floor_px >= 0)) {
    throw Error("calibration: bad_view_ratio must be 0 (off) or >= 1, and bad_view_floor_px >= 0");
  }
  if (!(max_obliquity_deg > 0 && max_obliquity_deg <= 90)) {
    throw Error(StrCat("calibration: max obliquity must be in (0, 90] degrees, got ", max_obliquity_deg));
  }
}

RigCalibrationResult CalibrateRig(const BoardSpec& board, const std::vector<CameraViews>& cameras,
                                  const RigCalibrationOptions& options, JobControl& job) {
  options.Check();
  if (cameras.empty()) throw Error("calibration: no camera to calibrate");
  const std::vector<Eigen::Vector3d> corners = BoardCorners(board);
  const int num_cameras = static_cast<int>(cameras.size());
  int num_views = 0;
  for (const CameraViews& c : cameras) {
    for (const BoardObservation& o : c.observations) num_views = std::max(num_views, o.view_index + 1);
  }
  // 1. Each camera on its own: Zhang's method through OpenCV.
  job.Begin("calibrating each camera", num_cameras);
  std::vector<CameraState> state(num_cameras);
  ParallelFor(0, num_cameras, options.threads, [&](int64_t c) {
    const CameraViews& cam = cameras[c];
    std::vector<std::vector<cv::Point3f>> object;
    std::vector<std::vector<cv::Point2f>> image;
    std::vector<const BoardObservation*> used;
    for (const BoardObservation& o : cam.observations) {
      if (static_cast<int>(o.size()) < options.min_corners_per_view) continue;
      std::vector<cv::Point3f> obj;
      std::vector<cv::Point2f> img;
      for (size_t k = 0; k < o.size(); ++k) {
        const Eigen::Vector3d& p = corners.at(o.corner_ids[k]);
        obj.emplace_back(static_cast<float>(p.x()), static_cast<float>(p.y()), 0.0f);
        img.emplace_back(static_cast<float>(o.corners_px[k].x()), static_cast<float>(o.corners_px[k].y()));
      }
      object.push_back(obj);
      image.push_back(img);
      used.push_back(&o);
    }
    if (static_cast<int>(used.size()) < options.min_views_per_camera) {
      throw Error(StrCat("calibration: camera ", Quote(cam.camera_id), ": the board was found with at least ",
                         options.min_corners_per_view, " corners in ", used.size(), " view(s), at least ",
                         options.min_views_per_camera, " needed"));
    }
    cv::Mat k, dist;
    std::vector<cv::Mat> rvecs, tvecs;
    const int flags = options.fix_k3 ? cv::CALIB_FIX_K3 : 0;
    try {
      cv::calibrateCamera(object, image, cv::Size(cam.width, cam.height), k, dist, rvecs, tvecs, flags);
    } catch (const cv::Exception& e) {
      throw Error(StrCat("calibration: camera ", Quote(cam.camera_id), ": OpenCV could not calibrate it from ",
                         used.size(), " views (degenerate board views?): ", Trim(e.err)));
    }
    if (!cv::checkRange(k) || !cv::checkRange(dist)) {
      throw Error(StrCat("calibration: camera ", Quote(cam.camera_id), ": OpenCV's calibration is not finite"));
    }
    CameraState& s = state[c];
    s.intrinsics = CameraIntrinsics(k.at<double>(0, 0), k.at<double>(1, 1), k.at<double>(0, 2), k.at<double>(1, 2),
                                    dist.at<double>(0), dist.at<double>(1), dist.at<double>(2), dist.at<double>(3),
                                    dist.total() > 4 ? dist.at<double>(4) : 0.0);
    for (size_t v = 0; v < used.size(); ++v) {
      s.camera_from_board[used[v]->view_index] = FromRvecTvec(rvecs[v], tvecs[v]);
      s.views[used[v]->view_index] = used[v];
    }
    job.Advance();
  });
  // 2. Extrinsics: breadth-first from the camera with the most views.
  int reference = 0;
  for (int c = 1; c < num_cameras; ++c) {
    if (state[c].views.size() > state[reference].views.size()) reference = c;
  }
  state[reference].camera_from_world = Rigid3d();
  std::queue<int> frontier;
  frontier.push(reference);
  while (!frontier.empty()) {
    frontier.pop();
    for (int c = 0; c < num_cameras; ++c) {
      if (state[c].camera_from_world) continue;
      // camera_from_world = c_from_board * (known_from_board)^-1 * known_from_world
      std::vector<Rigid3d> estimates;
      for (int k = 0; k < num_cameras; ++k) {
        if (!state[k].camera_from_world) continue;
        for (const auto& [view, c_from_board] : state[c].camera_from_board) {
          const auto it = state[k].camera_from_board.find(view);
          if (it == state[k].camera_from_board.end()) continue;
          estimates.push_back(c_from_board * it->second.Inverse() * *state[k].camera_from_world);
        }
      }
      if (estimates.empty()) continue;
      state[c].camera_from_world = MeanPose(estimates);
      frontier.push(c);
    }
  }
  std::vector<std::string> unconnected;
  for (int c = 0; c < num_cameras; ++c) {
    if (!state[c].camera_from_world) unconnected.push_back(cameras[c].camera_id);
  }
  if (!unconnected.empty()) {
    throw Error(StrCat("calibration: camera(s) ", Join(unconnected, ", "), " share no board view with camera ",
                       Quote(cameras[reference].camera_id), " or the cameras linked to it; film the board so that "
                       "every camera sees it together with another"));
  }
  RigCalibrationResult result;
  result.reference_camera = cameras[reference].camera_id;
  for (int c = 0; c < num_cameras; ++c) {
    Camera cam;
    cam.id = cameras[c].camera_id;
    cam.width = cameras[c].width;
    cam.height = cameras[c].height;
    cam.intrinsics = state[c].intrinsics;
    cam.world_from_camera = state[c].camera_from_world->Inverse();
    result.initial.cameras.push_back({cam, std::nullopt, {}, std::nullopt});
  }
  // Board poses: from the first camera (reference first) that saw each view.
  std::vector<std::optional<Rigid3d>> world_from_board(num_views);
  std::vector<int> order = {reference};
  for (int c = 0; c < num_cameras; ++c) {
    if (c != reference) order.push_back(c);
  }
  for (int v = 0; v < num_views; ++v) {
    for (const int c : order) {
      const auto it = state[c].camera_from_board.find(v);
      if (it == state[c].camera_from_board.end()) continue;
      world_from_board[v] = state[c].camera_from_world->Inverse() * it->second;
      break;
    }
  }
  // 3. Bundle adjustment.
  std::vector<Residual> residuals;
  for (int c = 0; c < num_cameras; ++c) {
    for (const auto& [view, obs] : state[c].views) {
      for (size_t k = 0; k < obs->size(); ++k) {
        residuals.push_back({c, view, corners.at(obs->corner_ids[k]), obs->corners_px[k]});
      }
    }
  }
  if (options.use_corner_covariances) {
    // Each corner weighted by its detector covariance, scaled so that a
    // corner of the median precision keeps weight 1 (residuals stay in
    // px-like units, and the px thresholds keep their meaning).
    std::vector<double> sds;
    for (int c = 0; c < num_cameras; ++c) {
      for (const auto& [view, obs] : state[c].views) {
        for (const Eigen::Matrix2d& cov : obs->corner_covariances_px2) sds.push_back(std::sqrt(0.5 * cov.trace()));
      }
    }
    if (!sds.empty()) {
      std::nth_element(sds.begin(), sds.begin() + static_cast<long>(sds.size() / 2), sds.end());
      const double reference_var = std::pow(sds[sds.size() / 2], 2);
      size_t i = 0;
      for (int c = 0; c < num_cameras; ++c) {
        for (const auto& [view, obs] : state[c].views) {
          const bool has = obs->corner_covariances_px2.size() == obs->size();
          for (size_t k = 0; k < obs->size(); ++k, ++i) {
            if (!has) continue;
            const Eigen::Matrix2d information = reference_var * obs->corner_covariances_px2[k].inverse();
            const Eigen::LLT<Eigen::Matrix2d> llt(information);
            if (llt.info() == Eigen::Success && information.allFinite()) {
              residuals[i].sqrt_information = llt.matrixL().transpose();
            }
          }
        }
      }
    }
  }
  std::vector<std::array<double, CameraIntrinsics::kNumParams>> intrinsics(num_cameras);
  std::vector<PoseBlock> camera_poses(num_cameras);
  std::vector<PoseBlock> board_poses(num_views);
  for (int c = 0; c < num_cameras; ++c) {
    intrinsics[c] = state[c].intrinsics.params;
    camera_poses[c] = PoseBlock(*state[c].camera_from_world);
  }
  for (int v = 0; v < num_views; ++v) {
    if (world_from_board[v]) board_poses[v] = PoseBlock(*world_from_board[v]);
  }
  std::vector<bool> inlier(residuals.size(), true);
  // `after` runs on the solved problem before it goes (the covariance).
  auto solve = [&](bool robust, const std::function<void(ceres::Problem&)>& after) {
    ceres::Problem problem;
    for (size_t i = 0; i < residuals.size(); ++i) {
      if (!inlier[i]) continue;
      const Residual& r = residuals[i];
      problem.AddResidualBlock(BoardReprojectionError::Create(r.corner, r.observed, r.sqrt_information),
                               robust ? new ceres::HuberLoss(options.huber_px) : nullptr, intrinsics[r.camera].data(),
                               camera_poses[r.camera].q, camera_poses[r.camera].t, board_poses[r.view].q,
                               board_poses[r.view].t);
    }
    for (int c = 0; c < num_cameras; ++c) {
      if (!problem.HasParameterBlock(intrinsics[c].data())) continue;
      if (options.fix_k3) {
        problem.SetManifold(intrinsics[c].data(), new ceres::SubsetManifold(CameraIntrinsics::kNumParams,
                                                                            {CameraIntrinsics::kK3}));
      }
      problem.SetManifold(camera_poses[c].q, new ceres::EigenQuaternionManifold);
      if (c == reference) {
        problem.SetParameterBlockConstant(camera_poses[c].q);
        problem.SetParameterBlockConstant(camera_poses[c].t);
      }
    }
    for (int v = 0; v < num_views; ++v) {
      if (problem.HasParameterBlock(board_poses[v].q)) problem.SetManifold(board_poses[v].q, new ceres::EigenQuaternionManifold);
    }
    ceres::Solver::Options solver;
    solver.linear_solver_type = ceres::DENSE_SCHUR;
    solver.max_num_iterations = options.max_iterations;
    // One thread: Ceres's threaded Schur elimination sums in scheduling
    // order, and results must not depend on the thread count.
    solver.num_threads = 1;
    solver.function_tolerance = 1e-12;
    solver.parameter_tolerance = 1e-12;
    solver.gradient_tolerance = 1e-14;
    ceres::Solver::Summary summary;
    ceres::Solve(solver, &problem, &summary);
    if (!summary.IsSolutionUsable()) {
      throw Error(StrCat("calibration: the bundle adjustment failed: ", summary.message));
    }
    if (after) after(problem);
  };
  // The residual's norm, whitened (as the adjustment sees it) or in px.
  auto residual_norm = [&](size_t i, bool whitened = true) {
    const Residual& r = residuals[i];
    double e[2] = {0, 0};
    const Eigen::Matrix2d w = whitened ? r.sqrt_information : Eigen::Matrix2d::Identity();
    if (!BoardReprojectionError(r.corner, r.observed, w)(intrinsics[r.camera].data(), camera_poses[r.camera].q,
                                                      camera_poses[r.camera].t, board_poses[r.view].q,
                                                      board_poses[r.view].t, e)) {
      return std::numeric_limits<double>::infinity();  // behind the camera
    }
    return std::hypot(e[0], e[1]);
  };
  job.Begin("bundle adjustment", 2);
  solve(true, nullptr);
  job.Advance();
  // The scale of the inliers: 1.4826 x the median residual norm (a robust
  // sd), so that a few gross errors cannot raise the threshold.
  std::vector<double> norms;
  for (size_t i = 0; i < residuals.size(); ++i) {
    const double e = residual_norm(i);
    if (std::isfinite(e)) norms.push_back(e);
  }
  std::nth_element(norms.begin(), norms.begin() + static_cast<long>(norms.size() / 2), norms.end());
  const double robust_scale = norms.empty() ? 0.0 : 1.4826 * norms[norms.size() / 2];
  const double threshold = std::max(options.outlier_px, 4.0 * robust_scale);
  for (size_t i = 0; i < residuals.size(); ++i) {
    inlier[i] = residual_norm(i) <= threshold;
    result.num_outliers += !inlier[i];
  }
  if (options.max_obliquity_deg < 90) {
    const Eigen::Vector3d board_centre(0.5 * board.squares_x * board.square_size_m,
                                       0.5 * board.squares_y * board.square_size_m, 0.0);
    std::vector<std::set<std::pair<double, int>>> oblique_views(num_cameras);
    std::vector<std::set<int>> views_used(num_cameras);
    for (const Residual& r : residuals) {
      if (!views_used[r.camera].insert(r.view).second) continue;
      const Rigid3d camera_from_board = camera_poses[r.camera].ToRigid() * board_poses[r.view].ToRigid();
      const Eigen::Vector3d ray = (camera_from_board * board_centre).normalized();
      const double cosine = std::abs(ray.dot(camera_from_board.rotation * Eigen::Vector3d::UnitZ()));
      const double obliquity_deg = std::acos(std::min(1.0, cosine)) * 180.0 / M_PI;
      if (obliquity_deg > options.max_obliquity_deg) oblique_views[r.camera].emplace(obliquity_deg, r.view);
    }
    std::set<std::pair<int, int>> dropped;
    for (int c = 0; c < num_cameras; ++c) {
      size_t kept = views_used[c].size();
      for (auto it = oblique_views[c].rbegin(); it != oblique_views[c].rend(); ++it) {
        if (static_cast<int>(kept) <= options.min_views_per_camera) break;
        dropped.insert({c, it->second});
        --kept;
      }
    }
    for (size_t i = 0; i < residuals.size(); ++i) {
      if (dropped.count({residuals[i].camera, residuals[i].view})) inlier[i] = false;
    }
    result.num_oblique_views = static_cast<int>(dropped.size());
  }
  if (options.bad_view_ratio > 0) {
    // Per camera and view: the RMS of the inliers; views far above the
    // camera's median are dropped, worst first, while enough remain.
    std::map<std::pair<int, int>, std::pair<double, int>> sums;
    for (size_t i = 0; i < residuals.size(); ++i) {
      if (!inlier[i]) continue;
      const double e = residual_norm(i);
      auto& [sum, count] = sums[{residuals[i].camera, residuals[i].view}];
      sum += e * e;
      ++count;
    }
    std::vector<std::vector<std::pair<double, int>>> views_of_camera(num_cameras);
    for (const auto& [key, value] : sums) {
      views_of_camera[key.first].emplace_back(std::sqrt(value.first / value.second), key.second);
    }
    std::set<std::pair<int, int>> dropped;
    for (int c = 0; c < num_cameras; ++c) {
      std::vector<std::pair<double, int>>& views = views_of_camera[c];
      if (views.empty()) continue;
      std::vector<double> rms;
      for (const auto& v : views) rms.push_back(v.first);
      std::nth_element(rms.begin(), rms.begin() + static_cast<long>(rms.size() / 2), rms.end());
      const double limit = std::max(options.bad_view_floor_px, options.bad_view_ratio * rms[rms.size() / 2]);
      std::sort(views.rbegin(), views.rend());
      size_t kept = views.size();
      for (const auto& [r, view] : views) {
        if (r <= limit || static_cast<int>(kept) <= options.min_views_per_camera) break;
        dropped.insert({c, view});
        --kept;
      }
    }
    for (size_t i = 0; i < residuals.size(); ++i) {
      if (dropped.count({residuals[i].camera, residuals[i].view})) inlier[i] = false;
    }
    result.num_dropped_views = static_cast<int>(dropped.size());
  }
  // The intrinsics' standard deviations: Ceres's covariance of the final
  // (least-squares) adjustment, J^T J inverted, scaled by the residual
  // variance per degree of freedom (the whitened residuals' unit is the
  // median corner's precision, so this is that precision as measured).
  std::vector<std::optional<std::array<double, CameraIntrinsics::kNumParams>>> intrinsics_sd(num_cameras);
  solve(false, [&](ceres::Problem& problem) {
    double cost = 0.0;
    problem.Evaluate(ceres::Problem::EvaluateOptions(), &cost, nullptr, nullptr, nullptr);
    std::vector<double*> blocks;
    problem.GetParameterBlocks(&blocks);
    int free_parameters = 0;
    for (double* b : blocks) {
      if (!problem.IsParameterBlockConstant(b)) free_parameters += problem.ParameterBlockTangentSize(b);
    }
    const int dof = problem.NumResiduals() - free_parameters;
    if (dof <= 0) return;
    const double variance = 2.0 * cost / dof;
    ceres::Covariance::Options covariance_options;
    covariance_options.num_threads = 1;
    ceres::Covariance covariance(covariance_options);
    std::vector<std::pair<const double*, const double*>> wanted;
    for (int c = 0; c < num_cameras; ++c) {
      const double* block = intrinsics[c].data();
      if (problem.HasParameterBlock(block)) wanted.emplace_back(block, block);
    }
    // A rank-deficient adjustment (too few views for a camera) has no
    // covariance: the deviations are then left out, not made up.
    if (!covariance.Compute(wanted, &problem)) return;
    for (int c = 0; c < num_cameras; ++c) {
      if (!problem.HasParameterBlock(intrinsics[c].data())) continue;
      Eigen::Matrix<double, CameraIntrinsics::kNumParams, CameraIntrinsics::kNumParams, Eigen::RowMajor> block;
      if (!covariance.GetCovarianceBlock(intrinsics[c].data(), intrinsics[c].data(), block.data())) continue;
      std::array<double, CameraIntrinsics::kNumParams> sd{};
      for (int k = 0; k < CameraIntrinsics::kNumParams; ++k) sd[k] = std::sqrt(std::max(0.0, variance * block(k, k)));
      intrinsics_sd[c] = sd;
    }
  });
  job.Advance();
  // 4. Quality figures.
  std::vector<double> camera_sum(num_cameras, 0.0);
  std::vector<int> camera_count(num_cameras, 0);
  std::map<std::pair<int, int>, std::pair<double, int>> view_sums;
  double total = 0;
  for (size_t i = 0; i < residuals.size(); ++i) {
    if (!inlier[i]) continue;
    const double e2 = std::pow(residual_norm(i, false), 2);
    camera_sum[residuals[i].camera] += e2;
    camera_count[residuals[i].camera]++;
    auto& vs = view_sums[{residuals[i].camera, residuals[i].view}];
    vs.first += e2;
    vs.second++;
    total += e2;
    ++result.num_corners;
  }
  result.rms_px = std::sqrt(total / std::max(1, result.num_corners));
  for (int c = 0; c < num_cameras; ++c) {
    Camera cam = result.initial.cameras[c].camera;
    cam.intrinsics.params = intrinsics[c];
    cam.world_from_camera = camera_poses[c].ToRigid().Inverse();
    CameraCalibration cc{cam, std::sqrt(camera_sum[c] / std::max(1, camera_count[c])), {}, intrinsics_sd[c]};
    for (const auto& [key, sums] : view_sums) {
      if (key.first != c) continue;
      cc.views.push_back({state[c].views.at(key.second)->view, std::sqrt(sums.first / sums.second)});
    }
    result.calibration.cameras.push_back(cc);
  }
  for (int v = 0; v < num_views; ++v) {
    if (world_from_board[v]) world_from_board[v] = board_poses[v].ToRigid();
  }
  result.world_from_board = world_from_board;
  return result;
}

RigCalibrationResult CalibrateSession(const Session& session, const RigCalibrationOptions& options, JobControl& job) {
  const RigCalibrationResult first =
      CalibrateRig(session.calibration.board, DetectSessionBoards(session, options.threads, job), options, job);
  if (!options.lens_pass) return first;
  try {
    return CalibrateRig(session.calibration.board,
                        DetectSessionBoards(session, options.threads, job, &first.calibration), options, job);
  } catch (const Error& e) {
    // Fewer corners through the lenses (a lens that bends them too much)
    // can leave a camera short of views: the first calibration stands.
    RigCalibrationResult kept = first;
    kept.lens_pass_skipped = e.what();
    return kept;
  }
}

std::vector<CameraViews> DetectSessionBoards(const Session& session, int threads, JobControl& job,
                                             const Calibration* lenses) {
  std::vector<std::string> missing;
  for (const SessionCamera& c : session.cameras) {
    bool found = false;
    for (const auto& [id, source] : session.calibration.footage) found = found || id == c.id;
    if (!found) missing.push_back(c.id);
  }
  if (!missing.empty()) {
    throw Error(StrCat(session.directory.string(), "/session.json: /calibration/footage: no board footage for camera(s) ",
                       Join(missing, ", ")));
  }
  // Each camera's footage in order, in batches detected in parallel, so that
  // long board videos are never held in memory whole.
  constexpr int64_t kBatch = 64;
  int64_t total = 0;
  std::vector<std::unique_ptr<FrameReader>> readers;
  for (const SessionCamera& c : session.cameras) {
    const MediaSource* source = nullptr;
    for (const auto& [id, s] : session.calibration.footage) {
      if (id == c.id) source = &s;
    }
    readers.push_back(std::make_unique<FrameReader>(session, *source, StrCat("camera ", c.id, " board footage"),
                                                    c.width, c.height));
    total += readers.back()->num_frames();
  }
  job.Begin(lenses ? "detecting the board through the lenses" : "detecting the board", total);
  std::vector<CameraViews> cameras;
  for (size_t c = 0; c < session.cameras.size(); ++c) {
    const SessionCamera& camera = session.cameras[c];
    cameras.push_back({camera.id, camera.width, camera.height, {}});
    FrameReader& reader = *readers[c];
    const CameraCalibration* calibrated = lenses ? lenses->Find(camera.id) : nullptr;
    const CameraIntrinsics* lens = calibrated ? &calibrated->camera.intrinsics : nullptr;
    for (int64_t first = 0; first < reader.num_frames(); first += kBatch) {
      const int64_t count = std::min(kBatch, reader.num_frames() - first);
      std::vector<cv::Mat> images;
      for (int64_t f = first; f < first + count; ++f) images.push_back(reader.Read(f));
      std::vector<BoardObservation> found(static_cast<size_t>(count));
      ParallelFor(0, count, threads, [&](int64_t i) {
        found[i] = DetectBoard(images[i], session.calibration.board, lens);
        found[i].view = reader.FrameName(first + i);
        found[i].view_index = static_cast<int>(first + i);
        job.Advance();
      });
      for (BoardObservation& o : found) {
        if (o.size() > 0) cameras.back().observations.push_back(std::move(o));
      }
    }
  }
  return cameras;
}

}  // namespace facework
