#include "capture/bead_tracker.h"

#include <algorithm>
#include <cmath>
#include <tuple>

#include "capture/assignment.h"
#include "core/error.h"
#include "core/strings.h"

namespace facework {

void BeadTrackerOptions::Check() const {
  matching.Check();
  registration.Check();
  triangulation.Check();
  if (!(min_initial_fraction > 0 && min_initial_fraction <= 1)) {
    throw Error("tracking: min_initial_fraction must be in (0, 1]");
  }
  if (!(gate_px > 0 && gate_one_frame_px > 0 && gate_reacquire_px > 0)) throw Error("tracking: gates must be > 0 px");
  if (!(ambiguity_ratio >= 1)) throw Error("tracking: ambiguity_ratio must be >= 1");
  if (!(min_separation_px >= 0)) throw Error("tracking: min_separation_px must be >= 0");
  if (!(min_area_fraction >= 0 && min_area_fraction < 1)) throw Error("tracking: min_area_fraction in [0, 1)");
}

void RoiWindowOptions::Check() const {
  if (!(margin_px >= 0)) throw Error("tracking: ROI margin_px must be >= 0");
  if (!(min_slack_px >= 0)) throw Error("tracking: ROI min_slack_px must be >= 0");
  if (!(slack_factor >= 0)) throw Error("tracking: ROI slack_factor must be >= 0");
}

int TrackedRoiHalfSize(double area_px, double roundness, double error_px, double gate_px,
                       const RoiWindowOptions& options) {
  if (!(area_px > 0) || !std::isfinite(error_px)) return static_cast<int>(std::ceil(gate_px + options.margin_px));
  const double extent = std::sqrt(area_px / (M_PI * std::max(roundness, 0.35))) + 1.0;
  const double slack = std::clamp(options.slack_factor * error_px, std::min(options.min_slack_px, gate_px), gate_px);
  return static_cast<int>(std::ceil(extent + slack));
}

cv::Rect RoiWindow(const Eigen::Vector2d& centre_px, int half) {
  return cv::Rect(static_cast<int>(std::lround(centre_px.x())) - half,
                  static_cast<int>(std::lround(centre_px.y())) - half, 2 * half + 1, 2 * half + 1);
}

BeadTracker::BeadTracker(std::vector<Camera> cameras, std::vector<TrackedBeadSpec> beads, BeadTrackerOptions options)
    : cameras_(std::move(cameras)), beads_(std::move(beads)), options_(std::move(options)) {
  options_.Check();
  FACEWORK_CHECK_LE(cameras_.size(), 32u);
  state_.resize(beads_.size());
  for (BeadState& s : state_) {
    s.last_px.assign(cameras_.size(), Eigen::Vector2d::Constant(NAN));
    s.previous_px = s.last_px;
    s.usual_area_px.assign(cameras_.size(), 0.0);
    s.last_error_px.assign(cameras_.size(), NAN);
    s.last_roundness.assign(cameras_.size(), 0.0);
  }
}

std::optional<std::pair<Eigen::Vector3d, double>> BeadTracker::Predict(int bead) const {
  const BeadState& s = state_[bead];
  if (s.last && s.previous) return std::make_pair(Eigen::Vector3d(2.0 * *s.last - *s.previous), options_.gate_px);
  if (s.last) return std::make_pair(*s.last, options_.gate_one_frame_px);
  if (s.in_chart) return std::make_pair(head_.Apply(*s.in_chart), options_.gate_reacquire_px);
  return std::nullopt;
}

bool BeadTracker::Initialise(int64_t /*frame*/, const std::vector<std::vector<BeadDetection>>& detections) {
  const std::vector<UnlabelledPoint> points = MatchUnlabelled(cameras_, detections, options_.matching);
  std::vector<Eigen::Vector3d> chart, positions;
  std::vector<int> chart_colour, point_colour;
  for (const TrackedBeadSpec& b : beads_) {
    chart.push_back(b.chart_m);
    chart_colour.push_back(b.colour);
  }
  for (const UnlabelledPoint& p : points) {
    positions.push_back(p.point.position_m);
    point_colour.push_back(p.colour);
  }
  const LayoutRegistration registration =
      RegisterLayout(chart, chart_colour, positions, point_colour, options_.registration);
  const int needed = static_cast<int>(std::ceil(options_.min_initial_fraction * beads_.size()));
  if (registration.num_paired < std::max(3, needed)) return false;
  head_ = registration;
  initial_ = registration;
  const Eigen::Matrix3d chart_from_world = registration.rotation.transpose() / registration.scale;
  for (size_t b = 0; b < beads_.size(); ++b) {
    BeadState& s = state_[b];
    const int p = registration.point_of_bead[b];
    if (p >= 0) {
      s.last = positions[p];
      s.in_chart = chart_from_world * (positions[p] - registration.translation);
    } else {
      s.in_chart = beads_[b].chart_m;
    }
  }
  labelled_ = true;
  return true;
}

FrameLabels BeadTracker::TrackFromLabels(int64_t frame, const std::vector<std::vector<BeadDetection>>& detections,
                                         const std::vector<std::vector<int>>& given) {
  const int num_cameras = static_cast<int>(cameras_.size());
  const int num_beads = static_cast<int>(beads_.size());
  FACEWORK_CHECK(!labelled_);
  FACEWORK_CHECK_EQ(static_cast<int>(detections.size()), num_cameras);
  CheckGiven(frame, detections, given);
  std::vector<std::optional<TriangulatedPoint>> points(num_beads);
  std::vector<Eigen::Vector3d> chart, positions;
  for (int b = 0; b < num_beads; ++b) {
    std::vector<PointObservation> views;
    for (int c = 0; c < num_cameras; ++c) {
      const int d = given[c][b];
      if (d >= 0) views.push_back({c, detections[c][d].centre_px});
    }
    if (views.size() < 2) continue;
    points[b] = TriangulatePoint(cameras_, views, options_.triangulation);
    if (!points[b]) continue;
    chart.push_back(beads_[b].chart_m);
    positions.push_back(points[b]->position_m);
  }
  if (positions.size() < 3) {
    throw Error(StrCat("labels given for frame ", frame, ": ", positions.size(),
                       " beads triangulate from them; expected at least 3, each labelled in two or more cameras"));
  }
  // The chart's similarity to the labelled beads: from all of them, then as
  // each frame fits it (trimmed of the worst-fitting beads, or from the rigid
  // ones), so that chart places that are wrong do not pull it.
  FitSimilarity(chart, positions, &head_.scale, &head_.rotation, &head_.translation);
  UpdateHead(points);
  head_.point_of_bead.assign(num_beads, -1);
  head_.num_paired = static_cast<int>(positions.size());
  double sum2 = 0.0;
  const Eigen::Matrix3d chart_from_world = head_.rotation.transpose() / head_.scale;
  for (int b = 0, i = 0; b < num_beads; ++b) {
    BeadState& s = state_[b];
    if (points[b]) {
      head_.point_of_bead[b] = i++;
      sum2 += (head_.Apply(beads_[b].chart_m) - points[b]->position_m).squaredNorm();
      s.last = points[b]->position_m;
      beads_[b].chart_m = chart_from_world * (points[b]->position_m - head_.translation);  // its own place
    }
    s.in_chart = beads_[b].chart_m;
  }
  head_.rms_m = std::sqrt(sum2 / static_cast<double>(positions.size()));
  initial_ = head_;
  labelled_ = true;
  return Track(frame, detections, &given);
}

void BeadTracker::CheckGiven(int64_t frame, const std::vector<std::vector<BeadDetection>>& detections,
                             const std::vector<std::vector<int>>& given) const {
  const int num_beads = static_cast<int>(beads_.size());
  FACEWORK_CHECK_EQ(given.size(), cameras_.size());
  for (size_t c = 0; c < given.size(); ++c) {
    FACEWORK_CHECK_EQ(static_cast<int>(given[c].size()), num_beads);
    std::vector<int> bead_of(detections[c].size(), -1);
    for (int b = 0; b < num_beads; ++b) {
      const int d = given[c][b];
      if (d < 0) continue;
      if (d >= static_cast<int>(detections[c].size()) || detections[c][d].colour != beads_[b].colour) {
        throw Error(StrCat("labels given for frame ", frame, ": bead ", b, " in camera ", c, " names detection ", d,
                           ", which is out of range or of another colour"));
      }
      if (bead_of[d] >= 0) {
        throw Error(StrCat("labels given for frame ", frame, ": beads ", bead_of[d], " and ", b, " in camera ", c,
                           " name the same detection ", d, "; expected one bead a detection"));
      }
      bead_of[d] = b;
    }
  }
}

void BeadTracker::UpdateHead(const std::vector<std::optional<TriangulatedPoint>>& points) {
  // The head's similarity from the rigid beads when enough are seen, else
  // from every bead, trimmed of the worst-fitting third (the deforming face).
  std::vector<int> used;
  for (size_t b = 0; b < beads_.size(); ++b) {
    if (points[b] && beads_[b].rigid) used.push_back(static_cast<int>(b));
  }
  const bool rigid_only = used.size() >= 4;
  if (!rigid_only) {
    used.clear();
    for (size_t b = 0; b < beads_.size(); ++b) {
      if (points[b]) used.push_back(static_cast<int>(b));
    }
  }
  if (used.size() < 4) return;
  for (int round = 0; round < (rigid_only ? 1 : 2); ++round) {
    std::vector<Eigen::Vector3d> src, dst;
    for (int b : used) {
      src.push_back(beads_[b].chart_m);
      dst.push_back(points[b]->position_m);
    }
    FitSimilarity(src, dst, &head_.scale, &head_.rotation, &head_.translation);
    if (round == 0 && !rigid_only) {
      std::vector<std::pair<double, int>> errors;
      for (int b : used) errors.emplace_back((points[b]->position_m - head_.Apply(beads_[b].chart_m)).norm(), b);
      std::sort(errors.begin(), errors.end());
      errors.resize(std::max<size_t>(4, errors.size() * 2 / 3));
      used.clear();
      for (const auto& [e, b] : errors) used.push_back(b);
      std::sort(used.begin(), used.end());
    }
  }
}

FrameLabels BeadTracker::Track(int64_t frame, const std::vector<std::vector<BeadDetection>>& detections,
                               const std::vector<std::vector<int>>* given) {
  const int num_cameras = static_cast<int>(cameras_.size());
  const int num_beads = static_cast<int>(beads_.size());
  FACEWORK_CHECK_EQ(static_cast<int>(detections.size()), num_cameras);
  if (given) CheckGiven(frame, detections, *given);
  const auto given_of = [&](int c, int b) { return given ? (*given)[c][b] : -1; };
  // Beads whose motion starts afresh after this frame (see the given
  // detections below).
  std::vector<char> restart(num_beads, 0);
  FrameLabels out;
  out.labels.assign(num_cameras, std::vector<int>(num_beads, -1));
  out.points.assign(num_beads, std::nullopt);
  if (!labelled_ && !Initialise(frame, detections)) return out;
  out.labelled = true;

  std::vector<std::optional<std::pair<Eigen::Vector3d, double>>> predicted(num_beads);
  for (int b = 0; b < num_beads; ++b) predicted[b] = Predict(b);

  // 2. Per camera: a gated, colour-constrained minimum-cost assignment.
  // The 2-D constant-velocity predictions, per camera and bead (NaN: none).
  std::vector<std::vector<Eigen::Vector2d>> tracked_px(
      num_cameras, std::vector<Eigen::Vector2d>(num_beads, Eigen::Vector2d::Constant(NAN)));
  for (int c = 0; c < num_cameras; ++c) {
    const Camera& camera = cameras_[c];
    const std::vector<BeadDetection>& found = detections[c];
    std::vector<AssignmentEdge> edges;
    std::vector<double> distance_of_edge;
    std::vector<std::optional<Eigen::Vector2d>> pixel_of_bead(num_beads);
    std::vector<double> gate_of_bead(num_beads, 0.0);
    for (int b = 0; b < num_beads; ++b) {
      const BeadState& s = state_[b];
      std::optional<Eigen::Vector2d> pixel;
      double gate = options_.gate_px;
      if ((pixel = TrackedPixel(s, static_cast<size_t>(c)))) {
        tracked_px[c][b] = *pixel;
      } else if (predicted[b]) {
        pixel = camera.Project(predicted[b]->first);
        gate = predicted[b]->second;
      }
      if (!pixel || !camera.InImage(*pixel, -gate)) continue;
      pixel_of_bead[b] = pixel;
      gate_of_bead[b] = gate;
    }
    // Same-colour beads predicted on top of each other: a merged blob.
    const auto close = [&](int b, int k) {
      return pixel_of_bead[b] && pixel_of_bead[k] && beads_[k].colour == beads_[b].colour &&
             (*pixel_of_bead[k] - *pixel_of_bead[b]).norm() < options_.min_separation_px;
    };
    std::vector<char> merged(num_beads, 0);
    // Two lost beads last seen close together would stay merged for ever
    // (each is predicted where it was last seen): they are predicted at
    // their places in the chart instead, moved with the head, and stay
    // merged only while the detections of their colour around those places
    // are still closer to each other than min_separation_px.
    const auto lost = [&](int b) { return !state_[b].last && !TrackedPixel(state_[b], static_cast<size_t>(c)); };
    for (int b = 0; b < num_beads; ++b) {
      for (int k = b + 1; k < num_beads && lost(b); ++k) {
        if (!close(b, k) || !lost(k)) continue;
        std::vector<Eigen::Vector2d> near;
        for (const int i : {b, k}) {
          const std::optional<Eigen::Vector2d> at_chart = camera.Project(head_.Apply(beads_[i].chart_m));
          pixel_of_bead[i] = at_chart && camera.InImage(*at_chart, -options_.gate_reacquire_px)
                                 ? at_chart
                                 : std::optional<Eigen::Vector2d>();
          gate_of_bead[i] = options_.gate_reacquire_px;
          if (!pixel_of_bead[i]) continue;
          for (const BeadDetection& d : found) {
            if (d.colour == beads_[b].colour && (d.centre_px - *pixel_of_bead[i]).norm() < gate_of_bead[i]) {
              near.push_back(d.centre_px);
            }
          }
        }
        for (size_t i = 0; i < near.size(); ++i) {
          for (size_t j = 0; j < near.size(); ++j) {
            const double separation = (near[i] - near[j]).norm();
            if (separation > 0 && separation < options_.min_separation_px) merged[b] = merged[k] = 1;
          }
        }
      }
    }
    for (int b = 0; b < num_beads; ++b) {
      for (int k = b + 1; k < num_beads; ++k) {
        if (close(b, k)) merged[b] = merged[k] = 1;
      }
    }
    // Detections given by hand go to their beads, outside the assignment.
    // A bead given another detection than the one nearest its prediction
    // (a correction), and any other bead of its colour that predicted the
    // given detection within its gate, start their motion afresh.
    std::vector<char> given_detection(found.size(), 0);
    for (int g = 0; g < num_beads; ++g) {
      const int d = given_of(c, g);
      if (d < 0) continue;
      given_detection[d] = 1;
      const auto distance = [&](int bead, size_t k) { return (found[k].centre_px - *pixel_of_bead[bead]).norm(); };
      if (!pixel_of_bead[g] || distance(g, d) >= gate_of_bead[g]) {
        restart[g] = 1;
      } else {
        for (size_t k = 0; k < found.size(); ++k) {
          if (found[k].colour == beads_[g].colour && distance(g, k) < distance(g, d)) restart[g] = 1;
        }
      }
      for (int b = 0; b < num_beads; ++b) {
        if (b != g && given_of(c, b) < 0 && beads_[b].colour == beads_[g].colour && pixel_of_bead[b] &&
            distance(b, d) < gate_of_bead[b]) {
          restart[b] = 1;
        }
      }
    }
    for (int b = 0; b < num_beads; ++b) {
      if (!pixel_of_bead[b] || given_of(c, b) >= 0) continue;
      const Eigen::Vector2d pixel = *pixel_of_bead[b];
      const double gate = gate_of_bead[b];
      for (size_t d = 0; d < found.size(); ++d) {
        if (found[d].colour != beads_[b].colour || given_detection[d]) continue;
        const double r = (found[d].centre_px - pixel).norm();
        if (r >= gate) continue;
        edges.push_back({b, static_cast<int>(d), (r / gate) * (r / gate)});
        distance_of_edge.push_back(r);
      }
    }
    const std::vector<int> match = SolveSparseAssignment(num_beads, static_cast<int>(found.size()), edges);
    // Likely swaps: a rival bead that predicts the chosen detection nearly as well.
    std::vector<std::pair<double, int>> assigned_distance(found.size(), {-1.0, -1});
    for (size_t k = 0; k < edges.size(); ++k) {
      if (match[edges[k].row] == edges[k].col) assigned_distance[edges[k].col] = {distance_of_edge[k], edges[k].row};
    }
    std::vector<int> labels = match;
    std::vector<double> cost_of_bead(num_beads, 0.0);
    for (const AssignmentEdge& e : edges) {
      if (match[e.row] == e.col) cost_of_bead[e.row] = e.cost;
    }
    for (size_t k = 0; k < edges.size(); ++k) {
      const auto [r, b] = assigned_distance[edges[k].col];
      const int rival = edges[k].row;
      if (b < 0 || b == rival) continue;
      if (distance_of_edge[k] < options_.ambiguity_ratio * std::max(r, 0.5)) {
        events_.push_back({TrackingEvent::Kind::kAmbiguous, frame, c, b, rival});
      }
      // The rival holds a detection of its own that b could take: would the
      // swap cost about as much? Then neither label is trusted here.
      if (match[rival] < 0) continue;
      double swapped_rival = -1.0;
      for (size_t m = 0; m < edges.size(); ++m) {
        if (edges[m].row == b && edges[m].col == match[rival]) swapped_rival = edges[m].cost;
      }
      if (swapped_rival < 0) continue;
      const double chosen = cost_of_bead[b] + cost_of_bead[rival];
      const double swapped = edges[k].cost + swapped_rival;
      const double ratio2 = options_.ambiguity_ratio * options_.ambiguity_ratio;
      if (swapped < ratio2 * std::max(chosen, 0.01)) {
        labels[b] = -1;
        labels[rival] = -1;
      }
    }
    for (int b = 0; b < num_beads; ++b) {
      if (given_of(c, b) >= 0) labels[b] = given_of(c, b);
      if (labels[b] < 0) continue;
      const double area = found[labels[b]].area_px;
      double& usual = state_[b].usual_area_px[c];
      usual = std::max(area, 0.995 * usual);
      if (given_of(c, b) < 0 && (merged[b] || area < options_.min_area_fraction * usual)) labels[b] = -1;
    }
    out.labels[c] = labels;
  }

  // 3. Triangulate each bead from its labelled views.
  for (int b = 0; b < num_beads; ++b) {
    std::vector<PointObservation> views;
    for (int c = 0; c < num_cameras; ++c) {
      if (out.labels[c][b] >= 0) views.push_back({c, detections[c][out.labels[c][b]].centre_px});
    }
    if (views.size() >= 2) {
      out.points[b] = TriangulatePoint(cameras_, views, options_.triangulation);
      uint32_t rejected = out.points[b] ? out.points[b]->outlier_mask : [&] {
        uint32_t all = 0;
        for (const PointObservation& v : views) all |= 1u << v.camera;
        return all;
      }();
      // When the tracker's views outvote a view given by hand, they are the
      // ones dropped, and the bead is placed from its given views alone (two
      // or more), or not at all.
      std::vector<PointObservation> given_views;
      bool given_rejected = false;
      for (const PointObservation& v : views) {
        if (given_of(v.camera, b) < 0) continue;
        given_views.push_back(v);
        given_rejected |= (rejected >> v.camera) & 1u;
      }
      if (given_rejected) {
        for (const PointObservation& v : views) {
          if (given_of(v.camera, b) < 0) rejected |= 1u << v.camera;
        }
        out.points[b] = given_views.size() >= 2 ? TriangulatePoint(cameras_, given_views, options_.triangulation)
                                                : std::nullopt;
      }
      for (int c = 0; c < num_cameras; ++c) {
        if ((rejected & (1u << c)) == 0 || given_of(c, b) >= 0) continue;
        out.labels[c][b] = -1;
        events_.push_back({TrackingEvent::Kind::kRejectedView, frame, c, b, -1});
      }
    } else if (views.size() == 1 && !state_[b].last && given_of(views[0].camera, b) < 0) {
      out.labels[views[0].camera][b] = -1;  // one loose view: a gap rather than a guess
    }
  }

  // 4. The new state.
  UpdateHead(out.points);
  const Eigen::Matrix3d chart_from_world = head_.rotation.transpose() / head_.scale;
  for (int b = 0; b < num_beads; ++b) {
    BeadState& s = state_[b];
    for (int c = 0; c < num_cameras; ++c) {
      s.previous_px[c] = s.last_px[c];
      const int d = out.labels[c][b];
      s.last_px[c] = d >= 0 ? detections[c][d].centre_px : Eigen::Vector2d::Constant(NAN);
      s.last_error_px[c] = d >= 0 && tracked_px[c][b].allFinite() ? (s.last_px[c] - tracked_px[c][b]).norm() : NAN;
      s.last_roundness[c] = d >= 0 ? detections[c][d].roundness : 0.0;
    }
    s.previous = s.last;
    s.last.reset();
    if (out.points[b]) {
      s.last = out.points[b]->position_m;
      s.in_chart = chart_from_world * (*s.last - head_.translation);
    }
    bool is_given = false;
    for (int c = 0; c < num_cameras; ++c) is_given |= given_of(c, b) >= 0;
    if (is_given && out.points[b]) beads_[b].chart_m = *s.in_chart;  // its own place
    if (restart[b]) {
      s.previous.reset();
      for (int c = 0; c < num_cameras; ++c) s.previous_px[c] = Eigen::Vector2d::Constant(NAN);
    }
  }
  return out;
}

std::optional<Eigen::Vector2d> BeadTracker::TrackedPixel(const BeadState& s, size_t c) {
  if (!s.last_px[c].allFinite() || !s.previous_px[c].allFinite()) return std::nullopt;
  return Eigen::Vector2d(2.0 * s.last_px[c] - s.previous_px[c]);
}

std::vector<std::vector<cv::Rect>> BeadTracker::PredictRois(const RoiWindowOptions& options) const {
  std::vector<std::vector<cv::Rect>> rois(cameras_.size());
  if (!labelled_) return rois;
  for (size_t b = 0; b < beads_.size(); ++b) {
    const BeadState& s = state_[b];
    const std::optional<std::pair<Eigen::Vector3d, double>> p = Predict(static_cast<int>(b));
    for (size_t c = 0; c < cameras_.size(); ++c) {
      // Where Track will look for the bead, and how sure that is.
      std::optional<Eigen::Vector2d> pixel;
      int half = 0;
      if ((pixel = TrackedPixel(s, c))) {
        half = TrackedRoiHalfSize(s.usual_area_px[c], s.last_roundness[c], s.last_error_px[c], options_.gate_px,
                                  options);
      } else if (p) {
        pixel = cameras_[c].Project(p->first);
        half = static_cast<int>(std::ceil(p->second + options.margin_px));
      }
      if (!pixel || !cameras_[c].InImage(*pixel, -half)) continue;
      rois[c].push_back(RoiWindow(*pixel, half));
    }
  }
  return rois;
}

}  // namespace facework
