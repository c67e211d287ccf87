// Evaluates model-based (analysis-by-synthesis) tracking (issue 5, part 5)
// against the virtual speaker's ground truth, in one process, beside its
// baseline: the parameters fitted by least squares to the triangulated,
// gap-filled beads in the head frame (what the model gives without going
// back to the images).
//
// The session must have been through `facework run` (calibration, tracks
// with their detections, triangulated and filled beads). The model is learnt
// here as `facework pca` does: head pose from the rigid beads, the default
// guided-PCA recipe on the filled head-frame beads.
//
// Reference parameters: the model's least-squares parameters of the TRUE
// beads (true head-frame beads mapped into our head frame by one similarity
// fitted between the shapes' means), every bead weighing alike whatever the
// model's bead weights.
// Parameter RMSE is given in % of the reference's range over the session.
// Bead error: model beads in the world (world_from_head * model(a)) against
// the true world beads, after one rigid fit of our world onto the truth's
// (the calibration's gauge), over every bead of every fitted frame.
// Speed: the tracking alone (association + Ceres) over preloaded detections,
// one thread, with all cameras and with the first three.
// Beside it: the same tracking on perfect detections (the estimator's own
// floor), and a reference under the model's bead weights.
//   bench_model_tracking_eval --session DIR [--no-bead-weights]
#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <string>

#include "core/quantile.h"
#include "bench/timing.h"
#include "capture/calibration_io.h"
#include "capture/detection_io.h"
#include "capture/marker_set.h"
#include "capture/session.h"
#include "capture/session_tracking.h"
#include "core/error.h"
#include "core/point_alignment.h"
#include "core/trajectory_io.h"
#include "fitting/articulatory_model.h"
#include "fitting/head_pose.h"
#include "fitting/model_tracking.h"

namespace fs = std::filesystem;
using namespace facework;

namespace {

Eigen::Vector3d At(const Trajectory& t, int64_t f, int m) {
  return Eigen::Vector3d(t.value(f, 3 * m), t.value(f, 3 * m + 1), t.value(f, 3 * m + 2));
}

double Correlation(const Eigen::VectorXd& x, const Eigen::VectorXd& y) {
  const Eigen::VectorXd a = x.array() - x.mean(), b = y.array() - y.mean();
  return a.dot(b) / std::sqrt(a.squaredNorm() * b.squaredNorm());
}

// One line of per-parameter RMSE (and mean error) of tracked parameters
// against a reference, in % of the reference's range, over the frames both
// the tracking and the baseline fitted; *worst receives the largest RMSE.
std::string ErrorLine(const std::vector<ModelFrame>& tracked, const Eigen::MatrixXd& reference,
                      const Eigen::MatrixXd& baseline, const std::vector<std::string>& names, double* worst) {
  std::string line;
  *worst = 0.0;
  for (Eigen::Index p = 0; p < reference.cols(); ++p) {
    double sum = 0, mean = 0;
    int64_t count = 0;
    for (Eigen::Index f = 0; f < reference.rows(); ++f) {
      if (!tracked[static_cast<size_t>(f)].fitted || !baseline.row(f).allFinite()) continue;
      const double e = tracked[static_cast<size_t>(f)].params[p] - reference(f, p);
      sum += e * e, mean += e, ++count;
    }
    if (count == 0) continue;
    const double range = reference.col(p).maxCoeff() - reference.col(p).minCoeff();
    const double rmse = 100.0 * std::sqrt(sum / count) / range;
    *worst = std::max(*worst, rmse);
    char part[96];
    std::snprintf(part, sizeof(part), " %s %.2f (%+.2f);", names[static_cast<size_t>(p)].c_str(), rmse,
                  100.0 * mean / count / range);
    line += part;
  }
  return line;
}

}  // namespace

