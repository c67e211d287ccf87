#include "capture/gap_filling.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>

#include "core/error.h"

namespace facework {
namespace {

Eigen::Vector3d Smooth(double t, int m) {
  return {0.01 * std::sin(0.07 * t + m), 0.02 * std::cos(0.05 * t), 0.001 * t + 0.01 * m};
}

MarkerSet MakeSmooth(int markers, int frames) {
  std::vector<std::string> labels;
  for (int m = 0; m < markers; ++m) labels.push_back("m" + std::to_string(m));
  MarkerSet set = MakeMarkerSet(labels, TimeBase(100.0), frames);
  for (int f = 0; f < frames; ++f) {
    for (int m = 0; m < markers; ++m) set.SetMeasured(f, m, Smooth(f, m), 0.0001, 3);
  }
  return set;
}

TEST(GapFillingTest, SplineFillsShortGapsOnlyAndFlagsThem) {
  MarkerSet set = MakeSmooth(2, 100);
  for (int f = 20; f < 26; ++f) set.SetGap(f, 0);  // 6 frames
  for (int f = 50; f < 80; ++f) set.SetGap(f, 0);  // 30 frames: too long
  for (int f = 0; f < 5; ++f) set.SetGap(f, 1);    // leading: nothing to interpolate from
  const MarkerSet before = set;
  SplineFillOptions options;
  EXPECT_EQ(FillGapsSpline(options, &set), 6);
  for (int f = 20; f < 26; ++f) {
    EXPECT_TRUE(set.IsValid(f, 0));
    EXPECT_TRUE(set.IsFilled(f, 0));
    EXPECT_EQ(set.camera_mask(f, 0), 0u);
    EXPECT_LT((set.Position(f, 0) - Smooth(f, 0)).norm(), 2e-5);  // 20 um on a 1 cm motion
  }
  for (int f = 50; f < 80; ++f) EXPECT_FALSE(set.IsValid(f, 0));
  for (int f = 0; f < 5; ++f) EXPECT_FALSE(set.IsValid(f, 1));
  // Measured samples are untouched.
  for (int f = 0; f < 100; ++f) {
    if (before.IsValid(f, 0)) {
      EXPECT_FALSE(set.IsFilled(f, 0));
      EXPECT_EQ(set.Position(f, 0), before.Position(f, 0));
    }
  }
  set.Check();
  options.max_gap_frames = 0;
  EXPECT_THROW(FillGapsSpline(options, &set), Error);
}

TEST(GapFillingTest, SplineFillIsTheSameOnAnyThreadCount) {
  MarkerSet set = MakeSmooth(9, 120);
  for (int m = 0; m < 9; ++m) {
    for (int f = 10 + 7 * m; f < 14 + 8 * m; ++f) set.SetGap(f, m);
  }
  MarkerSet one = set, four = set;
  SplineFillOptions options;
  options.num_threads = 1;
  const int64_t a = FillGapsSpline(options, &one);
  options.num_threads = 4;
  const int64_t b = FillGapsSpline(options, &four);
  EXPECT_GT(a, 0);
  EXPECT_EQ(a, b);
  EXPECT_TRUE(one.positions == four.positions);
  EXPECT_EQ(one.camera_mask, four.camera_mask);
}

TEST(GapFillingTest, RigidFillFollowsTheBody) {
  // Four markers on a rotating, translating body.
  const std::vector<Eigen::Vector3d> body = {{0, 0, 0}, {0.05, 0, 0}, {0, 0.04, 0}, {0.01, 0.02, 0.03}};
  MarkerSet set = MakeMarkerSet({"a", "b", "c", "d"}, TimeBase(100.0), 60);
  const auto pose = [](int f) {
    return Eigen::Translation3d(0.001 * f, 0.1, 0.6) *
           Eigen::AngleAxisd(0.02 * f, Eigen::Vector3d(1, 2, 3).normalized());
  };
  for (int f = 0; f < 60; ++f) {
    for (int m = 0; m < 4; ++m) set.SetMeasured(f, m, pose(f) * body[m], 0.0, 1);
  }
  for (int f = 10; f < 40; ++f) set.SetGap(f, 3);
  EXPECT_EQ(FillGapsRigid(RigidFillOptions{}, {0, 1, 2, 3}, &set), 30);
  for (int f = 10; f < 40; ++f) {
    ASSERT_TRUE(set.IsFilled(f, 3));
    EXPECT_LT((set.Position(f, 3) - pose(f) * body[3]).norm(), 1e-9);
  }
  // Too few donors: nothing is filled.
  MarkerSet sparse = set;
  for (int f = 10; f < 40; ++f) {
    sparse.SetGap(f, 3);
    sparse.SetGap(f, 2);
  }
  EXPECT_EQ(FillGapsRigid(RigidFillOptions{}, {0, 1, 2, 3}, &sparse), 0);
}

TEST(GapFillingTest, PatternFillCopiesTheDonorsMotion) {
  MarkerSet set = MakeMarkerSet({"target", "donor"}, TimeBase(100.0), 50);
  for (int f = 0; f < 50; ++f) {
    const Eigen::Vector3d donor = Smooth(3.0 * f, 0);
    set.SetMeasured(f, 1, donor, 0.0, 1);
    set.SetMeasured(f, 0, donor + Eigen::Vector3d(0.01, 0.002 * f / 50.0, 0), 0.0, 1);  // slowly drifting offset
  }
  for (int f = 15; f < 30; ++f) set.SetGap(f, 0);
  EXPECT_EQ(FillGapsPattern(0, 1, 20, &set), 15);
  for (int f = 15; f < 30; ++f) {
    EXPECT_TRUE(set.IsFilled(f, 0));
    EXPECT_LT((set.Position(f, 0) - Smooth(3.0 * f, 0) - Eigen::Vector3d(0.01, 0.002 * f / 50.0, 0)).norm(), 1e-12);
  }
  // The donor must cover the whole gap.
  for (int f = 15; f < 30; ++f) set.SetGap(f, 0);
  set.SetGap(20, 1);
  EXPECT_EQ(FillGapsPattern(0, 1, 20, &set), 0);
  EXPECT_THROW(FillGapsPattern(0, 0, 20, &set), Error);
}

}  // namespace
}  // namespace facework
