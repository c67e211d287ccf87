// Evaluates 2-D tracking and labelling and triangulation (issue 4, parts 3
// and 4) against the virtual speaker's ground truth, in one process:
//   - identity errors: labelled observations whose detection lies on another
//     same-colour bead's true projection (within 2 px) rather than its own
//     (and how many are neither: > 2 px from the own projection, mostly
//     partly hidden beads whose centroid is biased);
//   - coverage: labelled observations over the views where the bead is
//     >= 50 % visible;
//   - 3-D error of the triangulated beads (median, 95th percentile, max)
//     beside the baselines on the same labels: the DLT alone, and OpenCV's
//     cv::triangulatePoints on the two first views;
//   - throughput of the stage: track (read + detect + label) and triangulate.
// With the estimated calibration (derived/calibration.json, computed here if
// absent) and with the true one, to tell calibration from triangulation.
// With --clicks FRAME[,FRAME...], the estimated calibration's tracking is run
// a second time, started from frames labelled by hand instead of from the
// chart (capture/hand_labels.h), from a virtual user's clicks
// (SimulatedHandLabelsCsv: beads well visible and apart, 1 px off, on every
// frame listed).
// --chart-noise MM moves every bead's chart place by that much in
// a random direction (a chart that fits this face less well), for both runs.
//   bench_tracking_eval [--session DIR] [--roi] [--threads N] [--estimated-only]
//                       [--separation PX] [--area-fraction F] [--clicks FRAME[,FRAME...]]
//                       [--chart-noise MM]
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <opencv2/calib3d.hpp>
#include <string>

#include "bench/alignment.h"
#include "core/quantile.h"
#include "bench/timing.h"
#include "capture/gap_filling.h"
#include "capture/hand_labels.h"
#include "capture/rig_calibration.h"
#include "capture/session_tracking.h"
#include "capture/triangulation.h"
#include "core/error.h"
#include "core/point_alignment.h"
#include "core/random.h"
#include "core/strings.h"
#include "core/trajectory_io.h"
#include "samples/session_generator.h"

namespace fs = std::filesystem;
using namespace facework;

