#include "hmm/hmm_training.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <string>
#include <utility>
#include <vector>

#include "hmm/forward_backward.h"
#include "hmm/htk_mmf_io.h"
#include "tests/hmm/sampled_hmm.h"
#include "tests/hmm/test_util.h"

namespace facework {
namespace {

using testing_hmm::TrueModels;

// Utterances sampled from set (testing_hmm::Sample), their labels the true
// phone boundaries.
std::vector<TrainingUtterance> Sample(const HmmModelSet& set, int num_utterances, int phones_per_utterance,
                                      uint64_t seed) {
  std::vector<TrainingUtterance> utterances;
  for (testing_hmm::SampledUtterance& s : testing_hmm::Sample(set, num_utterances, phones_per_utterance, seed)) {
    utterances.push_back(std::move(s.utterance));
  }
  return utterances;
}

HmmTrainingOptions Options() {
  HmmTrainingOptions options;
  options.max_iterations = 5;
  options.convergence_threshold = 0.0;
  return options;
}

// InitializeModels, ReestimateInSegments and ReestimateEmbedded in turn.
HmmModelSet TrainAll(const std::vector<TrainingUtterance>& data, const HmmTrainingOptions& options,
                     std::vector<TrainingSummary>* summaries = nullptr) {
  HmmModelSet set;
  TrainingSummary a = InitializeModels(data, {"_", "a", "b"}, options, &set);
  TrainingSummary b = ReestimateInSegments(data, options, &set);
  TrainingSummary c = ReestimateEmbedded(data, options, &set);
  if (summaries != nullptr) *summaries = {a, b, c};
  return set;
}

TEST(HmmTraining, RecoversTheGeneratingModels) {
  const HmmModelSet truth = TrueModels();
  const std::vector<TrainingUtterance> data = Sample(truth, 80, 8, 11);
  const HmmModelSet set = TrainAll(data, Options());
  for (size_t m = 0; m < truth.models.size(); ++m) {
    const HmmModelSet::Model& want = truth.models[m];
    const HmmModelSet::Model* got = set.Find(want.name);
    ASSERT_NE(got, nullptr);
    for (int j = 0; j < 3; ++j) {
      const DiagonalGaussian& g = set.states[static_cast<size_t>(got->state_ids[static_cast<size_t>(j)])];
      const DiagonalGaussian& w = truth.states[static_cast<size_t>(want.state_ids[static_cast<size_t>(j)])];
      for (int d = 0; d < 2; ++d) {
        EXPECT_NEAR(g.mean[d], w.mean[d], 0.06) << want.name << " state " << j << " dim " << d;
        EXPECT_NEAR(g.variance[d] / w.variance[d], 1.0, 0.15) << want.name << " state " << j << " dim " << d;
      }
    }
    const Eigen::MatrixXd& a = set.transitions[static_cast<size_t>(got->transition_id)];
    const Eigen::MatrixXd& b = truth.transitions[static_cast<size_t>(want.transition_id)];
    EXPECT_LT((a - b).cwiseAbs().maxCoeff(), 0.04) << want.name << "\n" << a;
    // Durations: geometric with p = a_jj: mean 1 / (1 - p), variance p / (1 - p)^2.
    ASSERT_EQ(got->durations.size(), 3u);
    for (int j = 0; j < 3; ++j) {
      const double p = b(j + 1, j + 1);
      EXPECT_NEAR(got->durations[static_cast<size_t>(j)].mean_frames, 1.0 / (1.0 - p), 0.1 / (1.0 - p))
          << want.name << " state " << j;
      EXPECT_NEAR(got->durations[static_cast<size_t>(j)].variance_frames / (p / ((1 - p) * (1 - p))), 1.0, 0.35)
          << want.name << " state " << j;
    }
  }
}

TEST(HmmTraining, LogLikelihoodNeverDecreases) {
  const std::vector<TrainingUtterance> data = Sample(TrueModels(), 30, 6, 12);
  HmmTrainingOptions options = Options();
  options.max_iterations = 8;
  std::vector<TrainingSummary> summaries;
  TrainAll(data, options, &summaries);
  for (size_t s = 1; s < summaries.size(); ++s) {  // Baum-Welch stages
    const std::vector<TrainingIteration>& it = summaries[s].iterations;
    ASSERT_EQ(it.size(), 8u);
    for (size_t i = 1; i < it.size(); ++i) {
      EXPECT_GE(it[i].log_likelihood_per_frame, it[i - 1].log_likelihood_per_frame - 1e-12)
          << it[i].stage << " iteration " << it[i].iteration;
    }
  }
  // Free boundaries explain the data at least as well as the labelled ones.
  EXPECT_GE(summaries[2].iterations.front().log_likelihood_per_frame,
            summaries[1].iterations.back().log_likelihood_per_frame - 1e-12);
}

TEST(HmmTraining, ConvergenceStopsEarlyAndCallbackSeesEveryIteration) {
  const std::vector<TrainingUtterance> data = Sample(TrueModels(), 20, 6, 13);
  HmmTrainingOptions options = Options();
  options.max_iterations = 50;
  options.convergence_threshold = 1e-3;
  std::vector<TrainingIteration> seen;
  options.on_iteration = [&](const TrainingIteration& it) { seen.push_back(it); };
  HmmModelSet set;
  InitializeModels(data, {}, options, &set);
  seen.clear();
  const TrainingSummary summary = ReestimateInSegments(data, options, &set);
  EXPECT_TRUE(summary.converged);
  EXPECT_LT(summary.iterations.size(), 50u);
  ASSERT_EQ(seen.size(), summary.iterations.size());
  EXPECT_EQ(seen.back().stage, "segmental");
  EXPECT_GT(seen.back().num_frames, 0);
  EXPECT_EQ(seen.back().num_units, 20 * 8);
}

TEST(HmmTraining, OneThreadEqualsTwoThreadsBitForBit) {
  const std::vector<TrainingUtterance> data = Sample(TrueModels(), 24, 6, 14);
  HmmTrainingOptions one = Options();
  one.max_iterations = 3;
  HmmTrainingOptions two = one;
  two.num_threads = 2;
  std::vector<TrainingSummary> s1, s2;
  const HmmModelSet a = TrainAll(data, one, &s1);
  const HmmModelSet b = TrainAll(data, two, &s2);
  EXPECT_TRUE(a == b);
  for (size_t s = 0; s < s1.size(); ++s) {
    ASSERT_EQ(s1[s].iterations.size(), s2[s].iterations.size());
    for (size_t i = 0; i < s1[s].iterations.size(); ++i) {
      EXPECT_EQ(s1[s].iterations[i].log_likelihood_per_frame, s2[s].iterations[i].log_likelihood_per_frame);
    }
  }
  // Triphones too.
  const std::vector<TrainingUtterance> tri = WithTriphoneLabels(data);
  HmmModelSet ca = CloneTriphones(a, DistinctLabels(tri));
  HmmModelSet cb = ca;
  ReestimateEmbedded(tri, one, &ca);
  ReestimateEmbedded(tri, two, &cb);
  EXPECT_TRUE(ca == cb);
}

TEST(HmmTraining, WindowZeroStaysInsideTheSegments) {
  const std::vector<TrainingUtterance> data = Sample(TrueModels(), 10, 6, 15);
  HmmTrainingOptions options = Options();
  options.max_iterations = 1;
  HmmModelSet start;
  InitializeModels(data, {}, options, &start);

  // The occupancy of each label's model sums to exactly its labelled frames.
  const HmmEvaluator evaluator(start);
  const TrainingUtterance& u = data[0];
  for (size_t k = 0; k < u.segments.size(); ++k) {
    std::vector<ModelOccurrence> occurrences;
    for (size_t i = 0; i < u.segments.size(); ++i) {
      occurrences.push_back({start.FindIndex(u.segments[i].label), u.segments[i].begin_frame, u.segments[i].end_frame});
    }
    // Give occurrence k states of its own so its statistics stand apart.
    HmmModelSet separate = start;
    HmmModelSet::Model copy = *start.Find(u.segments[k].label);
    copy.name = "copy";
    for (int& id : copy.state_ids) {
      separate.states.push_back(start.states[static_cast<size_t>(id)]);
      id = static_cast<int>(separate.states.size()) - 1;
    }
    separate.models.push_back(copy);
    occurrences[k].model_index = static_cast<int>(separate.models.size()) - 1;
    const HmmEvaluator e(separate);
    HmmStatistics stats;
    ASSERT_TRUE(std::isfinite(e.ForwardBackward(u.features, u.valid, 0, u.num_frames(), occurrences, &stats)));
    double occupancy = 0;
    for (const int id : copy.state_ids) occupancy += stats.states.at(id).occupancy;
    EXPECT_NEAR(occupancy, static_cast<double>(u.segments[k].num_frames()), 1e-9) << "segment " << k;
  }

  // Hence one windowed embedded iteration with W = 0 is one HRest iteration.
  HmmModelSet segmental = start;
  HmmModelSet embedded = start;
  const TrainingSummary s = ReestimateInSegments(data, options, &segmental);
  options.window_frames = 0;
  const TrainingSummary e = ReestimateEmbedded(data, options, &embedded);
  EXPECT_NEAR(s.iterations[0].log_likelihood_per_frame, e.iterations[0].log_likelihood_per_frame, 1e-9);
  for (size_t i = 0; i < start.states.size(); ++i) {
    EXPECT_LT((segmental.states[i].mean - embedded.states[i].mean).cwiseAbs().maxCoeff(), 1e-9);
    EXPECT_LT((segmental.states[i].variance - embedded.states[i].variance).cwiseAbs().maxCoeff(), 1e-9);
  }
  for (size_t i = 0; i < start.transitions.size(); ++i) {
    EXPECT_LT((segmental.transitions[i] - embedded.transitions[i]).cwiseAbs().maxCoeff(), 1e-9);
  }
  // A wider window lets boundaries move: the likelihood can only grow.
  HmmModelSet wide = start;
  options.window_frames = 3;
  const TrainingSummary w = ReestimateEmbedded(data, options, &wide);
  EXPECT_GT(w.iterations[0].log_likelihood_per_frame, e.iterations[0].log_likelihood_per_frame);
}

TEST(HmmTraining, VarianceFloorsAreAppliedAndCounted) {
  std::vector<TrainingUtterance> data = Sample(TrueModels(), 10, 6, 16);
  // Dimension 1 of every "a" frame is constant: its variance collapses.
  for (TrainingUtterance& u : data) {
    for (const LabelledSegment& s : u.segments) {
      if (s.label != "a") continue;
      for (int64_t t = s.begin_frame; t < s.end_frame; ++t) u.features(t, 1) = 1.0;
    }
  }
  HmmTrainingOptions options = Options();
  options.variance_floor_fraction = 0.02;
  HmmModelSet set;
  const TrainingSummary summary = InitializeModels(data, {}, options, &set);
  EXPECT_GE(summary.iterations.back().num_floored, 3);
  const double floor = 0.02 * GlobalStatistics(data).variance[1];
  for (const int id : set.Find("a")->state_ids) EXPECT_EQ(set.states[static_cast<size_t>(id)].variance[1], floor);
  for (const DiagonalGaussian& g : set.states) EXPECT_GE(g.variance[1], floor);
}

TEST(HmmTraining, MaskedFramesContributeNothing) {
  std::vector<TrainingUtterance> data = Sample(TrueModels(), 12, 6, 17);
  std::vector<TrainingUtterance> poisoned = data;
  for (size_t u = 0; u < data.size(); ++u) {
    for (int64_t t = 5; t < data[u].num_frames(); t += 7) {
      data[u].valid[static_cast<size_t>(t)] = 0;
      data[u].features(t, 0) = 1e6;
      poisoned[u].valid[static_cast<size_t>(t)] = 0;
      poisoned[u].features.row(t).setConstant(std::numeric_limits<double>::quiet_NaN());
    }
  }
  HmmTrainingOptions options = Options();
  options.max_iterations = 2;
  const HmmModelSet a = TrainAll(data, options);
  const HmmModelSet b = TrainAll(poisoned, options);
  EXPECT_TRUE(a == b);
  for (const DiagonalGaussian& g : b.states) {
    EXPECT_TRUE(g.mean.allFinite());
    EXPECT_TRUE(g.variance.allFinite());
  }
  const ScoreSummary score = ScoreUtterances(b, poisoned, options);
  EXPECT_TRUE(std::isfinite(score.log_likelihood_per_frame));
  int64_t valid = 0;
  for (const TrainingUtterance& u : poisoned) valid += u.NumValidFrames();
  EXPECT_EQ(score.num_frames, valid);
}

TEST(HmmTraining, TooShortUtteranceIsSkippedInBatchAndAnErrorAlone) {
  std::vector<TrainingUtterance> data = Sample(TrueModels(), 6, 4, 18);
  HmmTrainingOptions options = Options();
  options.max_iterations = 1;
  HmmModelSet set;
  InitializeModels(data, {}, options, &set);
  TrainingUtterance short_one;
  short_one.id = "tiny";
  short_one.features = data[0].features.topRows(5);
  short_one.valid.assign(5, 1);
  short_one.segments = {{"_", 0, 2}, {"a", 2, 5}};
  data.push_back(short_one);
  HmmModelSet batch = set;
  const TrainingSummary summary = ReestimateEmbedded(data, options, &batch);
  ASSERT_FALSE(summary.warnings.empty());
  EXPECT_NE(summary.warnings.back().find("utterance \"tiny\": 5 frames for 2 labels whose models have 6 states"),
            std::string::npos)
      << summary.warnings.back();
  EXPECT_EQ(summary.iterations[0].num_units, 6);
  EXPECT_ERROR_CONTAINS(ReestimateEmbedded({short_one}, options, &batch),
                        "utterance \"tiny\": 5 frames for 2 labels whose models have 6 states; expected at least one "
                        "frame per state");
  // With a window, a path may not exist: named too.
  TrainingUtterance pinned = data[0];
  pinned.id = "pinned";
  pinned.segments[1].end_frame = pinned.segments[1].begin_frame + 1;
  pinned.segments[2].begin_frame = pinned.segments[1].end_frame;
  options.window_frames = 0;
  EXPECT_ERROR_CONTAINS(ReestimateEmbedded({pinned}, options, &batch),
                        "utterance \"pinned\": no state path keeps every model within 0 frames of its labels");
}

TEST(HmmTraining, UnknownLabelsAreListed) {
  std::vector<TrainingUtterance> data = Sample(TrueModels(), 4, 4, 19);
  HmmModelSet set;
  InitializeModels(data, {}, Options(), &set);
  data[1].segments[1].label = "zz";
  data[2].segments[1].label = "zz";
  data[3].segments[2].label = "q";
  EXPECT_ERROR_CONTAINS(ReestimateEmbedded(data, Options(), &set),
                        "HMM training: 2 label(s) have no model in the set: \"q\" (1), \"zz\" (2)");
}

TEST(HmmTraining, TriphonesAreClonedAndRetrained) {
  const std::vector<TrainingUtterance> data = Sample(TrueModels(), 30, 6, 20);
  HmmTrainingOptions options = Options();
  options.max_iterations = 2;
  const HmmModelSet mono = TrainAll(data, options);
  const std::vector<TrainingUtterance> tri = WithTriphoneLabels(data);
  HmmModelSet cd = CloneTriphones(mono, DistinctLabels(tri));
  // Monophones first, then a clone per triphone with copied states and the
  // central phone's matrix.
  EXPECT_EQ(cd.models[0].name, "_");
  const HmmModelSet::Model* t = cd.Find("_-a+b");
  ASSERT_NE(t, nullptr);
  EXPECT_EQ(t->transition_id, mono.Find("a")->transition_id);
  EXPECT_EQ(cd.transition_names.at(static_cast<size_t>(t->transition_id)), "T_a");
  EXPECT_NE(t->state_ids, mono.Find("a")->state_ids);
  EXPECT_EQ(cd.states[static_cast<size_t>(t->state_ids[0])].mean,
            mono.states[static_cast<size_t>(mono.Find("a")->state_ids[0])].mean);
  EXPECT_ERROR_CONTAINS(CloneTriphones(mono, {"a-c+b"}), "central phone of 1 model(s) has no model: \"a-c+b\"");

  const double before = ScoreUtterances(cd, tri, options).log_likelihood_per_frame;
  ReestimateEmbedded(tri, options, &cd);
  const double after = ScoreUtterances(cd, tri, options).log_likelihood_per_frame;
  EXPECT_GT(after, before);
  // The CD set, durations and all, goes through the MMFs.
  const auto dir = TestDir("hmm");
  WriteHtkMmf(cd, dir / "cd.mmf");
  WriteHtkDurationMmf(cd, dir / "dur.mmf");
  HmmModelSet read = ReadHtkMmf(dir / "cd.mmf");
  ReadHtkDurationMmf(dir / "dur.mmf", &read);
  EXPECT_TRUE(read == cd);
  // Back-off for unseen triphones.
  std::vector<TrainingUtterance> unseen = tri;
  unseen[0].segments[1].label = "_-a+_";  // never in the data: 6 phones between silences
  EXPECT_EQ(BackOffUnknownLabels(cd, &unseen), 1);
  EXPECT_EQ(unseen[0].segments[1].label, "a");
  EXPECT_EQ(BackOffUnknownLabels(mono, &unseen), 30 * 8 - 1);
}

TEST(HmmTrainingOptions, CheckNamesTheField) {
  HmmTrainingOptions options;
  options.variance_floor_fraction = 1.5;
  EXPECT_ERROR_CONTAINS(options.Check(), "variance_floor_fraction must be in [0, 1), got 1.5");
  options = HmmTrainingOptions();
  options.max_iterations = 0;
  EXPECT_ERROR_CONTAINS(options.Check(), "max_iterations must be >= 1, got 0");
}

}  // namespace
}  // namespace facework
