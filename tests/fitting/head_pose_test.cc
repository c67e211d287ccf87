#include "fitting/head_pose.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>

#include "core/error.h"
#include "core/random.h"

namespace facework {
namespace {

// Six rigid beads on a moving head plus two deforming ones, with noise.
struct Scene {
  MarkerSet beads;
  std::vector<Rigid3d> world_from_head;
  std::vector<Eigen::Vector3d> shape;
};

Scene MakeScene(int frames, double noise_m, uint64_t seed) {
  Scene s;
  s.shape = {{0.0, 0.07, 0.09}, {0.03, 0.06, 0.08},  {-0.03, 0.06, 0.08},
             {0.0, 0.03, 0.1},  {0.065, 0.03, 0.02}, {-0.065, 0.03, 0.02}};
  s.beads = MakeMarkerSet({"r0", "r1", "r2", "r3", "r4", "r5", "lip", "chin"}, TimeBase(100.0), frames);
  Rng rng(seed);
  for (int f = 0; f < frames; ++f) {
    const Rigid3d pose(Eigen::Quaterniond(Eigen::AngleAxisd(0.2 * std::sin(0.03 * f), Eigen::Vector3d::UnitY()) *
                                          Eigen::AngleAxisd(0.1 * std::cos(0.02 * f), Eigen::Vector3d::UnitX())),
                       Eigen::Vector3d(0.01 * std::sin(0.01 * f), 0.05, 0.6));
    s.world_from_head.push_back(pose);
    for (int k = 0; k < 6; ++k) {
      const Eigen::Vector3d noise(rng.Normal(), rng.Normal(), rng.Normal());
      s.beads.SetMeasured(f, k, pose * s.shape[k] + noise_m * noise, 0.0001, 7);
    }
    s.beads.SetMeasured(f, 6, pose * Eigen::Vector3d(0, -0.04 - 0.01 * std::sin(0.1 * f), 0.09), 0.0001, 7);
    s.beads.SetMeasured(f, 7, pose * Eigen::Vector3d(0, -0.08 - 0.015 * std::sin(0.1 * f), 0.07), 0.0001, 7);
  }
  return s;
}

// Relative motion errors (the head frame is a gauge: compare motions from frame 0).
void ExpectMotion(const Scene& s, const HeadPoseTrack& track, double max_deg, double max_m) {
  const Rigid3d est0 = *track.world_from_head[0];
  const Rigid3d true0 = s.world_from_head[0];
  for (size_t f = 0; f < track.world_from_head.size(); ++f) {
    if (!track.world_from_head[f]) continue;
    const Rigid3d est = *track.world_from_head[f] * est0.Inverse();
    const Rigid3d truth = s.world_from_head[f] * true0.Inverse();
    EXPECT_LT(est.rotation.angularDistance(truth.rotation) * 180 / M_PI, max_deg) << "frame " << f;
    const Eigen::Vector3d probe = true0 * Eigen::Vector3d(0, 0, 0.05);
    EXPECT_LT((est * probe - truth * probe).norm(), max_m) << "frame " << f;
  }
}

TEST(HeadPoseTest, RecoversTheMotionAndTheShape) {
  const Scene s = MakeScene(200, 0.0, 1);
  const HeadPoseTrack track = EstimateHeadPose(s.beads, {0, 1, 2, 3, 4, 5}, HeadPoseOptions{});
  EXPECT_EQ(track.num_flagged(), 0);
  ExpectMotion(s, track, 1e-6, 1e-8);
  // The shape is the true one up to a rigid motion: same pairwise distances.
  for (int i = 0; i < 6; ++i) {
    for (int j = i + 1; j < 6; ++j) {
      EXPECT_NEAR((track.rigid_in_head[i] - track.rigid_in_head[j]).norm(), (s.shape[i] - s.shape[j]).norm(), 1e-9);
    }
  }
  // In the head frame, rigid beads stand still and the lip moves.
  const MarkerSet head = ToHeadFrame(s.beads, track);
  EXPECT_LT((head.Position(150, 0) - head.Position(3, 0)).norm(), 1e-9);
  EXPECT_GT((head.Position(15, 6) - head.Position(0, 6)).norm(), 0.005);
}

TEST(HeadPoseTest, NoiseAndAnOutlierBead) {
  Scene s = MakeScene(200, 0.0001, 2);
  // Bead r4 knocked off for a while (5 mm): dropped, not followed.
  for (int f = 50; f < 90; ++f) {
    s.beads.SetMeasured(f, 4, s.beads.Position(f, 4) + Eigen::Vector3d(0.005, 0, 0), 0.0001, 7);
  }
  const HeadPoseTrack ours = EstimateHeadPose(s.beads, {0, 1, 2, 3, 4, 5}, HeadPoseOptions{});
  ExpectMotion(s, ours, 0.6, 0.001);  // 0.1 mm noise over a 6 cm shape: ~0.15 deg per frame pair
  EXPECT_EQ(ours.beads_used[60], 5);
  EXPECT_EQ(ours.beads_used[10], 6);
  HeadPoseOptions naive;
  naive.outlier_m = 1.0;
  naive.refine = false;
  const HeadPoseTrack baseline = EstimateHeadPose(s.beads, {0, 1, 2, 3, 4, 5}, naive);
  const Rigid3d b = *baseline.world_from_head[60] * baseline.world_from_head[0]->Inverse();
  const Rigid3d o = *ours.world_from_head[60] * ours.world_from_head[0]->Inverse();
  const Rigid3d t = s.world_from_head[60] * s.world_from_head[0].Inverse();
  EXPECT_LT(o.rotation.angularDistance(t.rotation), b.rotation.angularDistance(t.rotation));
}

TEST(HeadPoseTest, TooFewBeadsFlagTheFrameAndBadInputIsAnError) {
  Scene s = MakeScene(30, 0.0, 3);
  for (int k = 0; k < 4; ++k) s.beads.SetGap(12, k);  // two rigid beads left
  const HeadPoseTrack track = EstimateHeadPose(s.beads, {0, 1, 2, 3, 4, 5}, HeadPoseOptions{});
  EXPECT_EQ(track.num_flagged(), 1);
  EXPECT_FALSE(track.world_from_head[12]);
  EXPECT_TRUE(std::isnan(track.rms_m[12]));
  const MarkerSet head = ToHeadFrame(s.beads, track);
  EXPECT_FALSE(head.IsValid(12, 6));
  EXPECT_THROW(EstimateHeadPose(s.beads, {0, 1}, HeadPoseOptions{}), Error);
  MarkerSet never = s.beads;
  for (int f = 0; f < 30; ++f) never.SetGap(f, f % 6);
  EXPECT_THROW(EstimateHeadPose(never, {0, 1, 2, 3, 4, 5}, HeadPoseOptions{}), Error);
}

}  // namespace
}  // namespace facework