namespace {

struct IdentityScore {
  int64_t labelled = 0, correct = 0, wrong = 0, other = 0, visible = 0;
  std::vector<int64_t> wrong_of_bead, other_of_bead;
  std::vector<int64_t> first_wrong, last_wrong;  // per bead, frames (-1: none)
};

// The beads most often wrong or off (> 2 px), with both counts.
void PrintMostOftenWrong(const Session& session, const IdentityScore& id) {
  std::vector<std::pair<int64_t, int>> worst;
  for (size_t b = 0; b < session.beads.size(); ++b) worst.emplace_back(id.wrong_of_bead[b] + id.other_of_bead[b], b);
  std::sort(worst.rbegin(), worst.rend());
  std::printf("  most often wrong or off:");
  for (size_t k = 0; k < std::min<size_t>(6, worst.size()); ++k) {
    const BeadSpec& bead = session.beads[worst[k].second];
    const int b = worst[k].second;
    std::printf(" %s %s (%lld+%lld%s)", bead.id.c_str(), bead.name.c_str(),
                static_cast<long long>(id.wrong_of_bead[b]), static_cast<long long>(id.other_of_bead[b]),
                id.first_wrong[b] < 0 ? ""
                                      : StrCat(", wrong in frames ", id.first_wrong[b], "-", id.last_wrong[b]).c_str());
  }
  std::printf("\n");
}

// Each labelled observation against the true projections of every bead.
IdentityScore ScoreIdentities(const Session& session, const std::vector<Trajectory>& tracks,
                              const std::vector<Trajectory>& truth) {
  IdentityScore s;
  const int num_beads = static_cast<int>(session.beads.size());
  s.wrong_of_bead.assign(num_beads, 0);
  s.other_of_bead.assign(num_beads, 0);
  s.first_wrong.assign(num_beads, -1);
  s.last_wrong.assign(num_beads, -1);
  for (size_t c = 0; c < tracks.size(); ++c) {
    for (int64_t f = 0; f < tracks[c].num_frames(); ++f) {
      for (int b = 0; b < num_beads; ++b) {
        if (truth[c].value(f, 3 * b + 2) >= 0.5) ++s.visible;
        if (!tracks[c].IsValid(f, 3 * b)) continue;
        ++s.labelled;
        const Eigen::Vector2d p(tracks[c].value(f, 3 * b), tracks[c].value(f, 3 * b + 1));
        const auto distance = [&](int k) {
          const Eigen::Vector2d t(truth[c].value(f, 3 * k), truth[c].value(f, 3 * k + 1));
          return t.allFinite() && truth[c].value(f, 3 * k + 2) > 0 ? (t - p).norm() : INFINITY;
        };
        const double own = distance(b);
        // A rival is a bead of the same colour (labels are colour-true by
        // construction, and a blob of one colour cannot be a bead of another).
        double nearest_other = INFINITY;
        for (int k = 0; k < num_beads; ++k) {
          if (k != b && session.beads[k].colour == session.beads[b].colour) {
            nearest_other = std::min(nearest_other, distance(k));
          }
        }
        if (own <= 2.0 && own <= nearest_other) {
          ++s.correct;
        } else if (nearest_other < own && nearest_other <= 2.0) {
          ++s.wrong;
          ++s.wrong_of_bead[b];
          if (s.first_wrong[b] < 0 || f < s.first_wrong[b]) s.first_wrong[b] = f;
          s.last_wrong[b] = std::max(s.last_wrong[b], f);
        } else {
          ++s.other;
          ++s.other_of_bead[b];
        }
      }
    }
  }
  return s;
}

struct PointScore {
  std::vector<double> errors_mm;
  int64_t possible = 0;  // bead-frames >= 50 % visible in >= 2 cameras
};

// gt_from_est: the estimated calibration's world frame is the board's, fixed
// to the true one by the camera centres.
PointScore ScorePoints(const MarkerSet& set, const Trajectory& world, const std::vector<Trajectory>& truth,
                       const Rigid3d& gt_from_est) {
  PointScore s;
  for (int64_t f = 0; f < set.num_frames(); ++f) {
    for (int b = 0; b < set.num_markers(); ++b) {
      int seen = 0;
      for (const Trajectory& t : truth) seen += t.value(f, 3 * b + 2) >= 0.5;
      s.possible += seen >= 2;
      if (!set.IsValid(f, b)) continue;
      const Eigen::Vector3d x(world.value(f, 3 * b), world.value(f, 3 * b + 1), world.value(f, 3 * b + 2));
      s.errors_mm.push_back(1000.0 * (gt_from_est * set.Position(f, b) - x).norm());
    }
  }
  return s;
}

// The rigid transform (no scale) that best maps all triangulated beads of
// the session onto the truth: the calibration's world frame is a gauge
// choice, and this is the one most favourable to the reconstruction (scale
// errors still count).
Rigid3d AlignPoints(const MarkerSet& set, const Trajectory& world) {
  std::vector<Eigen::Vector3d> a, b;
  for (int64_t f = 0; f < set.num_frames(); ++f) {
    for (int m = 0; m < set.num_markers(); ++m) {
      if (!set.IsValid(f, m)) continue;
      a.push_back(set.Position(f, m));
      b.emplace_back(world.value(f, 3 * m), world.value(f, 3 * m + 1), world.value(f, 3 * m + 2));
    }
  }
  const std::optional<Rigid3d> gt_from_est = FitRigid(a, b);
  if (!gt_from_est) throw Error("tracking eval: fewer than 3 triangulated beads to align to the truth");
  return *gt_from_est;
}

// OpenCV's two-view triangulation of each bead from its first two labelled
// views (undistorted with cv::undistortPoints), as a peer baseline.
MarkerSet TriangulateWithOpenCv(const Session& session, const std::vector<Camera>& cameras,
                                const std::vector<Trajectory>& tracks) {
  MarkerSet set = MakeMarkerSet(session.BeadIds(), tracks[0].time_base(), tracks[0].num_frames());
  std::vector<cv::Matx34d> projection;
  for (const Camera& camera : cameras) {
    const Rigid3d cfw = camera.CameraFromWorld();
    const Eigen::Matrix3d r = cfw.rotation.toRotationMatrix();
    cv::Matx34d p;
    for (int i = 0; i < 3; ++i) {
      for (int j = 0; j < 3; ++j) p(i, j) = r(i, j);
      p(i, 3) = cfw.translation[i];
    }
    projection.push_back(p);
  }
  for (int64_t f = 0; f < set.num_frames(); ++f) {
    for (int b = 0; b < set.num_markers(); ++b) {
      std::vector<int> views;
      for (size_t c = 0; c < tracks.size() && views.size() < 2; ++c) {
        if (tracks[c].IsValid(f, 3 * b)) views.push_back(static_cast<int>(c));
      }
      if (views.size() < 2) continue;
      cv::Mat normalised[2];
      for (int k = 0; k < 2; ++k) {
        const Camera& camera = cameras[views[k]];
        const CameraIntrinsics& in = camera.intrinsics;
        const cv::Matx33d K(in.fx(), 0, in.cx(), 0, in.fy(), in.cy(), 0, 0, 1);
        const cv::Mat dist =
            (cv::Mat_<double>(1, 5) << in.params[CameraIntrinsics::kK1], in.params[CameraIntrinsics::kK2],
             in.params[CameraIntrinsics::kP1], in.params[CameraIntrinsics::kP2], in.params[CameraIntrinsics::kK3]);
        const std::vector<cv::Point2d> pixel = {
            {tracks[views[k]].value(f, 3 * b), tracks[views[k]].value(f, 3 * b + 1)}};
        std::vector<cv::Point2d> undistorted;
        cv::undistortPoints(pixel, undistorted, K, dist);
        normalised[k] = (cv::Mat_<double>(2, 1) << undistorted[0].x, undistorted[0].y);
      }
      cv::Mat h;
      cv::triangulatePoints(projection[views[0]], projection[views[1]], normalised[0], normalised[1], h);
      const Eigen::Vector3d x(h.at<double>(0) / h.at<double>(3), h.at<double>(1) / h.at<double>(3),
                              h.at<double>(2) / h.at<double>(3));
      set.SetMeasured(f, b, x, NAN, (1u << views[0]) | (1u << views[1]));
    }
  }
  return set;
}

// Gap filling, by hiding runs of `length` measured frames (one run per bead
// every 40 frames, at a bead-dependent phase) and filling them back; the
// error is against the ground truth of the hidden frames.
void EvaluateFilling(const Session& session, const MarkerSet& measured, const Trajectory& world,
                     const Rigid3d& gt_from_est, int length) {
  MarkerSet hidden = measured;
  std::vector<std::pair<int64_t, int>> holes;
  for (int b = 0; b < measured.num_markers(); ++b) {
    for (int64_t start = 10 + (7 * b) % 40; start + length + 10 < measured.num_frames(); start += 40) {
      bool all = true;
      for (int64_t f = start - 1; f <= start + length && all; ++f) all = measured.IsValid(f, b);
      if (!all) continue;
      for (int64_t f = start; f < start + length; ++f) {
        hidden.SetGap(f, b);
        holes.emplace_back(f, b);
      }
    }
  }
  // The donor of each bead: its nearest neighbour on the chart.
  std::vector<int> donor(measured.num_markers(), -1);
  for (int b = 0; b < measured.num_markers(); ++b) {
    double best = INFINITY;
    for (int k = 0; k < measured.num_markers(); ++k) {
      if (k == b) continue;
      const auto& x = *session.beads[b].nominal_m;
      const auto& y = *session.beads[k].nominal_m;
      const double d = std::hypot(x[0] - y[0], x[1] - y[1], x[2] - y[2]);
      if (d < best) best = d, donor[b] = k;
    }
  }
  const auto score = [&](const MarkerSet& filled) {
    std::vector<double> e;
    for (const auto& [f, b] : holes) {
      if (!filled.IsValid(f, b)) continue;
      const Eigen::Vector3d x(world.value(f, 3 * b), world.value(f, 3 * b + 1), world.value(f, 3 * b + 2));
      e.push_back(1000.0 * (gt_from_est * filled.Position(f, b) - x).norm());
    }
    return e;
  };
  MarkerSet linear = hidden, spline = hidden, pattern = hidden;
  SplineFillOptions one_each_side;
  one_each_side.support_frames = 1;  // a natural spline through two points: linear interpolation
  FillGapsSpline(one_each_side, &linear);
  FillGapsSpline(SplineFillOptions{}, &spline);
  for (int b = 0; b < measured.num_markers(); ++b) FillGapsPattern(b, donor[b], length, &pattern);
  std::printf("gap filling, %zu hidden bead-frames in runs of %d [mm]:   median      p95  filled\n", holes.size(),
              length);
  for (const auto& [name, set] : {std::pair<const char*, const MarkerSet*>{"linear interpolation (baseline)", &linear},
                                  {"natural cubic spline, 6 + 6 support", &spline},
                                  {"pattern from the nearest bead", &pattern}}) {
    const std::vector<double> e = score(*set);
    std::printf("  %-44s %8.3f %8.3f %6.1f %%\n", name, Quantile(e, 0.5), Quantile(e, 0.95),
                holes.empty() ? 0.0 : 100.0 * e.size() / holes.size());
  }
}

void PrintPoints(const char* name, const PointScore& s, double seconds, int64_t frames) {
  std::printf("  %-44s %8.3f %8.3f %8.3f %7.2f %%", name, Quantile(s.errors_mm, 0.5), Quantile(s.errors_mm, 0.95),
              s.errors_mm.empty() ? NAN : *std::max_element(s.errors_mm.begin(), s.errors_mm.end()),
              s.possible ? 100.0 * s.errors_mm.size() / s.possible : 0.0);
  if (seconds > 0) std::printf(" %9.0f", frames / seconds);
  std::printf("\n");
}

}  // namespace

