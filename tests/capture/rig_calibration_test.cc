#include "capture/rig_calibration.h"

#include <algorithm>
#include <cmath>
#include <filesystem>

#include <gtest/gtest.h>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgcodecs.hpp>

#include "capture/board.h"
#include "capture/opencv_stereo_reference.h"
#include "core/error.h"
#include "core/random.h"
#include "samples/board_footage.h"
#include "samples/camera_rig.h"

namespace facework {
namespace {

// Observations of a board in true poses through true cameras, with noise.
std::vector<CameraViews> Observe(const std::vector<Camera>& cameras, const std::vector<Rigid3d>& poses,
                                 const BoardSpec& board, double noise_px, uint64_t seed) {
  Rng rng(seed);
  const std::vector<Eigen::Vector3d> corners = BoardCorners(board);
  std::vector<CameraViews> out;
  for (const Camera& camera : cameras) {
    CameraViews views{camera.id, camera.width, camera.height, {}};
    for (size_t v = 0; v < poses.size(); ++v) {
      BoardObservation o;
      o.view = "view" + std::to_string(v);
      o.view_index = static_cast<int>(v);
      for (size_t k = 0; k < corners.size(); ++k) {
        const Eigen::Vector3d in_camera = camera.CameraFromWorld() * (poses[v] * corners[k]);
        const std::optional<Eigen::Vector2d> px = camera.ProjectFromCamera(in_camera);
        const Eigen::Vector3d normal = camera.CameraFromWorld().rotation * (poses[v].rotation * Eigen::Vector3d::UnitZ());
        if (!px || !camera.InImage(*px, 3) || normal.dot(in_camera) <= 0) continue;
        o.corner_ids.push_back(static_cast<int>(k));
        o.corners_px.push_back(*px + Eigen::Vector2d(rng.Normal(0, noise_px), rng.Normal(0, noise_px)));
      }
      if (o.size() >= 6) views.observations.push_back(o);
    }
    out.push_back(views);
  }
  return out;
}

// The largest principal point error over the cameras [px].
double WorstPrincipalPointErrorPx(const RigCalibrationResult& r, const std::vector<Camera>& truth) {
  double worst = 0;
  for (size_t c = 0; c < truth.size(); ++c) {
    const CameraIntrinsics& e = r.calibration.cameras[c].camera.intrinsics;
    worst = std::max(worst, std::hypot(e.cx() - truth[c].intrinsics.cx(), e.cy() - truth[c].intrinsics.cy()));
  }
  return worst;
}

TEST(CalibrateRig, RecoversASyntheticRig) {
  CameraRigOptions rig;
  const std::vector<Camera> truth = MakeCameraRig(rig, 5);
  const BoardSpec board = DefaultCalibrationBoard();
  const std::vector<Rigid3d> poses = MakeBoardPoses(board, 40, 6);
  std::vector<CameraViews> views = Observe(truth, poses, board, 0.1, 7);
  // A few gross detection errors, which the robust pass must drop.
  views[1].observations[2].corners_px[3] += Eigen::Vector2d(25, -10);
  views[2].observations[5].corners_px[0] += Eigen::Vector2d(-15, 30);
  const RigCalibrationResult r = CalibrateRig(board, views, RigCalibrationOptions{}, NullJob());
  EXPECT_EQ(r.num_outliers, 2);  // the two, and no corner of a view dropped whole
  EXPECT_LT(r.rms_px, 0.2);
  EXPECT_NEAR(r.rms_px, 0.1 * std::sqrt(2.0), 0.04);
  ASSERT_EQ(r.calibration.cameras.size(), truth.size());
  const Camera* reference = nullptr;
  for (const Camera& c : truth) {
    if (c.id == r.reference_camera) reference = &c;
  }
  ASSERT_NE(reference, nullptr);
  for (size_t c = 0; c < truth.size(); ++c) {
    const Camera& e = r.calibration.cameras[c].camera;
    const Camera& g = truth[c];
    EXPECT_NEAR(e.intrinsics.fx() / g.intrinsics.fx(), 1.0, 0.005) << g.id;
    EXPECT_NEAR(e.intrinsics.cx(), g.intrinsics.cx(), 6.0) << g.id;
    EXPECT_NEAR(e.intrinsics.cy(), g.intrinsics.cy(), 6.0) << g.id;
    EXPECT_NEAR(e.intrinsics.params[CameraIntrinsics::kK3], 0.0, 0.0);  // fixed
    // World = the reference camera's frame: compare relative poses.
    const Rigid3d est_rel = e.CameraFromWorld();
    const Rigid3d true_rel = g.CameraFromWorld() * reference->world_from_camera;
    EXPECT_LT(RotationErrorRad(est_rel, true_rel) * 180 / M_PI, 0.3) << g.id;
    EXPECT_LT((est_rel.translation - true_rel.translation).norm(), 0.002) << g.id;
    EXPECT_GT(r.calibration.cameras[c].views.size(), 10u);
  }
  // The bundle adjustment improves on the OpenCV start.
  double before = 0, after = 0;
  for (size_t c = 0; c < truth.size(); ++c) {
    before += std::abs(r.initial.cameras[c].camera.intrinsics.fx() - truth[c].intrinsics.fx());
    after += std::abs(r.calibration.cameras[c].camera.intrinsics.fx() - truth[c].intrinsics.fx());
  }
  EXPECT_LT(after, before);
}

// The intrinsics' standard deviations come from the adjustment's covariance
// scaled by the measured residual variance: they must grow with the corners'
// noise in proportion, and over cameras and noise draws the principal point's
// errors must be about one deviation (RMS of error / sd near 1).
TEST(CalibrateRig, ReportsHonestIntrinsicDeviations) {
  CameraRigOptions rig;
  const std::vector<Camera> truth = MakeCameraRig(rig, 5);
  const BoardSpec board = DefaultCalibrationBoard();
  const std::vector<Rigid3d> poses = MakeBoardPoses(board, 30, 6);
  double z2 = 0;
  int n = 0;
  for (const uint64_t seed : {11u, 12u, 13u}) {
    const RigCalibrationResult low = CalibrateRig(board, Observe(truth, poses, board, 0.05, seed), {}, NullJob());
    const RigCalibrationResult high = CalibrateRig(board, Observe(truth, poses, board, 0.2, seed), {}, NullJob());
    for (size_t c = 0; c < truth.size(); ++c) {
      ASSERT_TRUE(low.calibration.cameras[c].intrinsics_sd.has_value());
      ASSERT_TRUE(high.calibration.cameras[c].intrinsics_sd.has_value());
      const auto& sd_low = *low.calibration.cameras[c].intrinsics_sd;
      const auto& sd_high = *high.calibration.cameras[c].intrinsics_sd;
      for (const int k : {CameraIntrinsics::kFx, CameraIntrinsics::kCx, CameraIntrinsics::kCy}) {
        EXPECT_GT(sd_low[k], 0.0);
        EXPECT_NEAR(sd_high[k] / sd_low[k], 4.0, 0.6) << truth[c].id << " parameter " << k;
      }
      EXPECT_EQ(sd_low[CameraIntrinsics::kK3], 0.0);  // fixed
      const CameraIntrinsics& e = high.calibration.cameras[c].camera.intrinsics;
      const double zx = (e.cx() - truth[c].intrinsics.cx()) / sd_high[CameraIntrinsics::kCx];
      const double zy = (e.cy() - truth[c].intrinsics.cy()) / sd_high[CameraIntrinsics::kCy];
      z2 += zx * zx + zy * zy, n += 2;
    }
  }
  const double rms_z = std::sqrt(z2 / n);
  EXPECT_GT(rms_z, 0.5);
  EXPECT_LT(rms_z, 1.6);
}

// Corners of known, unequal precision: weighted by their covariances, the
// adjustment must beat the unweighted one that trusts the noisy corners as
// much as the good ones.
TEST(CalibrateRig, WeightsCornersByTheirCovariance) {
  const std::vector<Camera> truth = MakeCameraRig(CameraRigOptions{}, 5);
  const BoardSpec board = DefaultCalibrationBoard();
  const std::vector<Rigid3d> poses = MakeBoardPoses(board, 30, 6);
  std::vector<CameraViews> views = Observe(truth, poses, board, 0.0, 7);
  Rng rng(8);
  for (CameraViews& c : views) {
    for (BoardObservation& o : c.observations) {
      for (size_t k = 0; k < o.size(); ++k) {
        // Every third corner is ten times noisier, and along x only.
        const bool noisy = k % 3 == 0;
        const double sx = noisy ? 0.5 : 0.05, sy = 0.05;
        o.corners_px[k] += Eigen::Vector2d(rng.Normal(0, sx), rng.Normal(0, sy));
        o.corner_covariances_px2.push_back(Eigen::Vector2d(sx * sx, sy * sy).asDiagonal());
      }
    }
  }
  RigCalibrationOptions options;
  const RigCalibrationResult weighted = CalibrateRig(board, views, options, NullJob());
  options.use_corner_covariances = false;
  const RigCalibrationResult unweighted = CalibrateRig(board, views, options, NullJob());
  EXPECT_LT(WorstPrincipalPointErrorPx(weighted, truth), WorstPrincipalPointErrorPx(unweighted, truth));
  EXPECT_LT(WorstPrincipalPointErrorPx(weighted, truth), 3.0);
  // rms_px stays the plain pixel RMS, which the weighting cannot lower.
  EXPECT_GE(weighted.rms_px, unweighted.rms_px - 1e-9);
}

// The angle between a board's normal and the ray from the camera to its centre.
double ObliquityDeg(const Camera& camera, const Rigid3d& world_from_board, const BoardSpec& board) {
  const Rigid3d camera_from_board = camera.CameraFromWorld() * world_from_board;
  const Eigen::Vector3d centre(0.5 * board.squares_x * board.square_size_m, 0.5 * board.squares_y * board.square_size_m, 0);
  const Eigen::Vector3d ray = (camera_from_board * centre).normalized();
  return std::acos(std::abs(ray.dot(camera_from_board.rotation * Eigen::Vector3d::UnitZ()))) * 180 / M_PI;
}

// Views where the board is seen at a grazing angle, with corners that lean
// together (as foreshortened corners do): they are dropped whole, the others
// kept, and the calibration is better for it.
TEST(CalibrateRig, DropsOverlyObliqueViews) {
  const std::vector<Camera> truth = MakeCameraRig(CameraRigOptions{}, 5);
  const BoardSpec board = DefaultCalibrationBoard();
  const std::vector<Rigid3d> poses = MakeBoardPoses(board, 40, 6);
  std::vector<CameraViews> views = Observe(truth, poses, board, 0.05, 7);
  int oblique = 0;
  for (size_t c = 0; c < views.size(); ++c) {
    for (BoardObservation& o : views[c].observations) {
      if (ObliquityDeg(truth[c], poses[o.view_index], board) <= 60) continue;
      ++oblique;
      for (Eigen::Vector2d& p : o.corners_px) p += Eigen::Vector2d(0.4, -0.25);
    }
  }
  ASSERT_GE(oblique, 8);
  RigCalibrationOptions options;
  options.bad_view_ratio = 0;
  const RigCalibrationResult filtered = CalibrateRig(board, views, options, NullJob());
  options.max_obliquity_deg = 90;
  const RigCalibrationResult all = CalibrateRig(board, views, options, NullJob());
  EXPECT_EQ(all.num_oblique_views, 0);
  // Near the threshold the estimated pose decides; away from it, the truth.
  for (size_t c = 0; c < views.size(); ++c) {
    const std::vector<ViewResidual>& kept = filtered.calibration.cameras[c].views;
    for (const BoardObservation& o : views[c].observations) {
      const double obliquity = ObliquityDeg(truth[c], poses[o.view_index], board);
      const bool is_kept = std::any_of(kept.begin(), kept.end(), [&](const ViewResidual& v) { return v.view == o.view; });
      if (obliquity > 61 || obliquity < 59) {
        EXPECT_EQ(is_kept, obliquity < 59) << truth[c].id << " " << o.view << " at " << obliquity << " deg";
      }
    }
  }
  EXPECT_NEAR(filtered.num_oblique_views, oblique, 2);
  EXPECT_LT(WorstPrincipalPointErrorPx(filtered, truth), 0.5 * WorstPrincipalPointErrorPx(all, truth));
  RigCalibrationOptions bad;
  bad.max_obliquity_deg = 0;
  EXPECT_THROW(CalibrateRig(board, views, bad, NullJob()), Error);
}

TEST(CalibrateRig, InvalidInput) {
  const BoardSpec board = DefaultCalibrationBoard();
  const std::vector<Camera> truth = MakeCameraRig(CameraRigOptions{}, 5);
  const std::vector<Rigid3d> poses = MakeBoardPoses(board, 12, 6);
  std::vector<CameraViews> views = Observe(truth, poses, board, 0.1, 7);
  // A camera that shares no view with the others.
  std::vector<CameraViews> apart = views;
  for (BoardObservation& o : apart[3].observations) o.view_index += 100;
  try {
    CalibrateRig(board, apart, RigCalibrationOptions{}, NullJob());
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("cam3"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("share no board view"), std::string::npos) << e.what();
  }
  // A camera that saw the board twice.
  std::vector<CameraViews> few = views;
  few[2].observations.resize(2);
  try {
    CalibrateRig(board, few, RigCalibrationOptions{}, NullJob());
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("\"cam2\""), std::string::npos) << e.what();
  }
  // A camera that never saw the board.
  std::vector<CameraViews> blind = views;
  blind[1].observations.clear();
  try {
    CalibrateRig(board, blind, RigCalibrationOptions{}, NullJob());
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("\"cam1\""), std::string::npos) << e.what();
  }
  EXPECT_THROW(CalibrateRig(board, {}, RigCalibrationOptions{}, NullJob()), Error);
}

