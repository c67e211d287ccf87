#include "capture/bead_tracker.h"

#include <gtest/gtest.h>

#include <vector>

#include <Eigen/Geometry>

#include "core/error.h"
#include "core/random.h"
#include "tests/capture/test_rig.h"

namespace facework {
namespace {

constexpr int kColours = 4;

// 30 beads scattered on a gently curved patch 12 cm across (no symmetry a
// registration could confuse), colours in turn, bead 4 placed 6.7 mm from
// bead 0 along x (about 10 px in the middle cameras); the chart is where
// they are at rest (the head does not move).
std::vector<Eigen::Vector3d> RestPositions() {
  Rng rng(17);
  std::vector<Eigen::Vector3d> x;
  for (int i = 0; i < 6; ++i) {
    for (int j = 0; j < 5; ++j) {
      const double u = -0.06 + 0.024 * i + rng.Uniform(-0.006, 0.006);
      const double v = -0.05 + 0.025 * j + rng.Uniform(-0.006, 0.006);
      x.emplace_back(u, v, 0.03 * std::cos(8.0 * u) * std::cos(8.0 * v));
    }
  }
  x[4] = x[0] + Eigen::Vector3d(0.0067, 0, 0);
  return x;
}

std::vector<TrackedBeadSpec> Specs(const std::vector<Eigen::Vector3d>& rest) {
  std::vector<TrackedBeadSpec> specs;
  for (size_t b = 0; b < rest.size(); ++b) {
    TrackedBeadSpec s;
    s.colour = static_cast<int>(b % kColours);
    s.chart_m = rest[b];
    specs.push_back(s);
  }
  return specs;
}

// Specs() with the chart places of the first colour's beads passed round
// among them (bead 0 has bead 4's place, bead 4 bead 8's, ...).
std::vector<TrackedBeadSpec> PermutedChart(const std::vector<Eigen::Vector3d>& rest) {
  std::vector<TrackedBeadSpec> specs = Specs(rest);
  std::vector<int> first_colour;
  for (size_t b = 0; b < specs.size(); ++b) {
    if (specs[b].colour == 0) first_colour.push_back(static_cast<int>(b));
  }
  for (size_t i = 0; i < first_colour.size(); ++i) {
    specs[first_colour[i]].chart_m = rest[first_colour[(i + 1) % first_colour.size()]];
  }
  return specs;
}

// Each camera's detections of the beads at x (in bead order, unless
// `hidden` says otherwise), with 0.05 px of noise.
std::vector<std::vector<BeadDetection>> Detect(const std::vector<Camera>& cameras,
                                               const std::vector<Eigen::Vector3d>& x,
                                               const std::vector<TrackedBeadSpec>& specs, Rng* rng,
                                               const std::vector<std::pair<int, int>>& hidden = {}) {
  std::vector<std::vector<BeadDetection>> out(cameras.size());
  for (size_t c = 0; c < cameras.size(); ++c) {
    for (size_t b = 0; b < x.size(); ++b) {
      bool is_hidden = false;
      for (const auto& [camera, bead] : hidden)
        is_hidden |= camera == static_cast<int>(c) && bead == static_cast<int>(b);
      if (is_hidden) continue;
      BeadDetection d;
      d.centre_px = *cameras[c].Project(x[b]) + 0.05 * Eigen::Vector2d(rng->Normal(), rng->Normal());
      d.colour = specs[b].colour;
      d.area_px = 30;
      d.roundness = 1;
      d.confidence = 1;
      out[c].push_back(d);
    }
  }
  return out;
}

// The bead that detection d of camera c came from (Detect() keeps bead
// order, skipping the hidden ones).
int TrueBead(int c, int d, const std::vector<std::pair<int, int>>& hidden) {
  int bead = 0;
  for (int seen = -1;; ++bead) {
    bool is_hidden = false;
    for (const auto& [camera, b] : hidden) is_hidden |= camera == c && b == bead;
    if (!is_hidden && ++seen == d) return bead;
  }
}

// Bead 0 jumps towards bead 4 (its colour) by more than half their
// distance in one frame, stays there, and goes back: the tracker reports a
// likely swap, leaves the two as gaps while they look like one blob, labels
// them again once apart, and never gives one bead the other's detection; a
// bead hidden from one camera is a gap there, and is labelled again when it
// comes back.
TEST(BeadTrackerTest, ReportsLikelySwapsAndLeavesHiddenBeadsAsGaps) {
  const std::vector<Camera> cameras = MakeRig();
  const std::vector<Eigen::Vector3d> rest = RestPositions();
  const std::vector<TrackedBeadSpec> specs = Specs(rest);
  ASSERT_EQ(specs[0].colour, specs[4].colour);
  // At frame 10 bead 0 moves 3.7 mm towards bead 4.
  const std::vector<Eigen::Vector3d>& x = rest;
  BeadTracker tracker(cameras, specs, {});
  Rng rng(5);
  int64_t labelled = 0, wrong = 0;
  bool swap_reported = false;
  for (int64_t f = 0; f < 30; ++f) {
    std::vector<Eigen::Vector3d> now = x;
    if (f >= 10 && f < 20) now[0] = x[0] + Eigen::Vector3d(0.0037, 0, 0);
    std::vector<std::pair<int, int>> hidden;
    if (f >= 15 && f < 19) hidden.push_back({1, 7});  // bead 7 hidden from camera 1
    const FrameLabels labels = tracker.Track(f, Detect(cameras, now, specs, &rng, hidden));
    if (f == 0) {
      ASSERT_TRUE(labels.labelled);
    }
    for (int c = 0; c < static_cast<int>(cameras.size()); ++c) {
      for (int b = 0; b < static_cast<int>(specs.size()); ++b) {
        const int d = labels.labels[c][b];
        // Every other bead is labelled in every view it is seen in.
        if (b != 0 && b != 4 && !(b == 7 && c == 1 && f >= 15 && f < 19)) {
          EXPECT_GE(d, 0) << f << " " << c << " " << b;
        }
        if (d < 0) continue;
        ++labelled;
        wrong += TrueBead(c, d, hidden) != b;
      }
      if (f >= 15 && f < 19 && c == 1) {
        EXPECT_EQ(labels.labels[1][7], -1) << "frame " << f;
      }
    }
    if (f >= 19) {
      EXPECT_GE(labels.labels[1][7], 0) << "frame " << f;
    }
    // Beads 0 and 4 predicted closer than min_separation_px look like one
    // blob: gaps, not guesses; apart again, they are labelled again.
    for (int c = 0; c < static_cast<int>(cameras.size()); ++c) {
      if (f >= 12 && f < 20) {
        EXPECT_TRUE(labels.labels[c][0] < 0 && labels.labels[c][4] < 0) << f << " " << c;
      }
      if (f >= 25) {
        EXPECT_TRUE(labels.labels[c][0] >= 0 && labels.labels[c][4] >= 0) << f << " " << c;
      }
    }
    if (f >= 15 && f < 19) {
      ASSERT_TRUE(labels.points[7].has_value()) << "frame " << f;  // the other cameras still see it
      EXPECT_EQ(labels.points[7]->inlier_mask & 2u, 0u);
    }
  }
  for (const TrackingEvent& e : tracker.events()) {
    if (e.kind == TrackingEvent::Kind::kAmbiguous && e.frame == 10 && e.bead == 0 && e.other_bead == 4) {
      swap_reported = true;
    }
    // Nothing else is ambiguous: the other beads are far from their kin;
    // beads 0 and 4 are, from the jump until they are apart again.
    if (e.kind == TrackingEvent::Kind::kAmbiguous) {
      EXPECT_TRUE(e.frame >= 10 && e.frame <= 21) << e.frame;
      EXPECT_TRUE((e.bead == 0 && e.other_bead == 4) || (e.bead == 4 && e.other_bead == 0))
          << e.bead << " " << e.other_bead;
    }
  }
  EXPECT_TRUE(swap_reported);
  EXPECT_EQ(wrong, 0) << "of " << labelled;
}

// The rest positions moved by a small rotation about the vertical and a
// drift, frame by frame.
std::vector<Eigen::Vector3d> Moved(const std::vector<Eigen::Vector3d>& rest, int64_t f) {
  const Eigen::Matrix3d r = Eigen::AngleAxisd(0.003 * f, Eigen::Vector3d::UnitY()).toRotationMatrix();
  std::vector<Eigen::Vector3d> x;
  for (const Eigen::Vector3d& p : rest) x.push_back(r * p + Eigen::Vector3d(0.0004 * f, 0.0002 * f, 0));
  return x;
}

// A chart that does not fit the face (the places of the first colour's beads
// passed round among them) mislabels them when the labelling starts from its
// registration; started from a frame labelled by hand, every bead is labelled
// right, those left out of the hand labels too (their chart places are
// right).
TEST(BeadTrackerTest, StartsFromAFrameLabelledByHandWhereTheChartDoesNotFit) {
  const std::vector<Camera> cameras = MakeRig();
  const std::vector<Eigen::Vector3d> rest = RestPositions();
  const std::vector<TrackedBeadSpec> specs = PermutedChart(rest);
  const auto wrong_labels = [&](const FrameLabels& labels, int64_t* labelled) {
    int wrong = 0;
    for (size_t c = 0; c < cameras.size(); ++c) {
      for (size_t b = 0; b < specs.size(); ++b) {
        if (labels.labels[c][b] < 0) continue;
        ++*labelled;
        wrong += labels.labels[c][b] != static_cast<int>(b);  // Detect() keeps bead order
      }
    }
    return wrong;
  };
  const int left_out[] = {1, 2};
  for (const bool by_hand : {false, true}) {
    BeadTracker tracker(cameras, specs, {});
    Rng rng(9);
    int64_t labelled = 0, wrong = 0, missing = 0;
    for (int64_t f = 0; f < 20; ++f) {
      const std::vector<std::vector<BeadDetection>> found = Detect(cameras, Moved(rest, f), specs, &rng);
      FrameLabels labels;
      if (f == 0 && by_hand) {
        std::vector<std::vector<int>> given(cameras.size(), std::vector<int>(specs.size(), -1));
        for (size_t c = 0; c < cameras.size(); ++c) {
          for (size_t b = 0; b < specs.size(); ++b) given[c][b] = static_cast<int>(b);
          for (const int b : left_out) given[c][b] = -1;
        }
        labels = tracker.TrackFromLabels(f, found, given);
        ASSERT_TRUE(tracker.initial_registration().has_value());
        EXPECT_EQ(tracker.initial_registration()->num_paired, static_cast<int>(specs.size()) - 2);
      } else {
        labels = tracker.Track(f, found);
      }
      ASSERT_TRUE(labels.labelled);
      wrong += wrong_labels(labels, &labelled);
      for (size_t c = 0; c < cameras.size() && f > 0; ++c) {
        for (size_t b = 0; b < specs.size(); ++b) missing += labels.labels[c][b] < 0;
      }
    }
    if (by_hand) {
      EXPECT_EQ(wrong, 0) << "of " << labelled;
      EXPECT_EQ(missing, 0);
    } else {
      EXPECT_GT(wrong, 0) << "the permuted chart should mislabel its beads";
    }
  }
}

// Labels given by hand in a later frame correct the tracker: with the
// permuted chart and two of its beads left out of the first frame's labels,
// bead 0 takes bead 4's detection (its chart place is bead 4's) in every
// camera; labelling only those two, in two of the four cameras, in frame 10
// puts them right from there on (the other two cameras' views, which
// disagree, are dropped there, and the beads start their motion afresh),
// and they stay right and labelled.
TEST(BeadTrackerTest, LaterLabelsByHandCorrectTheTracker) {
  const std::vector<Camera> cameras = MakeRig();
  const std::vector<Eigen::Vector3d> rest = RestPositions();
  const std::vector<TrackedBeadSpec> specs = PermutedChart(rest);
  constexpr int64_t kCorrection = 10;
  BeadTracker tracker(cameras, specs, {});
  Rng rng(9);
  int64_t wrong_before = 0, wrong_after = 0, missing_after = 0;
  for (int64_t f = 0; f < 24; ++f) {
    const std::vector<std::vector<BeadDetection>> found = Detect(cameras, Moved(rest, f), specs, &rng);
    std::vector<std::vector<int>> given(cameras.size(), std::vector<int>(specs.size(), -1));
    FrameLabels labels;
    if (f == 0) {
      for (size_t c = 0; c < cameras.size(); ++c) {
        for (size_t b = 0; b < specs.size(); ++b) given[c][b] = b == 0 || b == 4 ? -1 : static_cast<int>(b);
      }
      labels = tracker.TrackFromLabels(f, found, given);
    } else if (f == kCorrection) {
      for (size_t c = 0; c < 2; ++c) given[c][0] = 0, given[c][4] = 4;
      labels = tracker.Track(f, found, &given);
    } else {
      labels = tracker.Track(f, found);
    }
    for (size_t c = 0; c < cameras.size(); ++c) {
      for (size_t b = 0; b < specs.size(); ++b) {
        const int d = labels.labels[c][b];
        if (d >= 0 && d != static_cast<int>(b)) ++(f < kCorrection ? wrong_before : wrong_after);
        if (f > kCorrection && d < 0) ++missing_after;
      }
    }
  }
  EXPECT_GT(wrong_before, 0) << "bead 0 should take bead 4's detection before the correction";
  EXPECT_EQ(wrong_after, 0);
  EXPECT_EQ(missing_after, 0);
}

TEST(BeadTrackerTest, LabelsByHandThatCannotStartAreErrors) {
  const std::vector<Camera> cameras = MakeRig();
  const std::vector<Eigen::Vector3d> rest = RestPositions();
  const std::vector<TrackedBeadSpec> specs = Specs(rest);
  Rng rng(3);
  const std::vector<std::vector<BeadDetection>> found = Detect(cameras, rest, specs, &rng);
  std::vector<std::vector<int>> given(cameras.size(), std::vector<int>(specs.size(), -1));
  // Two beads in every camera and a third in one camera only: two triangulate.
  for (size_t c = 0; c < cameras.size(); ++c) given[c][0] = 0, given[c][1] = 1;
  given[0][2] = 2;
  BeadTracker tracker(cameras, specs, {});
  EXPECT_THROW(tracker.TrackFromLabels(0, found, given), Error);
  given[1][2] = 2;
  given[1][3] = 2;  // bead 3's label names bead 2's detection, of another colour
  EXPECT_THROW(tracker.TrackFromLabels(0, found, given), Error);
  given[1][3] = -1;
  given[2][4] = 0;  // beads 0 and 4 (one colour) name the same detection
  given[2][0] = 0;
  EXPECT_THROW(tracker.TrackFromLabels(0, found, given), Error);
  given[2][4] = -1;
  EXPECT_TRUE(tracker.TrackFromLabels(0, found, given).labelled);
}

}  // namespace
}  // namespace facework
