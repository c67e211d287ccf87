#include "hmm/global_variance.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <string>
#include <utility>
#include <vector>

#include "core/atomic_file.h"
#include "hmm/mlpg.h"
#include "hmm/synthesis.h"
#include "tests/hmm/random_pdfs.h"
#include "tests/hmm/test_util.h"

namespace facework {
namespace {

// A GV for `dims` dimensions, the same mean and variance for each.
GlobalVariance UniformGv(int dims, double mean, double variance) {
  GlobalVariance gv;
  for (int d = 0; d < dims; ++d) gv.channels.push_back("p" + std::to_string(d));
  gv.mean = Eigen::VectorXd::Constant(dims, mean);
  gv.variance = Eigen::VectorXd::Constant(dims, variance);
  gv.num_utterances = 10;
  return gv;
}

// Random pdfs, their MLPG trajectory and a GV whose mean is `factor` times
// each dimension's MLPG variance v, with variance relative_variance v².
struct GvCase {
  DeltaWindows windows;
  Pdfs pdfs;
  FrameMatrix mlpg;
  Eigen::VectorXd v_mlpg;
  GlobalVariance gv;
};

GvCase MakeCase(int64_t frames, int dims, double mask, uint64_t seed, double factor, double relative_variance) {
  GvCase k;
  k.pdfs = RandomPdfs(frames, dims, k.windows.num_windows(), mask, seed);
  k.mlpg = GenerateParameters(k.pdfs.means, k.pdfs.variances, k.windows);
  k.v_mlpg = TrajectoryVariance(k.mlpg);
  k.gv = UniformGv(dims, 1.0, 1.0);
  k.gv.mean = factor * k.v_mlpg;
  k.gv.variance = relative_variance * k.v_mlpg.cwiseAbs2();
  return k;
}

TEST(GlobalVarianceTest, RaisesTheObjectiveAndTheVarianceTowardsTheGv) {
  // A GV of twice each dimension's MLPG variance, weighing much.
  const GvCase k = MakeCase(200, 3, 0.0, 7, 2.0, 0.01);
  const DeltaWindows& windows = k.windows;
  const Pdfs& pdfs = k.pdfs;
  const FrameMatrix& mlpg = k.mlpg;
  const Eigen::VectorXd& v_mlpg = k.v_mlpg;
  const GlobalVariance& gv = k.gv;
  GvGenerationReport report;
  const FrameMatrix c = GenerateParametersWithGv(pdfs.means, pdfs.variances, windows, gv, {}, {}, &report);
  const Eigen::VectorXd v = TrajectoryVariance(c);
  for (int d = 0; d < 3; ++d) {
    SCOPED_TRACE(d);
    const double objective = GvObjective(c, d, pdfs.means, pdfs.variances, windows, gv);
    EXPECT_NEAR(report.final_objective[d], objective, 1e-9 * std::abs(objective));
    EXPECT_NEAR(report.initial_objective[d], GvObjective(mlpg, d, pdfs.means, pdfs.variances, windows, gv),
                1e-9 * std::abs(objective));
    EXPECT_GT(report.final_objective[d], report.initial_objective[d]);
    EXPECT_NEAR(report.mlpg_variance[d], v_mlpg(d), 1e-12 * v_mlpg(d));
    EXPECT_NEAR(report.final_variance[d], v(d), 1e-12 * v(d));
    // The variance moves most of the way to the GV's (its weight is high).
    EXPECT_GT(v(d), 1.8 * v_mlpg(d));
    EXPECT_LT(v(d), 2.0 * v_mlpg(d));
    EXPECT_GE(report.iterations[d], 1);
    EXPECT_LT(report.iterations[d], 50);
  }
}

TEST(GlobalVarianceTest, TheResultIsALocalMaximum) {
  const GvCase k = MakeCase(60, 2, 0.1, 11, 1.5, 0.1);
  const DeltaWindows& windows = k.windows;
  const Pdfs& pdfs = k.pdfs;
  const Eigen::VectorXd& v_mlpg = k.v_mlpg;
  const GlobalVariance& gv = k.gv;
  const FrameMatrix c = GenerateParametersWithGv(pdfs.means, pdfs.variances, windows, gv);
  for (int d = 0; d < 2; ++d) {
    const double f = GvObjective(c, d, pdfs.means, pdfs.variances, windows, gv);
    // The central-difference gradient vanishes and no single-frame move
    // raises the objective.
    for (int64_t t = 0; t < c.rows(); t += 7) {
      SCOPED_TRACE(testing::Message() << "dimension " << d << ", frame " << t);
      const double h = 1e-4 * std::sqrt(v_mlpg(d));
      FrameMatrix up = c, down = c;
      up(t, d) += h;
      down(t, d) -= h;
      const double f_up = GvObjective(up, d, pdfs.means, pdfs.variances, windows, gv);
      const double f_down = GvObjective(down, d, pdfs.means, pdfs.variances, windows, gv);
      EXPECT_LE(f_up, f + 1e-12 * std::abs(f));
      EXPECT_LE(f_down, f + 1e-12 * std::abs(f));
      const double curvature = (f_up - 2 * f + f_down) / (h * h);
      EXPECT_NEAR((f_up - f_down) / (2 * h), 0.0, 1e-5 * std::abs(curvature) * std::sqrt(v_mlpg(d)));
    }
  }
}

TEST(GlobalVarianceTest, AGvThatAgreesWithMlpgOrWeighsNothingLeavesMlpg) {
  for (const auto& [factor, relative_variance] : {std::pair<double, double>{1.0, 1.0}, {3.0, 1e12}}) {
    const GvCase k = MakeCase(120, 2, 0.0, 3, factor, relative_variance);
    const FrameMatrix c = GenerateParametersWithGv(k.pdfs.means, k.pdfs.variances, k.windows, k.gv);
    EXPECT_LT((c - k.mlpg).cwiseAbs().maxCoeff(), 1e-6 * k.mlpg.cwiseAbs().maxCoeff()) << factor;
  }
}

TEST(GlobalVarianceTest, AStrongGvImposesItsVariance) {
  const GvCase k = MakeCase(150, 2, 0.0, 5, 1.7, 1e-10);
  const Eigen::VectorXd v =
      TrajectoryVariance(GenerateParametersWithGv(k.pdfs.means, k.pdfs.variances, k.windows, k.gv));
  for (int d = 0; d < 2; ++d) EXPECT_NEAR(v(d), k.gv.mean(d), 1e-4 * k.gv.mean(d));
}

TEST(GlobalVarianceTest, ResultsAreTheSameOnAnyThreadCount) {
  const GvCase k = MakeCase(90, 5, 0.05, 13, 1.4, 0.05);
  MlpgOptions one, three;
  one.num_threads = 1;
  three.num_threads = 3;
  const FrameMatrix a = GenerateParametersWithGv(k.pdfs.means, k.pdfs.variances, k.windows, k.gv, {}, one);
  const FrameMatrix b = GenerateParametersWithGv(k.pdfs.means, k.pdfs.variances, k.windows, k.gv, {}, three);
  EXPECT_TRUE(a == b);
}

TEST(GlobalVarianceTest, BadInputIsNamed) {
  const DeltaWindows windows;
  const Pdfs pdfs = RandomPdfs(20, 2, windows.num_windows(), 0.0, 1);
  EXPECT_ERROR_CONTAINS(GenerateParametersWithGv(pdfs.means, pdfs.variances, windows, UniformGv(3, 1.0, 1.0)),
                        "the GV has 3 dimensions but the means have 2");
  GlobalVariance negative = UniformGv(2, 1.0, 1.0);
  negative.mean(1) = -1.0;
  EXPECT_ERROR_CONTAINS(GenerateParametersWithGv(pdfs.means, pdfs.variances, windows, negative),
                        "dimension 1 (p1): mean -1, expected finite and >= 0");
  GlobalVariance zero = UniformGv(2, 1.0, 1.0);
  zero.variance(0) = 0.0;
  EXPECT_ERROR_CONTAINS(GenerateParametersWithGv(pdfs.means, pdfs.variances, windows, zero),
                        "dimension 0 (p0): variance 0, expected finite and > 0");
  FrameMatrix nan_variances = pdfs.variances;
  nan_variances(4, 1) = std::numeric_limits<double>::quiet_NaN();
  EXPECT_ERROR_CONTAINS(GenerateParametersWithGv(pdfs.means, nan_variances, windows, UniformGv(2, 1.0, 1.0)),
                        "frame 4, static of dimension 1");
  GvGenerationOptions options;
  options.max_iterations = -1;
  EXPECT_ERROR_CONTAINS(GenerateParametersWithGv(pdfs.means, pdfs.variances, windows, UniformGv(2, 1.0, 1.0), options),
                        "max_iterations must be >= 0");
}

// Frames alternating +sd, -sd about 5 (from +sd at frame 0), so that an even
// number of frames has variance sd² exactly; Δ and ΔΔ columns are zero.
TrainingUtterance AlternatingUtterance(const std::string& id, int frames, const std::vector<double>& sd) {
  TrainingUtterance u;
  u.id = id;
  const int dims = static_cast<int>(sd.size());
  u.features = FrameMatrix::Zero(frames, 3 * dims);
  for (int t = 0; t < frames; ++t) {
    for (int d = 0; d < dims; ++d) u.features(t, d) = (t % 2 == 0 ? 1.0 : -1.0) * sd[d] + 5.0;
  }
  u.valid.assign(static_cast<size_t>(frames), 1);
  u.segments.push_back({"a", 0, frames});
  return u;
}

TEST(GlobalVarianceEstimationTest, MeansAndVariancesOfTheUtterancesVariances) {
  std::vector<TrainingUtterance> data = {AlternatingUtterance("u1", 20, {1.0, 0.1}),
                                         AlternatingUtterance("u2", 20, {2.0, 0.1}),
                                         AlternatingUtterance("u3", 4, {9.0, 9.0})};  // too short: left out
  // A masked frame, far off, counts nowhere.
  data[0].features(3, 0) = 1e6;
  data[0].valid[3] = 0;
  const GlobalVariance gv = EstimateGlobalVariance(data, {"a", "b"});
  ASSERT_EQ(gv.num_dimensions(), 2);
  EXPECT_EQ(gv.num_utterances, 2);
  EXPECT_EQ(gv.channels, (std::vector<std::string>{"a", "b"}));
  // u1 without frame 3: 10 frames at +1 and 9 at -1 about 5.
  const double m1 = (10.0 - 9.0) / 19.0, v1 = 1.0 - m1 * m1;
  EXPECT_NEAR(gv.mean(0), (v1 + 4.0) / 2.0, 1e-12);
  EXPECT_NEAR(gv.variance(0), std::pow((4.0 - v1) / 2.0, 2), 1e-12);
  // Nearly equal variances in both (the mask holds for every channel):
  // floored at 1e-2 of the mean's square.
  const double mean1 = 0.01 * (v1 + 1.0) / 2.0;
  EXPECT_NEAR(gv.mean(1), mean1, 1e-15);
  EXPECT_NEAR(gv.variance(1), 1e-2 * mean1 * mean1, 1e-18);
}

TEST(GlobalVarianceEstimationTest, BadInputIsNamed) {
  EXPECT_ERROR_CONTAINS(EstimateGlobalVariance({AlternatingUtterance("u1", 20, {1.0})}, {"a"}),
                        "1 of 1 utterances have >= 10 valid frames; expected at least 2");
  EXPECT_ERROR_CONTAINS(
      EstimateGlobalVariance({AlternatingUtterance("u1", 20, {0.0}), AlternatingUtterance("u2", 20, {0.0})}, {"jaw"}),
      "channel \"jaw\" is constant in every utterance");
  EXPECT_ERROR_CONTAINS(EstimateGlobalVariance({AlternatingUtterance("u1", 20, {1.0})}, {"a", "b", "c", "d"}),
                        "utterance \"u1\" has 3 feature columns, expected at least the 4 static channels");
}

TEST(GlobalVarianceIoTest, RoundTripsAndNamesBadFiles) {
  GlobalVariance gv = UniformGv(2, 0.25, 0.5);
  gv.mean(1) = 1.0 / 3.0;
  const std::string dir = TestDir("global_variance_io");
  gv.Save(dir + "/gv.json");
  const GlobalVariance back = GlobalVariance::Load(dir + "/gv.json");
  EXPECT_EQ(back.channels, gv.channels);
  EXPECT_TRUE(back.mean == gv.mean);
  EXPECT_TRUE(back.variance == gv.variance);
  EXPECT_EQ(back.num_utterances, gv.num_utterances);
  std::string text = gv.ToJson();
  text.replace(text.find("\"variance\": 0.5"), 15, "\"variance\": -2");
  EXPECT_ERROR_CONTAINS(GlobalVariance::FromJson(text, "gv.json"), "gv.json");
  EXPECT_ERROR_CONTAINS(GlobalVariance::FromJson("{\"format\": \"other\"}", "x.json"),
                        "x.json: expected \"format\": \"facework-global-variance\"");
}

}  // namespace
}  // namespace facework