int main(int argc, char** argv) {
  fs::path session_dir;
  ModelTrackingOptions options;
  for (int i = 1; i + 1 < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--session") session_dir = argv[++i];
    if (a == "--sigma-parameter") options.sigma_parameter = std::stod(argv[++i]);
    if (a == "--sigma-rotation") options.sigma_rotation_rad = std::stod(argv[++i]);
    if (a == "--sigma-translation") options.sigma_translation_m = std::stod(argv[++i]);
    if (a == "--huber") options.huber_px = std::stod(argv[++i]);
  }
  // --no-bead-weights: every bead weighs alike in the model (as before the
  // weights), for the comparison.
  const bool bead_weights = std::find(argv + 1, argv + argc, std::string("--no-bead-weights")) == argv + argc;
  if (session_dir.empty()) {
    std::fprintf(stderr,
                 "usage: bench_model_tracking_eval --session DIR [--no-bead-weights] (after `facework run DIR`)\n");
    return 2;
  }
  try {
    const Session session = LoadSession(session_dir);
    const fs::path derived = session.DerivedDir();
    const Calibration calibration = ReadCalibration(derived / "calibration.json");
    const std::vector<Camera> cameras = SessionCameras(session, calibration, "calibration");
    const MarkerSet measured = ReadMarkerSetBinary(derived / "beads_3d");
    const MarkerSet filled = ReadMarkerSetBinary(derived / "beads_3d_filled");
    std::vector<int> rigid, colour;
    for (const BeadSpec& b : session.beads) {
      if (b.rigid) rigid.push_back(measured.FindMarker(b.id));
      colour.push_back(session.PaletteIndex(b.colour));
    }
    const HeadPoseTrack pose = EstimateHeadPose(measured, rigid, HeadPoseOptions{});
    const MarkerSet in_head = ToHeadFrame(filled, pose);
    ArticulatoryModel model = LearnArticulatoryModel(in_head, DefaultGuidedPcaRecipe(session.beads));
    if (!bead_weights) model.bead_weight.resize(0);
    const int k = model.num_parameters();
    const int64_t n = filled.num_frames();
    std::vector<CameraDetections> detections;
    for (const SessionCamera& c : session.cameras) {
      detections.push_back(ReadDetections(derived / "tracks" / (c.id + ".fdet")));
    }

    // Baseline: least squares on the triangulated, filled beads.
    const Eigen::MatrixXd baseline = FitParametersToBeads(model, in_head);
    // As `facework analyze`: a run per utterance, each starting at its first
    // frame with a head pose and baseline parameters.
    std::vector<int64_t> run_begins;
    for (const Utterance& u : session.utterances) {
      run_begins.push_back(measured.positions.time_base().CeilFrame(u.start_s));
    }
    const std::vector<ModelStart> starts =
        RunStarts(run_begins, n, [&](int64_t f) { return pose.world_from_head[static_cast<size_t>(f)]; }, baseline);
    if (starts.empty()) throw Error("model tracking eval: no frame with a head pose to start from");

    std::vector<ModelFrame> tracked;
    const double seconds = SecondsOf([&] {
      tracked = TrackModelOverFrames(model, cameras, colour, detections, n, starts, options);
    });
    double seconds3 = NAN;
    if (cameras.size() > 3) {
      const std::vector<Camera> three(cameras.begin(), cameras.begin() + 3);
      const std::vector<CameraDetections> d3(detections.begin(), detections.begin() + 3);
      seconds3 = SecondsOf([&] { TrackModelOverFrames(model, three, colour, d3, n, starts, options); });
    }

    // The truth in our gauges.
    const Trajectory true_world = ReadTrajectory(session_dir / "ground_truth" / "beads_world.ftraj");
    const Trajectory true_head = ReadTrajectory(session_dir / "ground_truth" / "beads_head.ftraj");
    const Trajectory true_params = ReadTrajectory(session_dir / "ground_truth" / "params.ftraj");
    std::vector<Eigen::Vector3d> a, b;
    for (int64_t f = 0; f < n; ++f) {
      for (int m = 0; m < measured.num_markers(); ++m) {
        if (measured.IsValid(f, m)) a.push_back(measured.Position(f, m)), b.push_back(At(true_world, f, m));
      }
    }
    const Rigid3d gt_from_est = *FitRigid(a, b);
    // True head-frame beads into our head frame: one similarity between the
    // mean shapes, the beads weighted as given (at the chin 0.01 degree of
    // tilt is 0.02 mm, a few % of jaw advance's range, so two badly measured
    // beads can move it).
    std::vector<Eigen::Vector3d> true_mean(model.num_beads(), Eigen::Vector3d::Zero()), our_mean;
    std::vector<double> bead_weight;
    for (int m = 0; m < model.num_beads(); ++m) {
      for (int64_t f = 0; f < n; ++f) true_mean[m] += At(true_head, f, m) / static_cast<double>(n);
      our_mean.push_back(model.pca.mean.segment<3>(3 * m));
      bead_weight.push_back(model.BeadWeight(m));
    }
    const auto reference_in_gauge = [&](const std::vector<double>& weights, const ArticulatoryModel& fitting) {
      double s;
      Eigen::Matrix3d r;
      Eigen::Vector3d t;
      FitWeightedSimilarity(true_mean, our_mean, weights, &s, &r, &t);
      MarkerSet true_in_ours = MakeMarkerSet(model.bead_ids, filled.positions.time_base(), n);
      for (int64_t f = 0; f < n; ++f) {
        for (int m = 0; m < model.num_beads(); ++m) {
          true_in_ours.SetMeasured(f, m, s * r * At(true_head, f, m) + t, 0, 0);
        }
      }
      return FitParametersToBeads(fitting, true_in_ours);
    };
    // The acceptance reference weighs every bead alike, in the alignment and
    // in the least squares, whatever the model's weights: one definition of
    // the true parameters for every version of the model.
    ArticulatoryModel unweighted = model;
    unweighted.bead_weight.resize(0);
    const Eigen::MatrixXd reference = reference_in_gauge(std::vector<double>(model.num_beads(), 1.0), unweighted);

    std::printf("model-based tracking on %s: %lld frames, %zu cameras, %d beads, %d parameters, from frame %lld\n",
                session_dir.c_str(), static_cast<long long>(n), cameras.size(), model.num_beads(), k,
                static_cast<long long>(starts[0].frame));
    int64_t fitted = 0;
    for (const ModelFrame& m : tracked) fitted += m.fitted;
    std::printf("  fitted frames %lld of %lld\n", static_cast<long long>(fitted), static_cast<long long>(n));
    std::printf("  parameter RMSE vs the model's parameters of the true beads [%% of range]     |r| with the generator\n");
    std::printf("  %-14s %10s %14s %14s %10s %10s %8s\n", "parameter", "range", "baseline (3-D)", "ours (2-D)", "target",
                "baseline", "ours");
    double worst = 0.0, worst_base = 0.0;
    std::string offsets;  // ours: the mean error and the RMSE about it, per parameter
    for (int p = 0; p < k; ++p) {
      double sum = 0, sum_base = 0, sum_error = 0, sum_base_error = 0;
      int64_t count = 0;
      Eigen::VectorXd ours(fitted), base(fitted), gen(fitted);
      const std::optional<int> g = true_params.FindChannel(model.pca.names[p]);
      int64_t i = 0;
      for (int64_t f = 0; f < n; ++f) {
        if (!tracked[f].fitted || !baseline.row(f).allFinite()) continue;
        sum += std::pow(tracked[f].params[p] - reference(f, p), 2);
        sum_error += tracked[f].params[p] - reference(f, p);
        sum_base += std::pow(baseline(f, p) - reference(f, p), 2);
        sum_base_error += baseline(f, p) - reference(f, p);
        ours[i] = tracked[f].params[p];
        base[i] = baseline(f, p);
        gen[i] = g ? true_params.value(f, *g) : 0.0;
        ++i, ++count;
      }
      ours.conservativeResize(i), base.conservativeResize(i), gen.conservativeResize(i);
      const double range = reference.col(p).maxCoeff() - reference.col(p).minCoeff();
      const double e = 100.0 * std::sqrt(sum / count) / range, eb = 100.0 * std::sqrt(sum_base / count) / range;
      worst = std::max(worst, e), worst_base = std::max(worst_base, eb);
      const double mean = sum_error / count;
      char part[96];
      std::snprintf(part, sizeof(part), " %s %+.2f / %.2f (3-D %+.2f);", model.pca.names[p].c_str(),
                    100.0 * mean / range, 100.0 * std::sqrt(std::max(0.0, sum / count - mean * mean)) / range,
                    100.0 * sum_base_error / count / range);
      offsets += part;
      std::printf("  %-14s %10.3f %13.2f%% %13.2f%% %9.1f%% %10.3f %8.3f\n", model.pca.names[p].c_str(), range, eb, e,
                  3.0, g ? std::abs(Correlation(base, gen)) : NAN, g ? std::abs(Correlation(ours, gen)) : NAN);
    }
    std::printf("  %-14s %10s %13.2f%% %13.2f%% %9.1f%%  %s\n", "worst", "", worst_base, worst, 3.0,
                worst <= 3.0 ? "pass" : "FAIL");
    // A constant offset is where the model's zero lies against the truth's
    // (the per-bead biases of the mean shape it was learnt from), the rest
    // how the error moves.
    std::printf("  ours (2-D), its mean error / RMSE about it [%% of range] (3-D: the baseline's mean error):%s\n",
                offsets.c_str());
    {
      // The same against the model's own definition of the true parameters:
      // the alignment and the least squares under its bead weights. The
      // true beads are not exactly in the model's span, so their parameters
      // depend on how the beads are weighed; the mean errors, on where the
      // alignment puts the truth.
      const Eigen::MatrixXd plain = reference_in_gauge(bead_weight, model);
      double worst_plain = 0.0;
      const std::string line = ErrorLine(tracked, plain, baseline, model.pca.names, &worst_plain);
      std::printf("  against a reference under the model's bead weights: ours [%% of range] (mean error):%s "
                  "worst %.2f%%\n",
                  line.c_str(), worst_plain);
    }

    {
      // The estimator's own floor: the same tracking on perfect detections
      // (each bead >= 50 % visible by the renderer projected through our
      // cameras from where the truth puts it in our world). What is left is
      // how the model's misfit to the true beads moves the head pose and the
      // parameters when the pose is free, as the fixed true pose of the
      // reference does not let it.
      const Rigid3d est_from_gt = gt_from_est.Inverse();
      std::vector<CameraDetections> perfect(cameras.size());
      for (size_t c = 0; c < cameras.size(); ++c) {
        const Trajectory proj =
            ReadTrajectory(session_dir / "ground_truth" / "projections" / (session.cameras[c].id + ".ftraj"));
        perfect[c].num_colours = static_cast<int>(session.palette.size());
        for (int64_t f = 0; f < n; ++f) {
          perfect[c].frames.push_back(f);
          std::vector<BeadDetection> found;
          for (int m = 0; m < model.num_beads(); ++m) {
            if (!(proj.value(f, 3 * m + 2) >= 0.5)) continue;
            const std::optional<Eigen::Vector2d> px = cameras[c].Project(est_from_gt * At(true_world, f, m));
            if (!px) continue;
            BeadDetection d;
            d.centre_px = *px;
            d.colour = colour[static_cast<size_t>(m)];
            d.confidence = 1.0;
            found.push_back(d);
          }
          perfect[c].detections.push_back(std::move(found));
        }
      }
      const std::vector<ModelFrame> floor = TrackModelOverFrames(model, cameras, colour, perfect, n, starts, options);
      double worst_floor = 0.0;
      const std::string line = ErrorLine(floor, reference, baseline, model.pca.names, &worst_floor);
      std::printf("  the same tracking on perfect detections: [%% of range] (mean error):%s worst %.2f%%\n",
                  line.c_str(), worst_floor);
    }

    // Against the generator's parameters: one affine map from the model's
    // parameters to the generator's, fitted on the reference (the model of
    // the true beads), then applied to ours and to the baseline.
    {
      std::vector<int64_t> rows;
      for (int64_t f = 0; f < n; ++f) {
        if (tracked[f].fitted && baseline.row(f).allFinite()) rows.push_back(f);
      }
      const Eigen::Index nr = static_cast<Eigen::Index>(rows.size());
      Eigen::MatrixXd x_ref(nr, k + 1), x_ours(nr, k + 1), x_base(nr, k + 1), y(nr, true_params.num_channels());
      for (Eigen::Index i = 0; i < nr; ++i) {
        const int64_t f = rows[i];
        x_ref.row(i) << reference.row(f), 1.0;
        x_ours.row(i) << tracked[f].params.transpose(), 1.0;
        x_base.row(i) << baseline.row(f), 1.0;
        for (int c = 0; c < true_params.num_channels(); ++c) y(i, c) = true_params.value(f, c);
      }
      const Eigen::MatrixXd map = x_ref.colPivHouseholderQr().solve(y);
      std::printf("  generator's parameters through one affine map fitted on the reference: RMSE [%% of the true range]\n");
      std::printf("  %-14s %10s %14s %14s %14s %9s\n", "parameter", "range", "reference", "baseline (3-D)", "ours (2-D)",
                  "target");
      double worst_gen = 0.0;
      for (int c = 0; c < true_params.num_channels(); ++c) {
        const double range = y.col(c).maxCoeff() - y.col(c).minCoeff();
        const auto rmse = [&](const Eigen::MatrixXd& x) {
          return 100.0 * std::sqrt((x * map.col(c) - y.col(c)).squaredNorm() / nr) / range;
        };
        const bool speech = true_params.channel_names()[c] != "smile";
        if (speech) worst_gen = std::max(worst_gen, rmse(x_ours));
        std::printf("  %-14s %10.3f %13.2f%% %13.2f%% %13.2f%% %8.1f%%%s\n", true_params.channel_names()[c].c_str(),
                    range, rmse(x_ref), rmse(x_base), rmse(x_ours), 3.0, speech ? "" : "  (not a speech parameter)");
      }
      std::printf("  %-14s %10s %14s %14s %13.2f%% %8.1f%%  %s\n", "worst speech", "", "", "", worst_gen, 3.0,
                  worst_gen <= 3.0 ? "pass" : "FAIL");
    }

    std::vector<double> e_ours, e_base, e_tri;
    double sq_ours = 0, sq_base = 0, sq_tri = 0;
    for (int64_t f = 0; f < n; ++f) {
      if (!tracked[f].fitted || !baseline.row(f).allFinite() || !pose.world_from_head[f]) continue;
      for (int m = 0; m < model.num_beads(); ++m) {
        const Eigen::Vector3d truth = At(true_world, f, m);
        const Eigen::Vector3d ours = gt_from_est * (tracked[f].world_from_head * model.BeadAt(m, tracked[f].params));
        const Eigen::Vector3d base =
            gt_from_est * (*pose.world_from_head[f] * model.BeadAt(m, baseline.row(f).transpose()));
        e_ours.push_back(1000 * (ours - truth).norm());
        e_base.push_back(1000 * (base - truth).norm());
        sq_ours += e_ours.back() * e_ours.back();
        sq_base += e_base.back() * e_base.back();
        if (filled.IsValid(f, m)) {
          e_tri.push_back(1000 * (gt_from_est * filled.Position(f, m) - truth).norm());
          sq_tri += e_tri.back() * e_tri.back();
        }
      }
    }
    std::printf("  bead error vs truth [mm]                       RMSE   median      p95   target\n");
    std::printf("  %-44s %6.3f %8.3f %8.3f\n", "triangulated + filled beads (no model)",
                std::sqrt(sq_tri / e_tri.size()), Quantile(e_tri, 0.5), Quantile(e_tri, 0.95));
    std::printf("  %-44s %6.3f %8.3f %8.3f\n", "baseline: model fitted to those (3-D)", std::sqrt(sq_base / e_base.size()),
                Quantile(e_base, 0.5), Quantile(e_base, 0.95));
    const double rmse = std::sqrt(sq_ours / e_ours.size());
    std::printf("  %-44s %6.3f %8.3f %8.3f %8.2f  %s\n", "ours: model fitted to the 2-D detections", rmse,
                Quantile(e_ours, 0.5), Quantile(e_ours, 0.95), 0.5, rmse <= 0.5 ? "pass" : "FAIL");
    std::printf("  speed (tracking only, 1 thread): %.0f frames/s with %zu cameras", n / seconds, cameras.size());
    if (std::isfinite(seconds3)) std::printf(", %.0f frames/s with 3 cameras (target >= 200)", n / seconds3);
    std::printf("\n");
  } catch (const Error& e) {
    std::fprintf(stderr, "bench_model_tracking_eval: %s\n", e.what());
    return 1;
  }
  return 0;
}
