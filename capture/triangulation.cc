#include "capture/triangulation.h"

#include <ceres/jet.h>

#include <Eigen/Cholesky>
#include <Eigen/SVD>
#include <algorithm>
#include <cmath>

#include "core/error.h"
#include "core/strings.h"

namespace facework {
namespace {

// Squared pixel error of a world point in one view, or +inf when the point is
// behind the camera.
double SquaredError(const Camera& camera, const Eigen::Vector2d& pixel, const Eigen::Vector3d& x) {
  const std::optional<Eigen::Vector2d> p = camera.Project(x);
  if (!p) return std::numeric_limits<double>::infinity();
  return (*p - pixel).squaredNorm();
}

// The largest angle [rad] between two views' rays to x: what fixes depth.
double MaxRayAngle(const std::vector<Camera>& cameras, const std::vector<PointObservation>& views,
                   const Eigen::Vector3d& x) {
  double best = 0.0;
  for (size_t i = 0; i < views.size(); ++i) {
    const Eigen::Vector3d a = (x - cameras[views[i].camera].Centre()).normalized();
    for (size_t j = i + 1; j < views.size(); ++j) {
      const Eigen::Vector3d b = (x - cameras[views[j].camera].Centre()).normalized();
      best = std::max(best, std::acos(std::clamp(a.dot(b), -1.0, 1.0)));
    }
  }
  return best;
}

struct Fit {
  Eigen::Vector3d x;
  std::vector<PointObservation> inliers;
  double sum_squared = 0.0;
};

// The inliers among all observations of a point at x, and their error.
Fit Evaluate(const std::vector<Camera>& cameras, const std::vector<PointObservation>& all, const Eigen::Vector3d& x,
             double threshold_px) {
  Fit fit;
  fit.x = x;
  const double t2 = threshold_px * threshold_px;
  for (const PointObservation& o : all) {
    const double e2 = SquaredError(cameras[o.camera], o.pixel_px, x);
    if (e2 < t2) {
      fit.inliers.push_back(o);
      fit.sum_squared += e2;
    }
  }
  return fit;
}

bool Better(const Fit& a, const Fit& b) {
  if (a.inliers.size() != b.inliers.size()) return a.inliers.size() > b.inliers.size();
  return a.sum_squared < b.sum_squared;
}

}  // namespace

void TriangulationOptions::Check() const {
  if (!(inlier_threshold_px > 0)) throw Error(StrCat("triangulation: inlier threshold must be > 0 px"));
  if (min_views < 2) throw Error(StrCat("triangulation: min_views must be >= 2, got ", min_views));
  if (!(min_triangulation_angle_deg >= 0 && min_triangulation_angle_deg < 90)) {
    throw Error("triangulation: the minimum angle must be in [0, 90) degrees");
  }
  if (refine_iterations < 0) throw Error("triangulation: refine_iterations must be >= 0");
  if (!(min_confidence >= 0 && min_confidence <= 1)) {
    throw Error(StrCat("triangulation: min_confidence must be in [0, 1], got ", min_confidence));
  }
}

int TriangulatedPoint::num_inliers() const { return __builtin_popcount(inlier_mask); }

std::optional<Eigen::Vector3d> TriangulateLinear(const std::vector<Camera>& cameras,
                                                 const std::vector<PointObservation>& observations) {
  if (observations.size() < 2) return std::nullopt;
  Eigen::MatrixXd a(2 * observations.size(), 4);
  for (size_t i = 0; i < observations.size(); ++i) {
    const Camera& camera = cameras[observations[i].camera];
    const Eigen::Vector3d ray = camera.Unproject(observations[i].pixel_px);
    const Rigid3d camera_from_world = camera.CameraFromWorld();
    Eigen::Matrix<double, 3, 4> p;
    p.leftCols<3>() = camera_from_world.rotation.toRotationMatrix();
    p.col(3) = camera_from_world.translation;
    a.row(2 * i) = ray.x() * p.row(2) - p.row(0);
    a.row(2 * i + 1) = ray.y() * p.row(2) - p.row(1);
    // Equal weight per view: rows of unit norm.
    a.row(2 * i).normalize();
    a.row(2 * i + 1).normalize();
  }
  const Eigen::JacobiSVD<Eigen::MatrixXd> svd(a, Eigen::ComputeFullV);
  const Eigen::Vector4d h = svd.matrixV().col(3);
  if (!(std::abs(h[3]) > 1e-12)) return std::nullopt;
  const Eigen::Vector3d x = h.head<3>() / h[3];
  if (!x.allFinite()) return std::nullopt;
  return x;
}

Eigen::Vector3d RefinePoint(const std::vector<Camera>& cameras, const std::vector<PointObservation>& observations,
                            const Eigen::Vector3d& initial_m, int iterations) {
  using Jet = ceres::Jet<double, 3>;
  Eigen::Vector3d x = initial_m;
  double cost = 0.0;
  for (const PointObservation& o : observations) cost += SquaredError(cameras[o.camera], o.pixel_px, x);
  for (int it = 0; it < iterations; ++it) {
    Eigen::Matrix3d jtj = Eigen::Matrix3d::Zero();
    Eigen::Vector3d jtr = Eigen::Vector3d::Zero();
    const Jet point[3] = {Jet(x[0], 0), Jet(x[1], 1), Jet(x[2], 2)};
    for (const PointObservation& o : observations) {
      const Camera& camera = cameras[o.camera];
      const Rigid3d cfw = camera.CameraFromWorld();
      Jet params[CameraIntrinsics::kNumParams];
      for (int k = 0; k < CameraIntrinsics::kNumParams; ++k) params[k] = Jet(camera.intrinsics.params[k]);
      const Jet q[4] = {Jet(cfw.rotation.x()), Jet(cfw.rotation.y()), Jet(cfw.rotation.z()), Jet(cfw.rotation.w())};
      const Jet t[3] = {Jet(cfw.translation.x()), Jet(cfw.translation.y()), Jet(cfw.translation.z())};
      Jet pixel[2];
      if (!ProjectWorldPoint(params, q, t, point, pixel)) return x;
      for (int r = 0; r < 2; ++r) {
        const Eigen::Vector3d j = pixel[r].v;
        const double residual = pixel[r].a - o.pixel_px[r];
        jtj += j * j.transpose();
        jtr += j * residual;
      }
    }
    const Eigen::LDLT<Eigen::Matrix3d> ldlt(jtj);
    if (ldlt.info() != Eigen::Success) break;
    const Eigen::Vector3d step = ldlt.solve(-jtr);
    if (!step.allFinite()) break;
    const Eigen::Vector3d candidate = x + step;
    double candidate_cost = 0.0;
    for (const PointObservation& o : observations) {
      candidate_cost += SquaredError(cameras[o.camera], o.pixel_px, candidate);
    }
    if (!(candidate_cost <= cost)) break;
    const bool converged = step.norm() < 1e-10;
    x = candidate;
    cost = candidate_cost;
    if (converged) break;
  }
  return x;
}

std::optional<TriangulatedPoint> TriangulatePoint(const std::vector<Camera>& cameras,
                                                  const std::vector<PointObservation>& all_observations,
                                                  const TriangulationOptions& options) {
  uint32_t seen = 0;
  std::vector<PointObservation> confident;
  for (const PointObservation& o : all_observations) {
    FACEWORK_CHECK(o.camera >= 0 && o.camera < static_cast<int>(cameras.size()) && o.camera < 32);
    FACEWORK_CHECK_MSG((seen & (1u << o.camera)) == 0, "camera ", o.camera, " observed twice");
    seen |= 1u << o.camera;
    if (o.confidence >= options.min_confidence) confident.push_back(o);
  }
  const bool leave_out = confident.size() < all_observations.size() &&
                         static_cast<int>(confident.size()) >= options.min_views;
  const std::vector<PointObservation>& observations = leave_out ? confident : all_observations;
  if (static_cast<int>(observations.size()) < options.min_views) return std::nullopt;

  // All views first; the exhaustive pair search only when one disagrees.
  std::optional<Fit> best;
  if (const std::optional<Eigen::Vector3d> x = TriangulateLinear(cameras, observations)) {
    Fit fit = Evaluate(cameras, observations, RefinePoint(cameras, observations, *x, options.refine_iterations),
                       options.inlier_threshold_px);
    if (fit.inliers.size() == observations.size()) best = std::move(fit);
  }
  if (!best) {
    for (size_t i = 0; i < observations.size(); ++i) {
      for (size_t j = i + 1; j < observations.size(); ++j) {
        const std::vector<PointObservation> pair = {observations[i], observations[j]};
        const std::optional<Eigen::Vector3d> x = TriangulateLinear(cameras, pair);
        if (!x) continue;
        Fit fit = Evaluate(cameras, observations, *x, options.inlier_threshold_px);
        if (static_cast<int>(fit.inliers.size()) < options.min_views) continue;
        if (!best || Better(fit, *best)) best = std::move(fit);
      }
    }
    if (!best) return std::nullopt;
    // Re-estimate from the inliers, then re-collect them once.
    const std::optional<Eigen::Vector3d> x = TriangulateLinear(cameras, best->inliers);
    if (!x) return std::nullopt;
    Fit fit = Evaluate(cameras, observations, RefinePoint(cameras, best->inliers, *x, options.refine_iterations),
                       options.inlier_threshold_px);
    if (static_cast<int>(fit.inliers.size()) < options.min_views) return std::nullopt;
    if (fit.inliers.size() != best->inliers.size()) {
      fit.x = RefinePoint(cameras, fit.inliers, fit.x, options.refine_iterations);
      fit = Evaluate(cameras, observations, fit.x, options.inlier_threshold_px);
      if (static_cast<int>(fit.inliers.size()) < options.min_views) return std::nullopt;
    }
    best = std::move(fit);
  }
  const double angle_deg = MaxRayAngle(cameras, best->inliers, best->x) * 180.0 / M_PI;
  if (angle_deg < options.min_triangulation_angle_deg) return std::nullopt;

  TriangulatedPoint point;
  point.position_m = best->x;
  double ray_sum = 0.0;
  for (const PointObservation& o : best->inliers) {
    point.inlier_mask |= 1u << o.camera;
    const Camera& camera = cameras[o.camera];
    const Eigen::Vector3d d = camera.RayDirectionInWorld(o.pixel_px);
    const Eigen::Vector3d v = best->x - camera.Centre();
    ray_sum += (v - v.dot(d) * d).squaredNorm();
  }
  uint32_t used = 0;
  for (const PointObservation& o : observations) used |= 1u << o.camera;
  point.outlier_mask = used & ~point.inlier_mask;
  const double n = static_cast<double>(best->inliers.size());
  point.reprojection_rms_px = std::sqrt(best->sum_squared / n);
  point.ray_residual_m = std::sqrt(ray_sum / n);
  return point;
}

}  // namespace facework
