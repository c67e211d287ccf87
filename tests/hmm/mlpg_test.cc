#include "hmm/mlpg.h"

#include <cmath>
#include <cstdlib>
#include <limits>
#include <string>

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <gtest/gtest.h>

#include "core/random.h"
#include "tests/hmm/random_pdfs.h"
#include "tests/hmm/sptk_util.h"
#include "tests/hmm/test_util.h"

namespace facework {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

// The dense reference: W from ForEachWindowTap, R = W'PW and r = W'Pμ with
// P the precisions (0 where masked or, with ignore_truncated, where a dynamic
// window leaves the utterance), solved by Eigen's LDLT. Returns false if R
// is ill-conditioned (no meaningful comparison).
bool DenseSolve(const Pdfs& pdfs, const DeltaWindows& windows, bool ignore_truncated, int64_t d,
                Eigen::VectorXd* c) {
  const int64_t num_frames = pdfs.means.rows();
  const int64_t dims = pdfs.means.cols() / windows.num_windows();
  Eigen::MatrixXd w_matrix = Eigen::MatrixXd::Zero(num_frames * windows.num_windows(), num_frames);
  Eigen::VectorXd precision = Eigen::VectorXd::Zero(w_matrix.rows());
  Eigen::VectorXd mean = Eigen::VectorXd::Zero(w_matrix.rows());
  for (int w = 0; w < windows.num_windows(); ++w) {
    for (int64_t t = 0; t < num_frames; ++t) {
      const int64_t row = w * num_frames + t;
      ForEachWindowTap(windows, w, t, num_frames, [&](int64_t frame, double a) { w_matrix(row, frame) += a; });
      const double variance = pdfs.variances(t, w * dims + d);
      if (variance == kInf || (ignore_truncated && w > 0 && !WindowInside(windows, w, t, num_frames))) continue;
      precision(row) = 1.0 / variance;
      mean(row) = pdfs.means(t, w * dims + d);
    }
  }
  const Eigen::MatrixXd r = w_matrix.transpose() * precision.asDiagonal() * w_matrix;
  const Eigen::VectorXd eigenvalues = Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd>(r).eigenvalues();
  if (!(eigenvalues.minCoeff() > 1e-8 * eigenvalues.maxCoeff())) return false;
  *c = r.ldlt().solve(w_matrix.transpose() * (precision.asDiagonal() * mean));
  return true;
}

TEST(GenerateParameters, RecoversTrajectoryFromItsOwnFeatures) {
  // μ = W c of a smooth trajectory with equal variances: W c - μ = 0, so c
  // is the unique maximum, edges included (both use the same W).
  const int64_t num_frames = 200;
  FrameMatrix c(num_frames, 3);
  for (int64_t t = 0; t < num_frames; ++t) {
    c(t, 0) = std::sin(0.05 * t);
    c(t, 1) = 2.0 + std::cos(0.013 * t * t / 10.0);
    c(t, 2) = 0.001 * t;
  }
  for (const DeltaWindows& windows : {DeltaWindows(), DeltaWindows::FromRegressionWidths(2, 2)}) {
    const FrameMatrix means = ComputeDynamicFeatures(c, windows);
    const FrameMatrix variances = FrameMatrix::Constant(means.rows(), means.cols(), 0.1);
    for (const bool ignore : {false, true}) {
      MlpgOptions options;
      options.ignore_truncated_windows = ignore;
      const FrameMatrix generated = GenerateParameters(means, variances, windows, options);
      ASSERT_EQ(generated.rows(), num_frames);
      ASSERT_EQ(generated.cols(), 3);
      EXPECT_LT((generated - c).cwiseAbs().maxCoeff(), 1e-9) << windows.ToString() << " ignore=" << ignore;
    }
  }
}

TEST(GenerateParameters, EqualsDenseSolve) {
  int compared = 0;
  for (const DeltaWindows& windows : {DeltaWindows(), DeltaWindows::FromRegressionWidths(2, 1),
                                      DeltaWindows::FromCoefficients({{0.2, -1.0, 0.5, 0.3, 0.0}})}) {
    for (const int64_t num_frames : {1, 2, 3, 4, 7, 30}) {
      for (const double mask : {0.0, 0.25}) {
        for (const bool ignore : {false, true}) {
          const uint64_t seed = DeriveSeed(5, num_frames, static_cast<uint64_t>(mask * 100), compared);
          const Pdfs pdfs = RandomPdfs(num_frames, 3, windows.num_windows(), mask, seed);
          MlpgOptions options;
          options.ignore_truncated_windows = ignore;
          for (int64_t d = 0; d < 3; ++d) {
            Eigen::VectorXd expected;
            if (!DenseSolve(pdfs, windows, ignore, d, &expected)) continue;
            // Solve this one dimension alone so that another, singular one
            // cannot stop the comparison.
            Pdfs one{FrameMatrix(num_frames, windows.num_windows()), FrameMatrix(num_frames, windows.num_windows())};
            for (int w = 0; w < windows.num_windows(); ++w) {
              one.means.col(w) = pdfs.means.col(w * 3 + d);
              one.variances.col(w) = pdfs.variances.col(w * 3 + d);
            }
            const FrameMatrix generated = GenerateParameters(one.means, one.variances, windows, options);
            ASSERT_FALSE(generated.hasNaN());
            const double scale = 1.0 + expected.cwiseAbs().maxCoeff();
            for (int64_t t = 0; t < num_frames; ++t) {
              EXPECT_NEAR(generated(t, 0), expected(t), 1e-9 * scale)
                  << windows.ToString() << " T=" << num_frames << " mask=" << mask << " ignore=" << ignore
                  << " d=" << d << " t=" << t;
            }
            ++compared;
          }
        }
      }
    }
  }
  EXPECT_GT(compared, 150);  // most cases are well-posed
}

TEST(GenerateParameters, IgnoreTruncatedWindowsEqualsMaskingThem) {
  const DeltaWindows windows = DeltaWindows::FromRegressionWidths(2, 1);
  const Pdfs pdfs = RandomPdfs(40, 2, windows.num_windows(), 0.0, 9);
  Pdfs masked = pdfs;
  for (int w = 1; w < windows.num_windows(); ++w) {
    for (int64_t t = 0; t < 40; ++t) {
      if (!WindowInside(windows, w, t, 40)) masked.variances.block(t, w * 2, 1, 2).setConstant(kInf);
    }
  }
  MlpgOptions ignore;
  ignore.ignore_truncated_windows = true;
  const FrameMatrix a = GenerateParameters(pdfs.means, pdfs.variances, windows, ignore);
  const FrameMatrix b = GenerateParameters(masked.means, masked.variances, windows);
  EXPECT_EQ(a, b);
  // And the edge windows do matter when they are used.
  EXPECT_GT((a - GenerateParameters(pdfs.means, pdfs.variances, windows)).cwiseAbs().maxCoeff(), 1e-6);
}

TEST(GenerateParameters, IdenticalOnAnyThreadCount) {
  const DeltaWindows windows;
  const Pdfs pdfs = RandomPdfs(500, 7, windows.num_windows(), 0.1, 21);
  MlpgOptions one, many;
  one.num_threads = 1;
  many.num_threads = 4;
  EXPECT_EQ(GenerateParameters(pdfs.means, pdfs.variances, windows, one),
            GenerateParameters(pdfs.means, pdfs.variances, windows, many));
}

TEST(GenerateParameters, SingleFrame) {
  // T = 1: every window collapses onto c_0 (replicated edges), so Δ and ΔΔ
  // have coefficient sum 0 and only the static element counts.
  FrameMatrix means(1, 3), variances(1, 3);
  means << 1.5, 7.0, -3.0;
  variances << 0.5, 1.0, 2.0;
  const FrameMatrix c = GenerateParameters(means, variances, DeltaWindows());
  ASSERT_EQ(c.rows(), 1);
  EXPECT_NEAR(c(0, 0), 1.5, 1e-12);
}

TEST(GenerateParameters, Empty) {
  const FrameMatrix c = GenerateParameters(FrameMatrix(0, 6), FrameMatrix(0, 6), DeltaWindows());
  EXPECT_EQ(c.rows(), 0);
  EXPECT_EQ(c.cols(), 2);
}

TEST(GenerateParameters, InvalidInput) {
  const DeltaWindows windows;
  const Pdfs good = RandomPdfs(10, 2, 3, 0.0, 1);
  {
    Pdfs bad = good;
    bad.variances(4, 3) = std::numeric_limits<double>::quiet_NaN();
    EXPECT_ERROR_CONTAINS(GenerateParameters(bad.means, bad.variances, windows),
                          "frame 4, window 1 of dimension 1 (column 3): variance must be > 0");
  }
  {
    Pdfs bad = good;
    bad.variances(2, 0) = 0.0;
    EXPECT_ERROR_CONTAINS(GenerateParameters(bad.means, bad.variances, windows),
                          "frame 2, static of dimension 0 (column 0): variance must be > 0 (or +inf to mask), got 0");
  }
  {
    Pdfs bad = good;
    bad.variances(9, 5) = -kInf;
    EXPECT_ERROR_CONTAINS(GenerateParameters(bad.means, bad.variances, windows), "frame 9, window 2 of dimension 1");
  }
  {
    Pdfs bad = good;
    bad.means(3, 1) = std::numeric_limits<double>::quiet_NaN();
    EXPECT_ERROR_CONTAINS(GenerateParameters(bad.means, bad.variances, windows),
                          "frame 3, static of dimension 1 (column 1): mean must be finite");
  }
  EXPECT_ERROR_CONTAINS(GenerateParameters(good.means, good.variances.leftCols(5), windows),
                        "expected the same shape");
  EXPECT_ERROR_CONTAINS(GenerateParameters(good.means.leftCols(5), good.variances.leftCols(5), windows),
                        "expected a multiple of 3 columns");
  MlpgOptions options;
  options.singular_tolerance = 0.0;
  EXPECT_ERROR_CONTAINS(GenerateParameters(good.means, good.variances, windows, options), "singular_tolerance");
}

TEST(GenerateParameters, SingularSystems) {
  const DeltaWindows windows;
  const Pdfs good = RandomPdfs(20, 2, 3, 0.0, 2);
  {
    // Every element of dimension 1 masked.
    Pdfs bad = good;
    for (int w = 0; w < 3; ++w) bad.variances.col(w * 2 + 1).setConstant(kInf);
    EXPECT_ERROR_CONTAINS(GenerateParameters(bad.means, bad.variances, windows),
                          "dimension 1: frame 0 is not constrained by any unmasked element");
  }
  {
    // No static element in dimension 0: Δ and ΔΔ leave a constant free.
    Pdfs bad = good;
    bad.variances.col(0).setConstant(kInf);
    EXPECT_ERROR_CONTAINS(GenerateParameters(bad.means, bad.variances, windows), "dimension 0: W'U^-1 W is singular");
    MlpgOptions ignore;
    ignore.ignore_truncated_windows = true;
    EXPECT_ERROR_CONTAINS(GenerateParameters(bad.means, bad.variances, windows, ignore),
                          "dimension 0: W'U^-1 W is singular");
  }
}

TEST(GenerateParameters, MatchesSptkMlpg) {
  const auto mlpg = FindSptkTool("mlpg");
  if (!mlpg) GTEST_SKIP() << "SPTK `mlpg` not found (Debian package sptk); set FACEWORK_SPTK_BIN";
  const auto dir = TestDir("hmm");
  const int64_t num_frames = 80;
  const DeltaWindows windows;
  Pdfs pdfs = RandomPdfs(num_frames, 2, 3, 0.0, 4);
  pdfs.means = RoundToFloat(pdfs.means);
  pdfs.variances = RoundToFloat(pdfs.variances);
  FrameMatrix input(num_frames, 12);
  input << pdfs.means, pdfs.variances;
  WriteFloats(dir / "pdf.f", input);
  // SPTK's recursion delays its output by s + L frames (L = 1, the widest
  // window) and flushes min(T, s + L) frames at the end, so -s T - L is the
  // widest exact range: every output frame has seen the whole utterance. A
  // larger -s shifts the output by a frame.
  const std::string command = StrCat(mlpg->string(), " -l 2 -d -0.5 0 0.5 -d 1 -2 1 -s ",
                                     num_frames - windows.max_half_width(), " ",
                                     (dir / "pdf.f").string(), " > ", (dir / "c.f").string());
  ASSERT_EQ(std::system(command.c_str()), 0) << command;
  const FrameMatrix sptk = ReadFloats(dir / "c.f", 2);
  ASSERT_EQ(sptk.rows(), num_frames);
  MlpgOptions options;
  options.ignore_truncated_windows = true;  // SPTK's boundary convention
  const FrameMatrix ours = GenerateParameters(pdfs.means, pdfs.variances, windows, options);
  for (int64_t d = 0; d < 2; ++d) {
    const double scale = sptk.col(d).cwiseAbs().maxCoeff();
    for (int64_t t = 0; t < num_frames; ++t) EXPECT_NEAR(ours(t, d), sptk(t, d), 1e-5 * scale) << "t=" << t;
  }
}

}  // namespace
}  // namespace facework
