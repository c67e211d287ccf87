// Evaluates the rig calibration (issue 4, part 1) in one process, each result
// beside its baseline:
//  A. the virtual speaker's session against its ground truth, for our Ceres
//     bundle adjustment and for the OpenCV baseline it starts from
//     (calibrateCamera per camera, extrinsics chained through shared views);
//     targets: focal length within 0.3 %, principal point within 1.5 px,
//     camera rotation within 0.1 degrees, camera centre within 1 mm;
//  B. OpenCV's own stereo images (Debian's opencv-doc) against
//     cv::stereoCalibrate with the same model and the same corners;
//     targets: RMS within 0.01 px of OpenCV's, intrinsics within 1 %.
//   bench_calibration_eval [--session DIR] [--stereo-dir DIR] [--bad-view-ratio R (0: off)]
//                          [--worst-views N (list the N views of largest corner bias)]
//                          [--unweighted (corners not weighted by the detector's covariance)]
//                          [--one-pass (no second detection through the first pass's lenses)]
//                          [--outlier-px PX] [--huber-px PX] [--max-obliquity DEG] (RigCalibrationOptions)
//                          [--oracle-noise PX (noise per axis added to the true corners, default 0.01)]
#include <Eigen/SVD>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgcodecs.hpp>
#include <limits>
#include <string>

#include "bench/alignment.h"
#include "core/quantile.h"
#include "capture/board.h"
#include "capture/calibration_io.h"
#include "capture/opencv_stereo_reference.h"
#include "capture/rig_calibration.h"
#include "core/error.h"
#include "core/json_reader.h"
#include "core/random.h"
#include "samples/session_generator.h"

namespace fs = std::filesystem;
using namespace facework;

