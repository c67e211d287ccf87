#include "capture/triangulation.h"

#include <gtest/gtest.h>

#include <cmath>

#include "core/error.h"
#include "core/random.h"
#include "tests/capture/test_rig.h"

namespace facework {
namespace {

std::vector<PointObservation> Observe(const std::vector<Camera>& cameras, const Eigen::Vector3d& x, Rng* rng,
                                      double noise_px) {
  std::vector<PointObservation> views;
  for (int c = 0; c < static_cast<int>(cameras.size()); ++c) {
    const Eigen::Vector2d p = *cameras[c].Project(x);
    views.push_back({c, p + noise_px * Eigen::Vector2d(rng->Normal(), rng->Normal())});
  }
  return views;
}

TEST(TriangulationTest, ExactWithoutNoise) {
  const std::vector<Camera> cameras = MakeRig();
  Rng rng(3);
  for (int i = 0; i < 50; ++i) {
    const Eigen::Vector3d x(rng.Uniform(-0.08, 0.08), rng.Uniform(-0.08, 0.08), rng.Uniform(-0.05, 0.05));
    const std::vector<PointObservation> views = Observe(cameras, x, &rng, 0.0);
    const std::optional<TriangulatedPoint> p = TriangulatePoint(cameras, views, {});
    ASSERT_TRUE(p);
    EXPECT_LT((p->position_m - x).norm(), 1e-9);
    EXPECT_EQ(p->inlier_mask, 0xFu);
    EXPECT_EQ(p->outlier_mask, 0u);
    EXPECT_LT(p->reprojection_rms_px, 1e-6);
    // The DLT ignores distortion only through Unproject, so it is exact too.
    EXPECT_LT((*TriangulateLinear(cameras, views) - x).norm(), 1e-7);
  }
}

TEST(TriangulationTest, NonlinearRefinementBeatsDltUnderNoise) {
  const std::vector<Camera> cameras = MakeRig();
  Rng rng(4);
  double dlt_sum = 0.0, refined_sum = 0.0, reprojection_sum = 0.0;
  const int n = 400;
  for (int i = 0; i < n; ++i) {
    const Eigen::Vector3d x(rng.Uniform(-0.08, 0.08), rng.Uniform(-0.08, 0.08), rng.Uniform(-0.05, 0.05));
    std::vector<PointObservation> views = Observe(cameras, x, &rng, 0.3);
    views.resize(2 + i % 3);  // 2 to 4 views
    const std::optional<TriangulatedPoint> p = TriangulatePoint(cameras, views, {});
    ASSERT_TRUE(p);
    refined_sum += (p->position_m - x).squaredNorm();
    dlt_sum += (*TriangulateLinear(cameras, views) - x).squaredNorm();
    reprojection_sum += p->reprojection_rms_px;
    // The refined point's reprojection error is a minimum: no worse than the DLT point's.
    double dlt_error = 0.0;
    for (const PointObservation& o : views) {
      dlt_error += (*cameras[o.camera].Project(*TriangulateLinear(cameras, views)) - o.pixel_px).squaredNorm();
    }
    EXPECT_LE(p->reprojection_rms_px * p->reprojection_rms_px * views.size(), dlt_error + 1e-12);
  }
  EXPECT_LT(std::sqrt(refined_sum / n), 0.5e-3);  // 0.3 px at 900 px focal, 0.6 m: ~0.2 mm
  // In 3-D the two are close at this noise (the refinement minimises the
  // reprojection error, not this one): within 1 %, which a broken refinement
  // would not be. The per-point minimum above is the exact property.
  EXPECT_LE(refined_sum, dlt_sum * 1.01);
  EXPECT_GT(reprojection_sum / n, 0.05);  // noise is seen in the residual
}

TEST(TriangulationTest, RejectsTheViewThatDisagrees) {
  const std::vector<Camera> cameras = MakeRig();
  Rng rng(5);
  for (int i = 0; i < 40; ++i) {
    const Eigen::Vector3d x(rng.Uniform(-0.05, 0.05), rng.Uniform(-0.05, 0.05), 0.0);
    std::vector<PointObservation> views = Observe(cameras, x, &rng, 0.1);
    const int bad = i % 4;
    views[bad].pixel_px += Eigen::Vector2d(15.0, -9.0);  // a swapped detection
    const std::optional<TriangulatedPoint> p = TriangulatePoint(cameras, views, {});
    ASSERT_TRUE(p);
    EXPECT_EQ(p->outlier_mask, 1u << bad);
    EXPECT_EQ(p->num_inliers(), 3);
    EXPECT_LT((p->position_m - x).norm(), 0.5e-3);
    EXPECT_LT(p->reprojection_rms_px, 0.5);
  }
}

TEST(TriangulationTest, RefusesWhatCannotBeTriangulated) {
  const std::vector<Camera> cameras = MakeRig();
  Rng rng(6);
  const Eigen::Vector3d x(0.01, 0.02, 0.0);
  std::vector<PointObservation> views = Observe(cameras, x, &rng, 0.0);
  // One view.
  EXPECT_FALSE(TriangulatePoint(cameras, {views[0]}, {}));
  // Two views that disagree.
  std::vector<PointObservation> two = {views[0], views[1]};
  two[1].pixel_px.y() += 40.0;
  EXPECT_FALSE(TriangulatePoint(cameras, two, {}));
  // A very small baseline: two cameras almost at the same place.
  std::vector<Camera> close = {cameras[0], cameras[0]};
  close[1].world_from_camera.translation += Eigen::Vector3d(0.001, 0, 0);
  const std::vector<PointObservation> narrow = {{0, *close[0].Project(x)}, {1, *close[1].Project(x)}};
  EXPECT_FALSE(TriangulatePoint(close, narrow, {}));
  // Duplicate cameras are a caller's bug.
  EXPECT_THROW(TriangulatePoint(cameras, {views[0], views[0]}, {}), InternalError);
}

// A partly hidden bead: one view is off by 1.5 px (within the inlier
// threshold, so view selection keeps it) and the detector says so.
TEST(TriangulationTest, LeavesOutLowConfidenceViewsWhenEnoughRemain) {
  const std::vector<Camera> cameras = MakeRig();
  Rng rng(5);
  const Eigen::Vector3d x(0.01, -0.02, 0.015);
  std::vector<PointObservation> views = Observe(cameras, x, &rng, 0.0);
  views[1].pixel_px += Eigen::Vector2d(1.5, 0.0);
  views[1].confidence = 0.2;
  const std::optional<TriangulatedPoint> left_out = TriangulatePoint(cameras, views, {});
  ASSERT_TRUE(left_out);
  EXPECT_LT((left_out->position_m - x).norm(), 1e-9);
  EXPECT_EQ(left_out->inlier_mask, 0xDu);
  EXPECT_EQ(left_out->outlier_mask, 0u);
  TriangulationOptions every_view;
  every_view.min_confidence = 0.0;
  const std::optional<TriangulatedPoint> kept = TriangulatePoint(cameras, views, every_view);
  ASSERT_TRUE(kept);
  EXPECT_EQ(kept->inlier_mask, 0xFu);
  EXPECT_GT((kept->position_m - x).norm(), 1e-5);
  // With two views, one of them doubtful, both are still used.
  const std::vector<PointObservation> two = {views[0], views[1]};
  const std::optional<TriangulatedPoint> both = TriangulatePoint(cameras, two, {});
  ASSERT_TRUE(both);
  EXPECT_EQ(both->inlier_mask, 0x3u);
}

TEST(TriangulationTest, OptionsAreChecked) {
  TriangulationOptions options;
  options.min_views = 1;
  EXPECT_THROW(options.Check(), Error);
  options = TriangulationOptions{};
  options.min_confidence = -0.1;
  EXPECT_THROW(options.Check(), Error);
}

}  // namespace
}  // namespace facework
