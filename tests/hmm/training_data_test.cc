#include "hmm/training_data.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "tests/hmm/test_util.h"

namespace facework {
namespace {

// 50 frames at 100 Hz of two channels, value 0.1 t and -t.
Trajectory Ramp(int64_t frames = 50) {
  Trajectory trajectory(TimeBase(100.0), {"jaw_open", "lip_rounding"}, frames);
  for (int64_t t = 0; t < frames; ++t) {
    trajectory.Set(t, 0, 0.1 * static_cast<double>(t));
    trajectory.Set(t, 1, -static_cast<double>(t));
  }
  return trajectory;
}

TEST(MakeTrainingUtterance, FrameRounding) {
  // Boundaries at 0.105 s (frame 10.5) and exactly 0.2 s (frame 20): interval
  // [s, e) gets the frames sampled in [s, e).
  const IntervalTier tier = IntervalTier::FromBoundaries("phones", {0.0, 0.105, 0.2, 0.5}, {"_", "a", "_"});
  const TrainingUtterance u = MakeTrainingUtterance("u1", Ramp(), tier, DeltaWindows());
  ASSERT_EQ(u.segments.size(), 3u);
  EXPECT_EQ(u.segments[0].begin_frame, 0);
  EXPECT_EQ(u.segments[0].end_frame, 11);
  EXPECT_EQ(u.segments[1].begin_frame, 11);
  EXPECT_EQ(u.segments[1].end_frame, 20);
  EXPECT_EQ(u.segments[2].end_frame, 50);
  EXPECT_EQ(u.num_frames(), 50);
  EXPECT_EQ(u.features.cols(), 6);
  // Static, Δ = (c[t+1] - c[t-1]) / 2, ΔΔ = c[t+1] - 2 c[t] + c[t-1].
  EXPECT_DOUBLE_EQ(u.features(10, 0), 1.0);
  EXPECT_DOUBLE_EQ(u.features(10, 2), 0.1);
  EXPECT_NEAR(u.features(10, 4), 0.0, 1e-15);
  EXPECT_DOUBLE_EQ(u.features(10, 3), -1.0);
  EXPECT_EQ(u.NumValidFrames(), 50);
}

TEST(MakeTrainingUtterance, CropsToTheLabels) {
  const IntervalTier tier = IntervalTier::FromBoundaries("phones", {0.1, 0.2, 0.3}, {"a", "b"});
  const TrainingUtterance u = MakeTrainingUtterance("u1", Ramp(), tier, DeltaWindows());
  EXPECT_EQ(u.num_frames(), 20);
  EXPECT_EQ(u.segments[0].end_frame, 10);
  EXPECT_DOUBLE_EQ(u.features(0, 0), 1.0);  // frame 10 of the trajectory
}

TEST(MakeTrainingUtterance, InvalidFramesAreMaskedWithTheirWindows) {
  Trajectory trajectory = Ramp();
  trajectory.SetInvalid(25, 1);
  const IntervalTier tier = IntervalTier::FromBoundaries("phones", {0.0, 0.5}, {"a"});
  const TrainingUtterance u = MakeTrainingUtterance("u1", trajectory, tier, DeltaWindows());
  for (int64_t t = 0; t < 50; ++t) {
    EXPECT_EQ(u.valid[static_cast<size_t>(t)] != 0, t < 24 || t > 26) << t;
  }
  for (int64_t t = 0; t < 50; ++t) {
    if (u.valid[static_cast<size_t>(t)] == 0) continue;
    for (int d = 0; d < 6; ++d) EXPECT_TRUE(std::isfinite(u.features(t, d)));
  }
}

TEST(MakeTrainingUtterance, InvalidInput) {
  EXPECT_ERROR_CONTAINS(MakeTrainingUtterance("u7", Ramp(), IntervalTier("phones", {}), DeltaWindows()),
                        "utterance \"u7\": tier \"phones\" has no intervals");
  const IntervalTier late = IntervalTier::FromBoundaries("phones", {0.0, 0.8}, {"a"});
  EXPECT_ERROR_CONTAINS(MakeTrainingUtterance("u7", Ramp(), late, DeltaWindows()),
                        "utterance \"u7\": tier \"phones\" spans [0, 0.8] s but the parameters have 50 frames");
}

TEST(TrainingUtterance, CheckFindsGapsAndNaN) {
  TrainingUtterance u;
  u.id = "u";
  u.features = FrameMatrix::Zero(4, 1);
  u.valid.assign(4, 1);
  u.segments = {{"a", 0, 2}, {"b", 3, 4}};
  EXPECT_ERROR_CONTAINS(u.Check(), "utterance \"u\": segment 2 \"b\" spans frames [3, 4), expected it to begin at 2");
  u.segments = {{"a", 0, 2}, {"b", 2, 4}};
  u.features(1, 0) = std::numeric_limits<double>::quiet_NaN();
  EXPECT_ERROR_CONTAINS(u.Check(), "frame 1 is valid but feature 0 is nan");
  u.valid[1] = 0;
  EXPECT_NO_THROW(u.Check());
}

TEST(Triphones, NamesAndCentralPhones) {
  EXPECT_EQ(TriphoneName("a", "b", "c"), "a-b+c");
  EXPECT_EQ(TriphoneName("", "_", "e~"), "x-_+e~");
  EXPECT_EQ(CentralPhone("a-e~+c"), "e~");
  EXPECT_EQ(CentralPhone("e~"), "e~");
  EXPECT_EQ(CentralPhone("l-c"), "c");
  EXPECT_EQ(CentralPhone("c+r"), "c");
  TrainingUtterance u;
  u.features = FrameMatrix::Zero(3, 1);
  u.valid.assign(3, 1);
  u.segments = {{"_", 0, 1}, {"a", 1, 2}, {"_", 2, 3}};
  const std::vector<TrainingUtterance> tri = WithTriphoneLabels({u});
  EXPECT_EQ(tri[0].segments[0].label, "x-_+a");
  EXPECT_EQ(tri[0].segments[1].label, "_-a+_");
  EXPECT_EQ(tri[0].segments[2].label, "a-_+x");
  EXPECT_EQ(DistinctLabels(tri), (std::vector<std::string>{"x-_+a", "_-a+_", "a-_+x"}));
}

}  // namespace
}  // namespace facework
