#include "capture/bead_labelling.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <limits>
#include <tuple>

#include "capture/assignment.h"
#include "core/error.h"
#include "core/random.h"
#include "core/strings.h"

namespace facework {
namespace {

// The essential matrix of camera j relative to camera i: x_j^T E x_i = 0 for
// unit-depth rays of one point.
Eigen::Matrix3d Essential(const Camera& i, const Camera& j) {
  const Rigid3d ci = i.CameraFromWorld(), cj = j.CameraFromWorld();
  const Eigen::Matrix3d r = cj.rotation.toRotationMatrix() * ci.rotation.toRotationMatrix().transpose();
  const Eigen::Vector3d t = cj.translation - r * ci.translation;
  Eigen::Matrix3d tx;
  tx << 0, -t.z(), t.y(), t.z(), 0, -t.x(), -t.y(), t.x(), 0;
  return tx * r;
}

// Distance [px] of a ray to an epipolar line in a camera of focal f.
double LineDistancePx(const Eigen::Vector3d& ray, const Eigen::Vector3d& line, double focal_px) {
  const double norm = std::hypot(line.x(), line.y());
  if (!(norm > 0)) return std::numeric_limits<double>::infinity();
  return std::abs(ray.dot(line)) / norm * focal_px;
}

struct Candidate {
  std::vector<int> detection;  // per camera
  TriangulatedPoint point;
  int colour;
  int views;
};

}  // namespace

void MultiviewMatchOptions::Check() const {
  if (!(epipolar_px > 0 && confirm_px > 0)) throw Error("multiview matching: tolerances must be > 0 px");
  if (min_views < 2) throw Error(StrCat("multiview matching: min_views must be >= 2, got ", min_views));
}

void LayoutRegistrationOptions::Check() const {
  if (num_starts < 1 || icp_iterations < 1) throw Error("layout registration: starts and iterations must be >= 1");
  if (!(trim_fraction > 0.1 && trim_fraction <= 1.0)) throw Error("layout registration: trim fraction in (0.1, 1]");
  if (!(gate_m > 0)) throw Error("layout registration: the gate must be > 0 m");
}

std::vector<UnlabelledPoint> MatchUnlabelled(const std::vector<Camera>& cameras,
                                             const std::vector<std::vector<BeadDetection>>& detections,
                                             const MultiviewMatchOptions& options) {
  options.Check();
  const int num_cameras = static_cast<int>(cameras.size());
  FACEWORK_CHECK_EQ(static_cast<int>(detections.size()), num_cameras);
  std::vector<std::vector<Eigen::Vector3d>> rays(num_cameras);
  for (int c = 0; c < num_cameras; ++c) {
    for (const BeadDetection& d : detections[c]) rays[c].push_back(cameras[c].Unproject(d.centre_px));
  }
  TriangulationOptions triangulation;
  triangulation.inlier_threshold_px = options.confirm_px;
  std::vector<Candidate> candidates;
  for (int i = 0; i < num_cameras; ++i) {
    for (int j = i + 1; j < num_cameras; ++j) {
      const Eigen::Matrix3d e = Essential(cameras[i], cameras[j]);
      for (size_t a = 0; a < detections[i].size(); ++a) {
        const Eigen::Vector3d line_in_j = e * rays[i][a];
        for (size_t b = 0; b < detections[j].size(); ++b) {
          if (detections[j][b].colour != detections[i][a].colour) continue;
          if (LineDistancePx(rays[j][b], line_in_j, cameras[j].intrinsics.fx()) > options.epipolar_px) continue;
          if (LineDistancePx(rays[i][a], e.transpose() * rays[j][b], cameras[i].intrinsics.fx()) >
              options.epipolar_px) {
            continue;
          }
          const std::vector<PointObservation> pair = {{i, detections[i][a].centre_px}, {j, detections[j][b].centre_px}};
          const std::optional<Eigen::Vector3d> x = TriangulateLinear(cameras, pair);
          if (!x) continue;
          Candidate candidate;
          candidate.detection.assign(num_cameras, -1);
          candidate.detection[i] = static_cast<int>(a);
          candidate.detection[j] = static_cast<int>(b);
          candidate.colour = detections[i][a].colour;
          std::vector<PointObservation> views = pair;
          for (int k = 0; k < num_cameras; ++k) {
            if (k == i || k == j) continue;
            const std::optional<Eigen::Vector2d> p = cameras[k].Project(*x);
            if (!p) continue;
            double best = options.confirm_px;
            int best_index = -1;
            for (size_t d = 0; d < detections[k].size(); ++d) {
              if (detections[k][d].colour != candidate.colour) continue;
              const double dist = (detections[k][d].centre_px - *p).norm();
              if (dist < best) {
                best = dist;
                best_index = static_cast<int>(d);
              }
            }
            if (best_index < 0) continue;
            candidate.detection[k] = best_index;
            views.push_back({k, detections[k][best_index].centre_px});
          }
          if (static_cast<int>(views.size()) < options.min_views) continue;
          const std::optional<TriangulatedPoint> point = TriangulatePoint(cameras, views, triangulation);
          if (!point || point->num_inliers() < options.min_views) continue;
          for (int k = 0; k < num_cameras; ++k) {
            if ((point->inlier_mask & (1u << k)) == 0) candidate.detection[k] = -1;
          }
          candidate.point = *point;
          candidate.views = point->num_inliers();
          candidates.push_back(std::move(candidate));
        }
      }
    }
  }
  std::sort(candidates.begin(), candidates.end(), [](const Candidate& x, const Candidate& y) {
    return std::tie(y.views, x.point.reprojection_rms_px, x.detection) <
           std::tie(x.views, y.point.reprojection_rms_px, y.detection);
  });
  std::vector<std::vector<char>> used(num_cameras);
  for (int c = 0; c < num_cameras; ++c) used[c].assign(detections[c].size(), 0);
  std::vector<UnlabelledPoint> points;
  for (const Candidate& candidate : candidates) {
    bool free = true;
    for (int c = 0; c < num_cameras; ++c)
      free = free && (candidate.detection[c] < 0 || !used[c][candidate.detection[c]]);
    if (!free) continue;
    for (int c = 0; c < num_cameras; ++c) {
      if (candidate.detection[c] >= 0) used[c][candidate.detection[c]] = 1;
    }
    points.push_back({candidate.point, candidate.colour, candidate.detection});
  }
  return points;
}

LayoutRegistration RegisterLayout(const std::vector<Eigen::Vector3d>& chart_m, const std::vector<int>& chart_colour,
                                  const std::vector<Eigen::Vector3d>& points_m, const std::vector<int>& point_colour,
                                  const LayoutRegistrationOptions& options) {
  options.Check();
  FACEWORK_CHECK_EQ(chart_m.size(), chart_colour.size());
  FACEWORK_CHECK_EQ(points_m.size(), point_colour.size());
  const int num_beads = static_cast<int>(chart_m.size());
  LayoutRegistration result;
  result.point_of_bead.assign(num_beads, -1);
  if (points_m.size() < 3 || chart_m.size() < 3) return result;

  int num_colours = 0;
  for (int c : chart_colour) num_colours = std::max(num_colours, c + 1);
  for (int c : point_colour) num_colours = std::max(num_colours, c + 1);
  std::vector<std::vector<int>> points_of_colour(num_colours);
  for (size_t p = 0; p < points_m.size(); ++p) {
    if (point_colour[p] >= 0) points_of_colour[point_colour[p]].push_back(static_cast<int>(p));
  }
  // Nearest point of the bead's colour to y, and its squared distance.
  auto nearest = [&](int bead, const Eigen::Vector3d& y) {
    std::pair<int, double> best{-1, std::numeric_limits<double>::infinity()};
    if (chart_colour[bead] < 0) return best;
    for (int p : points_of_colour[chart_colour[bead]]) {
      const double d2 = (points_m[p] - y).squaredNorm();
      if (d2 < best.second) best = {p, d2};
    }
    return best;
  };

  Eigen::Vector3d chart_centre = Eigen::Vector3d::Zero(), point_centre = Eigen::Vector3d::Zero();
  for (const Eigen::Vector3d& x : chart_m) chart_centre += x;
  for (const Eigen::Vector3d& x : points_m) point_centre += x;
  chart_centre /= num_beads;
  point_centre /= static_cast<double>(points_m.size());
  double chart_spread = 0.0, point_spread = 0.0;
  for (const Eigen::Vector3d& x : chart_m) chart_spread += (x - chart_centre).squaredNorm();
  for (const Eigen::Vector3d& x : points_m) point_spread += (x - point_centre).squaredNorm();
  const double scale0 = std::sqrt((point_spread / points_m.size()) / (chart_spread / num_beads));
  const double gate2 = options.gate_m * options.gate_m;

  struct Score {
    int paired = -1;
    double sum_squared = 0.0;
    double scale = 1.0;
    Eigen::Matrix3d rotation = Eigen::Matrix3d::Identity();
    Eigen::Vector3d translation = Eigen::Vector3d::Zero();
  };
  Score best;
  Rng rng(0x1ab311);  // fixed: the starts are part of the method
  for (int start = 0; start < options.num_starts; ++start) {
    Eigen::Quaterniond q(rng.Normal(), rng.Normal(), rng.Normal(), rng.Normal());
    if (start == 0) q = Eigen::Quaterniond::Identity();
    q.normalize();
    double scale = scale0;
    Eigen::Matrix3d rotation = q.toRotationMatrix();
    Eigen::Vector3d translation = point_centre - scale * rotation * chart_centre;
    std::vector<std::tuple<double, int, int>> pairs;
    for (int it = 0; it < options.icp_iterations; ++it) {
      pairs.clear();
      for (int b = 0; b < num_beads; ++b) {
        const auto [p, d2] = nearest(b, scale * (rotation * chart_m[b]) + translation);
        if (p >= 0) pairs.emplace_back(d2, b, p);
      }
      std::sort(pairs.begin(), pairs.end());
      pairs.resize(std::max<size_t>(3, static_cast<size_t>(options.trim_fraction * pairs.size())));
      if (pairs.size() < 3) break;
      std::vector<Eigen::Vector3d> src, dst;
      for (const auto& [d2, b, p] : pairs) {
        src.push_back(chart_m[b]);
        dst.push_back(points_m[p]);
      }
      const Eigen::Matrix3d old_rotation = rotation;
      const Eigen::Vector3d old_translation = translation;
      // Rigid, at the spread ratio's scale: a free scale in trimmed ICP
      // shrinks the chart onto a few points. The scale is freed at the end.
      for (Eigen::Vector3d& x : src) x *= scale0;
      double unused_scale;
      FitSimilarity(src, dst, &unused_scale, &rotation, &translation, /*with_scale=*/false);
      if ((rotation - old_rotation).norm() < 1e-9 && (translation - old_translation).norm() < 1e-9) break;
    }
    Score score{0, 0.0, scale, rotation, translation};
    for (int b = 0; b < num_beads; ++b) {
      const auto [p, d2] = nearest(b, scale * (rotation * chart_m[b]) + translation);
      if (p >= 0 && d2 < gate2) {
        ++score.paired;
        score.sum_squared += d2;
      }
    }
    if (score.paired > best.paired || (score.paired == best.paired && score.sum_squared < best.sum_squared)) {
      best = score;
    }
  }

  // The pairing: an assignment within the gate, then one refit and reassignment.
  result.scale = best.scale;
  result.rotation = best.rotation;
  result.translation = best.translation;
  for (int round = 0; round < 2; ++round) {
    std::vector<AssignmentEdge> edges;
    for (int b = 0; b < num_beads; ++b) {
      if (chart_colour[b] < 0) continue;
      const Eigen::Vector3d y = result.Apply(chart_m[b]);
      for (int p : points_of_colour[chart_colour[b]]) {
        const double d2 = (points_m[p] - y).squaredNorm();
        if (d2 < gate2) edges.push_back({b, p, d2 / gate2});
      }
    }
    result.point_of_bead = SolveSparseAssignment(num_beads, static_cast<int>(points_m.size()), edges);
    std::vector<Eigen::Vector3d> src, dst;
    for (int b = 0; b < num_beads; ++b) {
      if (result.point_of_bead[b] < 0) continue;
      src.push_back(chart_m[b]);
      dst.push_back(points_m[result.point_of_bead[b]]);
    }
    if (round == 0 && src.size() >= 3) FitSimilarity(src, dst, &result.scale, &result.rotation, &result.translation);
  }
  double sum = 0.0;
  result.num_paired = 0;
  for (int b = 0; b < num_beads; ++b) {
    if (result.point_of_bead[b] < 0) continue;
    ++result.num_paired;
    sum += (points_m[result.point_of_bead[b]] - result.Apply(chart_m[b])).squaredNorm();
  }
  result.rms_m = result.num_paired > 0 ? std::sqrt(sum / result.num_paired) : 0.0;
  return result;
}

}  // namespace facework
