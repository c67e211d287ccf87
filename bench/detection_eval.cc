// Evaluates bead detection (issue 4, part 2) against the virtual speaker's
// ground truth, in one process, beside OpenCV's SimpleBlobDetector with its
// default parameters and with the parameters that give it its best F1 here:
// recall of visible beads, precision, centroid error (median, 95th
// percentile) and single-core throughput, full frame and ROI mode.
//   bench_detection_eval [--session DIR] [--frames N]
// A bead counts as visible when >= 50 % of it is; a detection of a bead less
// visible than that is neither right nor wrong. The renderer's visible
// fraction (ground_truth/projections) counts only what the face hides, not
// what a nearer bead hides (a bead painted over another leaves the hidden
// one at 1.0), so the share of each bead's disc that nearer beads' discs
// cover is taken out too (beads_world.ftraj, the true calibration, the
// default 3 mm beads); the figures under the renderer's fraction alone are
// printed after the table.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <functional>
#include <opencv2/features2d.hpp>
#include <string>

#include "bench/stats.h"
#include "bench/timing.h"
#include "capture/bead_detector.h"
#include "capture/calibration_io.h"
#include "capture/media_reader.h"
#include "capture/session.h"
#include "core/error.h"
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
};

// Greedy nearest matching within 2.5 px (colour is not required for the
// baseline, which has none; ours must also get the colour right), tallied
// into `s` under the visibility that counts nearer beads and, if not null,
// into `face_only` under the renderer's visible fraction alone.
void Match(const View& view, const std::vector<Eigen::Vector2d>& found, const std::vector<int>& found_colour,
           const std::vector<int>& bead_colour, Score* s, Score* face_only = nullptr) {
  std::vector<bool> used(found.size(), false);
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
    tally(view.visible[b], best, best_d, s);
    if (face_only) tally(view.face_visible[b], best, best_d, face_only);
  }
  s->detections += static_cast<int64_t>(found.size());
  if (face_only) face_only->detections += static_cast<int64_t>(found.size());
}

// Share of each bead's image disc (radius fx r / z) that no nearer bead's
// disc covers, on a 16 x 16 grid of the disc's bounding square; 1 for a bead
// without a finite projection.
std::vector<float> UncoveredShare(const Camera& camera, const std::vector<Eigen::Vector3d>& bead_in_world,
                                  const std::vector<Eigen::Vector2d>& bead_px, double radius_m) {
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
  for (int i = 1; i + 1 < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--session") session_dir = argv[++i];
    if (a == "--frames") max_frames = std::stoi(argv[++i]);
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
        const std::vector<float> uncovered = UncoveredShare(calibrated->camera, in_world, v.truth, bead_radius_m);
        for (size_t b = 0; b < session.beads.size(); ++b) v.visible.push_back(v.face_visible[b] * uncovered[b]);
        views.push_back(v);
      }
      cameras.push_back(views);
    }
    Score ours, ours_roi, blob_default, blob_tuned;
    Score ours_face, ours_roi_face, blob_default_face, blob_tuned_face;  // under the renderer's fraction alone
    BeadDetectorOptions options;
    for (size_t c = 0; c < cameras.size(); ++c) {
      // The colour model from this camera's first five frames.
      BeadColourModel model = BeadColourModel::FromPalette(session.palette);
      std::vector<cv::Mat> first;
      for (size_t f = 0; f < std::min<size_t>(5, cameras[c].size()); ++f) first.push_back(cameras[c][f].image);
      model.Learn(first, options.min_chroma);
      const BeadDetector detector(model, options);
      std::vector<std::vector<BeadDetection>> found(cameras[c].size());
      ours.seconds += facework::SecondsOf([&] {
        for (size_t f = 0; f < cameras[c].size(); ++f) found[f] = detector.Detect(cameras[c][f].image);
      });
      ours.frames += static_cast<int64_t>(cameras[c].size());
      // ROI mode: windows around the previous frame's detections.
      std::vector<std::vector<BeadDetection>> roi_found(cameras[c].size());
      std::vector<std::vector<cv::Rect>> windows(cameras[c].size());
      for (size_t f = 1; f < cameras[c].size(); ++f) {
        for (const BeadDetection& d : found[f - 1]) {
          windows[f].emplace_back(static_cast<int>(d.centre_px.x()) - 10, static_cast<int>(d.centre_px.y()) - 10, 21,
                                  21);
        }
      }
      ours_roi.seconds += facework::SecondsOf([&] {
        for (size_t f = 1; f < cameras[c].size(); ++f)
          roi_found[f] = detector.DetectInRois(cameras[c][f].image, windows[f]);
      });
      ours_roi.frames += static_cast<int64_t>(cameras[c].size()) - 1;
      for (size_t f = 0; f < cameras[c].size(); ++f) {
        std::vector<Eigen::Vector2d> p, q;
        std::vector<int> k, l;
        for (const BeadDetection& d : found[f]) p.push_back(d.centre_px), k.push_back(d.colour);
        Match(cameras[c][f], p, k, bead_colour, &ours, &ours_face);
        if (f == 0) continue;
        for (const BeadDetection& d : roi_found[f]) q.push_back(d.centre_px), l.push_back(d.colour);
        Match(cameras[c][f], q, l, bead_colour, &ours_roi, &ours_roi_face);
      }
    }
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
    run_blob(cv::SimpleBlobDetector::Params(), 1, &blob_default, &blob_default_face);
    // Its best F1 over a grid, tuned on every 10th frame.
    cv::SimpleBlobDetector::Params best_params;
    double best_f1 = -1;
    for (const bool by_colour : {false, true}) {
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
    run_blob(best_params, 1, &blob_tuned, &blob_tuned_face);
    std::printf("bead detection on %s: %zu cameras x %zu frames (640x480), %zu beads\n", session_dir.string().c_str(),
                cameras.size(), cameras[0].size(), session.beads.size());
    std::printf("  %-38s %9s %10s %6s %8s %8s %10s\n", "detector", "recall", "precision", "F1", "med px", "p95 px",
                "frames/s");
    Print("OpenCV SimpleBlobDetector (defaults)", blob_default);
    Print("OpenCV SimpleBlobDetector (best F1)", blob_tuned);
    Print("ours, full frame", ours);
    Print("ours, ROI (previous detections)", ours_roi);
    std::printf(
        "  targets: recall >= 99 %%, precision >= 99.5 %%, median <= 0.15 px, p95 <= 0.5 px, >= 2000 frames/s\n");
    std::printf("  with a bead visible by the renderer's fraction alone (nearer beads not counted; before):\n");
    Print("OpenCV SimpleBlobDetector (defaults)", blob_default_face);
    Print("OpenCV SimpleBlobDetector (best F1)", blob_tuned_face);
    Print("ours, full frame", ours_face);
    Print("ours, ROI (previous detections)", ours_roi_face);
    std::printf("  speed-up: %.1fx over tuned SimpleBlobDetector, %.1fx over defaults; ROI %.1fx over full frame\n",
                ours.Fps() / blob_tuned.Fps(), ours.Fps() / blob_default.Fps(), ours_roi.Fps() / ours.Fps());
  } catch (const Error& e) {
    std::fprintf(stderr, "bench_detection_eval: %s\n", e.what());
    return 1;
  }
  return 0;
}