// Real images: OpenCV's own stereo set, against cv::stereoCalibrate with the
// same model on the same corners.
TEST(CalibrateRig, MatchesOpenCvOnItsStereoImages) {
  const std::optional<std::vector<CameraViews>> views = LoadOpenCvStereoViews(OpenCvStereoDir());
  if (!views) GTEST_SKIP() << "Debian's opencv-doc is not installed (" << OpenCvStereoDir() << ")";
  ASSERT_GE((*views)[0].observations.size(), 10u);
  const OpenCvStereoResult opencv = StereoCalibrateWithOpenCv(OpenCvStereoBoard(), *views);
  RigCalibrationOptions options;
  options.outlier_px = 1e9;  // the same corners as OpenCV
  options.max_obliquity_deg = 90;
  const RigCalibrationResult ours = CalibrateRig(OpenCvStereoBoard(), *views, options, NullJob());
  EXPECT_NEAR(ours.rms_px, opencv.rms_px, 0.01);
  EXPECT_EQ(ours.reference_camera, "left");
  for (int c = 0; c < 2; ++c) {
    const CameraIntrinsics& mine = ours.calibration.cameras[c].camera.intrinsics;
    const CameraIntrinsics& theirs = opencv.calibration.cameras[c].camera.intrinsics;
    for (int i = 0; i < 4; ++i) EXPECT_NEAR(mine.params[i] / theirs.params[i], 1.0, 0.01) << c << " " << i;
  }
  const Rigid3d& a = ours.calibration.cameras[1].camera.world_from_camera;
  const Rigid3d& b = opencv.calibration.cameras[1].camera.world_from_camera;
  EXPECT_LT((a.translation - b.translation).norm(), 0.001);
  EXPECT_LT(RotationErrorRad(a, b), 1e-3);
}

}  // namespace
}  // namespace facework