namespace {

struct Errors {
  double focal_pct = 0, principal_px = 0, rotation_deg = 0, centre_mm = 0;
  double scale_ppm = 0;  // signed: the mean relative error of the baselines between camera centres
};

Errors Worst(const Calibration& est, const Calibration& gt, bool print, const char* label) {
  const Rigid3d align = AlignCentres(est, gt);
  Errors worst;
  for (const CameraCalibration& c : est.cameras) {
    const Camera& e = c.camera;
    const Camera& g = gt.Find(e.id)->camera;
    const double focal = 100.0 * std::max(std::abs(e.intrinsics.fx() / g.intrinsics.fx() - 1),
                                          std::abs(e.intrinsics.fy() / g.intrinsics.fy() - 1));
    const double principal = std::hypot(e.intrinsics.cx() - g.intrinsics.cx(), e.intrinsics.cy() - g.intrinsics.cy());
    const Rigid3d world_from_camera = align * e.world_from_camera;
    const double rotation = RotationErrorRad(world_from_camera, g.world_from_camera) * 180.0 / M_PI;
    const double centre = 1000.0 * (world_from_camera.translation - g.world_from_camera.translation).norm();
    if (print) {
      const auto& pe = e.intrinsics.params;
      const auto& pg = g.intrinsics.params;
      std::printf("  %-9s %-5s  focal %7.3f %%  principal %6.2f px  rotation %7.4f deg  centre %7.3f mm"
                  "   (est - true: cx %+.2f cy %+.2f k1 %+.4f k2 %+.4f p1 %+.5f p2 %+.5f)\n",
                  label, e.id.c_str(), focal, principal, rotation, centre, pe[2] - pg[2], pe[3] - pg[3], pe[4] - pg[4],
                  pe[5] - pg[5], pe[6] - pg[6], pe[7] - pg[7]);
    }
    worst.focal_pct = std::max(worst.focal_pct, focal);
    worst.principal_px = std::max(worst.principal_px, principal);
    worst.rotation_deg = std::max(worst.rotation_deg, rotation);
    worst.centre_mm = std::max(worst.centre_mm, centre);
  }
  worst.scale_ppm = 1e6 * RigScaleError(est, gt);
  return worst;
}

const char* Verdict(double value, double target) { return value <= target ? "pass" : "FAIL"; }

// The principal point's predicted standard deviations (the adjustment's
// covariance) against its true error, per camera, and the RMS of error / sd
// over cameras and both axes (about 1 when the deviations are honest).
void PrintUncertainty(const Calibration& est, const Calibration& gt, const char* label) {
  double z2 = 0;
  int n = 0;
  std::printf("  %-9s principal point: error / predicted sd per camera:", label);
  for (const CameraCalibration& c : est.cameras) {
    if (!c.intrinsics_sd) continue;
    const CameraIntrinsics& e = c.camera.intrinsics;
    const CameraIntrinsics& g = gt.Find(c.camera.id)->camera.intrinsics;
    const double sx = (*c.intrinsics_sd)[CameraIntrinsics::kCx], sy = (*c.intrinsics_sd)[CameraIntrinsics::kCy];
    const double zx = (e.cx() - g.cx()) / sx, zy = (e.cy() - g.cy()) / sy;
    std::printf("  %s cx %+.2f/%.2f cy %+.2f/%.2f px", c.camera.id.c_str(), e.cx() - g.cx(), sx, e.cy() - g.cy(), sy);
    z2 += zx * zx + zy * zy, n += 2;
  }
  if (n > 0) {
    std::printf("; RMS of error/sd %.2f\n", std::sqrt(z2 / n));
  } else {
    std::printf(" no covariance\n");
  }
}

// The board's true pose at a view (ground_truth/board_poses.json).
Rigid3d TrueWorldFromBoard(const nlohmann::json& poses, int view_index) {
  const auto& r = poses["poses"][view_index]["world_from_board"]["rotation_wxyz"];
  const auto& t = poses["poses"][view_index]["world_from_board"]["translation_m"];
  return Rigid3d(Eigen::Quaterniond(r[0], r[1], r[2], r[3]), Eigen::Vector3d(t[0], t[1], t[2]));
}

// The detections replaced by the true corner projections plus isotropic
// Gaussian noise of noise_px per axis (and weighted alike): what the
// calibration would give with an unbiased detector of that noise, to tell
// detection errors from the geometry of the views.
std::vector<CameraViews> OracleViews(const std::vector<CameraViews>& detected, const fs::path& session_dir,
                                     const BoardSpec& board, const Calibration& gt, double noise_px) {
  const nlohmann::json poses = JsonValue::ParseFile(session_dir / "ground_truth" / "board_poses.json");
  const std::vector<Eigen::Vector3d> corners = BoardCorners(board);
  Rng rng(99);
  std::vector<CameraViews> out = detected;
  for (CameraViews& c : out) {
    const Camera& camera = gt.Find(c.camera_id)->camera;
    for (BoardObservation& o : c.observations) {
      o.corner_covariances_px2.clear();
      const Rigid3d world_from_board = TrueWorldFromBoard(poses, o.view_index);
      for (size_t k = 0; k < o.size(); ++k) {
        o.corners_px[k] = *camera.Project(world_from_board * corners[o.corner_ids[k]]) +
                          noise_px * Eigen::Vector2d(rng.Normal(), rng.Normal());
      }
    }
  }
  return out;
}

// Detected corners against the true projections: the error of each corner,
// and the mean error of each view (a bias shared by a view's corners moves the
// calibration much more than noise does).
// With num_worst > 0, also lists the views of largest bias: the bias vector,
// the spread of the corners about it, and the board's scale in the image (the
// smallest distance between neighbouring true corners).
void PrintCornerAccuracy(const std::vector<CameraViews>& detected, const std::vector<CameraViews>& truth,
                         const BoardSpec& board, const Calibration& gt, const nlohmann::json& poses, int num_worst) {
  struct ViewError {
    double bias_px;
    std::string line;
  };
  std::vector<double> errors, biases, normalised, predicted;
  double scale_num = 0.0, scale_den = 0.0;
  std::vector<ViewError> views;
  for (size_t c = 0; c < detected.size(); ++c) {
    for (size_t v = 0; v < detected[c].observations.size(); ++v) {
      const BoardObservation& d = detected[c].observations[v];
      const BoardObservation& t = truth[c].observations[v];
      Eigen::Vector2d mean = Eigen::Vector2d::Zero();
      for (size_t k = 0; k < d.size(); ++k) {
        const Eigen::Vector2d e = d.corners_px[k] - t.corners_px[k];
        errors.push_back(e.norm());
        mean += e / static_cast<double>(d.size());
      }
      for (size_t k = 0; k < d.corner_covariances_px2.size(); ++k) {
        const Eigen::Vector2d e = d.corners_px[k] - t.corners_px[k];
        normalised.push_back(std::sqrt(e.dot(d.corner_covariances_px2[k].inverse() * e)));
        predicted.push_back(std::sqrt(0.5 * d.corner_covariances_px2[k].trace()));
      }
      double spread = 0.0, max_error = 0.0;
      for (size_t k = 0; k < d.size(); ++k) {
        const Eigen::Vector2d e = d.corners_px[k] - t.corners_px[k];
        spread += (e - mean).squaredNorm() / static_cast<double>(d.size());
        max_error = std::max(max_error, e.norm());
      }
      double min_step = std::numeric_limits<double>::infinity();
      const int nx = board.squares_x - 1;
      for (size_t a = 0; a < t.size(); ++a) {
        for (size_t b = 0; b < t.size(); ++b) {
          const int ia = t.corner_ids[a], ib = t.corner_ids[b];
          const bool neighbours = (ib == ia + 1 && ia % nx != nx - 1) || ib == ia + nx;
          if (neighbours) min_step = std::min(min_step, (t.corners_px[a] - t.corners_px[b]).norm());
        }
      }
      biases.push_back(mean.norm());
      Eigen::Vector2d centre_px = Eigen::Vector2d::Zero();
      for (size_t k = 0; k < t.size(); ++k) centre_px += t.corners_px[k] / static_cast<double>(t.size());
      for (size_t k = 0; k < d.size(); ++k) {
        scale_num += (d.corners_px[k] - t.corners_px[k]).dot(t.corners_px[k] - centre_px);
        scale_den += (t.corners_px[k] - centre_px).squaredNorm();
      }
      // The board's obliquity: the angle between its normal and the ray
      // from the camera to its centre.
      const Rigid3d world_from_board = TrueWorldFromBoard(poses, d.view_index);
      const Eigen::Vector3d centre =
          world_from_board * Eigen::Vector3d(0.5 * board.squares_x * board.square_size_m,
                                             0.5 * board.squares_y * board.square_size_m, 0);
      const Eigen::Vector3d ray = (centre - gt.Find(detected[c].camera_id)->camera.Centre()).normalized();
      const double obliquity =
          std::acos(std::min(1.0, std::abs(ray.dot(world_from_board.rotation * Eigen::Vector3d::UnitZ())))) * 180 / M_PI;
      char line[256];
      std::snprintf(line, sizeof(line),
                    "    %s %s: %2zu corners, bias %.3f px (%+.3f, %+.3f), spread %.3f px, max %.3f px, "
                    "min step %.1f px, obliquity %.0f deg",
                    detected[c].camera_id.c_str(), d.view.c_str(), d.size(), mean.norm(), mean.x(), mean.y(),
                    std::sqrt(spread), max_error, min_step, obliquity);
      views.push_back({mean.norm(), line});
    }
  }
  std::sort(views.begin(), views.end(), [](const ViewError& a, const ViewError& b) { return a.bias_px > b.bias_px; });
  std::printf(
      "  corner error vs truth: median %.3f px, p95 %.3f px; per-view mean error (bias): median %.3f px, "
      "p95 %.3f px, worst %.3f px (%s)\n",
      Quantile(errors, 0.5), Quantile(errors, 0.95), Quantile(biases, 0.5), Quantile(biases, 0.95),
      views.empty() ? 0.0 : views[0].bias_px, views.empty() ? "" : views[0].line.c_str() + 4);
  // A detector that shrinks or grows every board in the image biases the
  // rig's scale: the errors' scale about each view's centre, pooled.
  std::printf("  corner error's scale about each view's centre: %+.0f ppm\n", 1e6 * scale_num / std::max(1e-12, scale_den));
  if (!normalised.empty()) {
    // For a Gaussian error of the estimated covariance, the Mahalanobis
    // norm has median 1.18.
    std::printf("  detector's covariance: predicted sd median %.3f px, p95 %.3f px; error / predicted (Mahalanobis) median %.2f, p95 %.2f (Gaussian: 1.18, 2.45)\n",
                Quantile(predicted, 0.5), Quantile(predicted, 0.95), Quantile(normalised, 0.5), Quantile(normalised, 0.95));
  }
  for (int i = 0; i < num_worst && i < static_cast<int>(views.size()); ++i) std::printf("%s\n", views[i].line.c_str());
}

void Synthetic(const fs::path& session_dir, const RigCalibrationOptions& options, int num_worst_views,
               double oracle_noise_px) {
  const Session session = LoadSession(session_dir);
  const Calibration gt = ReadCalibration(session_dir / "ground_truth" / "calibration.json");
  // As CalibrateSession: a first calibration, then (options.lens_pass) the
  // boards detected again through its lenses and calibrated again.
  const std::vector<CameraViews> first_detected = DetectSessionBoards(session, 0, NullJob());
  const RigCalibrationResult first = CalibrateRig(session.calibration.board, first_detected, options, NullJob());
  const std::vector<CameraViews> detected =
      options.lens_pass ? DetectSessionBoards(session, 0, NullJob(), &first.calibration) : first_detected;
  const RigCalibrationResult result =
      options.lens_pass ? CalibrateRig(session.calibration.board, detected, options, NullJob()) : first;
  const RigCalibrationResult oracle = CalibrateRig(
      session.calibration.board, OracleViews(detected, session_dir, session.calibration.board, gt, oracle_noise_px), options, NullJob());
  std::printf(
      "A. virtual speaker session %s: %d corners, %d outliers dropped (%d views whole, %d of them too oblique), RMS "
      "%.4f px\n",
      session_dir.string().c_str(), result.num_corners, result.num_outliers,
      result.num_dropped_views + result.num_oblique_views, result.num_oblique_views, result.rms_px);
  const nlohmann::json board_poses = JsonValue::ParseFile(session_dir / "ground_truth" / "board_poses.json");
  if (options.lens_pass) {
    std::printf("  first pass (no lens):\n");
    PrintCornerAccuracy(first_detected, OracleViews(first_detected, session_dir, session.calibration.board, gt, 0.0),
                        session.calibration.board, gt, board_poses, 0);
    std::printf("  through the first pass's lenses:\n");
  }
  PrintCornerAccuracy(detected, OracleViews(detected, session_dir, session.calibration.board, gt, 0.0),
                      session.calibration.board, gt, board_poses, num_worst_views);
  const Errors base = Worst(result.initial, gt, true, "OpenCV");
  const Errors one_pass = Worst(first.calibration, gt, false, "first");
  const Errors ours = Worst(result.calibration, gt, true, "ours(BA)");
  const Errors ideal = Worst(oracle.calibration, gt, false, "oracle");
  std::printf("  %-28s %12s %12s %10s %14s %8s %8s\n", "worst over cameras", "OpenCV init", "BA, 1st pass",
              "ours (BA)", "BA, oracle", "target", "verdict");
  const auto row = [](const char* what, double b, double f, double o, double i, double target) {
    std::printf("  %-28s %12.4f %12.4f %10.4f %14.4f %8.2f %8s\n", what, b, f, o, i, target, Verdict(o, target));
  };
  row("focal length error [%]", base.focal_pct, one_pass.focal_pct, ours.focal_pct, ideal.focal_pct, 0.3);
  row("principal point error [px]", base.principal_px, one_pass.principal_px, ours.principal_px, ideal.principal_px,
      1.5);
  row("camera rotation error [deg]", base.rotation_deg, one_pass.rotation_deg, ours.rotation_deg, ideal.rotation_deg,
      0.1);
  row("camera centre error [mm]", base.centre_mm, one_pass.centre_mm, ours.centre_mm, ideal.centre_mm, 1.0);
  std::printf("  %-28s %12.0f %12.0f %10.0f %14.0f\n", "rig scale error [ppm]", base.scale_ppm, one_pass.scale_ppm,
              ours.scale_ppm, ideal.scale_ppm);
  std::printf("  (BA, oracle: the same views with the true corners plus %.3f px noise per axis, RMS %.3f px)\n",
              oracle_noise_px, oracle.rms_px);
  PrintUncertainty(result.calibration, gt, "ours(BA)");
  PrintUncertainty(oracle.calibration, gt, "oracle");
}

void Stereo(const fs::path& dir) {
  const std::optional<std::vector<CameraViews>> views = LoadOpenCvStereoViews(dir);
  if (!views || (*views)[0].observations.size() < 3) {
    std::printf("B. OpenCV stereo set: not found in %s (install opencv-doc); skipped\n", dir.string().c_str());
    return;
  }
  const BoardSpec board = OpenCvStereoBoard();
  const OpenCvStereoResult opencv = StereoCalibrateWithOpenCv(board, *views);
  RigCalibrationOptions options;
  options.outlier_px = 1e9;  // ours on the same corners, keeping them all
  options.max_obliquity_deg = 90;
  const RigCalibrationResult ours = CalibrateRig(board, *views, options, NullJob());
  std::printf(
      "B. OpenCV stereo set (%zu pairs, %zu corners each): RMS  OpenCV stereoCalibrate %.5f px, ours %.5f px, "
      "difference %.5f px (target <= 0.01): %s\n",
      (*views)[0].observations.size(), (*views)[0].observations[0].size(), opencv.rms_px, ours.rms_px,
      std::abs(ours.rms_px - opencv.rms_px), Verdict(std::abs(ours.rms_px - opencv.rms_px), 0.01));
  const char* names[] = {"fx", "fy", "cx", "cy", "k1", "k2", "p1", "p2"};
  double worst = 0;
  for (int c = 0; c < 2; ++c) {
    const CameraIntrinsics& mine = ours.calibration.cameras[c].camera.intrinsics;
    const CameraIntrinsics& theirs = opencv.calibration.cameras[c].camera.intrinsics;
    for (int i = 0; i < 8; ++i) {
      const double pct = 100.0 * std::abs(mine.params[i] / theirs.params[i] - 1);
      if (i < 4) worst = std::max(worst, pct);
      std::printf("  %-5s %s  OpenCV %10.5f  ours %10.5f  (%.4f %%)\n", (*views)[c].camera_id.c_str(), names[i],
                  theirs.params[i], mine.params[i], pct);
    }
  }
  std::printf("  worst intrinsic (fx fy cx cy) difference %.4f %% (target <= 1 %%): %s\n", worst, Verdict(worst, 1.0));
  std::printf("  baseline: OpenCV %.3f mm, ours %.3f mm\n", 1000 * opencv.calibration.cameras[1].camera.Centre().norm(),
              1000 * ours.calibration.cameras[1].camera.Centre().norm());
}

}  // namespace

