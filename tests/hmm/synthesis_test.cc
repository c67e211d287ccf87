#include "hmm/synthesis.h"

#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <limits>
#include <numeric>
#include <string>
#include <vector>

#include "core/random.h"
#include "tests/hmm/sampled_hmm.h"
#include "tests/hmm/test_util.h"

namespace facework {
namespace {

int64_t Sum(const std::vector<int64_t>& v) { return std::accumulate(v.begin(), v.end(), int64_t{0}); }

// The best integer durations by enumeration (n <= 3).
double BruteForceBest(const std::vector<DurationGaussian>& g, int64_t total) {
  double best = -std::numeric_limits<double>::infinity();
  const size_t n = g.size();
  std::vector<int64_t> d(n, 1);
  std::function<void(size_t, int64_t)> rec = [&](size_t i, int64_t left) {
    if (i + 1 == n) {
      if (left < 1) return;
      d[i] = left;
      best = std::max(best, DurationLogLikelihood(g, d));
      return;
    }
    for (int64_t x = 1; x <= left - static_cast<int64_t>(n - 1 - i); ++x) {
      d[i] = x;
      rec(i + 1, left - x);
    }
  };
  rec(0, total);
  return best;
}

TEST(AllocateDurations, RhoAndMlAgreeOnEasyCases) {
  // Means that already sum to the segment: both give the means.
  const std::vector<DurationGaussian> g = {{3, 2}, {5, 1}, {4, 3}};
  EXPECT_EQ(AllocateDurationsRho(g, 12), (std::vector<int64_t>{3, 5, 4}));
  EXPECT_EQ(AllocateDurationsMl(g, 12), (std::vector<int64_t>{3, 5, 4}));
  // ρ = 1 stretches by σ²: 3 + 2, 5 + 1, 4 + 3 = 17 frames, integers.
  EXPECT_EQ(AllocateDurationsRho(g, 18), (std::vector<int64_t>{5, 6, 7}));
  EXPECT_EQ(AllocateDurationsMl(g, 18), (std::vector<int64_t>{5, 6, 7}));
  // ρ = -1: 1, 4, 1 — the clamp at one frame is reached exactly.
  EXPECT_EQ(AllocateDurationsRho(g, 6), (std::vector<int64_t>{1, 4, 1}));
  EXPECT_EQ(AllocateDurationsMl(g, 6), (std::vector<int64_t>{1, 4, 1}));
  // As many frames as states.
  EXPECT_EQ(AllocateDurationsRho(g, 3), (std::vector<int64_t>{1, 1, 1}));
  EXPECT_EQ(AllocateDurationsMl(g, 3), (std::vector<int64_t>{1, 1, 1}));
}

TEST(AllocateDurations, RhoClampsAtOneFrameExactly) {
  // Without the clamp, ρ = (5 - 12) / 6 would give d_2 = 1 - 7/6 * 5 < 0.
  // With it, states 2 and 3 (breakpoints (1 - μ) / σ² = 0) sit at one frame
  // and state 1 takes the rest: ρ = (5 - 2 - 10) / 0.5 = -14, d_1 = 3.
  const std::vector<DurationGaussian> g = {{10, 0.5}, {1, 5}, {1, 0.5}};
  const std::vector<int64_t> d = AllocateDurationsRho(g, 5);
  EXPECT_EQ(d, (std::vector<int64_t>{3, 1, 1}));
  EXPECT_EQ(AllocateDurationsMl(g, 5), d);
}

TEST(AllocateDurations, MlIsExactAndNeverWorseThanRho) {
  Rng rng(31);
  int strictly_better = 0;
  for (int trial = 0; trial < 400; ++trial) {
    const size_t n = 1 + rng.UniformInt(3);
    std::vector<DurationGaussian> g;
    for (size_t i = 0; i < n; ++i) g.push_back({rng.Uniform(0.5, 12.0), rng.Uniform(0.2, 20.0)});
    const int64_t total = static_cast<int64_t>(n) + static_cast<int64_t>(rng.UniformInt(30));
    const std::vector<int64_t> rho = AllocateDurationsRho(g, total);
    const std::vector<int64_t> ml = AllocateDurationsMl(g, total);
    ASSERT_EQ(Sum(rho), total);
    ASSERT_EQ(Sum(ml), total);
    for (size_t i = 0; i < n; ++i) {
      EXPECT_GE(rho[i], 1);
      EXPECT_GE(ml[i], 1);
    }
    const double l_rho = DurationLogLikelihood(g, rho);
    const double l_ml = DurationLogLikelihood(g, ml);
    EXPECT_GE(l_ml, l_rho - 1e-12) << "trial " << trial;
    EXPECT_NEAR(l_ml, BruteForceBest(g, total), 1e-9) << "trial " << trial;
    strictly_better += l_ml > l_rho + 1e-9 ? 1 : 0;
  }
  // Rounding makes ρ suboptimal now and then, never by much.
  EXPECT_GT(strictly_better, 0);
}

TEST(AllocateDurations, InvalidInputIsNamed) {
  EXPECT_ERROR_CONTAINS(AllocateDurationsRho({{3, 1}, {3, 1}}, 1), "1 frames for 2 states");
  EXPECT_ERROR_CONTAINS(AllocateDurationsMl({{3, 0}}, 4), "state 1: expected a finite mean and a variance > 0");
}

// A one-dimensional model set with static, Δ and ΔΔ: tiny static variances.
HmmModelSet PreciseModels(double static_variance) {
  HmmModelSet set;
  set.vector_size = 3;
  set.stream_widths = {3};
  const char* names[2] = {"p", "q"};
  const double means[2][3] = {{1.0, -2.0, 0.5}, {3.0, 4.0, -1.0}};
  for (int m = 0; m < 2; ++m) {
    HmmModelSet::Model model;
    model.name = names[m];
    for (int j = 0; j < 3; ++j) {
      DiagonalGaussian g;
      g.mean = Eigen::Vector3d(means[m][j], 0.0, 0.0);
      g.variance = Eigen::Vector3d(static_variance, 1.0, 1.0);
      model.state_ids.push_back(static_cast<int>(set.states.size()));
      set.states.push_back(g);
      model.durations.push_back({2.0 + j, 1.0});
    }
    model.transition_id = 0;
    set.models.push_back(model);
  }
  set.transitions.push_back(LeftToRightTransitions(3, 0.6));
  set.Check();
  return set;
}

TEST(Synthesize, TinyVariancesReproduceTheStateMeans) {
  const HmmModelSet set = PreciseModels(1e-10);
  const std::vector<LabelledSegment> segments = {{"p", 0, 9}, {"q", 9, 20}, {"x-p+y", 20, 26}};
  for (const DurationAllocation allocation : {DurationAllocation::kRho, DurationAllocation::kMaximumLikelihood}) {
    SynthesisOptions options;
    options.allocation = allocation;
    const SynthesisResult r =
        Synthesize(segments, set, CentralPhoneLookup(set), DeltaWindows(), TimeBase(100.0, 0.5), {"c"}, options);
    ASSERT_EQ(r.parameters.num_frames(), 26);
    EXPECT_EQ(r.parameters.channel_names(), std::vector<std::string>{"c"});
    EXPECT_EQ(r.parameters.time_base(), TimeBase(100.0, 0.5));
    ASSERT_EQ(r.states.size(), 9u);
    int64_t t = 0;
    for (const AlignedState& s : r.states) {
      EXPECT_EQ(s.begin_frame, t);
      EXPECT_GE(s.num_frames(), 1);
      const LabelledSegment& segment = segments[static_cast<size_t>(s.segment)];
      EXPECT_GE(s.begin_frame, segment.begin_frame);
      EXPECT_LE(s.end_frame, segment.end_frame);
      const HmmModelSet::Model& model = *CentralPhoneLookup(set)(segment.label);
      const double mean = set.states[static_cast<size_t>(model.state_ids[static_cast<size_t>(s.state)])].mean[0];
      for (; t < s.end_frame; ++t) EXPECT_NEAR(r.parameters.value(t, 0), mean, 1e-6) << "frame " << t;
    }
    EXPECT_EQ(t, 26);
  }
  // The ML durations of "p" in 9 frames: means 2, 3, 4 sum to 9.
  const SynthesisResult r = Synthesize(segments, set, CentralPhoneLookup(set), DeltaWindows(), TimeBase(), {"c"});
  EXPECT_EQ(r.states[0].num_frames(), 2);
  EXPECT_EQ(r.states[1].num_frames(), 3);
  EXPECT_EQ(r.states[2].num_frames(), 4);
}

TEST(Synthesize, SmoothTrajectoryIsTheMlpgSolution) {
  // With comparable variances the output is MLPG of the per-frame Gaussians:
  // feed the same means/variances to GenerateParameters directly.
  const HmmModelSet set = PreciseModels(0.5);
  const std::vector<LabelledSegment> segments = {{"p", 0, 7}, {"q", 7, 15}};
  const SynthesisResult r = Synthesize(segments, set, CentralPhoneLookup(set), DeltaWindows(), TimeBase(), {"c"});
  const FrameMatrix c = GenerateParameters(r.means, r.variances, DeltaWindows());
  for (int64_t t = 0; t < 15; ++t) EXPECT_EQ(r.parameters.value(t, 0), c(t, 0));
  // Smoothing: the jump from p's last state (0.5) to q's first (3) is spread.
  EXPECT_GT(r.parameters.value(6, 0), 0.5 + 0.1);
  EXPECT_LT(r.parameters.value(7, 0), 3.0 - 0.1);
}

TEST(Synthesize, GlobalVarianceIsGenerationWithGv) {
  const HmmModelSet set = PreciseModels(0.5);
  const std::vector<LabelledSegment> segments = {{"p", 0, 7}, {"q", 7, 15}, {"p", 15, 24}};
  const SynthesisResult plain = Synthesize(segments, set, CentralPhoneLookup(set), DeltaWindows(), TimeBase(), {"c"});
  const double v_plain = TrajectoryVariance(plain.parameters.values())(0);
  SynthesisOptions options;
  options.global_variance = GlobalVariance();
  options.global_variance->channels = {"c"};
  options.global_variance->mean = Eigen::VectorXd::Constant(1, 1.5 * v_plain);
  options.global_variance->variance = Eigen::VectorXd::Constant(1, 0.01 * v_plain * v_plain);
  const SynthesisResult gv =
      Synthesize(segments, set, CentralPhoneLookup(set), DeltaWindows(), TimeBase(), {"c"}, options);
  const FrameMatrix expected = GenerateParametersWithGv(gv.means, gv.variances, DeltaWindows(), *options.global_variance);
  for (int64_t t = 0; t < 24; ++t) EXPECT_EQ(gv.parameters.value(t, 0), expected(t, 0));
  EXPECT_GT(TrajectoryVariance(gv.parameters.values())(0), 1.3 * v_plain);
  options.global_variance->channels = {"jaw"};
  EXPECT_ERROR_CONTAINS(Synthesize(segments, set, CentralPhoneLookup(set), DeltaWindows(), TimeBase(), {"c"}, options),
                        "the global variance is of channels jaw, expected c");
}

TEST(Synthesize, LookupIsReplaceable) {
  const HmmModelSet set = PreciseModels(1e-10);
  const std::vector<LabelledSegment> segments = {{"anything", 0, 9}};
  const ModelLookup always_q = [&set](const std::string&) { return set.Find("q"); };
  const SynthesisResult r = Synthesize(segments, set, always_q, DeltaWindows(), TimeBase(), {"c"});
  EXPECT_NEAR(r.parameters.value(0, 0), 3.0, 1e-6);
}

TEST(Synthesize, InvalidInputIsNamed) {
  const HmmModelSet set = PreciseModels(0.5);
  const ModelLookup lookup = CentralPhoneLookup(set);
  const DeltaWindows w;
  EXPECT_ERROR_CONTAINS(Synthesize({{"p", 0, 9}, {"zz", 9, 20}, {"a-yy+b", 20, 30}}, set, lookup, w, TimeBase(), {"c"}),
                        "no model for the labels \"zz\", \"a-yy+b\"");
  EXPECT_ERROR_CONTAINS(Synthesize({{"p", 0, 9}, {"q", 9, 11}}, set, lookup, w, TimeBase(), {"c"}),
                        "segment 2 \"q\" has 2 frame(s), expected at least one per state");
  EXPECT_ERROR_CONTAINS(Synthesize({{"p", 0, 9}, {"q", 10, 20}}, set, lookup, w, TimeBase(), {"c"}),
                        "segment 2 \"q\" spans frames [10, 20), expected a non-empty segment beginning at 9");
  EXPECT_ERROR_CONTAINS(Synthesize({{"p", 0, 9}}, set, lookup, w, TimeBase(), {"c", "d"}),
                        "2 channel names, expected 1");
  EXPECT_ERROR_CONTAINS(Synthesize({}, set, lookup, w, TimeBase(), {"c"}), "no segments");
}

TEST(SegmentsFromBoundaries, InvertsTheTierTimeConvention) {
  const TimeBase time_base(100.0, 0.3);
  const std::vector<LabelledSegment> s =
      SegmentsFromBoundaries({0.37, 0.40, 0.455, 0.5}, {"a", "b", "c"}, time_base);
  ASSERT_EQ(s.size(), 3u);
  EXPECT_EQ(s[0].begin_frame, 0);
  EXPECT_EQ(s[0].end_frame, 3);
  EXPECT_EQ(s[1].end_frame, 9);  // 0.455 s -> frame 16 (0.46 s) of the base, 16 - 7
  EXPECT_EQ(s[2].end_frame, 13);
  EXPECT_ERROR_CONTAINS(SegmentsFromBoundaries({0.1, 0.05}, {"a"}, time_base), "boundary 1 is 0.05");
  const std::vector<LabelledSegment> tri = WithTriphoneContext(s);
  EXPECT_EQ(tri[0].label, "x-a+b");
  EXPECT_EQ(tri[1].label, "a-b+c");
  EXPECT_EQ(tri[2].label, "b-c+x");
}

// Exact reference for RepairBoundaries: every active set of the constraints
// x_{k+1} - x_k >= m gives blocks of y_k = x_k - k m that are equal; a free
// block takes the mean of its targets, a block holding a fixed end that end.
// The optimum is the best feasible candidate.
std::vector<double> BruteForceRepair(const std::vector<double>& b, const std::vector<double>& lag, double m,
                                     bool keep_ends) {
  const size_t n = b.size() - 1;
  std::vector<double> z(n + 1);
  for (size_t k = 0; k <= n; ++k) z[k] = b[k] + lag[k] - static_cast<double>(k) * m;
  if (keep_ends) {
    z[0] = b[0];
    z[n] = b[n] - static_cast<double>(n) * m;
  }
  std::vector<double> best_y;
  double best = std::numeric_limits<double>::infinity();
  for (uint64_t mask = 0; mask < (uint64_t{1} << n); ++mask) {  // bit k: y_k == y_{k+1}
    std::vector<double> y(n + 1);
    size_t start = 0;
    for (size_t k = 0; k <= n; ++k) {
      if (k < n && ((mask >> k) & 1)) continue;
      double value = 0;
      bool fixed = false;
      for (size_t i = start; i <= k; ++i) {
        if (keep_ends && (i == 0 || i == n)) {
          if (fixed && value != z[i]) value = std::numeric_limits<double>::quiet_NaN();
          if (!fixed) value = z[i];
          fixed = true;
        }
      }
      if (!fixed) {
        for (size_t i = start; i <= k; ++i) value += z[i];
        value /= static_cast<double>(k - start + 1);
      }
      for (size_t i = start; i <= k; ++i) y[i] = value;
      start = k + 1;
    }
    bool feasible = true;
    double cost = 0;
    for (size_t k = 0; k <= n; ++k) {
      if (std::isnan(y[k]) || (k > 0 && y[k] < y[k - 1] - 1e-12)) feasible = false;
      const double x = y[k] + static_cast<double>(k) * m;
      if (!(keep_ends && (k == 0 || k == n))) cost += (x - b[k] - lag[k]) * (x - b[k] - lag[k]);
    }
    if (feasible && cost < best) {
      best = cost;
      best_y = y;
    }
  }
  std::vector<double> x(n + 1);
  for (size_t k = 0; k <= n; ++k) x[k] = best_y[k] + static_cast<double>(k) * m;
  return x;
}

TEST(RepairBoundaries, HandCases) {
  BoundaryRepairOptions options;
  options.min_segment_s = 0.02;
  // No conflict: acoustic + lag.
  std::vector<double> x = RepairBoundaries({0.0, 0.1, 0.2, 0.3}, {0.0, -0.03, 0.01, 0.0}, options);
  EXPECT_NEAR(x[1], 0.07, 1e-15);
  EXPECT_NEAR(x[2], 0.21, 1e-15);
  // Crossing: targets 0.15 and 0.12 must be >= 0.02 apart; least squares
  // splits the violation: 0.125 and 0.145.
  x = RepairBoundaries({0.0, 0.1, 0.2, 0.3}, {0.0, 0.05, -0.08, 0.0}, options);
  EXPECT_NEAR(x[1], 0.125, 1e-12);
  EXPECT_NEAR(x[2], 0.145, 1e-12);
  EXPECT_EQ(x[0], 0.0);
  EXPECT_EQ(x[3], 0.3);
  // Against a fixed end: target 0.295 for boundary 2 stops at 0.28.
  x = RepairBoundaries({0.0, 0.1, 0.2, 0.3}, {0.0, 0.0, 0.095, 0.0}, options);
  EXPECT_NEAR(x[2], 0.28, 1e-12);
  EXPECT_NEAR(x[1], 0.1, 1e-12);
  // Free ends move too.
  options.keep_ends = false;
  // Targets 0.05 and 0.06 pooled: y = (0.05 + 0.04) / 2, x = 0.045, 0.065.
  x = RepairBoundaries({0.0, 0.1}, {0.05, -0.04}, options);
  EXPECT_NEAR(x[0], 0.045, 1e-12);
  EXPECT_NEAR(x[1], 0.065, 1e-12);
}

TEST(RepairBoundaries, ExactOrderedAndAboveTheMinimum) {
  Rng rng(41);
  for (int trial = 0; trial < 300; ++trial) {
    const size_t n = 1 + rng.UniformInt(7);
    std::vector<double> b = {0.0};
    for (size_t k = 0; k < n; ++k) b.push_back(b.back() + rng.Uniform(0.02, 0.15));
    std::vector<double> lag;
    for (size_t k = 0; k <= n; ++k) lag.push_back(rng.Normal(0.0, 0.06));
    BoundaryRepairOptions options;
    options.min_segment_s = rng.Uniform(0.0, 0.03);
    options.keep_ends = trial % 2 == 0;
    if (options.keep_ends && b[n] - b[0] < static_cast<double>(n) * options.min_segment_s) continue;
    const std::vector<double> x = RepairBoundaries(b, lag, options);
    const std::vector<double> want = BruteForceRepair(b, lag, options.min_segment_s, options.keep_ends);
    ASSERT_EQ(x.size(), n + 1);
    for (size_t k = 0; k <= n; ++k) EXPECT_NEAR(x[k], want[k], 1e-12) << "trial " << trial << " boundary " << k;
    for (size_t k = 1; k <= n; ++k) EXPECT_GE(x[k] - x[k - 1], options.min_segment_s - 1e-12);
    if (options.keep_ends) {
      EXPECT_EQ(x[0], b[0]);
      EXPECT_EQ(x[n], b[n]);
    }
  }
}

TEST(RepairBoundaries, InvalidInputIsNamed) {
  EXPECT_ERROR_CONTAINS(RepairBoundaries({0.0, 0.01}, {0.0, 0.0}, {0.02, true}), "1 segments in 0.01 s");
  EXPECT_ERROR_CONTAINS(RepairBoundaries({0.0, 0.1}, {0.0}), "2 boundaries and 1 lags");
  EXPECT_ERROR_CONTAINS(RepairBoundaries({0.0, 0.1}, {0.0, NAN}), "boundary 1 at 0.1 s with lag nan");
  EXPECT_ERROR_CONTAINS(RepairBoundaries({0.0, 0.1}, {0.0, 0.0}, {-1.0, true}), "min_segment_s must be");
}

}  // namespace
}  // namespace facework
