#include "hmm/delta_windows.h"

#include <cmath>
#include <cstdlib>
#include <limits>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "core/random.h"
#include "tests/hmm/sptk_util.h"
#include "tests/hmm/test_util.h"

namespace facework {
namespace {

FrameMatrix RandomStatics(int64_t num_frames, int64_t dims, uint64_t seed) {
  Rng rng(seed);
  FrameMatrix c(num_frames, dims);
  for (int64_t t = 0; t < num_frames; ++t) {
    for (int64_t d = 0; d < dims; ++d) c(t, d) = rng.Normal();
  }
  return c;
}

// W for one dimension, (T W) x T, row w T + t = window w at frame t, built
// only from the shared ForEachWindowTap.
Eigen::MatrixXd WindowMatrix(const DeltaWindows& windows, int64_t num_frames) {
  Eigen::MatrixXd w_matrix = Eigen::MatrixXd::Zero(windows.num_windows() * num_frames, num_frames);
  for (int w = 0; w < windows.num_windows(); ++w) {
    for (int64_t t = 0; t < num_frames; ++t) {
      ForEachWindowTap(windows, w, t, num_frames,
                       [&](int64_t frame, double a) { w_matrix(w * num_frames + t, frame) += a; });
    }
  }
  return w_matrix;
}

TEST(DeltaWindows, DefaultsAreHts) {
  const DeltaWindows windows;
  ASSERT_EQ(windows.num_windows(), 3);
  EXPECT_EQ(windows.coefficients(0), std::vector<double>({1.0}));
  EXPECT_EQ(windows.coefficients(1), std::vector<double>({-0.5, 0.0, 0.5}));
  EXPECT_EQ(windows.coefficients(2), std::vector<double>({1.0, -2.0, 1.0}));
  EXPECT_EQ(windows.max_half_width(), 1);
  EXPECT_NO_THROW(windows.Check());
  EXPECT_EQ(windows.ToString(), "static {1}, window 1 {-0.5, 0, 0.5}, window 2 {1, -2, 1}");
}

TEST(DeltaWindows, RegressionWidthsFollowHtk) {
  // θ = 2: k / (2 (1 + 4)) = k / 10.
  const DeltaWindows two = DeltaWindows::FromRegressionWidths(2, 0);
  ASSERT_EQ(two.num_windows(), 2);
  const std::vector<double> expected{-0.2, -0.1, 0.0, 0.1, 0.2};
  for (int i = 0; i < 5; ++i) EXPECT_DOUBLE_EQ(two.coefficients(1)[i], expected[i]);
  // ΔΔ with θ_D = θ_A = 1: {-0.5, 0, 0.5} convolved with itself.
  const DeltaWindows one = DeltaWindows::FromRegressionWidths(1, 1);
  ASSERT_EQ(one.num_windows(), 3);
  EXPECT_EQ(one.coefficients(2), std::vector<double>({0.25, 0.0, -0.5, 0.0, 0.25}));
  EXPECT_EQ(one.max_half_width(), 2);
  EXPECT_EQ(DeltaWindows::FromRegressionWidths(0, 0).num_windows(), 1);
}

TEST(DeltaWindows, RegressionAccelerationIsRegressionOfDelta) {
  // Away from the edges ΔΔ equals the Δ regression applied to the Δ features.
  const DeltaWindows windows = DeltaWindows::FromRegressionWidths(2, 3);
  const DeltaWindows delta_only = DeltaWindows::FromRegressionWidths(2, 0);
  const DeltaWindows acc_only = DeltaWindows::FromRegressionWidths(3, 0);
  const FrameMatrix c = RandomStatics(40, 2, 7);
  const FrameMatrix features = ComputeDynamicFeatures(c, windows);
  const FrameMatrix delta = ComputeDynamicFeatures(c, delta_only).rightCols(2);
  const FrameMatrix delta_of_delta = ComputeDynamicFeatures(delta, acc_only).rightCols(2);
  for (int64_t t = 5; t < 35; ++t) {
    for (int d = 0; d < 2; ++d) EXPECT_NEAR(features(t, 4 + d), delta_of_delta(t, d), 1e-12) << t;
  }
}

TEST(DeltaWindows, InvalidInput) {
  EXPECT_ERROR_CONTAINS(DeltaWindows::FromCoefficients({{-0.5, 0.5}}), "window 1: expected an odd number of coefficients");
  EXPECT_ERROR_CONTAINS(DeltaWindows::FromCoefficients({{1.0}, {0.0, 0.0, 0.0}}), "window 2: all coefficients are 0");
  EXPECT_ERROR_CONTAINS(DeltaWindows::FromCoefficients({{0.0, std::nan(""), 1.0}}), "window 1: coefficient 1 is not finite");
  EXPECT_ERROR_CONTAINS(DeltaWindows::FromRegressionWidths(0, 2), "needs a delta window");
  EXPECT_ERROR_CONTAINS(DeltaWindows::FromRegressionWidths(-1, 0), "must be >= 0");
}

TEST(ComputeDynamicFeatures, LayoutAndValues) {
  // c = t^2 in dimension 0 and -t in dimension 1, 5 frames.
  FrameMatrix c(5, 2);
  for (int t = 0; t < 5; ++t) {
    c(t, 0) = t * t;
    c(t, 1) = -t;
  }
  const FrameMatrix o = ComputeDynamicFeatures(c, DeltaWindows());
  ASSERT_EQ(o.rows(), 5);
  ASSERT_EQ(o.cols(), 6);
  // Interior frame 2: Δ(t^2) = 0.5 (9 - 1) = 4, ΔΔ = 1 - 8 + 9 = 2; Δ(-t) = -1, ΔΔ = 0.
  EXPECT_DOUBLE_EQ(o(2, 0), 4.0);
  EXPECT_DOUBLE_EQ(o(2, 1), -2.0);
  EXPECT_DOUBLE_EQ(o(2, 2), 4.0);
  EXPECT_DOUBLE_EQ(o(2, 3), -1.0);
  EXPECT_DOUBLE_EQ(o(2, 4), 2.0);
  EXPECT_DOUBLE_EQ(o(2, 5), 0.0);
  // Edges replicate the first and last frame: Δ_0 = 0.5 (c_1 - c_0),
  // ΔΔ_0 = c_0 - 2 c_0 + c_1; Δ_4 = 0.5 (c_4 - c_3), ΔΔ_4 = c_3 - c_4.
  EXPECT_DOUBLE_EQ(o(0, 2), 0.5);
  EXPECT_DOUBLE_EQ(o(0, 4), 1.0);
  EXPECT_DOUBLE_EQ(o(4, 2), 0.5 * (16 - 9));
  EXPECT_DOUBLE_EQ(o(4, 4), 9.0 - 16.0);
  EXPECT_DOUBLE_EQ(o(4, 5), 1.0);
}

TEST(ComputeDynamicFeatures, EqualsExplicitWindowMatrix) {
  // The features and MLPG share one W: W (built from ForEachWindowTap)
  // times c equals ComputeDynamicFeatures, edge frames included, for T from
  // shorter than a window to long.
  for (const DeltaWindows& windows : {DeltaWindows(), DeltaWindows::FromRegressionWidths(2, 1),
                                      DeltaWindows::FromCoefficients({{0.1, -0.7, 0.0, 0.3, 0.3}})}) {
    for (const int64_t num_frames : {1, 2, 3, 4, 17}) {
      const FrameMatrix c = RandomStatics(num_frames, 3, 11 + num_frames);
      const FrameMatrix o = ComputeDynamicFeatures(c, windows);
      const Eigen::MatrixXd w_matrix = WindowMatrix(windows, num_frames);
      for (int d = 0; d < 3; ++d) {
        const Eigen::VectorXd wc = w_matrix * c.col(d);
        for (int w = 0; w < windows.num_windows(); ++w) {
          for (int64_t t = 0; t < num_frames; ++t) {
            EXPECT_NEAR(o(t, w * 3 + d), wc(w * num_frames + t), 1e-12)
                << windows.ToString() << " T=" << num_frames << " w=" << w << " t=" << t;
          }
        }
      }
    }
  }
}

TEST(ComputeDynamicFeatures, SingleFrameHasZeroDynamics) {
  FrameMatrix c(1, 2);
  c << 3.0, -1.0;
  const FrameMatrix o = ComputeDynamicFeatures(c, DeltaWindows());
  EXPECT_EQ(o.rows(), 1);
  EXPECT_DOUBLE_EQ(o(0, 0), 3.0);
  EXPECT_DOUBLE_EQ(o(0, 2), 0.0);
  EXPECT_DOUBLE_EQ(o(0, 5), 0.0);
}

TEST(ComputeDynamicFeatures, Empty) {
  const FrameMatrix o = ComputeDynamicFeatures(FrameMatrix(0, 4), DeltaWindows());
  EXPECT_EQ(o.rows(), 0);
  EXPECT_EQ(o.cols(), 12);
}

TEST(ComputeDynamicFeatures, InvalidInput) {
  FrameMatrix c = FrameMatrix::Zero(6, 3);
  c(4, 2) = std::numeric_limits<double>::quiet_NaN();
  EXPECT_ERROR_CONTAINS(ComputeDynamicFeatures(c, DeltaWindows()), "static frame 4, dimension 2: expected a finite value");
}

TEST(ComputeDynamicFeatures, MatchesSptkDelta) {
  const auto delta = FindSptkTool("delta");
  if (!delta) GTEST_SKIP() << "SPTK `delta` not found (Debian package sptk); set FACEWORK_SPTK_BIN";
  const auto dir = TestDir("hmm");
  const FrameMatrix c = RoundToFloat(RandomStatics(50, 4, 3));
  WriteFloats(dir / "c.f", c);
  const std::string command = StrCat(delta->string(), " -l 4 -d -0.5 0 0.5 -d 1 -2 1 ", (dir / "c.f").string(), " > ",
                                     (dir / "o.f").string());
  ASSERT_EQ(std::system(command.c_str()), 0) << command;
  const FrameMatrix sptk = ReadFloats(dir / "o.f", 12);
  const FrameMatrix ours = ComputeDynamicFeatures(c, DeltaWindows());
  ASSERT_EQ(sptk.rows(), ours.rows());
  // SPTK computes in double and writes float32: agreement to float rounding,
  // edge frames included (both replicate the edge frames).
  for (int64_t t = 0; t < ours.rows(); ++t) {
    for (int64_t i = 0; i < 12; ++i) EXPECT_NEAR(ours(t, i), sptk(t, i), 1e-6 * (1 + std::abs(sptk(t, i)))) << t;
  }
}

}  // namespace
}  // namespace facework
