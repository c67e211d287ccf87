#include "fitting/model_tracking.h"

#include <gtest/gtest.h>

#include <limits>
#include <optional>

#include <Eigen/Geometry>
#include <cmath>

#include "core/error.h"
#include "core/random.h"

namespace facework {
namespace {

// A small articulatory model (beads on a 6 x 5 grid of a face-sized patch,
// three smooth components, and 6 rigid beads that pin the head pose) seen by
// three cameras half a metre away.
struct Scene {
  ArticulatoryModel model;
  std::vector<Camera> cameras;
  std::vector<int> colour;
};

Scene MakeScene() {
  Scene s;
  Rng rng(3);
  const int m = 36;
  s.model.pca.names = {"open", "round", "raise"};
  s.model.pca.mean.resize(3 * m);
  s.model.pca.loadings.resize(3, 3 * m);
  for (int b = 0; b < m; ++b) {
    const double x = -0.05 + 0.02 * (b % 6), y = -0.06 + 0.025 * (b / 6);
    s.model.bead_ids.push_back("b" + std::to_string(b));
    s.model.pca.mean.segment<3>(3 * b) = Eigen::Vector3d(x, y, 0.08 - 4.0 * x * x);
    s.colour.push_back(b % 4);
    if (b >= 30) {  // rigid: forehead row
      s.model.pca.mean.segment<3>(3 * b) = Eigen::Vector3d(x, 0.08 + 0.01 * (b % 2), 0.07 - 4.0 * x * x);
      s.model.pca.loadings.middleCols<3>(3 * b).setZero();
      continue;
    }
    s.model.pca.loadings.block<1, 3>(0, 3 * b) = Eigen::RowVector3d(0, -0.06 * (0.06 - y), 0.01 * (0.06 - y));
    s.model.pca.loadings.block<1, 3>(1, 3 * b) = Eigen::RowVector3d(-0.03 * x, 0, 0.002 * std::exp(-40 * y * y));
    s.model.pca.loadings.block<1, 3>(2, 3 * b) = Eigen::RowVector3d(0, 0.002 * std::exp(-100 * (y - 0.02) * (y - 0.02)), 0);
  }
  s.model.pca.variance_explained = {0.5, 0.3, 0.1};
  s.model.parameter_min = Eigen::Vector3d::Constant(-2);
  s.model.parameter_max = Eigen::Vector3d::Constant(2);
  for (int c = 0; c < 3; ++c) {
    Camera cam;
    cam.id = "cam" + std::to_string(c);
    cam.width = 640, cam.height = 480;
    cam.intrinsics = CameraIntrinsics(1100, 1100, 320, 240, -0.1, 0.05);
    // On an arc around the face, looking at the origin along -z of the world.
    const double azimuth = (c - 1) * 0.6;
    const Eigen::Vector3d centre(0.5 * std::sin(azimuth), 0.02 * c, 0.5 * std::cos(azimuth));
    const Eigen::Vector3d forward = (-centre).normalized();
    const Eigen::Vector3d right = forward.cross(Eigen::Vector3d::UnitY()).normalized();
    const Eigen::Vector3d down = forward.cross(right);
    Eigen::Matrix3d world_from_camera_r;
    world_from_camera_r << right, down, forward;
    cam.world_from_camera = Rigid3d(Eigen::Quaterniond(world_from_camera_r), centre);
    s.cameras.push_back(cam);
  }
  return s;
}

Rigid3d PoseAt(int f) {
  return Rigid3d(Eigen::Quaterniond(Eigen::AngleAxisd(0.05 * std::sin(0.05 * f), Eigen::Vector3d::UnitY()) *
                                    Eigen::AngleAxisd(0.03 * std::sin(0.03 * f), Eigen::Vector3d::UnitX())),
                 Eigen::Vector3d(0.003 * std::sin(0.02 * f), 0.002 * std::cos(0.04 * f), 0.0));
}

Eigen::VectorXd ParamsAt(int f) {
  return Eigen::Vector3d(1.5 * std::sin(0.15 * f), std::cos(0.07 * f), 0.8 * std::sin(0.11 * f + 1));
}

// The detections of a frame: every bead's projection with noise, minus the
// hidden ones, plus a distractor of each colour.
std::vector<std::vector<BeadDetection>> Detect(const Scene& s, int f, double noise_px, double hidden_fraction,
                                               Rng* rng) {
  std::vector<std::vector<BeadDetection>> out(s.cameras.size());
  for (size_t c = 0; c < s.cameras.size(); ++c) {
    for (int b = 0; b < s.model.num_beads(); ++b) {
      if (rng->Uniform() < hidden_fraction) continue;
      const auto p = s.cameras[c].Project(PoseAt(f) * s.model.BeadAt(b, ParamsAt(f)));
      if (!p) continue;
      BeadDetection d;
      d.centre_px = *p + noise_px * Eigen::Vector2d(rng->Normal(), rng->Normal());
      d.colour = s.colour[b];
      d.confidence = 1.0;
      out[c].push_back(d);
    }
    for (int colour = 0; colour < 4; ++colour) {
      BeadDetection d;
      d.centre_px = Eigen::Vector2d(40 + 150 * colour, 30);
      d.colour = colour;
      d.confidence = 1.0;
      out[c].push_back(d);
    }
  }
  return out;
}

std::vector<const std::vector<BeadDetection>*> Pointers(const std::vector<std::vector<BeadDetection>>& d) {
  std::vector<const std::vector<BeadDetection>*> p;
  for (const auto& x : d) p.push_back(&x);
  return p;
}

TEST(ModelTrackingTest, RecoversPoseAndParametersFromExactDetections) {
  const Scene s = MakeScene();
  ModelTracker tracker(s.model, s.cameras, s.colour, ModelTrackingOptions{});
  tracker.Reset(PoseAt(0), ParamsAt(0));
  Rng rng(1);
  for (int f = 1; f < 120; ++f) {
    const auto found = Detect(s, f, 0.0, 0.0, &rng);
    const ModelFrame r = tracker.Track(Pointers(found));
    ASSERT_TRUE(r.fitted) << "frame " << f;
    EXPECT_EQ(r.observations, 108) << "frame " << f;
    // The temporal prior pulls slightly; exact data dominates it.
    EXPECT_LT((r.params - ParamsAt(f)).cwiseAbs().maxCoeff(), 2e-3) << "frame " << f;
    EXPECT_LT(r.world_from_head.rotation.angularDistance(PoseAt(f).rotation), 1e-4) << "frame " << f;
    EXPECT_LT(r.rms_px, 0.01) << "frame " << f;
  }
}

TEST(ModelTrackingTest, HiddenBeadsAndNoiseStillGiveParameters) {
  const Scene s = MakeScene();
  ModelTracker tracker(s.model, s.cameras, s.colour, ModelTrackingOptions{});
  tracker.Reset(PoseAt(0), ParamsAt(0));
  Rng rng(2);
  double sum = 0.0;
  int n = 0;
  for (int f = 1; f < 200; ++f) {
    // A third of the views hidden, 0.2 px noise.
    const auto found = Detect(s, f, 0.2, 0.33, &rng);
    const ModelFrame r = tracker.Track(Pointers(found));
    ASSERT_TRUE(r.fitted) << "frame " << f;
    EXPECT_LT(r.observations, 90);
    sum += (r.params - ParamsAt(f)).squaredNorm() / 3;
    ++n;
    EXPECT_LT((r.params - ParamsAt(f)).cwiseAbs().maxCoeff(), 0.1) << "frame " << f;
  }
  EXPECT_LT(std::sqrt(sum / n), 0.03);
}

TEST(ModelTrackingTest, AFrameWithoutDetectionsKeepsThePredictionFlagged) {
  const Scene s = MakeScene();
  ModelTracker tracker(s.model, s.cameras, s.colour, ModelTrackingOptions{});
  tracker.Reset(PoseAt(0), ParamsAt(0));
  const std::vector<std::vector<BeadDetection>> none(3);
  const ModelFrame r = tracker.Track({&none[0], nullptr, &none[2]});
  EXPECT_FALSE(r.fitted);
  EXPECT_EQ(r.observations, 0);
  EXPECT_TRUE((r.params - ParamsAt(0)).isZero(1e-12));
  // And the track goes on when the beads come back.
  Rng rng(4);
  const auto found = Detect(s, 1, 0.0, 0.0, &rng);
  const ModelFrame back = tracker.Track(Pointers(found));
  EXPECT_TRUE(back.fitted);
  EXPECT_LT((back.params - ParamsAt(1)).cwiseAbs().maxCoeff(), 2e-3);
}

TEST(ModelTrackingTest, OverFramesIsTheSameAsFrameByFrameAndWritesTrajectories) {
  const Scene s = MakeScene();
  Rng rng(5);
  std::vector<CameraDetections> detections(3);
  for (auto& d : detections) d.num_colours = 4;
  for (int f = 0; f < 40; ++f) {
    const auto found = Detect(s, f, 0.1, 0.1, &rng);
    for (int c = 0; c < 3; ++c) {
      if (c == 1 && f == 7) continue;  // camera 1 lacks frame 7
      detections[c].frames.push_back(f);
      detections[c].detections.push_back(found[c]);
    }
  }
  const std::vector<ModelFrame> all = TrackModelOverFrames(s.model, s.cameras, s.colour, detections, 40,
                                                           {{5, PoseAt(5), ParamsAt(5)}}, ModelTrackingOptions{});
  ASSERT_EQ(all.size(), 40u);
  for (int f = 0; f < 5; ++f) EXPECT_FALSE(all[f].fitted);
  ModelTracker tracker(s.model, s.cameras, s.colour, ModelTrackingOptions{});
  tracker.Reset(PoseAt(5), ParamsAt(5));
  for (int f = 5; f < 40; ++f) {
    std::vector<const std::vector<BeadDetection>*> frame;
    for (const auto& d : detections) frame.push_back(d.Find(f));
    const ModelFrame r = tracker.Track(frame);
    EXPECT_EQ(r.params, all[f].params) << "frame " << f;
    EXPECT_TRUE(all[f].fitted);
  }
  const Trajectory params = ModelParameterTrajectory(s.model, all, TimeBase(100.0));
  EXPECT_EQ(params.channel_names(), s.model.pca.names);
  EXPECT_FALSE(params.IsValid(4, 0));
  EXPECT_DOUBLE_EQ(params.value(20, 1), all[20].params[1]);
  const Trajectory pose = ModelPoseTrajectory(all, TimeBase(100.0));
  EXPECT_EQ(pose.num_channels(), 9);
  EXPECT_DOUBLE_EQ(pose.value(20, 7), all[20].observations);

  // Several starts: independent runs, the same on 1 and 3 threads, and each
  // run equal to a tracker reset at its start.
  const std::vector<ModelStart> starts = {{5, PoseAt(5), ParamsAt(5)},
                                          {17, PoseAt(17), ParamsAt(17)},
                                          {17, PoseAt(3), ParamsAt(3)},  // a second start of a frame is ignored
                                          {30, PoseAt(30), ParamsAt(30)}};
  ModelTrackingOptions one, three;
  one.num_threads = 1;
  three.num_threads = 3;
  const std::vector<ModelFrame> a = TrackModelOverFrames(s.model, s.cameras, s.colour, detections, 40, starts, one);
  const std::vector<ModelFrame> b = TrackModelOverFrames(s.model, s.cameras, s.colour, detections, 40, starts, three);
  for (int f = 0; f < 40; ++f) {
    EXPECT_EQ(a[f].params, b[f].params) << "frame " << f;
    EXPECT_EQ(a[f].fitted, b[f].fitted) << "frame " << f;
  }
  for (int f = 5; f < 17; ++f) EXPECT_EQ(a[f].params, all[f].params) << "frame " << f;
  ModelTracker from_17(s.model, s.cameras, s.colour, ModelTrackingOptions{});
  from_17.Reset(PoseAt(17), ParamsAt(17));
  for (int f = 17; f < 30; ++f) {
    std::vector<const std::vector<BeadDetection>*> frame;
    for (const auto& d : detections) frame.push_back(d.Find(f));
    EXPECT_EQ(from_17.Track(frame).params, a[f].params) << "frame " << f;
  }
}

// Beads partly hidden: their detections are off the bead's centre and the
// detector gives them a low confidence. Tracking leaves them out by default.
TEST(ModelTrackingTest, RunStartsAtTheFirstUsableFrameOfEachRun) {
  Eigen::MatrixXd params = Eigen::MatrixXd::Ones(20, 2);
  params(10, 0) = std::numeric_limits<double>::quiet_NaN();
  const auto pose_at = [](int64_t f) { return f < 3 ? std::optional<Rigid3d>() : std::optional<Rigid3d>(Rigid3d()); };
  // Runs from 0 (always), 10 (its frame 10 lacks parameters) and 15, given
  // out of order and twice; a run beyond the frames gets nothing.
  const std::vector<ModelStart> starts = RunStarts({15, 10, 15, 40}, 20, pose_at, params);
  ASSERT_EQ(starts.size(), 3u);
  EXPECT_EQ(starts[0].frame, 3);
  EXPECT_EQ(starts[1].frame, 11);
  EXPECT_EQ(starts[2].frame, 15);
  EXPECT_TRUE(RunStarts({}, 20, [](int64_t) { return std::optional<Rigid3d>(); }, params).empty());
}

// Tracks frames 1-59 where, in every camera, every fifth lower-face bead
// (detections 0, 5, ..., 25) is found 1.5 px off with the given confidence;
// returns the worst parameter error, and the last frame's observations.
double WorstErrorWithBeadsOff(const Scene& s, const ModelTrackingOptions& options, double confidence,
                              int* observations) {
  ModelTracker tracker(s.model, s.cameras, s.colour, options);
  tracker.Reset(PoseAt(0), ParamsAt(0));
  Rng rng(5);
  double worst = 0.0;
  for (int f = 1; f < 60; ++f) {
    auto found = Detect(s, f, 0.0, 0.0, &rng);
    for (auto& camera : found) {
      for (size_t i = 0; i < camera.size() && i < 30; i += 5) {
        camera[i].centre_px += Eigen::Vector2d(1.5, 0.0);
        camera[i].confidence = confidence;
      }
    }
    const ModelFrame r = tracker.Track(Pointers(found));
    EXPECT_TRUE(r.fitted) << "frame " << f;
    *observations = r.observations;
    worst = std::max(worst, (r.params - ParamsAt(f)).cwiseAbs().maxCoeff());
  }
  return worst;
}

TEST(ModelTrackingTest, LowConfidenceDetectionsAreLeftOut) {
  const Scene s = MakeScene();
  ModelTrackingOptions options;
  int kept = 0, all = 0;
  options.min_confidence = 0.3;
  const double left_out = WorstErrorWithBeadsOff(s, options, 0.2, &kept);
  options.min_confidence = 0.0;
  const double used = WorstErrorWithBeadsOff(s, options, 0.2, &all);
  EXPECT_EQ(kept, 108 - 3 * 6);
  EXPECT_EQ(all, 108);
  EXPECT_LT(left_out, 2e-3);
  EXPECT_GT(used, 5 * left_out);
}

// Beads the model weighs little (ArticulatoryModel::bead_weight) pull the
// solution little: the same beads off, at full confidence.
TEST(ModelTrackingTest, BeadsOfLowWeightPullLess) {
  const auto track = [&](double weight) {
    Scene s = MakeScene();
    s.model.bead_weight = Eigen::VectorXd::Ones(s.model.num_beads());
    for (int b = 0; b < 30; b += 5) s.model.bead_weight[b] = weight;
    int observations = 0;
    const double worst = WorstErrorWithBeadsOff(s, ModelTrackingOptions{}, 1.0, &observations);
    EXPECT_EQ(observations, 108);
    return worst;
  };
  const double low = track(1e-4), full = track(1.0);
  EXPECT_LT(low, 2e-3);
  EXPECT_GT(full, 5 * low);
}

TEST(ModelTrackingTest, RejectsBadOptions) {
  ModelTrackingOptions o;
  o.gate_px = 0;
  EXPECT_THROW(o.Check(), Error);
  o = ModelTrackingOptions{};
  o.sigma_parameter = -1;
  EXPECT_THROW(o.Check(), Error);
  o = ModelTrackingOptions{};
  o.min_confidence = 1.5;
  EXPECT_THROW(o.Check(), Error);
}

}  // namespace
}  // namespace facework
