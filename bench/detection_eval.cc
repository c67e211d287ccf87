// Evaluates bead detection (issue 4, part 2) against the virtual speaker's
// ground truth, in one process, beside OpenCV's SimpleBlobDetector with its
// default parameters and with the parameters that give it its best F1 here:
// recall of visible beads, precision, centroid error (median, 95th
// percentile) and single-core throughput, full frame and ROI mode.
//   bench_detection_eval [--session DIR] [--frames N] [--no-baselines]
//                        [--roi-min-slack PX] [--roi-slack-factor K] [--roi-gate-windows]
//                        [--roi-refresh N]
// ROI mode is chained on its own detections as tracking runs it (windows as
// BeadTracker::PredictRois sizes them, lost beads looked for again, the
// full frame searched every N frames, TrackSessionOptions::roi_refresh_frames
// by default; those frames are scored and timed as full frames only).
// "ours" is the detector without the disc fit of blobs touching another
// colour (BeadDetectorOptions::fit_touching); the row "ours + disc fit" is
// the detector tracking runs (TrackingDetectorOptions), on the same frames.
// A bead counts as visible when >= 50 % of it is; a detection of a bead less
// visible than that is neither right nor wrong. The renderer's visible
// fraction (ground_truth/projections) counts only what the face hides, not
// what a nearer bead hides (a bead painted over another leaves the hidden
// one at 1.0), so the share of each bead's disc that nearer beads' discs
// cover is taken out too (beads_world.ftraj, the true calibration, the
// default 3 mm beads); the figures under the renderer's fraction alone are
// printed after the table. The centroid errors are also broken down by
// whether a bead's true disc overlaps another bead's in the image.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <functional>
#include <map>
#include <opencv2/features2d.hpp>
#include <cstdint>
#include <string>

#include "core/quantile.h"
#include "bench/timing.h"
#include "capture/bead_detector.h"
#include "capture/bead_tracker.h"
#include "capture/calibration_io.h"
#include "capture/media_reader.h"
#include "capture/session.h"
#include "capture/session_tracking.h"
#include "core/error.h"
#include "core/strings.h"
#include "core/trajectory_io.h"
#include "samples/bead_layout.h"
#include "samples/session_generator.h"

namespace fs = std::filesystem;
using namespace facework;

namespace {

struct Score {
  int64_t truth = 0, detections = 0, hits = 0, ignored = 0;
  std::vector<double> errors;
  double seconds = 0.0;
  int64_t frames = 0;
  double Recall() const { return truth ? static_cast<double>(hits) / truth : 0; }
  double Precision() const { return detections - ignored ? static_cast<double>(hits) / (detections - ignored) : 0; }
  double F1() const { return Recall() + Precision() > 0 ? 2 * Recall() * Precision() / (Recall() + Precision()) : 0; }
  double Quantile(double q) const { return facework::Quantile(errors, q); }
  double Fps() const { return seconds > 0 ? frames / seconds : 0; }
};

struct View {
  cv::Mat image;
  std::vector<Eigen::Vector2d> truth;  // every bead's projection
  std::vector<float> visible;          // its visible fraction (face and nearer beads)
  std::vector<float> face_visible;     // the renderer's: what the face does not hide
  std::vector<double> radius_px;       // its disc's radius in the image (0 behind the camera)
};

// Which beads' true discs overlap in the image another bead's that the face
// does not hide wholly: 0 none, 1 only of other colours, 2 one of its own.
std::vector<int> Neighbourhood(const View& view, const std::vector<int>& bead_colour) {
  std::vector<int> kind(view.truth.size(), 0);
  for (size_t b = 0; b < view.truth.size(); ++b) {
    for (size_t o = 0; o < view.truth.size(); ++o) {
      if (o == b || !(view.face_visible[o] > 0.0f) || view.radius_px[o] <= 0) continue;
      if ((view.truth[o] - view.truth[b]).norm() < view.radius_px[o] + view.radius_px[b]) {
        kind[b] = std::max(kind[b], bead_colour[o] == bead_colour[b] ? 2 : 1);
      }
    }
  }
  return kind;
}

// Centroid errors of one detector's matches to beads visible >= 50 %, by
// what hides or touches the bead in the image, in classes that do not
// overlap (the first that applies): part hidden by the face, part hidden by
// nearer beads, wholly visible but touching a bead of its colour, of another
// colour, or nothing. Shows where the errors beyond the p95 target come from.
// The first two classes are the beads less than 99 % visible (what the face
// leaves of a bead is at least what nearer beads leave of it).
struct ErrorClasses {
  static constexpr int kCount = 5;
  static constexpr int kFirstWhole = 2;  // classes [0, 2): partly hidden; [2, 5): wholly visible
  static constexpr double kFarPx = 0.5;
  std::vector<double> errors[kCount];
  // Per camera and bead, the error vectors of its "alone" matches: their
  // mean over the frames is the part of the error that does not average out.
  std::map<std::pair<size_t, size_t>, std::vector<Eigen::Vector2d>> alone_by_bead;