int main(int argc, char** argv) {
  fs::path session;
  fs::path stereo = OpenCvStereoDir();
  RigCalibrationOptions options;
  int num_worst_views = 0;
  // About our detector's error: median corner error 0.011 px = 1.18 sigma.
  double oracle_noise_px = 0.01;
  for (int i = 1; i < argc; ++i) {
    if (std::string(argv[i]) == "--unweighted") options.use_corner_covariances = false;
    if (std::string(argv[i]) == "--one-pass") options.lens_pass = false;
  }
  for (int i = 1; i + 1 < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--session") session = argv[++i];
    if (a == "--stereo-dir") stereo = argv[++i];
    if (a == "--bad-view-ratio") options.bad_view_ratio = std::stod(argv[++i]);
    if (a == "--outlier-px") options.outlier_px = std::stod(argv[++i]);
    if (a == "--huber-px") options.huber_px = std::stod(argv[++i]);
    if (a == "--max-obliquity") options.max_obliquity_deg = std::stod(argv[++i]);
    if (a == "--worst-views") num_worst_views = std::stoi(argv[++i]);
    if (a == "--oracle-noise") oracle_noise_px = std::stod(argv[++i]);
  }
  try {
    if (session.empty()) {
      session = fs::temp_directory_path() / "facework_calibration_eval";
      fs::remove_all(session);
      SessionSynthOptions synth;
      synth.num_utterances = 1;
      GenerateSession(session, synth, NullJob());
    }
    Synthetic(session, options, num_worst_views, oracle_noise_px);
    Stereo(stereo);
  } catch (const Error& e) {
    std::fprintf(stderr, "bench_calibration_eval: %s\n", e.what());
    return 1;
  }
  return 0;
}
