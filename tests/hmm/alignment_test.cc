#include "hmm/alignment.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <functional>
#include <limits>
#include <string>
#include <vector>

#include "hmm/forward_backward.h"
#include "segmentation/textgrid_io.h"
#include "tests/hmm/sampled_hmm.h"
#include "tests/hmm/test_util.h"

namespace facework {
namespace {

using testing_hmm::SampledUtterance;
using testing_hmm::Sample;
using testing_hmm::TrueModels;

// log P(O, path) of an alignment recomputed from scratch: entry, self and
// forward arcs, exits, and log b at valid frames.
double PathLogLikelihood(const HmmModelSet& set, const TrainingUtterance& u, const Alignment& alignment) {
  const HmmEvaluator evaluator(set);
  double sum = 0;
  int previous_segment = -1;
  int previous_state = -1;
  for (const AlignedState& s : alignment.states) {
    const HmmModelSet::Model& model = *set.Find(alignment.segments[static_cast<size_t>(s.segment)].label);
    const Eigen::MatrixXd& a = set.transitions[static_cast<size_t>(model.transition_id)];
    if (s.segment != previous_segment) {
      if (previous_segment >= 0) {
        const HmmModelSet::Model& prev = *set.Find(alignment.segments[static_cast<size_t>(previous_segment)].label);
        const Eigen::MatrixXd& pa = set.transitions[static_cast<size_t>(prev.transition_id)];
        sum += std::log(pa(previous_state + 1, prev.num_states() + 1));
      }
      sum += std::log(a(0, s.state + 1));
    } else {
      sum += std::log(a(previous_state + 1, s.state + 1));
    }
    sum += static_cast<double>(s.num_frames() - 1) * std::log(a(s.state + 1, s.state + 1));
    for (int64_t t = s.begin_frame; t < s.end_frame; ++t) {
      if (u.valid[static_cast<size_t>(t)] == 0) continue;
      sum += evaluator.LogDensity(model.state_ids[static_cast<size_t>(s.state)], u.features.row(t).transpose());
    }
    previous_segment = s.segment;
    previous_state = s.state;
  }
  const HmmModelSet::Model& last = *set.Find(alignment.segments.back().label);
  sum += std::log(set.transitions[static_cast<size_t>(last.transition_id)](previous_state + 1, last.num_states() + 1));
  return sum;
}

// Structural checks: segments tile [0, T) in label order, states tile the
// segments, minima hold.
void ExpectWellFormed(const TrainingUtterance& u, const Alignment& alignment, const AlignmentOptions& options) {
  ASSERT_EQ(alignment.segments.size(), u.segments.size());
  int64_t t = 0;
  for (size_t k = 0; k < alignment.segments.size(); ++k) {
    EXPECT_EQ(alignment.segments[k].label, u.segments[k].label);
    EXPECT_EQ(alignment.segments[k].begin_frame, t);
    EXPECT_GE(alignment.segments[k].num_frames(), options.min_segment_frames) << u.id << " segment " << k;
    t = alignment.segments[k].end_frame;
  }
  EXPECT_EQ(t, u.num_frames());
  t = 0;
  for (const AlignedState& s : alignment.states) {
    EXPECT_EQ(s.begin_frame, t);
    EXPECT_GE(s.num_frames(), options.min_state_frames) << u.id;
    const LabelledSegment& segment = alignment.segments[static_cast<size_t>(s.segment)];
    EXPECT_GE(s.begin_frame, segment.begin_frame);
    EXPECT_LE(s.end_frame, segment.end_frame);
    t = s.end_frame;
  }
  EXPECT_EQ(t, u.num_frames());
}

std::vector<ModelOccurrence> FreeOccurrences(const HmmModelSet& set, const TrainingUtterance& u) {
  std::vector<ModelOccurrence> occurrences;
  for (const LabelledSegment& s : u.segments) occurrences.push_back({set.FindIndex(s.label), 0, u.num_frames()});
  return occurrences;
}

TEST(AlignFree, EqualsPlainViterbiWithoutMinima) {
  const HmmModelSet set = TrueModels();
  const HmmEvaluator evaluator(set);
  AlignmentOptions options;
  options.min_segment_frames = 1;
  for (const SampledUtterance& s : Sample(set, 10, 6, 21)) {
    const TrainingUtterance& u = s.utterance;
    const Alignment a = AlignFree(evaluator, u, options);
    const std::optional<StatePath> path =
        evaluator.Viterbi(u.features, u.valid, 0, u.num_frames(), FreeOccurrences(set, u));
    ASSERT_TRUE(path.has_value());
    EXPECT_NEAR(a.log_likelihood, path->log_likelihood, 1e-9 * std::abs(path->log_likelihood));
    for (const AlignedState& st : a.states) {
      for (int64_t t = st.begin_frame; t < st.end_frame; ++t) {
        EXPECT_EQ(path->occurrence[static_cast<size_t>(t)], st.segment) << u.id << " frame " << t;
        EXPECT_EQ(path->state[static_cast<size_t>(t)], st.state) << u.id << " frame " << t;
      }
    }
    EXPECT_NEAR(a.log_likelihood, PathLogLikelihood(set, u, a), 1e-9 * std::abs(a.log_likelihood));
    ExpectWellFormed(u, a, options);
  }
}

TEST(AlignFree, RecoversTheTrueBoundaries) {
  const HmmModelSet set = TrueModels();
  const HmmEvaluator evaluator(set);
  int64_t count = 0, within_two = 0, state_count = 0, state_within_two = 0;
  double sum_abs = 0;
  for (const SampledUtterance& s : Sample(set, 30, 8, 22)) {
    const TrainingUtterance& u = s.utterance;
    const Alignment a = AlignFree(evaluator, u);
    ExpectWellFormed(u, a, AlignmentOptions());
    for (size_t k = 1; k < u.segments.size(); ++k) {
      const int64_t error = a.segments[k].begin_frame - u.segments[k].begin_frame;
      sum_abs += static_cast<double>(std::abs(error));
      within_two += std::abs(error) <= 2 ? 1 : 0;
      ++count;
    }
    ASSERT_EQ(a.states.size(), s.state_begin.size());
    for (size_t i = 0; i < a.states.size(); ++i) {
      state_within_two += std::abs(a.states[i].begin_frame - s.state_begin[i]) <= 2 ? 1 : 0;
      ++state_count;
    }
  }
  EXPECT_LT(sum_abs / static_cast<double>(count), 0.5);
  EXPECT_GE(static_cast<double>(within_two) / static_cast<double>(count), 0.97);
  EXPECT_GE(static_cast<double>(state_within_two) / static_cast<double>(state_count), 0.9);
}

// The free optimum under minima is the best constrained alignment over all
// boundary placements that obey them (brute force on a short utterance).
TEST(AlignFree, MinimumDurationsAreExact) {
  const HmmModelSet set = TrueModels();
  const HmmEvaluator evaluator(set);
  // "_ a _" with a short "a" (4 frames: 1 + 1 + 2), which the minima forbid.
  TrainingUtterance u;
  u.id = "short_a";
  const std::vector<std::pair<int, int>> path = {{0, 0}, {0, 0}, {0, 1}, {0, 1}, {0, 2}, {0, 2}, {1, 0},
                                                 {1, 1}, {1, 2}, {1, 2}, {0, 0}, {0, 0}, {0, 1}, {0, 1},
                                                 {0, 2}, {0, 2}, {0, 2}, {0, 2}};
  u.features.resize(static_cast<int64_t>(path.size()), 2);
  for (size_t t = 0; t < path.size(); ++t) {
    const HmmModelSet::Model& m = set.models[static_cast<size_t>(path[t].first)];
    u.features.row(static_cast<int64_t>(t)) =
        set.states[static_cast<size_t>(m.state_ids[static_cast<size_t>(path[t].second)])].mean.transpose();
  }
  u.valid.assign(path.size(), 1);
  u.segments = {{"_", 0, 6}, {"a", 6, 10}, {"_", 10, 18}};

  AlignmentOptions loose;
  loose.min_segment_frames = 1;
  const Alignment unconstrained = AlignFree(evaluator, u, loose);
  EXPECT_EQ(unconstrained.segments[1].num_frames(), 4);  // the data's own boundaries
  EXPECT_EQ(unconstrained.states[4].num_frames(), 1);

  for (const auto& [min_state, min_segment] : std::vector<std::pair<int, int>>{{2, 1}, {1, 6}, {2, 6}}) {
    AlignmentOptions options;
    options.min_state_frames = min_state;
    options.min_segment_frames = min_segment;
    const Alignment a = AlignFree(evaluator, u, options);
    ExpectWellFormed(u, a, options);
    EXPECT_NEAR(a.log_likelihood, PathLogLikelihood(set, u, a), 1e-9 * std::abs(a.log_likelihood));
    double best = -std::numeric_limits<double>::infinity();
    for (int64_t b1 = 1; b1 < 18; ++b1) {
      for (int64_t b2 = b1 + 1; b2 < 18; ++b2) {
        TrainingUtterance pinned = u;
        pinned.segments = {{"_", 0, b1}, {"a", b1, b2}, {"_", b2, 18}};
        try {
          best = std::max(best, AlignInSegments(evaluator, pinned, options).log_likelihood);
        } catch (const Error&) {  // a segment too short for the minima
        }
      }
    }
    EXPECT_NEAR(a.log_likelihood, best, 1e-9 * std::abs(best)) << min_state << " " << min_segment;
    EXPECT_LT(a.log_likelihood, unconstrained.log_likelihood);
  }
}

// HSMM alignment: with the duration Gaussians of the sampling models it finds
// the true boundaries as well as the Viterbi alignment does.
TEST(AlignFreeWithDurations, RecoversTheTrueBoundaries) {
  const HmmModelSet set = TrueModels();
  const HmmEvaluator evaluator(set);
  int64_t count = 0, within_two = 0;
  double sum_abs = 0;
  for (const SampledUtterance& s : Sample(set, 30, 8, 22)) {
    const TrainingUtterance& u = s.utterance;
    const Alignment a = AlignFreeWithDurations(evaluator, u);
    ExpectWellFormed(u, a, AlignmentOptions());
    ASSERT_EQ(a.states.size(), 3 * u.segments.size());  // every state once, in order
    for (size_t i = 0; i < a.states.size(); ++i) {
      EXPECT_EQ(a.states[i].segment, static_cast<int>(i / 3));
      EXPECT_EQ(a.states[i].state, static_cast<int>(i % 3));
    }
    for (size_t k = 1; k < u.segments.size(); ++k) {
      const int64_t error = a.segments[k].begin_frame - u.segments[k].begin_frame;
      sum_abs += static_cast<double>(std::abs(error));
      within_two += std::abs(error) <= 2 ? 1 : 0;
      ++count;
    }
  }
  EXPECT_LT(sum_abs / static_cast<double>(count), 0.6);
  EXPECT_GE(static_cast<double>(within_two) / static_cast<double>(count), 0.95);
}

// The HSMM optimum is the best of all state-duration assignments (brute force
// over every way of cutting a short utterance into its 6 states).
TEST(AlignFreeWithDurations, IsExactAgainstEnumeration) {
  const HmmModelSet set = TrueModels();
  const HmmEvaluator evaluator(set);
  const std::vector<SampledUtterance> sampled = Sample(set, 1, 2, 5);
  TrainingUtterance u = sampled[0].utterance;
  u.segments = {{u.segments[0].label, 0, 5}, {u.segments[1].label, 5, 12}};
  u.features.conservativeResize(12, u.features.cols());
  u.valid.assign(12, 1);
  u.valid[7] = 0;  // a masked frame emits nothing
  std::vector<int> ids;
  std::vector<DurationGaussian> durations;
  for (const LabelledSegment& g : u.segments) {
    const HmmModelSet::Model& m = *set.Find(g.label);
    for (int j = 0; j < 3; ++j) {
      ids.push_back(m.state_ids[static_cast<size_t>(j)]);
      durations.push_back(m.durations[static_cast<size_t>(j)]);
    }
  }
  double best = -std::numeric_limits<double>::infinity();
  std::vector<int> cut(7, 0), best_cut;
  // Cut points 0 = c0 < c1 < ... < c6 = 12.
  cut[6] = 12;
  const std::function<void(int)> visit = [&](int s) {
    if (s == 6) {
      double score = 0;
      for (int j = 0; j < 6; ++j) {
        const double d = cut[j + 1] - cut[j], m = durations[j].mean_frames, v = durations[j].variance_frames;
        score += -0.5 * std::log(2 * M_PI * v) - 0.5 * (d - m) * (d - m) / v;
        for (int t = cut[j]; t < cut[j + 1]; ++t) {
          if (u.valid[static_cast<size_t>(t)]) score += evaluator.LogDensity(ids[j], u.features.row(t).transpose());
        }
      }
      if (score > best) best = score, best_cut = cut;
      return;
    }
    for (int c = cut[s - 1] + 1; c <= 12 - (6 - s); ++c) {
      cut[s] = c;
      visit(s + 1);
    }
  };
  visit(1);
  AlignmentOptions options;
  options.min_segment_frames = 1;
  const Alignment a = AlignFreeWithDurations(evaluator, u, options);
  EXPECT_NEAR(a.log_likelihood, best, 1e-9 * std::abs(best));
  ASSERT_EQ(a.states.size(), 6u);
  for (int j = 0; j < 6; ++j) EXPECT_EQ(a.states[static_cast<size_t>(j)].begin_frame, best_cut[static_cast<size_t>(j)]);
}

TEST(AlignFreeWithDurations, InvalidInputIsNamed) {
  HmmModelSet set = TrueModels();
  const std::vector<SampledUtterance> sampled = Sample(set, 2, 4, 9);
  TrainingUtterance tiny = sampled[0].utterance;
  tiny.features.conservativeResize(5, tiny.features.cols());
  tiny.valid.resize(5);
  tiny.segments = {{"_", 0, 2}, {"a", 2, 5}};  // 6 states need 6 frames
  EXPECT_ERROR_CONTAINS(AlignFreeWithDurations(HmmEvaluator(set), tiny), "too few");
  const AlignmentBatch batch = AlignUtterances(HmmEvaluator(set), {sampled[0].utterance, tiny, sampled[1].utterance},
                                               AlignmentMode::kFreeWithDurations);
  EXPECT_TRUE(batch.alignments[0] && batch.alignments[2] && !batch.alignments[1]);
  EXPECT_EQ(batch.warnings.size(), 1u);
  for (HmmModelSet::Model& m : set.models) {
    if (m.name == "a") m.durations.clear();
  }
  EXPECT_ERROR_CONTAINS(AlignFreeWithDurations(HmmEvaluator(set), sampled[0].utterance),
                        "model \"a\" has no state durations");
}

TEST(AlignInSegments, StaysInsideTheSegmentsAndIsViterbiPerSegment) {
  const HmmModelSet set = TrueModels();
  const HmmEvaluator evaluator(set);
  for (const SampledUtterance& s : Sample(set, 8, 6, 23)) {
    const TrainingUtterance& u = s.utterance;
    const Alignment a = AlignInSegments(evaluator, u, AlignmentOptions());
    ExpectWellFormed(u, a, AlignmentOptions());
    double sum = 0;
    for (size_t k = 0; k < u.segments.size(); ++k) {
      EXPECT_EQ(a.segments[k].begin_frame, u.segments[k].begin_frame);
      EXPECT_EQ(a.segments[k].end_frame, u.segments[k].end_frame);
      const LabelledSegment& g = u.segments[k];
      const std::optional<StatePath> p = evaluator.Viterbi(u.features, u.valid, g.begin_frame, g.end_frame,
                                                           {{set.FindIndex(g.label), 0, g.num_frames()}});
      ASSERT_TRUE(p.has_value());
      sum += p->log_likelihood;
    }
    // Per-segment Viterbi scores: the composite's exit-entry arcs are the
    // segments' exit and entry arcs, so the sums agree.
    EXPECT_NEAR(a.log_likelihood, sum, 1e-9 * std::abs(sum));
  }
}

TEST(AlignFree, MaskedFramesHaveNoObservation) {
  const HmmModelSet set = TrueModels();
  const HmmEvaluator evaluator(set);
  TrainingUtterance u = Sample(set, 1, 6, 24).front().utterance;
  for (int64_t t = 10; t < 20; ++t) {
    u.valid[static_cast<size_t>(t)] = 0;
    u.features.row(t).setConstant(std::numeric_limits<double>::quiet_NaN());
  }
  const Alignment a = AlignFree(evaluator, u);
  ExpectWellFormed(u, a, AlignmentOptions());
  EXPECT_TRUE(std::isfinite(a.log_likelihood));
  EXPECT_NEAR(a.log_likelihood, PathLogLikelihood(set, u, a), 1e-9 * std::abs(a.log_likelihood));
}

TEST(AlignmentTiers, RoundTripThroughTextGridAndFrameRounding) {
  const HmmModelSet set = TrueModels();
  const HmmEvaluator evaluator(set);
  const TrainingUtterance u = Sample(set, 1, 5, 25).front().utterance;
  const Alignment a = AlignFree(evaluator, u);
  // The utterance sits at frames 7.. of a trajectory at 100 Hz starting at 0.3 s.
  const int64_t offset = 7;
  Trajectory trajectory(TimeBase(100.0, 0.3), {"x", "y"}, u.num_frames() + offset + 3);
  for (int64_t t = 0; t < trajectory.num_frames(); ++t) trajectory.SetFrame(t, Eigen::Vector2d(0.1 * t, 1.0));
  const TimeBase time_base(100.0, trajectory.time_base().SecondsAt(offset));
  const TierDocument doc = AlignmentTiers(a, time_base);
  ASSERT_EQ(doc.num_tiers(), 2u);
  const IntervalTier& phones = doc.interval_tier(0);
  const IntervalTier& states = doc.interval_tier(1);
  EXPECT_EQ(phones.name(), "phones");
  EXPECT_EQ(states.size(), a.states.size());
  EXPECT_EQ(states[0].label, "_[2]");
  EXPECT_DOUBLE_EQ(phones.start_s(), 0.3 + 0.07);
  EXPECT_DOUBLE_EQ(phones.end_s(), 0.3 + 0.07 + 0.01 * static_cast<double>(u.num_frames()));

  const TierDocument read = ParseTextGrid(FormatTextGrid(doc, TextGridFormat::kLong), "aligned.TextGrid");
  EXPECT_TRUE(read == doc);
  // Back to frames by the training rounding: the aligned frames exactly.
  const TimeBase recovered = UtteranceTimeBase(trajectory, *read.FindIntervalTier("phones"));
  EXPECT_NEAR(recovered.offset_s(), time_base.offset_s(), 1e-12);
  const TrainingUtterance back =
      MakeTrainingUtterance("back", trajectory, *read.FindIntervalTier("phones"), DeltaWindows());
  ASSERT_EQ(back.segments.size(), a.segments.size());
  for (size_t k = 0; k < a.segments.size(); ++k) {
    EXPECT_EQ(back.segments[k].begin_frame, a.segments[k].begin_frame);
    EXPECT_EQ(back.segments[k].end_frame, a.segments[k].end_frame);
  }
  EXPECT_ERROR_CONTAINS(AlignmentTiers(a, time_base, "x", "x"), "two different");
}

TEST(Alignment, InvalidInputIsNamed) {
  const HmmModelSet set = TrueModels();
  const HmmEvaluator evaluator(set);
  std::vector<TrainingUtterance> batch;
  for (const SampledUtterance& s : Sample(set, 3, 4, 26)) batch.push_back(s.utterance);
  // Too short: 8 frames for "_ a _" needs 3 x 3 = 9 frames.
  TrainingUtterance tiny;
  tiny.id = "tiny";
  tiny.features = FrameMatrix::Zero(8, 2);
  tiny.valid.assign(8, 1);
  tiny.segments = {{"_", 0, 3}, {"a", 3, 5}, {"_", 5, 8}};
  EXPECT_ERROR_CONTAINS(AlignFree(evaluator, tiny), "utterance \"tiny\": 8 frames are too few for its 3 labels");
  EXPECT_ERROR_CONTAINS(AlignFree(evaluator, tiny), "expected at least 9");
  EXPECT_ERROR_CONTAINS(AlignInSegments(evaluator, tiny), "segment 2 \"a\" has 2 frame(s), expected at least 3");
  AlignmentOptions wide;
  wide.min_segment_frames = 5;
  EXPECT_ERROR_CONTAINS(AlignInSegments(evaluator, tiny, wide), "segment 1 \"_\" has 3 frame(s), expected at least 5");
  wide.min_state_frames = 0;
  EXPECT_ERROR_CONTAINS(AlignFree(evaluator, tiny, wide), "min_state_frames must be >= 1, got 0");

  batch.insert(batch.begin() + 1, tiny);
  const AlignmentBatch result = AlignUtterances(evaluator, batch, AlignmentMode::kFree);
  ASSERT_EQ(result.alignments.size(), 4u);
  EXPECT_TRUE(result.alignments[0].has_value());
  EXPECT_FALSE(result.alignments[1].has_value());
  EXPECT_TRUE(result.alignments[3].has_value());
  ASSERT_EQ(result.warnings.size(), 1u);
  EXPECT_NE(result.warnings[0].find("\"tiny\""), std::string::npos) << result.warnings[0];
  EXPECT_NE(result.warnings[0].find("skipped"), std::string::npos) << result.warnings[0];
  EXPECT_ERROR_CONTAINS(AlignUtterances(evaluator, {tiny}, AlignmentMode::kFree), "none of the 1 utterances");

  TrainingUtterance unknown = batch[0];
  unknown.segments[1].label = "zz";
  unknown.segments[2].label = "yy";
  EXPECT_ERROR_CONTAINS(AlignFree(evaluator, unknown), "no model for the labels \"zz\", \"yy\"");
  EXPECT_ERROR_CONTAINS(AlignUtterances(evaluator, {batch[0], unknown}, AlignmentMode::kInSegments),
                        "no model for the labels \"zz\", \"yy\"");
}

TEST(Alignment, BatchIsIndependentOfThreads) {
  const HmmModelSet set = TrueModels();
  const HmmEvaluator evaluator(set);
  std::vector<TrainingUtterance> batch;
  for (const SampledUtterance& s : Sample(set, 6, 6, 27)) batch.push_back(s.utterance);
  AlignmentOptions two;
  two.num_threads = 2;
  const AlignmentBatch a = AlignUtterances(evaluator, batch, AlignmentMode::kFree);
  const AlignmentBatch b = AlignUtterances(evaluator, batch, AlignmentMode::kFree, two);
  for (size_t u = 0; u < batch.size(); ++u) {
    ASSERT_TRUE(a.alignments[u] && b.alignments[u]);
    EXPECT_EQ(a.alignments[u]->log_likelihood, b.alignments[u]->log_likelihood);
    EXPECT_EQ(a.alignments[u]->states.size(), b.alignments[u]->states.size());
  }
}

TEST(MinimumStatesOnPath, SkipsShortenThePath) {
  HmmModelSet set = TrueModels();
  EXPECT_EQ(MinimumStatesOnPath(set, 0), 3);
  set.transitions[0](1, 3) = 0.1;  // skip from state 1 to 3
  set.transitions[0](1, 2) = 0.1;
  EXPECT_EQ(MinimumStatesOnPath(set, 0), 2);
}

}  // namespace
}  // namespace facework