  static int ClassOf(const View& view, const std::vector<int>& neighbours, size_t b) {
    if (view.face_visible[b] < 0.99f) return 0;
    if (view.visible[b] < 0.99f) return 1;
    return neighbours[b] == 2 ? 2 : (neighbours[b] == 1 ? 3 : 4);
  }
  void Add(size_t camera, const View& view, const std::vector<int>& neighbours,
           const std::vector<BeadDetection>& found, const std::vector<int>& match_of_truth) {
    for (size_t b = 0; b < match_of_truth.size(); ++b) {
      const int i = match_of_truth[b];
      if (i < 0 || view.visible[b] < 0.5f) continue;
      const Eigen::Vector2d error = found[i].centre_px - view.truth[b];
      const int k = ClassOf(view, neighbours, b);
      errors[k].push_back(error.norm());
      if (k == kCount - 1) alone_by_bead[{camera, b}].push_back(error);
    }
  }
  // The errors of classes [first, last) together.
  std::vector<double> Joined(int first, int last) const {
    std::vector<double> out;
    for (int k = first; k < last; ++k) out.insert(out.end(), errors[k].begin(), errors[k].end());
    return out;
  }
  // `bead_colour` (palette index per bead) and `palette` (names), when given,
  // add the alone errors' mean per camera and colour: a shift common to one
  // colour's beads in one camera (shading, chroma thresholds) moves them in
  // 3-D against the others and does not average out.
  void Print(const char* name, const std::vector<int>* bead_colour = nullptr,
             const std::vector<std::string>* palette = nullptr) const {
    static const char* const kNames[kCount] = {"part hidden by the face", "part hidden by nearer beads",
                                               "touching its colour", "touching other colours", "alone"};
    size_t total = 0, far_total = 0;
    size_t far[kCount];
    for (int k = 0; k < kCount; ++k) {
      far[k] = std::count_if(errors[k].begin(), errors[k].end(), [](double e) { return e > kFarPx; });
      total += errors[k].size(), far_total += far[k];
    }
    std::printf("  %s: %.2f %% of matches > %.1f px; by class (share of matches, p95, share > %.1f px, share of all "
                "> %.1f px):\n",
                name, total ? 100.0 * far_total / total : 0.0, kFarPx, kFarPx, kFarPx);
    for (int k = 0; k < kCount; ++k) {
      std::printf("    %-28s %6.2f %%  p95 %.3f px  %5.1f %% > %.1f px  %5.1f %% of them\n", kNames[k],
                  total ? 100.0 * errors[k].size() / total : 0.0, facework::Quantile(errors[k], 0.95),
                  errors[k].empty() ? 0.0 : 100.0 * far[k] / errors[k].size(), kFarPx,
                  far_total ? 100.0 * far[k] / far_total : 0.0);
    }
    // RMS of the alone errors, of each bead's mean error (over its frames in
    // one camera, beads with >= 20 of them), and about those means.
    double all2 = 0, mean2 = 0, about2 = 0;
    size_t n = 0, beads = 0;
    for (const auto& [key, list] : alone_by_bead) {
      if (list.size() < 20) continue;
      Eigen::Vector2d mean = Eigen::Vector2d::Zero();
      for (const Eigen::Vector2d& e : list) mean += e;
      mean /= static_cast<double>(list.size());
      for (const Eigen::Vector2d& e : list) all2 += e.squaredNorm(), about2 += (e - mean).squaredNorm();
      mean2 += mean.squaredNorm() * static_cast<double>(list.size());
      n += list.size(), ++beads;
    }
    if (n > 0) {
      std::printf("    alone, %zu beads x cameras: error RMS %.3f px = each bead's mean error over its frames %.3f px "
                  "(does not average out) + about that mean %.3f px\n",
                  beads, std::sqrt(all2 / n), std::sqrt(mean2 / n), std::sqrt(about2 / n));
    }
    if (bead_colour == nullptr || palette == nullptr) return;
    std::map<std::pair<size_t, int>, std::pair<Eigen::Vector2d, size_t>> by_colour;  // (camera, colour): sum, n
    for (const auto& [key, list] : alone_by_bead) {
      auto& [sum, count] = by_colour.try_emplace({key.first, (*bead_colour)[key.second]}, Eigen::Vector2d::Zero(), 0)
                               .first->second;
      for (const Eigen::Vector2d& e : list) sum += e;
      count += list.size();
    }
    std::printf("    alone, mean error per camera and colour (x, y) px:");
    size_t last_camera = SIZE_MAX;
    for (const auto& [key, value] : by_colour) {
      if (key.first != last_camera) std::printf("\n      camera %zu:", key.first), last_camera = key.first;
      const Eigen::Vector2d mean = value.first / static_cast<double>(std::max<size_t>(value.second, 1));
      std::printf(" %s (%+.3f, %+.3f)", (*palette)[key.second].c_str(), mean.x(), mean.y());
    }
    std::printf("\n");
  }
};

// Greedy nearest matching within 2.5 px (colour is not required for the
// baseline, which has none; ours must also get the colour right), tallied
// into `s` under the visibility that counts nearer beads and, if not null,
// into `face_only` under the renderer's visible fraction alone; the
// detection matched to each bead (or -1) into `match_of_truth` if not null.
void Match(const View& view, const std::vector<Eigen::Vector2d>& found, const std::vector<int>& found_colour,
           const std::vector<int>& bead_colour, Score* s, Score* face_only = nullptr,
           std::vector<int>* match_of_truth = nullptr) {
  std::vector<bool> used(found.size(), false);
  if (match_of_truth) match_of_truth->assign(view.truth.size(), -1);
  const auto tally = [](float visible, int best, double best_d, Score* t) {
    const bool counts = visible >= 0.5f;
    t->truth += counts;
    if (best < 0) return;
    if (counts) {
      t->hits++;
      t->errors.push_back(best_d);
    } else if (visible > 0.0f) {
      t->ignored++;
    }
  };
  for (size_t b = 0; b < view.truth.size(); ++b) {
    if (!std::isfinite(view.truth[b].x())) continue;
    int best = -1;
    double best_d = 2.5;
    for (size_t i = 0; i < found.size(); ++i) {
      const double d = (found[i] - view.truth[b]).norm();
      if (!used[i] && d < best_d && (found_colour.empty() || found_colour[i] == bead_colour[b])) {
        best_d = d;
        best = static_cast<int>(i);
      }
    }
    if (best >= 0) used[best] = true;
    if (match_of_truth) (*match_of_truth)[b] = best;
    tally(view.visible[b], best, best_d, s);
    if (face_only) tally(view.face_visible[b], best, best_d, face_only);
  }
  s->detections += static_cast<int64_t>(found.size());
  if (face_only) face_only->detections += static_cast<int64_t>(found.size());
}

// Match() on our detections, by centre and colour.
void MatchDetections(const View& view, const std::vector<BeadDetection>& found, const std::vector<int>& bead_colour,
                     Score* s, Score* face_only = nullptr, std::vector<int>* match_of_truth = nullptr) {
  std::vector<Eigen::Vector2d> centres;
  std::vector<int> colours;
  for (const BeadDetection& d : found) centres.push_back(d.centre_px), colours.push_back(d.colour);
  Match(view, centres, colours, bead_colour, s, face_only, match_of_truth);
}

// Share of each bead's image disc (radius fx r / z) that no nearer bead's
// disc covers, on a 16 x 16 grid of the disc's bounding square; 1 for a bead
// without a finite projection.
std::vector<float> UncoveredShare(const Camera& camera, const std::vector<Eigen::Vector3d>& bead_in_world,
                                  const std::vector<Eigen::Vector2d>& bead_px, double radius_m,
                                  std::vector<double>* radius_px) {
  const size_t n = bead_px.size();
  const Rigid3d camera_from_world = camera.CameraFromWorld();
  std::vector<double> z(n), r(n);
  for (size_t b = 0; b < n; ++b) {
    z[b] = (camera_from_world * bead_in_world[b]).z();
    r[b] = z[b] > 0 ? camera.intrinsics.fx() * radius_m / z[b] : 0.0;
  }
  std::vector<float> share(n, 1.0f);
  std::vector<size_t> front;
  for (size_t b = 0; b < n; ++b) {
    if (!std::isfinite(bead_px[b].x()) || r[b] <= 0) continue;
    front.clear();
    for (size_t o = 0; o < n; ++o) {
      if (o != b && std::isfinite(bead_px[o].x()) && r[o] > 0 && z[o] < z[b] &&
          (bead_px[o] - bead_px[b]).norm() < r[o] + r[b]) {
        front.push_back(o);
      }
    }
    if (front.empty()) continue;
    constexpr int kGrid = 16;
    int inside = 0, covered = 0;
    for (int i = 0; i < kGrid; ++i) {
      for (int j = 0; j < kGrid; ++j) {
        const Eigen::Vector2d d((i + 0.5) / kGrid * 2 - 1, (j + 0.5) / kGrid * 2 - 1);
        if (d.squaredNorm() > 1) continue;
        const Eigen::Vector2d q = bead_px[b] + r[b] * d;
        ++inside;
        for (const size_t o : front) {
          if ((q - bead_px[o]).norm() < r[o]) {
            ++covered;
            break;
          }
        }
      }
    }
    share[b] = 1.0f - static_cast<float>(covered) / inside;
  }
  *radius_px = r;
  return share;
}

void Print(const char* name, const Score& s) {
  std::printf("  %-38s %7.2f %% %8.2f %% %6.3f %8.3f %8.3f", name, 100 * s.Recall(), 100 * s.Precision(), s.F1(),
              s.Quantile(0.5), s.Quantile(0.95));
  if (s.frames > 0 && s.seconds > 0) {
    std::printf(" %10.0f\n", s.Fps());
  } else {
    std::printf(" %10s\n", "-");
  }
}

}  // namespace