int main(int argc, char** argv) {
  fs::path session_dir;
  TrackSessionOptions options;
  bool estimated_only = false;
  std::vector<int64_t> click_frames;
  double chart_noise_m = 0.0;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--session" && i + 1 < argc) session_dir = argv[++i];
    if (a == "--threads" && i + 1 < argc) options.threads = std::stoi(argv[++i]);
    if (a == "--roi") options.roi = true;
    if (a == "--separation" && i + 1 < argc) options.tracker.min_separation_px = std::stod(argv[++i]);
    if (a == "--area-fraction" && i + 1 < argc) options.tracker.min_area_fraction = std::stod(argv[++i]);
    if (a == "--estimated-only") estimated_only = true;
    if (a == "--clicks" && i + 1 < argc) {
      for (const std::string& f : Split(argv[++i], ',')) click_frames.push_back(std::stoll(f));
    }
    if (a == "--chart-noise" && i + 1 < argc) chart_noise_m = 1e-3 * std::stod(argv[++i]);
  }
  try {
    if (session_dir.empty()) {
      session_dir = fs::temp_directory_path() / "facework_tracking_eval";
      fs::remove_all(session_dir);
      GenerateSession(session_dir, SessionSynthOptions{}, NullJob());
    }
    Session session = LoadSession(session_dir);
    if (chart_noise_m > 0) {
      Rng rng(7);
      for (BeadSpec& b : session.beads) {
        if (!b.nominal_m) continue;
        const Eigen::Vector3d d = Eigen::Vector3d(rng.Normal(), rng.Normal(), rng.Normal()).normalized();
        for (int a = 0; a < 3; ++a) (*b.nominal_m)[a] += chart_noise_m * d[a];
      }
      std::printf("chart places moved by %.1f mm in random directions\n", 1e3 * chart_noise_m);
    }
    const fs::path estimated_path = session.DerivedDir() / "calibration.json";
    if (!fs::exists(estimated_path)) {
      WriteCalibration(CalibrateSession(session, RigCalibrationOptions{}, NullJob()).calibration, estimated_path);
    }
    std::vector<Trajectory> truth;
    for (const SessionCamera& c : session.cameras) {
      truth.push_back(ReadTrajectory(session_dir / "ground_truth" / "projections" / (c.id + ".ftraj")));
    }
    const Trajectory world = ReadTrajectory(session_dir / "ground_truth" / "beads_world.ftraj");
    const int64_t frames = truth[0].num_frames();
    std::printf("session %s: %zu cameras, %lld frames, %zu beads, threads %d%s\n", session_dir.c_str(),
                session.cameras.size(), static_cast<long long>(frames), session.beads.size(), options.threads,
                options.roi ? ", ROI detection" : "");

    for (const bool true_calibration : {false, true}) {
      if (true_calibration && estimated_only) break;
      const Calibration calibration =
          ReadCalibration(true_calibration ? session_dir / "ground_truth" / "calibration.json" : estimated_path);
      std::printf("\n== %s calibration ==\n", true_calibration ? "true" : "estimated");
      SessionTracks tracks;
      const double track_s = SecondsOf([&] { tracks = TrackSession(session, calibration, options); });
      const IdentityScore id = ScoreIdentities(session, tracks.tracks, truth);
      int64_t ambiguous = 0, rejected = 0;
      for (const TrackingEvent& e : tracks.events) {
        (e.kind == TrackingEvent::Kind::kAmbiguous ? ambiguous : rejected)++;
      }
      std::printf("tracking: labelled from frame %lld; %lld detections, %lld labelled\n",
                  static_cast<long long>(tracks.first_labelled_frame), static_cast<long long>(tracks.detections),
                  static_cast<long long>(tracks.labelled_observations));
      std::printf("  identity errors        %8lld  %7.3f %% of labelled observations   (target <= 0.1 %%)\n",
                  static_cast<long long>(id.wrong), 100.0 * id.wrong / std::max<int64_t>(1, id.labelled));
      std::printf("  neither bead (> 2 px)  %8lld  %7.3f %%\n", static_cast<long long>(id.other),
                  100.0 * id.other / std::max<int64_t>(1, id.labelled));
      std::printf("  coverage               %8lld  %7.2f %% of >= 50 %% visible bead views labelled correctly\n",
                  static_cast<long long>(id.correct), 100.0 * id.correct / std::max<int64_t>(1, id.visible));
      std::printf("  reported: %lld likely swaps (ambiguous), %lld views rejected by triangulation\n",
                  static_cast<long long>(ambiguous), static_cast<long long>(rejected));

      PrintMostOftenWrong(session, id);
      if (!true_calibration && !click_frames.empty()) {
        TrackSessionOptions by_hand = options;
        std::string csv;  // the first frame's file, then the rows after each later one's header
        const std::string header = "frame,camera,bead,u,v\n";
        for (const int64_t f : click_frames) {
          const std::string clicks = SimulatedHandLabelsCsv(session, truth, f, 11);
          const size_t at = clicks.find(header);
          csv += csv.empty() || at == std::string::npos ? clicks : clicks.substr(at + header.size());
        }
        by_hand.hand_labels = ParseHandLabels(csv, "simulated clicks", session);
        const SessionTracks hand_tracks = TrackSession(session, calibration, by_hand);
        const IdentityScore h = ScoreIdentities(session, hand_tracks.tracks, truth);
        std::string listed;
        for (const int64_t f : click_frames) listed += StrCat(listed.empty() ? "" : ", ", f);
        std::printf("  started from %zu clicks on frame%s %s instead (simulated, 1 px off): labelled from frame "
                    "%lld, identity errors %lld (%.3f %%), neither bead %.3f %%, coverage %.2f %%\n",
                    by_hand.hand_labels->labels.size(), click_frames.size() > 1 ? "s" : "", listed.c_str(),
                    static_cast<long long>(hand_tracks.first_labelled_frame), static_cast<long long>(h.wrong),
                    100.0 * h.wrong / std::max<int64_t>(1, h.labelled),
                    100.0 * h.other / std::max<int64_t>(1, h.labelled),
                    100.0 * h.correct / std::max<int64_t>(1, h.visible));
        PrintMostOftenWrong(session, h);
      }
      const std::vector<Camera> cameras = SessionCameras(session, calibration, "calibration");
      const Rigid3d gt_from_est =
          AlignCentres(calibration, ReadCalibration(session_dir / "ground_truth" / "calibration.json"));
      TriangulationOptions ours;
      TriangulationOptions every_view = ours;
      every_view.min_confidence = 0.0;
      TriangulationOptions dlt;
      dlt.min_confidence = 0.0;
      dlt.refine_iterations = 0;
      dlt.inlier_threshold_px = 1e9;  // every view, no selection
      MarkerSet points, every_view_points, linear, opencv;
      const double tri_s =
          SecondsOf([&] { points = TriangulateTracks(session, calibration, tracks.tracks, ours, options.threads); });
      every_view_points = TriangulateTracks(session, calibration, tracks.tracks, every_view, options.threads);
      linear = TriangulateTracks(session, calibration, tracks.tracks, dlt, options.threads);
      const double cv_s = SecondsOf([&] { opencv = TriangulateWithOpenCv(session, cameras, tracks.tracks); });
      std::printf("3-D error [mm] vs ground truth   %*s median      p95      max  coverage  frames/s\n", 10, "");
      PrintPoints("ours (DLT + Gauss-Newton + view selection)", ScorePoints(points, world, truth, gt_from_est), tri_s,
                  frames);
      PrintPoints("ours, low-confidence views kept", ScorePoints(every_view_points, world, truth, gt_from_est), 0,
                  frames);
      PrintPoints("DLT alone, every view", ScorePoints(linear, world, truth, gt_from_est), 0, frames);
      PrintPoints("OpenCV triangulatePoints, first two views", ScorePoints(opencv, world, truth, gt_from_est), cv_s,
                  frames);
      if (!true_calibration && options.subpixel_phase.enabled) {
        // The baseline of the phase correction: the same tracking without it.
        TrackSessionOptions raw = options;
        raw.subpixel_phase.enabled = false;
        const SessionTracks raw_tracks = TrackSession(session, calibration, raw);
        PrintPoints("ours, without the sub-pixel phase correction",
                    ScorePoints(TriangulateTracks(session, calibration, raw_tracks.tracks, ours, options.threads),
                                world, truth, gt_from_est),
                    0, frames);
      }
      PrintPoints("ours, world frame fitted to the truth",
                  ScorePoints(points, world, truth, AlignPoints(points, world)), 0, frames);
      PrintPoints("ours, low-confidence views kept, world fitted",
                  ScorePoints(every_view_points, world, truth, AlignPoints(every_view_points, world)), 0, frames);
      std::printf("  (coverage: triangulated over bead-frames >= 50 %% visible in >= 2 cameras)\n");
      for (const int length : {3, 10}) EvaluateFilling(session, points, world, gt_from_est, length);
      std::printf("throughput: track %.1f frames/s (x %zu cameras), track + triangulate %.1f frames/s\n",
                  frames / track_s, session.cameras.size(), frames / (track_s + tri_s));
    }
  } catch (const Error& e) {
    std::fprintf(stderr, "bench_tracking_eval: %s\n", e.what());
    return 1;
  }
  return 0;
}
