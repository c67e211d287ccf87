#include "hmm/phasing_model.h"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <map>
#include <algorithm>
#include <random>
#include <string>
#include <vector>

#include "core/error.h"
#include "hmm/phasing_training.h"

namespace facework {
namespace {

std::vector<LabelledSegment> Segments(const std::vector<std::string>& labels, const std::vector<int64_t>& bounds) {
  std::vector<LabelledSegment> out;
  for (size_t k = 0; k < labels.size(); ++k) out.push_back({labels[k], bounds[k], bounds[k + 1]});
  return out;
}

TEST(OnsetDelays, Nominal) {
  const auto acoustic = Segments({"x-_+a", "_-a+b", "a-b+_", "b-_+x"}, {0, 10, 20, 30, 40});
  const auto aligned = Segments({"x-_+a", "_-a+b", "a-b+_", "b-_+x"}, {0, 8, 23, 30, 40});
  const std::vector<PhasingObservation> d = OnsetDelays("u", acoustic, aligned, 0.01);
  ASSERT_EQ(d.size(), 3u);
  EXPECT_EQ(d[0].model, "_-a+b");
  EXPECT_EQ(d[0].position, UtterancePosition::kInitial);
  EXPECT_DOUBLE_EQ(d[0].delay_ms, -20.0);
  EXPECT_EQ(d[1].position, UtterancePosition::kInternal);
  EXPECT_DOUBLE_EQ(d[1].delay_ms, 30.0);
  EXPECT_EQ(d[2].position, UtterancePosition::kFinal);
  EXPECT_DOUBLE_EQ(d[2].delay_ms, 0.0);
}

TEST(OnsetDelays, InvalidInput) {
  const auto acoustic = Segments({"a", "b"}, {0, 10, 20});
  EXPECT_THROW(OnsetDelays("u", acoustic, Segments({"a"}, {0, 20}), 0.01), Error);
  EXPECT_THROW(OnsetDelays("u", acoustic, Segments({"a", "c"}, {0, 10, 20}), 0.01), Error);
  EXPECT_THROW(OnsetDelays("u", acoustic, acoustic, 0.0), Error);
}

PhasingModel HandModel(double k) {
  const PhoneClassMap classes = {{"b", "X"}, {"f", "X"}, {"g", "X"}};
  const auto internal = UtterancePosition::kInternal;
  const std::vector<PhasingObservation> o = {
      {"a-b+c", internal, 10}, {"a-b+c", internal, 20}, {"d-b+e", internal, 40}, {"f", internal, -10}};
  PhasingModelOptions options;
  options.shrinkage = k;
  return PhasingModel::Estimate(o, classes, options);
}

TEST(PhasingModel, BackOffAndShrinkage) {
  // Class X: 4 delays, mean 15; position mean 15; phone b: 3 delays, sum 70.
  const PhasingModel model = HandModel(2.0);
  const auto internal = UtterancePosition::kInternal;
  // lag_c = (60 + 2 * 15) / 6 = 15; lag_p = (70 + 2 * 15) / 5 = 20;
  // lag_t = (30 + 2 * 20) / 4 = 17.5.
  PhasingLag lag = model.Lag("a-b+c", internal);
  EXPECT_DOUBLE_EQ(lag.lag_ms, 17.5);
  EXPECT_EQ(lag.level, "triphone");
  EXPECT_EQ(lag.count, 2);
  lag = model.Lag("z-b+y", internal);  // unseen triphone: its phone
  EXPECT_DOUBLE_EQ(lag.lag_ms, 20.0);
  EXPECT_EQ(lag.level, "phone");
  EXPECT_EQ(lag.count, 3);
  lag = model.Lag("z-g+y", internal);  // unseen phone: its class
  EXPECT_DOUBLE_EQ(lag.lag_ms, 15.0);
  EXPECT_EQ(lag.level, "class");
  lag = model.Lag("q", internal);  // no class: the position's mean
  EXPECT_DOUBLE_EQ(lag.lag_ms, 15.0);
  EXPECT_EQ(lag.level, "position");
  lag = model.Lag("a-b+c", UtterancePosition::kInitial);  // never observed there
  EXPECT_DOUBLE_EQ(lag.lag_ms, 0.0);
  EXPECT_EQ(lag.level, "none");
  // Without shrinkage every level is its raw mean.
  EXPECT_DOUBLE_EQ(HandModel(0.0).LagMs("a-b+c", internal), 15.0);
  EXPECT_DOUBLE_EQ(HandModel(0.0).LagMs("d-b+e", internal), 40.0);
  // A lot of shrinkage pulls a triphone towards its phone.
  EXPECT_NEAR(HandModel(1e9).LagMs("d-b+e", internal), 15.0, 1e-6);
}

TEST(PhasingModel, OnsetLags) {
  const PhasingModel model = HandModel(0.0);
  const std::vector<double> lags = model.OnsetLagsMs({"x-_+a", "_-a+b", "a-b+c", "b-c+x"});
  ASSERT_EQ(lags.size(), 3u);
  EXPECT_DOUBLE_EQ(lags[0], 0.0);   // initial: never observed
  EXPECT_DOUBLE_EQ(lags[1], 15.0);  // a-b+c internal
  EXPECT_DOUBLE_EQ(lags[2], 0.0);   // final: never observed
}

TEST(PhasingModel, InvalidInput) {
  PhasingModelOptions options;
  options.shrinkage = -1;
  EXPECT_THROW(PhasingModel::Estimate({}, {}, options), Error);
  EXPECT_THROW(PhasingModel::Estimate({{"a", UtterancePosition::kInternal, std::nan("")}}, {}), Error);
}

TEST(PhasingModel, RoundTrip) {
  const PhasingModel model = HandModel(2.5);
  EXPECT_EQ(PhasingModel::FromJson(model.ToJson(), "m.json"), model);
  const std::filesystem::path path = std::filesystem::temp_directory_path() / "facework_phasing_model_test.json";
  model.Save(path);
  const PhasingModel read = PhasingModel::Load(path);
  EXPECT_EQ(read, model);
  EXPECT_DOUBLE_EQ(read.LagMs("a-b+c", UtterancePosition::kInternal),
                   model.LagMs("a-b+c", UtterancePosition::kInternal));
  std::filesystem::remove(path);
  std::string text = model.ToJson();
  text.replace(text.find("\"format_version\": 1"), 19, "\"format_version\": 2");
  EXPECT_THROW(PhasingModel::FromJson(text, "m.json"), Error);
  EXPECT_THROW(PhasingModel::FromJson("{\"format\": \"other\"}", "m.json"), Error);
}

TEST(PredictGesturalSegments, Nominal) {
  const auto acoustic = Segments({"_", "a", "b", "_"}, {0, 10, 20, 30, 40});
  // -50 ms on boundary 1, +20 ms on 2, 0 on 3; the ends stay.
  auto g = PredictGesturalSegments("u", acoustic, {-50, 20, 0}, 0.01, 3);
  EXPECT_EQ(g[0].begin_frame, 0);
  EXPECT_EQ(g[1].begin_frame, 5);
  EXPECT_EQ(g[2].begin_frame, 22);
  EXPECT_EQ(g[3].begin_frame, 30);
  EXPECT_EQ(g[3].end_frame, 40);
  EXPECT_EQ(g[1].label, "a");
  // Lags that would cross are repaired to >= 3 frames per segment.
  g = PredictGesturalSegments("u", acoustic, {150, -100, 0}, 0.01, 3);
  for (size_t k = 0; k < g.size(); ++k) {
    EXPECT_GE(g[k].num_frames(), 3) << k;
    if (k > 0) {
      EXPECT_EQ(g[k].begin_frame, g[k - 1].end_frame);
    }
  }
  // No lags: the acoustic segments, regularised.
  g = PredictGesturalSegments("u", Segments({"_", "a", "_"}, {0, 1, 20, 30}), {}, 0.01, 3);
  EXPECT_EQ(g[0].num_frames(), 3);
}

TEST(PredictGesturalSegments, TooShort) {
  try {
    PredictGesturalSegments("utt7", Segments({"_", "a", "b", "_"}, {0, 2, 4, 6, 8}), {}, 0.01, 3);
    FAIL() << "expected an error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("utt7"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("too short"), std::string::npos) << e.what();
  }
  EXPECT_THROW(PredictGesturalSegments("u", Segments({"a", "b"}, {0, 10, 20}), {1, 2}, 0.01, 3), Error);
}

// A small corpus whose gestures are phased against the acoustic labels with
// known lags: phones with 2-D targets, gesture of phone p starts at its
// acoustic onset + lag(p) (lag(b) = -60 ms, lag(o) = -40 ms, others 0), the
// trajectory is the piecewise-constant target sequence of the gestural
// segments, smoothed over 3 frames, plus noise.
std::vector<TrainingUtterance> PhasedCorpus(int num_utterances, unsigned seed) {
  const std::map<std::string, std::pair<double, double>> targets = {
      {"_", {0, 0}}, {"a", {3, 0}}, {"b", {0, 3}}, {"i", {-3, 0}}, {"o", {2, 2}}};
  const std::map<std::string, int> lag_frames = {{"b", -6}, {"o", -4}};
  const std::vector<std::string> inner = {"a", "b", "i", "o"};
  std::mt19937 rng(seed);
  std::normal_distribution<double> noise(0.0, 0.05);
  std::uniform_int_distribution<int> length(10, 16), pick(0, 3);
  std::vector<TrainingUtterance> out;
  for (int u = 0; u < num_utterances; ++u) {
    std::vector<std::string> labels = {"_"};
    for (int k = 0; k < 6; ++k) {
      std::string p = inner[static_cast<size_t>(pick(rng))];
      while (p == labels.back()) p = inner[static_cast<size_t>(pick(rng))];
      labels.push_back(p);
    }
    labels.push_back("_");
    std::vector<int64_t> bounds = {0};
    for (size_t k = 0; k < labels.size(); ++k) bounds.push_back(bounds.back() + length(rng));
    std::vector<int64_t> gestural = bounds;
    for (size_t k = 1; k + 1 < labels.size(); ++k) {
      const auto it = lag_frames.find(labels[k]);
      if (it != lag_frames.end()) gestural[k] += it->second;
    }
    const int64_t num_frames = bounds.back();
    FrameMatrix raw(num_frames, 2);
    for (size_t k = 0; k < labels.size(); ++k) {
      for (int64_t t = gestural[k]; t < gestural[k + 1]; ++t) {
        raw(t, 0) = targets.at(labels[k]).first;
        raw(t, 1) = targets.at(labels[k]).second;
      }
    }
    FrameMatrix statics(num_frames, 2);
    for (int64_t t = 0; t < num_frames; ++t) {
      for (int c = 0; c < 2; ++c) {
        const int64_t a = std::max<int64_t>(t - 1, 0), b = std::min<int64_t>(t + 1, num_frames - 1);
        statics(t, c) = (raw(a, c) + raw(t, c) + raw(b, c)) / 3.0 + noise(rng);
      }
    }
    TrainingUtterance utt;
    utt.id = "u" + std::to_string(u);
    utt.features = ComputeDynamicFeatures(statics, DeltaWindows());
    utt.valid.assign(static_cast<size_t>(num_frames), 1);
    utt.segments = Segments(labels, bounds);
    out.push_back(std::move(utt));
  }
  return out;
}

PhasingTrainingOptions SmallLoopOptions() {
  PhasingTrainingOptions options;
  options.context_dependent = false;
  options.phone_classes = {{"_", "silence"}, {"a", "vowel"}, {"i", "vowel"}, {"o", "vowel"}, {"b", "consonant"}};
  options.max_iterations = 2;
  options.convergence_threshold = 0;
  options.init_iterations = 3;
  options.segmental_iterations = 3;
  options.embedded_iterations = 2;
  return options;
}

TEST(TrainPhasingModel, RecoversKnownLags) {
  // The loop moves the boundaries most of the way to the true gestural ones
  // and then stops short, a fixed point of align/retrain (with the default
  // static-phone alignment b: about -50 of -60 ms, o: about -29 of -40 ms;
  // see docs/RESULTS.md, "Phasing model"). Checked: the order and signs,
  // most of the size, and that nothing moves where there is no lag.
  const std::vector<TrainingUtterance> corpus = PhasedCorpus(40, 7);
  PhasingTrainingOptions options = SmallLoopOptions();
  options.max_iterations = 3;
  const PhasingTrainingResult result = TrainPhasingModel(corpus, options);
  ASSERT_EQ(result.iterations.size(), 4u);
  const PhasingModel& phasing = result.models.phasing;
  const auto internal = UtterancePosition::kInternal;
  const double b = phasing.LagMs("b", internal), o = phasing.LagMs("o", internal);
  EXPECT_LT(b, -30.0);
  EXPECT_GT(b, -75.0);
  EXPECT_LT(o, -10.0);
  EXPECT_GT(o, -55.0);
  EXPECT_LT(b, o - 10.0);
  EXPECT_NEAR(phasing.LagMs("a", internal), 0.0, 12.0);
  EXPECT_NEAR(phasing.LagMs("i", internal), 0.0, 12.0);
  // Phased synthesis fits the training data better than acoustic synthesis,
  // and the loop has converged: the last change is below 1 %.
  EXPECT_LT(result.iterations.back().train_rmse, 0.5 * result.iterations.front().train_rmse);
  EXPECT_LT(result.iterations.back().relative_change, 0.01);
}

// Static-feature phone models do not keep the next gesture in their last
// state, so their alignment goes further towards the true lags than the
// loop's own phone models (with deltas) do.
TEST(TrainPhasingModel, StaticPhoneAlignmentGetsCloserToTheLags) {
  const std::vector<TrainingUtterance> corpus = PhasedCorpus(40, 7);
  PhasingTrainingOptions options = SmallLoopOptions();
  options.max_iterations = 3;
  const auto internal = UtterancePosition::kInternal;
  std::map<AlignmentModels, std::pair<double, double>> lags;  // b, o
  for (const AlignmentModels with : {AlignmentModels::kPhones, AlignmentModels::kStaticPhones}) {
    options.align_with = with;
    const PhasingModel phasing = TrainPhasingModel(corpus, options).models.phasing;
    lags[with] = {phasing.LagMs("b", internal), phasing.LagMs("o", internal)};
    if (with == AlignmentModels::kStaticPhones) {
      EXPECT_NEAR(phasing.LagMs("a", internal), 0.0, 5.0);
      EXPECT_NEAR(phasing.LagMs("i", internal), 0.0, 5.0);
    }
  }
  // Measured: b -40 / -50 ms of -60, o -19 / -29 ms of -40.
  const auto [b_phones, o_phones] = lags[AlignmentModels::kPhones];
  const auto [b_static, o_static] = lags[AlignmentModels::kStaticPhones];
  EXPECT_LT(std::abs(b_static + 60), std::abs(b_phones + 60) - 5) << b_static << " vs " << b_phones;
  EXPECT_LT(std::abs(o_static + 40), std::abs(o_phones + 40) - 5) << o_static << " vs " << o_phones;
  EXPECT_LT(b_static, o_static - 10);
}

TEST(TrainPhasingModel, TooShortUtterance) {
  std::vector<TrainingUtterance> corpus = PhasedCorpus(12, 3);
  TrainingUtterance short_one = corpus.front();
  short_one.id = "tiny";
  short_one.features = short_one.features.topRows(12).eval();
  short_one.valid.resize(12);
  short_one.segments = Segments({"_", "a", "b", "_", "a"}, {0, 2, 5, 8, 10, 12});
  corpus.push_back(short_one);
  PhasingTrainingOptions options = SmallLoopOptions();
  options.max_iterations = 1;
  const PhasingTrainingResult result = TrainPhasingModel(corpus, options);
  ASSERT_FALSE(result.warnings.empty());
  EXPECT_NE(result.warnings.front().find("tiny"), std::string::npos) << result.warnings.front();
  EXPECT_THROW(TrainPhasingModel({short_one}, options), Error);
}

TEST(TrainPhasingModel, DeterministicAcrossThreads) {
  const std::vector<TrainingUtterance> corpus = PhasedCorpus(16, 11);
  PhasingTrainingOptions one = SmallLoopOptions();
  one.training.num_threads = 1;
  PhasingTrainingOptions three = one;
  three.training.num_threads = 3;
  const PhasingTrainingResult a = TrainPhasingModel(corpus, one);
  const PhasingTrainingResult b = TrainPhasingModel(corpus, three);
  EXPECT_TRUE(a.models.set == b.models.set);
  EXPECT_TRUE(a.models.phasing == b.models.phasing);
  ASSERT_EQ(a.iterations.size(), b.iterations.size());
  for (size_t i = 0; i < a.iterations.size(); ++i) EXPECT_EQ(a.iterations[i].train_rmse, b.iterations[i].train_rmse);
}

TEST(PhasingTrainingOptions, InvalidInput) {
  PhasingTrainingOptions options = SmallLoopOptions();
  options.min_segment_frames = 2;  // < 3 states
  EXPECT_THROW(options.Check(), Error);
  options = SmallLoopOptions();
  options.context_dependent = true;  // no questions
  EXPECT_THROW(options.Check(), Error);
}

}  // namespace
}  // namespace facework