int main(int argc, char** argv) {
  fs::path session_dir;
  int max_frames = 200;
  bool baselines = true;
  TrackSessionOptions tracking_options;
  bool gate_windows = false;
  int refresh_frames = -1;  // -1: tracking's
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--help" || a == "-h") {
      std::printf(
          "usage: bench_detection_eval [--session DIR] [--frames N] [--no-baselines]\n"
          "                            [--roi-min-slack PX] [--roi-slack-factor K] [--roi-gate-windows]\n"
          "                            [--roi-refresh N]\n"
          "  --session DIR         a session with ground_truth/ (default: a new one-utterance session)\n"
          "  --frames N            frames per camera (default 200)\n"
          "  --no-baselines        skip OpenCV's SimpleBlobDetector (its parameter grid takes minutes)\n"
          "  --roi-min-slack PX    ROI windows of tracked beads: least room for the prediction error\n"
          "                        (RoiWindowOptions::min_slack_px, default %.1f)\n"
          "  --roi-slack-factor K  and room per px of the last prediction error (slack_factor, default %.1f)\n"
          "  --roi-gate-windows    windows of tracked beads of the gate + margin, whatever their error (before)\n"
          "  --roi-refresh N       ROI mode searches the full frame every N frames (default %d, tracking's;\n"
          "                        0: never, only frame 0)\n",
          tracking_options.roi_windows.min_slack_px, tracking_options.roi_windows.slack_factor,
          tracking_options.roi_refresh_frames);
      return 0;
    } else if (a == "--no-baselines") {
      baselines = false;
    } else if (a == "--session" && i + 1 < argc) {
      session_dir = argv[++i];
    } else if (a == "--frames" && i + 1 < argc) {
      max_frames = std::stoi(argv[++i]);
    } else if (a == "--roi-min-slack" && i + 1 < argc) {
      tracking_options.roi_windows.min_slack_px = std::stod(argv[++i]);
    } else if (a == "--roi-refresh" && i + 1 < argc) {
      refresh_frames = std::stoi(argv[++i]);
    } else if (a == "--roi-gate-windows") {
      gate_windows = true;
    } else if (a == "--roi-slack-factor" && i + 1 < argc) {
      tracking_options.roi_windows.slack_factor = std::stod(argv[++i]);
    } else {
      std::fprintf(stderr, "bench_detection_eval: unknown argument \"%s\" (see --help)\n", a.c_str());
      return 1;
    }
  }
  try {
    if (session_dir.empty()) {
      session_dir = fs::temp_directory_path() / "facework_detection_eval";
      fs::remove_all(session_dir);
      SessionSynthOptions options;
      options.num_utterances = 1;
      GenerateSession(session_dir, options, NullJob());
    }
    const Session session = LoadSession(session_dir);
    std::vector<int> bead_colour;
    for (const BeadSpec& b : session.beads) bead_colour.push_back(session.PaletteIndex(b.colour));
    // Frames in memory, per camera, with their truth.
    const Calibration true_calibration = ReadCalibration(session_dir / "ground_truth" / "calibration.json");
    const Trajectory bead_world = ReadTrajectory(session_dir / "ground_truth" / "beads_world.ftraj");
    const double bead_radius_m = BeadLayoutOptions().radius_m;
    std::vector<std::vector<View>> cameras;
    for (const SessionCamera& c : session.cameras) {
      FrameReader reader(session, c.footage, "camera " + c.id, c.width, c.height);
      const Trajectory proj = ReadTrajectory(session_dir / "ground_truth" / "projections" / (c.id + ".ftraj"));
      const CameraCalibration* calibrated = true_calibration.Find(c.id);
      if (calibrated == nullptr) throw Error("ground_truth/calibration.json: no camera \"" + c.id + "\"");
      std::vector<View> views;
      for (int64_t f = 0; f < std::min<int64_t>(reader.num_frames(), max_frames); ++f) {
        View v;
        v.image = reader.Read(f);
        std::vector<Eigen::Vector3d> in_world;
        for (size_t b = 0; b < session.beads.size(); ++b) {
          v.truth.emplace_back(proj.value(f, 3 * b), proj.value(f, 3 * b + 1));
          v.face_visible.push_back(static_cast<float>(proj.value(f, 3 * b + 2)));
          in_world.emplace_back(bead_world.value(f, 3 * b), bead_world.value(f, 3 * b + 1),
                                bead_world.value(f, 3 * b + 2));
        }
        const std::vector<float> uncovered =
            UncoveredShare(calibrated->camera, in_world, v.truth, bead_radius_m, &v.radius_px);
        for (size_t b = 0; b < session.beads.size(); ++b) v.visible.push_back(v.face_visible[b] * uncovered[b]);
        views.push_back(v);
      }
      cameras.push_back(views);
    }
    Score ours, ours_roi, blob_default, blob_tuned, ours_fit;
    // ours + disc fit, then the sub-pixel phase correction tracking applies,
    // estimated per camera and colour from these frames' detections (no
    // ground truth).
    Score ours_fit_phase;
    ErrorClasses classes_fit_phase;
    Score ours_face, ours_roi_face, blob_default_face, blob_tuned_face;  // under the renderer's fraction alone
    Score ours_cold, ours_roi_cold;                                      // timing only: frames cold in memory
    double window_px_per_frame = 0.0;                                    // ROI windows' area, before merging
    Score ours_by_neighbours[3];    // ... whose disc overlaps none, another colour's, its colour's
    ErrorClasses classes_fast, classes_fit;  // both detectors' errors by what hides or touches a bead
    // Confidence of ours (full frame) against the error: matches and those
    // off by more than 0.5 px, per confidence band.
    constexpr int kBands = 4;
    const double band_edges[kBands + 1] = {0.0, 0.5, 0.8, 0.95, 1.01};
    int64_t band_matches[kBands] = {}, band_far[kBands] = {};
    const BeadTrackerOptions tracker_options;
    tracking_options.Check();
    if (refresh_frames < 0) refresh_frames = tracking_options.roi_refresh_frames;
    // "ours" is the detector alone, as fast as it goes (no disc fit of
    // touching blobs); "ours + disc fit" is the one tracking runs
    // (TrackingDetectorOptions), full frame.
    BeadDetectorOptions options = tracking_options.detector;
    options.fit_touching = false;
    BeadDetectorOptions fitting = options;
    fitting.fit_touching = true;
    cv::Mat work;  // the frame "just decoded", as in tracking
    for (size_t c = 0; c < cameras.size(); ++c) {
      // The colour model from this camera's first five frames.
      BeadColourModel model = BeadColourModel::FromPalette(session.palette);
      std::vector<cv::Mat> first;
      for (size_t f = 0; f < std::min<size_t>(5, cameras[c].size()); ++f) first.push_back(cameras[c][f].image);
      model.Learn(first, options.min_chroma);
      const BeadDetector detector(model, options);
      const BeadDetector fitted(model, fitting);
      const std::vector<View>& views = cameras[c];
      // Both modes see each frame as tracking does, just decoded (copied
      // into one reused buffer, so warm in the cache), and the clock covers
      // the detector alone. The same frames straight from the stored copies
      // (cold: 700 MB of frames) are timed apart when `cold` is given.
      const auto timed = [&](const cv::Mat& stored, Score* warm, Score* cold, const auto& detect) {
        stored.copyTo(work);
        std::vector<BeadDetection> found;
        warm->seconds += facework::SecondsOf([&] { found = detect(work); });
        warm->frames++;
        if (cold != nullptr) {
          cold->seconds += facework::SecondsOf([&] { found = detect(stored); });
          cold->frames++;
        }
        return found;
      };
      std::vector<std::vector<BeadDetection>> found(views.size()), roi_found(views.size()), fit_found(views.size());
      for (size_t f = 0; f < views.size(); ++f) {
        found[f] = timed(views[f].image, &ours, &ours_cold, [&](const cv::Mat& m) { return detector.Detect(m); });
        fit_found[f] =
            timed(views[f].image, &ours_fit, nullptr, [&](const cv::Mat& m) { return fitted.Detect(m); });
      }
      // ROI mode as tracking uses it (BeadTracker::PredictRois), chained on
      // its own detections from frame 0's full frame, each linked to the
      // nearest of its colour within the gate in the frame before (its
      // track): a window per bead found in frame f - 1, at its
      // constant-velocity prediction when it was found in frame f - 2 too
      // (sized by TrackedRoiHalfSize: its extent plus room for the error of
      // its last prediction, or the gate + margin when that error is not
      // known), else at its last position (one-frame gate + margin); and a
      // window (re-acquisition gate + margin) at the last position of each
      // bead lost since, as the tracker predicts lost beads from the head
      // (see Lost below).
      const RoiWindowOptions& roi_options = tracking_options.roi_windows;
      const int half_tracked = static_cast<int>(std::ceil(tracker_options.gate_px + roi_options.margin_px));
      const int half_one = static_cast<int>(std::ceil(tracker_options.gate_one_frame_px + roi_options.margin_px));
      const int half_lost = static_cast<int>(std::ceil(tracker_options.gate_reacquire_px + roi_options.margin_px));
      const auto nearest = [](const std::vector<BeadDetection>& in, const BeadDetection& d, double gate) {
        int best = -1;
        double best_d = gate;
        for (size_t i = 0; i < in.size(); ++i) {
          const double e = (in[i].centre_px - d.centre_px).norm();
          if (in[i].colour == d.colour && e < best_d) best_d = e, best = static_cast<int>(i);
        }
        return best;
      };
      // A detection's track: the detection it continues in the frame before
      // (or -1), the error of its constant-velocity prediction (NaN when the
      // track is shorter than three frames) and its decaying maximum area.
      struct Link {
        int previous = -1;
        double error_px = NAN;
        double usual_area_px = 0.0;
      };
      std::vector<std::vector<Link>> links(views.size());
      const auto link = [&](size_t f) {
        links[f].assign(roi_found[f].size(), Link());
        for (size_t i = 0; i < roi_found[f].size(); ++i) {
          const BeadDetection& d = roi_found[f][i];
          Link& l = links[f][i];
          l.usual_area_px = d.area_px;
          if (f == 0) continue;
          l.previous = nearest(roi_found[f - 1], d, tracker_options.gate_px);
          if (l.previous < 0) continue;
          const Link& p = links[f - 1][l.previous];
          l.usual_area_px = std::max(d.area_px, 0.995 * p.usual_area_px);
          if (p.previous < 0) continue;
          const Eigen::Vector2d predicted =
              2.0 * roi_found[f - 1][l.previous].centre_px - roi_found[f - 2][p.previous].centre_px;
          l.error_px = (d.centre_px - predicted).norm();
        }
      };
      // Beads found in an earlier frame and not since: their last
      // detection and the first frame that missed them.
      struct Lost {
        BeadDetection last;
        size_t since;
      };
      std::vector<Lost> lost;
      const auto is_refresh = [&](size_t f) {
        return refresh_frames > 0 && f % static_cast<size_t>(refresh_frames) == 0;
      };
      roi_found[0] = found[0];
      link(0);
      int64_t window_px = 0, roi_frames = 0;
      for (size_t f = 1; f < views.size(); ++f) {
        if (is_refresh(f)) {
          roi_found[f] = found[f];
          lost.clear();
          link(f);
          continue;
        }
        ++roi_frames;
        std::vector<cv::Rect> windows;
        const std::vector<BeadDetection>& last = roi_found[f - 1];
        for (size_t i = 0; i < last.size(); ++i) {
          const BeadDetection& d = last[i];
          const Link& l = links[f - 1][i];
          if (l.previous >= 0) {
            const int half = gate_windows ? half_tracked
                                          : TrackedRoiHalfSize(l.usual_area_px, d.roundness, l.error_px,
                                                               tracker_options.gate_px, roi_options);
            windows.push_back(RoiWindow(2.0 * d.centre_px - roi_found[f - 2][l.previous].centre_px, half));
          } else {
            windows.push_back(RoiWindow(d.centre_px, half_one));
          }
        }
        if (f >= 2) {
          for (const BeadDetection& d : roi_found[f - 2]) {
            if (nearest(last, d, tracker_options.gate_px) < 0) lost.push_back({d, f - 1});
          }
        }
        // Lost beads are looked for until one of their colour is found
        // within the re-acquisition gate, or until tracking would have
        // searched the full frame again.
        lost.erase(std::remove_if(lost.begin(), lost.end(),
                                  [&](const Lost& l) {
                                    return (refresh_frames > 0 && f - l.since >= static_cast<size_t>(refresh_frames)) ||
                                           nearest(last, l.last, tracker_options.gate_reacquire_px) >= 0;
                                  }),
                   lost.end());
        for (const Lost& l : lost) windows.push_back(RoiWindow(l.last.centre_px, half_lost));
        for (const cv::Rect& w : windows) window_px += w.area();
        roi_found[f] = timed(views[f].image, &ours_roi, &ours_roi_cold,
                             [&](const cv::Mat& m) { return detector.DetectInRois(m, windows); });
        link(f);
      }
      window_px_per_frame += static_cast<double>(window_px) / std::max<int64_t>(1, roi_frames);
      // Per palette colour, as TrackSession estimates it, but with the
      // unlabelled detections split into the image's left and right halves
      // (TrackSession splits labelled beads by id).
      std::vector<SubpixelPhaseHistogram> phases(2 * session.palette.size(),
                                                 SubpixelPhaseHistogram(tracking_options.subpixel_phase));
      for (const std::vector<BeadDetection>& frame : fit_found) {
        for (const BeadDetection& d : frame) {
          phases[2 * d.colour + (2 * d.centre_px.x() < views[0].image.cols)].Add(d.centre_px);
        }
      }
      const std::vector<SubpixelPhaseEstimate> estimates = EstimateSubpixelPhasePerColour(phases);
      std::vector<std::vector<BeadDetection>> phase_found = fit_found;
      for (std::vector<BeadDetection>& frame : phase_found) {
        for (BeadDetection& d : frame) d.centre_px = estimates[d.colour].correction.Apply(d.centre_px);
      }
      for (size_t f = 0; f < views.size(); ++f) {
        std::vector<int> match_of_truth;
        MatchDetections(views[f], found[f], bead_colour, &ours, &ours_face, &match_of_truth);
        std::vector<int> fit_match_of_truth;
        MatchDetections(views[f], fit_found[f], bead_colour, &ours_fit, nullptr, &fit_match_of_truth);
        const std::vector<int> neighbours = Neighbourhood(views[f], bead_colour);
        classes_fast.Add(c, views[f], neighbours, found[f], match_of_truth);
        classes_fit.Add(c, views[f], neighbours, fit_found[f], fit_match_of_truth);
        std::vector<int> phase_match_of_truth;
        MatchDetections(views[f], phase_found[f], bead_colour, &ours_fit_phase, nullptr, &phase_match_of_truth);
        classes_fit_phase.Add(c, views[f], neighbours, phase_found[f], phase_match_of_truth);
        for (size_t b = 0; b < match_of_truth.size(); ++b) {
          const int i = match_of_truth[b];
          if (i < 0 || views[f].visible[b] < 0.5f) continue;
          const double e = (found[f][i].centre_px - views[f].truth[b]).norm();
          ours_by_neighbours[neighbours[b]].errors.push_back(e);
          for (int band = 0; band < kBands; ++band) {
            if (found[f][i].confidence < band_edges[band + 1]) {
              band_matches[band]++;
              band_far[band] += e > 0.5;
              break;
            }
          }
        }
        if (f == 0 || is_refresh(f)) continue;
        MatchDetections(views[f], roi_found[f], bead_colour, &ours_roi, &ours_roi_face);
      }
    }
    window_px_per_frame /= static_cast<double>(cameras.size());
    // The baseline: cv::SimpleBlobDetector on the grey image.
    const auto run_blob = [&](const cv::SimpleBlobDetector::Params& params, size_t frame_step, Score* s,
                              Score* face_only) {
      const cv::Ptr<cv::SimpleBlobDetector> blob = cv::SimpleBlobDetector::create(params);
      for (const auto& views : cameras) {
        for (size_t f = 0; f < views.size(); f += frame_step) {
          std::vector<cv::KeyPoint> keys;
          s->seconds += facework::SecondsOf([&] { blob->detect(views[f].image, keys); });
          s->frames++;
          std::vector<Eigen::Vector2d> p;
          for (const cv::KeyPoint& k : keys) p.emplace_back(k.pt.x, k.pt.y);
          Match(views[f], p, {}, bead_colour, s, face_only);
        }
      }
    };
    if (baselines) run_blob(cv::SimpleBlobDetector::Params(), 1, &blob_default, &blob_default_face);
    // Its best F1 over a grid, tuned on every 10th frame.
    cv::SimpleBlobDetector::Params best_params;
    double best_f1 = -1;
    for (const bool by_colour : {false, true}) {
      if (!baselines) break;
      for (const float min_area : {4.f, 8.f, 12.f}) {
        for (const float max_area : {80.f, 200.f}) {
          for (const float circularity : {0.3f, 0.6f}) {
            for (const float step : {5.f, 10.f}) {
              cv::SimpleBlobDetector::Params p;
              p.filterByColor = by_colour;
              p.blobColor = 0;
              p.minArea = min_area;
              p.maxArea = max_area;
              p.filterByCircularity = true;
              p.minCircularity = circularity;
              p.filterByInertia = false;
              p.filterByConvexity = false;
              p.thresholdStep = step;
              p.minDistBetweenBlobs = 3;
              Score s;
              run_blob(p, 10, &s, nullptr);
              if (s.F1() > best_f1) {
                best_f1 = s.F1();
                best_params = p;
              }
            }
          }
        }
      }
    }
    if (baselines) run_blob(best_params, 1, &blob_tuned, &blob_tuned_face);
    std::printf("bead detection on %s: %zu cameras x %zu frames (640x480), %zu beads\n", session_dir.string().c_str(),
                cameras.size(), cameras[0].size(), session.beads.size());
    std::printf("  %-38s %9s %10s %6s %8s %8s %10s\n", "detector", "recall", "precision", "F1", "med px", "p95 px",
                "frames/s");
    if (baselines) {
      Print("OpenCV SimpleBlobDetector (defaults)", blob_default);
      Print("OpenCV SimpleBlobDetector (best F1)", blob_tuned);
    }
    Print("ours, full frame", ours);
    Print("ours, ROI (previous detections)", ours_roi);
    Print("ours + disc fit (tracking), full frame", ours_fit);
    Print("  + sub-pixel phase correction", ours_fit_phase);
    std::printf(
        "  targets: recall >= 99 %%, precision >= 99.5 %%, median <= 0.15 px, p95 <= 0.5 px, >= 2000 frames/s\n");
    std::printf("  with a bead visible by the renderer's fraction alone (nearer beads not counted; before):\n");
    if (baselines) {
      Print("OpenCV SimpleBlobDetector (defaults)", blob_default_face);
      Print("OpenCV SimpleBlobDetector (best F1)", blob_tuned_face);
    }
    Print("ours, full frame", ours_face);
    Print("ours, ROI (previous detections)", ours_roi_face);
    if (baselines) {
      std::printf("  speed-up: %.1fx over tuned SimpleBlobDetector, %.1fx over defaults\n",
                  ours.Fps() / blob_tuned.Fps(), ours.Fps() / blob_default.Fps());
    }
    std::printf(
        "  ROI %.1fx over full frame (frames just decoded, detector timed alone; windows %.0f px^2 a frame "
        "before merging, %.1f %% of the frame; %s)\n",
        ours_roi.Fps() / ours.Fps(), window_px_per_frame,
        100.0 * window_px_per_frame / (cameras[0][0].image.cols * cameras[0][0].image.rows),
        refresh_frames > 0
            ? StrCat("full frame every ", refresh_frames, " frames as in tracking, not in the ROI row").c_str()
            : "full frame at frame 0 only");
    std::printf("  frames cold in memory: full frame %.0f frames/s, ROI %.0f frames/s, ROI %.1fx\n", ours_cold.Fps(),
                ours_roi_cold.Fps(), ours_roi_cold.Fps() / ours_cold.Fps());
    const std::vector<double> whole = classes_fast.Joined(ErrorClasses::kFirstWhole, ErrorClasses::kCount);
    const std::vector<double> hidden = classes_fast.Joined(0, ErrorClasses::kFirstWhole);
    std::printf("  ours, full frame, centroid error: wholly visible beads med %.3f p95 %.3f px (%zu), "
                "partly hidden med %.3f p95 %.3f px (%zu)\n",
                Quantile(whole, 0.5), Quantile(whole, 0.95), whole.size(), Quantile(hidden, 0.5),
                Quantile(hidden, 0.95), hidden.size());
    std::printf("  ours, full frame, centroid error by what a bead's true disc overlaps in the image: ");
    const char* const neighbourhoods[3] = {"no other bead", "beads of other colours", "a bead of its colour"};
    for (int k = 0; k < 3; ++k) {
      const Score& n = ours_by_neighbours[k];
      const auto far = std::count_if(n.errors.begin(), n.errors.end(), [](double e) { return e > 0.5; });
      std::printf("%s %zu, med %.3f p95 %.3f px, %.1f %% > 0.5 px%s", neighbourhoods[k], n.errors.size(),
                  n.Quantile(0.5), n.Quantile(0.95), n.errors.empty() ? 0.0 : 100.0 * far / n.errors.size(),
                  k < 2 ? "; " : "\n");
    }
    classes_fast.Print("ours, full frame");
    classes_fit.Print("ours + disc fit, full frame");
    std::vector<std::string> palette_names;
    for (const PaletteColour& c : session.palette) palette_names.push_back(c.name);
    classes_fit_phase.Print("ours + disc fit + sub-pixel phase correction, full frame", &bead_colour, &palette_names);
    std::printf("  ours, full frame, by confidence: ");
    for (int band = 0; band < kBands; ++band) {
      std::printf("[%.2f, %.2f) %lld matches, %.1f %% > 0.5 px%s", band_edges[band],
                  std::min(1.0, band_edges[band + 1]), static_cast<long long>(band_matches[band]),
                  band_matches[band] ? 100.0 * band_far[band] / band_matches[band] : 0.0,
                  band + 1 < kBands ? "; " : "\n");
    }
  } catch (const Error& e) {
    std::fprintf(stderr, "bench_detection_eval: %s\n", e.what());
    return 1;
  }
  return 0;
}
