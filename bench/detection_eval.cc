// Evaluates bead detection (issue 4, part 2) against the virtual speaker's
// ground truth, in one process, beside OpenCV's SimpleBlobDetector with its
// default parameters and with the parameters that give it its best F1 here:
// recall of visible beads, precision, centroid error (median, 95th
// percentile) and single-core throughput, full frame and ROI mode.
//   bench_detection_eval [--session DIR] [--frames N]
// A bead counts as visible when >= 50 % of it is (ground_truth/projections);
// a detection of a bead less visible than that is neither right nor wrong.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <functional>
#include <string>

#include <opencv2/features2d.hpp>

#include "capture/bead_detector.h"
#include "capture/media_reader.h"
#include "capture/session.h"
#include "core/error.h"
#include "core/trajectory_io.h"
#include "bench/timing.h"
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
  double Quantile(double q) const {
    if (errors.empty()) return NAN;
    std::vector<double> e = errors;
    std::sort(e.begin(), e.end());
    return e[std::min(e.size() - 1, static_cast<size_t>(q * e.size()))];
  }
  double Fps() const { return seconds > 0 ? frames / seconds : 0; }
};

struct View {
  cv::Mat image;
  std::vector<Eigen::Vector2d> truth;    // every bead's projection
  std::vector<float> visible;            // its visible fraction
};

// Greedy nearest matching within 2.5 px (colour is not required for the
// baseline, which has none; ours must also get the colour right).
void Match(const View& view, const std::vector<Eigen::Vector2d>& found, const std::vector<int>& found_colour,
           const std::vector<int>& bead_colour, Score* s) {
  std::vector<bool> used(found.size(), false);
  for (size_t b = 0; b < view.truth.size(); ++b) {
    if (!std::isfinite(view.truth[b].x())) continue;
    const bool counts = view.visible[b] >= 0.5f;
    s->truth += counts;
    int best = -1;
    double best_d = 2.5;
    for (size_t i = 0; i < found.size(); ++i) {
      const double d = (found[i] - view.truth[b]).norm();
      if (!used[i] && d < best_d && (found_colour.empty() || found_colour[i] == bead_colour[b])) {
        best_d = d;
        best = static_cast<int>(i);
      }
    }
    if (best < 0) continue;
    used[best] = true;
    if (counts) {
      s->hits++;
      s->errors.push_back(best_d);
    } else if (view.visible[b] > 0.0f) {
      s->ignored++;
    }
  }
  s->detections += static_cast<int64_t>(found.size());
}

void Print(const char* name, const Score& s) {
  std::printf("  %-38s %7.2f %% %8.2f %% %6.3f %8.3f %8.3f %10.0f\n", name, 100 * s.Recall(), 100 * s.Precision(), s.F1(),
              s.Quantile(0.5), s.Quantile(0.95), s.Fps());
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
    for (const BeadSpec& b : session.beads) {
      for (size_t k = 0; k < session.palette.size(); ++k) {
        if (session.palette[k].name == b.colour) bead_colour.push_back(static_cast<int>(k));
      }
    }
    // Frames in memory, per camera, with their truth.
    std::vector<std::vector<View>> cameras;
    for (const SessionCamera& c : session.cameras) {
      FrameReader reader(session, c.footage, "camera " + c.id, c.width, c.height);
      const Trajectory proj = ReadTrajectory(session_dir / "ground_truth" / "projections" / (c.id + ".ftraj"));
      std::vector<View> views;
      for (int64_t f = 0; f < std::min<int64_t>(reader.num_frames(), max_frames); ++f) {
        View v;
        v.image = reader.Read(f);
        for (size_t b = 0; b < session.beads.size(); ++b) {
          v.truth.emplace_back(proj.value(f, 3 * b), proj.value(f, 3 * b + 1));
          v.visible.push_back(static_cast<float>(proj.value(f, 3 * b + 2)));
        }
        views.push_back(v);
      }
      cameras.push_back(views);
    }
    Score ours, ours_roi, blob_default, blob_tuned;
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
          windows[f].emplace_back(static_cast<int>(d.centre_px.x()) - 10, static_cast<int>(d.centre_px.y()) - 10, 21, 21);
        }
      }
      ours_roi.seconds += facework::SecondsOf([&] {
        for (size_t f = 1; f < cameras[c].size(); ++f) roi_found[f] = detector.DetectInRois(cameras[c][f].image, windows[f]);
      });
      ours_roi.frames += static_cast<int64_t>(cameras[c].size()) - 1;
      for (size_t f = 0; f < cameras[c].size(); ++f) {
        std::vector<Eigen::Vector2d> p, q;
        std::vector<int> k, l;
        for (const BeadDetection& d : found[f]) p.push_back(d.centre_px), k.push_back(d.colour);
        Match(cameras[c][f], p, k, bead_colour, &ours);
        if (f == 0) continue;
        for (const BeadDetection& d : roi_found[f]) q.push_back(d.centre_px), l.push_back(d.colour);
        Match(cameras[c][f], q, l, bead_colour, &ours_roi);
      }
    }
    // The baseline: cv::SimpleBlobDetector on the grey image.
    const auto run_blob = [&](const cv::SimpleBlobDetector::Params& params, size_t frame_step, Score* s) {
      const cv::Ptr<cv::SimpleBlobDetector> blob = cv::SimpleBlobDetector::create(params);
      for (const auto& views : cameras) {
        for (size_t f = 0; f < views.size(); f += frame_step) {
          std::vector<cv::KeyPoint> keys;
          s->seconds += facework::SecondsOf([&] { blob->detect(views[f].image, keys); });
          s->frames++;
          std::vector<Eigen::Vector2d> p;
          for (const cv::KeyPoint& k : keys) p.emplace_back(k.pt.x, k.pt.y);
          Match(views[f], p, {}, bead_colour, s);
        }
      }
    };
    run_blob(cv::SimpleBlobDetector::Params(), 1, &blob_default);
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
              run_blob(p, 10, &s);
              if (s.F1() > best_f1) {
                best_f1 = s.F1();
                best_params = p;
              }
            }
          }
        }
      }
    }
    run_blob(best_params, 1, &blob_tuned);
    std::printf("bead detection on %s: %zu cameras x %zu frames (640x480), %zu beads\n", session_dir.string().c_str(),
                cameras.size(), cameras[0].size(), session.beads.size());
    std::printf("  %-38s %9s %10s %6s %8s %8s %10s\n", "detector", "recall", "precision", "F1", "med px", "p95 px",
                "frames/s");
    Print("OpenCV SimpleBlobDetector (defaults)", blob_default);
    Print("OpenCV SimpleBlobDetector (best F1)", blob_tuned);
    Print("ours, full frame", ours);
    Print("ours, ROI (previous detections)", ours_roi);
    std::printf("  targets: recall >= 99 %%, precision >= 99.5 %%, median <= 0.15 px, p95 <= 0.5 px, >= 2000 frames/s\n");
    std::printf("  speed-up: %.1fx over tuned SimpleBlobDetector, %.1fx over defaults; ROI %.1fx over full frame\n",
                ours.Fps() / blob_tuned.Fps(), ours.Fps() / blob_default.Fps(), ours_roi.Fps() / ours.Fps());
  } catch (const Error& e) {
    std::fprintf(stderr, "bench_detection_eval: %s\n", e.what());
    return 1;
  }
  return 0;
}
