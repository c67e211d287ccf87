#include "samples/utterance_script.h"

#include <algorithm>
#include <cmath>
#include <set>

#include <gtest/gtest.h>

#include "core/error.h"
#include "core/random.h"

namespace facework {
namespace {

// The first instant in [from_s, to_s] where parameter k crosses `level`
// (either way), linearly interpolated between 1 ms samples; -1 if none.
double Crossing(const UtteranceScript& s, int k, double level, double from_s, double to_s) {
  double t0 = from_s, v0 = s.SpeechAt(t0)[k] - level;
  for (double t1 = from_s + 0.001; t1 <= to_s; t1 += 0.001) {
    const double v1 = s.SpeechAt(t1)[k] - level;
    if ((v0 < 0) != (v1 < 0)) return t0 + v0 / (v0 - v1) * (t1 - t0);
    t0 = t1;
    v0 = v1;
  }
  return -1;
}

TEST(RepairBoundaries, KeepsMinimumGapWithLeastChange) {
  const std::vector<double> b = {0.0, 0.30, 0.25, 0.27, 0.60, 1.0};
  const std::vector<double> r = RepairBoundaries(b, 0.02);
  ASSERT_EQ(r.size(), b.size());
  EXPECT_EQ(r.front(), 0.0);
  EXPECT_EQ(r.back(), 1.0);
  for (size_t i = 1; i < r.size(); ++i) EXPECT_GE(r[i] - r[i - 1], 0.02 - 1e-12);
  // The violators 0.30, 0.25, 0.27 pool around their mean (shifted by the gap).
  EXPECT_NEAR(r[1], (0.30 + (0.25 - 0.02) + (0.27 - 0.04)) / 3.0, 1e-12);
  // Already valid boundaries are left alone.
  const std::vector<double> ok = {0.0, 0.1, 0.2, 0.5};
  EXPECT_EQ(RepairBoundaries(ok, 0.02), ok);
}

TEST(GeneratePhoneString, PlausibleAndDeterministic) {
  const SpeakerModel speaker = SpeakerModel::Default();
  UtteranceOptions options;
  Rng a(3), b(3);
  for (int u = 0; u < 50; ++u) {
    const std::vector<std::string> phones = GeneratePhoneString(&a, options);
    EXPECT_EQ(phones, GeneratePhoneString(&b, options));
    ASSERT_GE(phones.size(), 5u);
    EXPECT_EQ(phones.front(), "_");
    EXPECT_EQ(phones.back(), "_");
    for (size_t i = 0; i < phones.size(); ++i) {
      ASSERT_NE(speaker.Find(phones[i]), nullptr) << phones[i];
      if (i > 0) {
        EXPECT_FALSE(phones[i] == "_" && phones[i - 1] == "_");
      }
    }
  }
}

// The lag is real: lip protrusion for a rounded vowel starts before its
// acoustic onset, by the lag the generator drew for that context, within one
// 100 Hz frame.
TEST(BuildUtterance, RoundingAnticipatesByItsLag) {
  const SpeakerModel speaker = SpeakerModel::Default();
  const LagModel lags = LagModel::Default();
  UtteranceOptions options;
  options.target_noise_sd = 0.0;
  const std::vector<std::string> phones = {"_", "i", "y", "i", "_"};
  const std::vector<double> durations = {0.6, 0.3, 0.3, 0.3, 0.6};
  for (uint64_t seed = 1; seed <= 20; ++seed) {
    const UtteranceScript s = BuildUtterance(phones, speaker, lags, seed, seed + 100, "t", 0.0, options, durations);
    const BoundaryTruth& b = s.boundaries[1];  // i | y
    ASSERT_EQ(b.segment, 2);
    EXPECT_EQ(b.context, "i-y+i");
    // The drawn lag lies in the configured distributions: onset of a
    // rounded vowel plus offset of an unrounded one, plus jitter.
    const double lo = lags.onset(PhoneClass::kRoundedVowel).min_ms + lags.offset(PhoneClass::kUnroundedVowel).min_ms;
    const double hi = lags.onset(PhoneClass::kRoundedVowel).max_ms + lags.offset(PhoneClass::kUnroundedVowel).max_ms;
    EXPECT_GE(b.realised_lag_ms, lo - 4 * lags.occurrence_sd_ms());
    EXPECT_LE(b.realised_lag_ms, hi + 4 * lags.occurrence_sd_ms());
    EXPECT_LT(b.realised_lag_ms, -30.0);
    // Where protrusion crosses midway from the /i/ target to the /y/ one,
    // sampled at 100 Hz as the corpus is: the gestural boundary.
    const double mid = 0.5 * (s.segments[1].target[kLipRounding] + s.segments[2].target[kLipRounding]);
    const double crossing = Crossing(s, kLipRounding, mid, 0.0, 2.0);
    ASSERT_GT(crossing, 0);
    EXPECT_LT(crossing, b.acoustic_s);
    EXPECT_NEAR(crossing, b.gestural_s, 0.003) << "seed " << seed;
  }
}

// A bilabial's lip movement lies within its gestural segment, which is
// shorter than its acoustic one: the closing and the opening cross midway
// at its gestural boundaries, however much heavier its lip weight is than
// the vowels'.
TEST(BuildUtterance, BilabialMovesWithinItsGesturalSegment) {
  const SpeakerModel speaker = SpeakerModel::Default();
  const LagModel lags = LagModel::Default();
  UtteranceOptions options;
  options.target_noise_sd = 0.0;
  const std::vector<std::string> phones = {"_", "a", "p", "a", "_"};
  const std::vector<double> durations = {0.6, 0.2, 0.1, 0.2, 0.6};
  for (uint64_t seed = 1; seed <= 20; ++seed) {
    const UtteranceScript s = BuildUtterance(phones, speaker, lags, seed, seed + 100, "t", 0.0, options, durations);
    const ScriptSegment& p = s.segments[2];
    ASSERT_GT(p.weight[kLowerLip], 2 * s.segments[1].weight[kLowerLip]);
    EXPECT_LT(p.gestural_end_s - p.gestural_start_s, p.acoustic_end_s - p.acoustic_start_s);
    const double centre = 0.5 * (p.gestural_start_s + p.gestural_end_s);
    const double closing =
        Crossing(s, kLowerLip, 0.5 * (s.segments[1].target[kLowerLip] + p.target[kLowerLip]), 0.0, centre);
    const double opening =
        Crossing(s, kLowerLip, 0.5 * (p.target[kLowerLip] + s.segments[3].target[kLowerLip]), centre, 2.0);
    EXPECT_NEAR(closing, p.gestural_start_s, 0.004) << "seed " << seed;
    EXPECT_NEAR(opening, p.gestural_end_s, 0.004) << "seed " << seed;
  }
}

// At every gestural boundary the trajectory is midway between the outgoing
// and the incoming targets, on every parameter they differ on, except where a
// gesture is too short to get there (a segment squeezed to near the minimum
// gestural duration by its neighbours' lags) or where one of the two leaves
// the parameter to its neighbours (a low weight): these are left out.
TEST(BuildUtterance, TrajectoryIsMidwayAtTheGesturalBoundaries) {
  const SpeakerModel speaker = SpeakerModel::Default();
  const LagModel lags = LagModel::Default();
  UtteranceOptions options;
  Rng rng(5);
  int pairs = 0, midway = 0;
  for (int u = 0; u < 100; ++u) {
    const UtteranceScript s =
        BuildUtterance(GeneratePhoneString(&rng, options), speaker, lags, 7, 1000 + u, "t", 0.0, options);
    for (size_t i = 1; i < s.segments.size(); ++i) {
      const ScriptSegment& a = s.segments[i - 1];
      const ScriptSegment& b = s.segments[i];
      const SpeechVector at = s.SpeechAt(b.gestural_start_s);
      for (int k = 0; k < kNumSpeechParams; ++k) {
        EXPECT_LE(b.plateau_start_s[k] - b.gestural_start_s, 3 * b.tau_s + 1e-12);
        EXPECT_GE(a.plateau_end_s[k] - a.gestural_end_s, -3 * a.tau_s - 1e-12);
        const double diff = b.target[k] - a.target[k];
        const double shortest = std::min(a.gestural_end_s - a.gestural_start_s, b.gestural_end_s - b.gestural_start_s);
        const double weakest = std::min(a.weight[k], b.weight[k]);
        if (std::abs(diff) < 0.2 || shortest < 0.05 || weakest < 0.25) continue;
        ++pairs;
        if (std::abs(at[k] - 0.5 * (a.target[k] + b.target[k])) <= 0.01 * std::abs(diff)) ++midway;
      }
    }
  }
  EXPECT_GE(midway, 0.97 * pairs) << midway << " of " << pairs;
}

TEST(BuildUtterance, ContextsShareTheirLag) {
  const SpeakerModel speaker = SpeakerModel::Default();
  const LagModel lags = LagModel::Default();
  UtteranceOptions options;
  const std::vector<std::string> phones = {"_", "p", "a", "t", "u", "p", "a", "t", "u", "_"};
  const UtteranceScript s = BuildUtterance(phones, speaker, lags, 9, 10, "t", 0.0, options);
  // a-t+u occurs twice: same context mean, so drawn lags differ only by jitter.
  EXPECT_EQ(s.boundaries[2].context, "a-t+u");
  EXPECT_EQ(s.boundaries[6].context, "a-t+u");
  EXPECT_NEAR(s.boundaries[2].drawn_lag_ms, s.boundaries[6].drawn_lag_ms, 8 * lags.occurrence_sd_ms());
  // Initial and final gestures expand by 100-300 ms.
  EXPECT_LE(s.boundaries.front().realised_lag_ms, -100 + 4 * lags.occurrence_sd_ms());
  EXPECT_GE(s.boundaries.back().realised_lag_ms, 100 - 4 * lags.occurrence_sd_ms());
  // Gestural segments stay ordered and above the minimum.
  for (const ScriptSegment& seg : s.segments) {
    EXPECT_GE(seg.gestural_end_s - seg.gestural_start_s, lags.min_gestural_ms() / 1000.0 - 1e-9);
  }
  // The trajectory is continuous and finite.
  for (double t = 0; t < s.end_s; t += 0.005) {
    for (const double x : s.SpeechAt(t)) EXPECT_TRUE(std::isfinite(x));
  }
}

TEST(BuildUtterance, InvalidInput) {
  const SpeakerModel speaker = SpeakerModel::Default();
  const LagModel lags = LagModel::Default();
  UtteranceOptions options;
  EXPECT_THROW(BuildUtterance({"_", "q", "_"}, speaker, lags, 1, 1, "t", 0, options), Error);
  EXPECT_THROW(BuildUtterance({"a", "p", "_"}, speaker, lags, 1, 1, "t", 0, options), Error);
  EXPECT_THROW(BuildUtterance({"_", "a", "_"}, speaker, lags, 1, 1, "t", 0, options, std::vector<double>{1, 2}), Error);
  // No room for 5 gestural segments of at least 20 ms in 60 ms.
  EXPECT_THROW(BuildUtterance({"_", "p", "a", "t", "_"}, speaker, lags, 1, 1, "t", 0, options,
                              std::vector<double>{0.01, 0.01, 0.01, 0.02, 0.01}),
               Error);
  options.min_words = 0;
  EXPECT_THROW(options.Check(), Error);
}

TEST(SpeakerModel, MalformedFile) {
  try {
    SpeakerModel::Parse(R"({"format": "facework-virtual-speaker", "format_version": 1, "parameters": ["jaw_open"]})", "s.json");
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("s.json: /parameters"), std::string::npos) << e.what();
  }
  try {
    LagModel::Parse("{\"format\": ", "lags.json");
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("lags.json:1:"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace facework
