#include "capture/subpixel_phase.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "core/error.h"
#include "core/random.h"

namespace facework {
namespace {

// A detector's bias as a function of the true position: a 2-px sine in x
// (chroma blocks) and a 1-px one in y (the pixel grid) [px].
Eigen::Vector2d Bias(const Eigen::Vector2d& p) {
  return Eigen::Vector2d(0.06 * std::sin(M_PI * p.x() + 0.4), 0.03 * std::sin(2 * M_PI * p.y()));
}

TEST(SubpixelPhaseTest, RecoversAPeriodicBiasFromTheDetectedPositionsAlone) {
  Rng rng(5);
  std::vector<Eigen::Vector2d> truth, detected;
  SubpixelPhaseHistogram histogram;
  for (int i = 0; i < 200000; ++i) {
    truth.emplace_back(rng.Uniform(10, 630), rng.Uniform(10, 470));
    detected.push_back(truth.back() + Bias(truth.back()) + Eigen::Vector2d(rng.Normal(0, 0.05), rng.Normal(0, 0.05)));
    histogram.Add(detected.back());
  }
  const SubpixelPhaseCorrection correction = histogram.Equalise();
  ASSERT_FALSE(correction.identity());
  EXPECT_NEAR(correction.MaxAbsOffsetPx(), 0.06, 0.015);
  // The systematic part of the error (its mean per phase bin) is what the
  // correction removes; the noise stays.
  auto binned_bias = [&](bool corrected, int axis) {
    std::vector<double> sum(16, 0.0);
    std::vector<int> count(16, 0);
    for (size_t i = 0; i < truth.size(); ++i) {
      const Eigen::Vector2d p = corrected ? correction.Apply(detected[i]) : detected[i];
      const double phase = truth[i][axis] - 2 * std::floor(truth[i][axis] / 2);
      const int bin = std::min(15, static_cast<int>(phase * 8));
      sum[bin] += p[axis] - truth[i][axis];
      ++count[bin];
    }
    double worst = 0;
    for (int k = 0; k < 16; ++k) worst = std::max(worst, std::abs(sum[k] / count[k]));
    return worst;
  };
  for (int axis = 0; axis < 2; ++axis) {
    const double before = binned_bias(false, axis), after = binned_bias(true, axis);
    EXPECT_GT(before, axis == 0 ? 0.05 : 0.025) << "axis " << axis;
    EXPECT_LT(after, 0.3 * before) << "axis " << axis << ": " << before << " -> " << after;
  }
}

TEST(SubpixelPhaseTest, UnbiasedCentresAreLeftNearlyAlone) {
  Rng rng(9);
  SubpixelPhaseHistogram histogram;
  for (int i = 0; i < 100000; ++i) histogram.Add(Eigen::Vector2d(rng.Uniform(0, 640), rng.Uniform(0, 480)));
  const SubpixelPhaseCorrection correction = histogram.Equalise();
  ASSERT_FALSE(correction.identity());
  EXPECT_LT(correction.MaxAbsOffsetPx(), 0.01);
}

TEST(SubpixelPhaseTest, TooFewCentresOrDisabledGiveTheIdentity) {
  SubpixelPhaseOptions options;
  options.min_samples = 100;
  SubpixelPhaseHistogram few(options);
  for (int i = 0; i < 99; ++i) few.Add(Eigen::Vector2d(0.3 * i, 0.1 * i));
  few.Add(Eigen::Vector2d(std::numeric_limits<double>::quiet_NaN(), 1.0));  // ignored
  EXPECT_EQ(few.count(), 99);
  EXPECT_TRUE(few.Equalise().identity());
  few.Add(Eigen::Vector2d(1.0, 1.0));
  EXPECT_FALSE(few.Equalise().identity());
  options.enabled = false;
  SubpixelPhaseHistogram off(options);
  for (int i = 0; i < 1000; ++i) off.Add(Eigen::Vector2d(0.01 * i, 0.01 * i));
  EXPECT_TRUE(off.Equalise().identity());
  const Eigen::Vector2d p(12.25, 7.5);
  EXPECT_EQ(SubpixelPhaseCorrection().Apply(p), p);
}

TEST(SubpixelPhaseTest, MergedHistogramsEqualOneOverAllCentres) {
  Rng rng(3);
  SubpixelPhaseHistogram all, first, second;
  for (int i = 0; i < 5000; ++i) {
    const Eigen::Vector2d p(rng.Uniform(0, 100), rng.Uniform(0, 100));
    all.Add(p);
    (i % 3 == 0 ? first : second).Add(p);
  }
  first.Merge(second);
  EXPECT_EQ(first.count(), all.count());
  EXPECT_EQ(first.Equalise().offsets_px(), all.Equalise().offsets_px());
}

// Beads seen over frames: each at its own rest position, moving by
// `travel_px` (a slow sinusoid), detected with the bias above and noise.
void AddBeads(int num_beads, double travel_px, uint64_t seed, SubpixelPhaseHistogram* even,
              SubpixelPhaseHistogram* odd) {
  Rng rng(seed);
  for (int b = 0; b < num_beads; ++b) {
    const Eigen::Vector2d rest(rng.Uniform(100, 500), rng.Uniform(100, 400));
    const double phase = rng.Uniform(0, 2 * M_PI);
    for (int f = 0; f < 500; ++f) {
      const Eigen::Vector2d p = rest + travel_px * std::sin(0.01 * f + phase) * Eigen::Vector2d(0.8, 0.6);
      const Eigen::Vector2d d = p + Bias(p) + Eigen::Vector2d(rng.Normal(0, 0.02), rng.Normal(0, 0.02));
      (b % 2 == 0 ? even : odd)->Add(d);
    }
  }
}

TEST(SubpixelPhaseTest, BeadsMovingOverPixelsGiveAReliableCorrection) {
  SubpixelPhaseHistogram even, odd;
  AddBeads(120, 4.0, 11, &even, &odd);
  const SubpixelPhaseEstimate e = EstimateSubpixelPhase(even, odd);
  EXPECT_TRUE(e.applied) << e.signal_px << " against " << e.noise_px;
  EXPECT_GT(e.signal_px, 3 * e.noise_px);
  EXPECT_EQ(e.samples, 120 * 500);
  // Close to the true correction, minus the bias, at the bins' centres.
  for (int i = 0; i < 16; ++i) {
    const double x = (i + 0.5) / 8.0;  // detected phase ~ true phase
    EXPECT_NEAR(e.correction.Apply(Eigen::Vector2d(x, 0.5)).x() - x, -Bias(Eigen::Vector2d(x, 0.5)).x(), 0.025)
        << "bin " << i;
  }
}

TEST(SubpixelPhaseTest, BeadsThatHardlyMoveGiveNoCorrection) {
  // 30 beads that stay within a tenth of a pixel: their phases are spikes,
  // not a distribution, and equalising them would shift each bead.
  SubpixelPhaseHistogram even, odd;
  AddBeads(30, 0.05, 13, &even, &odd);
  SubpixelPhaseHistogram both = even;
  both.Merge(odd);
  EXPECT_GT(both.Equalise().MaxAbsOffsetPx(), 0.05);  // what equalisation alone would do
  const SubpixelPhaseEstimate e = EstimateSubpixelPhase(even, odd);
  EXPECT_FALSE(e.applied) << e.signal_px << " against " << e.noise_px;
  EXPECT_TRUE(e.correction.identity());
  // Too few centres in one half: not applied either.
  SubpixelPhaseHistogram none;
  EXPECT_FALSE(EstimateSubpixelPhase(both, none).applied);
}

TEST(SubpixelPhaseTest, AColourWithoutItsOwnCorrectionTakesTheCamerasOne) {
  // Colour 0: many moving beads; colour 1: a few nearly still ones.
  std::vector<SubpixelPhaseHistogram> halves(4);
  AddBeads(120, 4.0, 11, &halves[0], &halves[1]);
  AddBeads(30, 0.05, 13, &halves[2], &halves[3]);
  const std::vector<SubpixelPhaseEstimate> e = EstimateSubpixelPhasePerColour(halves);
  ASSERT_EQ(e.size(), 2u);
  EXPECT_EQ(e[0].source, "colour");
  EXPECT_EQ(e[0].correction.offsets_px(), EstimateSubpixelPhase(halves[0], halves[1]).correction.offsets_px());
  EXPECT_EQ(e[1].source, "camera");
  EXPECT_TRUE(e[1].applied);
  EXPECT_EQ(e[1].samples, 150 * 500);
  // Neither reliable: none.
  std::vector<SubpixelPhaseHistogram> still(2);
  AddBeads(30, 0.05, 13, &still[0], &still[1]);
  const std::vector<SubpixelPhaseEstimate> none = EstimateSubpixelPhasePerColour(still);
  EXPECT_EQ(none[0].source, "");
  EXPECT_TRUE(none[0].correction.identity());
}

TEST(SubpixelPhaseTest, CorrectionIsPeriodicAndLinearBetweenBinCentres) {
  std::vector<double> x = {0.04, 0.0, -0.04, 0.0}, y = {0.0, 0.0, 0.0, 0.0};
  const SubpixelPhaseCorrection c(2.0, {x, y});
  // Bin centres at 0.25, 0.75, 1.25, 1.75 px.
  EXPECT_NEAR(c.Apply(Eigen::Vector2d(10.25, 3.0)).x(), 10.25 + 0.04, 1e-12);
  EXPECT_NEAR(c.Apply(Eigen::Vector2d(10.5, 3.0)).x(), 10.5 + 0.02, 1e-12);
  EXPECT_NEAR(c.Apply(Eigen::Vector2d(11.25, 3.0)).x(), 11.25 - 0.04, 1e-12);
  // Between the last centre (1.75) and the next period's first (2.25).
  EXPECT_NEAR(c.Apply(Eigen::Vector2d(12.0, 3.0)).x(), 12.0 + 0.02, 1e-12);
  EXPECT_NEAR(c.Apply(Eigen::Vector2d(0.0, 3.0)).x(), 0.0 + 0.02, 1e-12);
  EXPECT_DOUBLE_EQ(c.Apply(Eigen::Vector2d(10.25, 3.0)).y(), 3.0);
  EXPECT_DOUBLE_EQ(c.MaxAbsOffsetPx(), 0.04);
}

TEST(SubpixelPhaseTest, BadValuesAreNamed) {
  EXPECT_THROW(SubpixelPhaseCorrection(0.0, {}), Error);
  EXPECT_THROW(SubpixelPhaseCorrection(2.0, {std::vector<double>(4, 0.0), std::vector<double>(5, 0.0)}), Error);
  EXPECT_THROW(SubpixelPhaseCorrection(2.0, {std::vector<double>(3, 0.0), std::vector<double>(3, 0.0)}), Error);
  std::vector<double> bad(4, 0.0);
  bad[2] = std::numeric_limits<double>::infinity();
  EXPECT_THROW(SubpixelPhaseCorrection(2.0, {bad, std::vector<double>(4, 0.0)}), Error);
  SubpixelPhaseOptions options;
  options.bins = 3;
  try {
    options.Check();
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("bins"), std::string::npos);
  }
  options = {};
  options.period_px = -1;
  EXPECT_THROW(options.Check(), Error);
}

}  // namespace
}  // namespace facework
