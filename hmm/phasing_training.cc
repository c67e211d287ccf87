#include "hmm/phasing_training.h"

#include <chrono>
#include <cmath>
#include <optional>
#include <utility>

#include "core/error.h"
#include "core/parallel.h"
#include "core/strings.h"
#include "hmm/forward_backward.h"

namespace facework {
namespace {

double Now() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

// The label sequence of segments.
std::vector<std::string> LabelsOf(const std::vector<LabelledSegment>& segments) {
  std::vector<std::string> labels;
  labels.reserve(segments.size());
  for (const LabelledSegment& s : segments) labels.push_back(s.label);
  return labels;
}

std::vector<LabelledSegment> TriphoneSegments(const std::vector<LabelledSegment>& segments) {
  return WithTriphoneContext(segments);
}

// Utterances with segments regularised to >= min frames; too-short ones
// skipped with a warning (an error when none is left).
std::vector<TrainingUtterance> Regularised(const std::vector<TrainingUtterance>& utterances, int min_frames,
                                           double period_s, std::vector<std::string>* warnings) {
  std::vector<TrainingUtterance> out;
  std::string last_error;
  for (const TrainingUtterance& u : utterances) {
    try {
      TrainingUtterance r = u;
      r.segments = PredictGesturalSegments(u.id, u.segments, {}, period_s, min_frames);
      out.push_back(std::move(r));
    } catch (const Error& e) {
      last_error = e.what();
      if (warnings != nullptr) warnings->push_back(StrCat(e.what(), "; skipped"));
    }
  }
  if (out.empty()) throw Error(last_error.empty() ? std::string("no utterances") : last_error);
  return out;
}

double TrainRmse(const std::vector<TrainingUtterance>& utterances, const PhasedModels& models, bool use_lags,
                 const PhasingTrainingOptions& options) {
  std::vector<std::vector<double>> sse(utterances.size());
  std::vector<int64_t> frames(utterances.size(), 0);
  const int channels = static_cast<int>(utterances.front().features.cols()) / options.windows.num_windows();
  std::vector<std::string> names;
  for (int c = 0; c < channels; ++c) names.push_back(StrCat("c", c));
  const TimeBase time_base(1.0 / options.frame_period_s);
  ParallelFor(0, static_cast<int64_t>(utterances.size()), options.training.num_threads, [&](int64_t i) {
    const TrainingUtterance& u = utterances[static_cast<size_t>(i)];
    const SynthesisResult r = SynthesizePhased(u.id, u.segments, models, use_lags, options.frame_period_s,
                                               options.min_segment_frames, options.windows, time_base, names,
                                               options.synthesis);
    frames[static_cast<size_t>(i)] = AddSquaredErrors(u, r.parameters, &sse[static_cast<size_t>(i)]);
  });
  double total = 0;
  int64_t count = 0;
  for (size_t i = 0; i < utterances.size(); ++i) {
    for (double v : sse[i]) total += v;
    count += frames[i] * channels;
  }
  return std::sqrt(total / static_cast<double>(std::max<int64_t>(count, 1)));
}

// The utterances with only their static features (the first 1/num_windows
// of the columns).
std::vector<TrainingUtterance> StaticFeatures(std::vector<TrainingUtterance> utterances, int num_windows) {
  for (TrainingUtterance& u : utterances) {
    const Eigen::Index statics = u.features.cols() / num_windows;
    FrameMatrix f = u.features.leftCols(statics);
    u.features = std::move(f);
  }
  return utterances;
}

// AlignmentModels::kStaticPhones: phone models on the static features of the
// utterances (regularised segments), HInit then HRest.
HmmModelSet StaticPhoneModels(const std::vector<TrainingUtterance>& static_data,
                              const PhasingTrainingOptions& options) {
  HmmTrainingOptions t = options.training;
  t.num_states = options.static_alignment_states;
  t.on_iteration = nullptr;
  HmmModelSet set;
  t.max_iterations = options.init_iterations;
  InitializeModels(static_data, {}, t, &set);
  t.max_iterations = options.segmental_iterations;
  ReestimateInSegments(static_data, t, &set);
  return set;
}

}  // namespace

std::optional<AlignmentModels> ParseAlignmentModels(std::string_view name) {
  if (name == "static-phones") return AlignmentModels::kStaticPhones;
  if (name == "phones") return AlignmentModels::kPhones;
  if (name == "triphones") return AlignmentModels::kTriphones;
  return std::nullopt;
}

void PhasingTrainingOptions::Check() const {
  training.Check();
  alignment.Check();
  tying.Check();
  duration_tying.Check();
  phasing.Check();
  synthesis.Check();
  auto fail = [](const std::string& what) { throw Error(StrCat("PhasingTrainingOptions: ", what)); };
  if (init_iterations < 1) fail(StrCat("init_iterations must be >= 1, got ", init_iterations));
  if (segmental_iterations < 1) fail(StrCat("segmental_iterations must be >= 1, got ", segmental_iterations));
  if (embedded_iterations < 1) fail(StrCat("embedded_iterations must be >= 1, got ", embedded_iterations));
  if (context_dependent && questions.empty()) fail("context-dependent models need questions");
  if (static_alignment_states < 1) {
    fail(StrCat("static_alignment_states must be >= 1, got ", static_alignment_states));
  }
  if (min_segment_frames < training.num_states) {
    fail(StrCat("min_segment_frames must be >= num_states (", training.num_states, "), got ", min_segment_frames));
  }
  if (max_iterations < 0) fail(StrCat("max_iterations must be >= 0, got ", max_iterations));
  if (!(convergence_threshold >= 0)) fail(StrCat("convergence_threshold must be >= 0, got ", convergence_threshold));
  if (!(frame_period_s > 0)) fail(StrCat("frame_period_s must be > 0, got ", frame_period_s));
}

PhasedModels TrainOnBoundaries(const std::vector<TrainingUtterance>& utterances,
                               const PhasingTrainingOptions& options, std::vector<std::string>* warnings) {
  options.Check();
  const std::vector<TrainingUtterance> data =
      Regularised(utterances, options.min_segment_frames, options.frame_period_s, warnings);
  auto keep = [&](const TrainingSummary& s) {
    if (warnings != nullptr) warnings->insert(warnings->end(), s.warnings.begin(), s.warnings.end());
  };
  HmmTrainingOptions t = options.training;
  PhasedModels models;
  models.context_dependent = options.context_dependent;
  HmmModelSet ci;
  t.max_iterations = options.init_iterations;
  keep(InitializeModels(data, {}, t, &ci));
  t.max_iterations = options.segmental_iterations;
  keep(ReestimateInSegments(data, t, &ci));
  t.window_frames = options.boundary_window_frames;
  t.max_iterations = options.embedded_iterations;
  if (!options.context_dependent) {
    keep(ReestimateEmbedded(data, t, &ci));
    models.phone_set = ci;
    models.set = std::move(ci);
    return models;
  }
  models.phone_set = ci;
  const std::vector<TrainingUtterance> cd_data = WithTriphoneLabels(data);
  HmmModelSet cd = CloneTriphones(ci, DistinctLabels(cd_data));
  const HmmStatistics stats = AccumulateEmbedded(cd_data, t, cd, warnings);
  StateTyingOptions tying = options.tying;
  tying.num_threads = options.training.num_threads;
  models.trees = TieTriphoneStates(stats, options.questions, tying, &cd);
  keep(ReestimateEmbedded(cd_data, t, &cd));
  if (options.tie_durations) {
    TieTriphoneDurations(AccumulateEmbedded(cd_data, t, cd), options.duration_tying, &cd, &models.trees);
  }
  models.set = std::move(cd);
  return models;
}

PhasingTrainingResult TrainPhasingModel(const std::vector<TrainingUtterance>& utterances,
                                        const PhasingTrainingOptions& options) {
  options.Check();
  const double start = Now();
  PhasingTrainingResult result;
  // The usable utterances, acoustic segments as given (phone labels).
  std::vector<TrainingUtterance> base;
  {
    std::vector<std::string> warnings;
    const std::vector<TrainingUtterance> regular =
        Regularised(utterances, options.min_segment_frames, options.frame_period_s, &warnings);
    result.warnings = warnings;
    size_t j = 0;
    for (const TrainingUtterance& u : utterances) {
      if (j < regular.size() && regular[j].id == u.id) {
        base.push_back(u);
        ++j;
      }
    }
  }
  double t0 = Now();
  PhasingTrainingOptions train_options = options;
  double last_log_likelihood = 0;
  train_options.training.on_iteration = [&](const TrainingIteration& it) {
    last_log_likelihood = it.log_likelihood_per_frame;
    if (options.training.on_iteration) options.training.on_iteration(it);
  };
  std::vector<std::string> ignored;
  PhasedModels models = TrainOnBoundaries(base, train_options, &ignored);
  PhasingIteration it0;
  it0.iteration = 0;
  it0.train_rmse = TrainRmse(base, models, false, options);
  it0.log_likelihood_per_frame = last_log_likelihood;
  it0.seconds = Now() - t0;
  result.iterations.push_back(it0);
  if (options.on_iteration) options.on_iteration(it0, models);

  AlignmentOptions alignment = options.alignment;
  alignment.num_threads = options.training.num_threads;
  // The boundaries the current models were trained on.
  std::vector<TrainingUtterance> current = base;
  for (int iteration = 1; iteration <= options.max_iterations; ++iteration) {
    t0 = Now();
    // 1. Unconstrained alignment with the current models (or models of
    // the current boundaries).
    const AlignmentModels with = options.context_dependent || options.align_with != AlignmentModels::kTriphones
                                     ? options.align_with
                                     : AlignmentModels::kPhones;
    AlignmentBatch batch;
    if (with == AlignmentModels::kStaticPhones) {
      batch = AlignWithStaticPhones(current, base, options);
    } else if (with == AlignmentModels::kTriphones) {
      std::vector<TrainingUtterance> triphone_labelled = base;
      for (TrainingUtterance& u : triphone_labelled) u.segments = TriphoneSegments(u.segments);
      batch = AlignUtterances(HmmEvaluator(models.set), triphone_labelled, options.alignment_mode, alignment);
    } else {
      batch = AlignUtterances(HmmEvaluator(models.phone_set), base, options.alignment_mode, alignment);
    }
    for (const std::string& w : batch.warnings) result.warnings.push_back(StrCat("iteration ", iteration, ": ", w));
    // 2. Lags from the delays aligned - acoustic, keyed by triphone context.
    std::vector<PhasingObservation> observations;
    for (size_t i = 0; i < base.size(); ++i) {
      if (!batch.alignments[i]) continue;
      std::vector<LabelledSegment> acoustic = TriphoneSegments(base[i].segments);
      std::vector<LabelledSegment> aligned = batch.alignments[i]->segments;
      for (size_t k = 0; k < aligned.size(); ++k) aligned[k].label = acoustic[k].label;
      const std::vector<PhasingObservation> o =
          OnsetDelays(base[i].id, acoustic, aligned, options.frame_period_s);
      observations.insert(observations.end(), o.begin(), o.end());
    }
    PhasingModel phasing = PhasingModel::Estimate(observations, options.phone_classes, options.phasing);
    // 3. Retrain on the gestural boundaries.
    std::vector<TrainingUtterance> gestural = base;
    for (size_t i = 0; i < base.size(); ++i) {
      if (options.boundaries == GesturalBoundaryMode::kAlignment && batch.alignments[i]) {
        const std::vector<LabelledSegment>& aligned = batch.alignments[i]->segments;
        for (size_t k = 0; k < aligned.size(); ++k) {
          gestural[i].segments[k].begin_frame = aligned[k].begin_frame;
          gestural[i].segments[k].end_frame = aligned[k].end_frame;
        }
      } else {
        gestural[i].segments = PhasedSegments(base[i].id, base[i].segments, phasing, true, options.frame_period_s,
                                              options.min_segment_frames);
      }
    }
    models = TrainOnBoundaries(gestural, train_options, &ignored);
    current = std::move(gestural);
    models.phasing = std::move(phasing);
    // 4. Convergence of the phased synthesis error.
    PhasingIteration it;
    it.iteration = iteration;
    it.train_rmse = TrainRmse(base, models, true, options);
    const double previous = result.iterations.back().train_rmse;
    it.relative_change = previous > 0 ? std::abs(it.train_rmse - previous) / previous : 0.0;
    it.num_observations = static_cast<int64_t>(observations.size());
    for (const PhasingObservation& o : observations) {
      it.mean_delay_ms += o.delay_ms;
      it.mean_abs_delay_ms += std::abs(o.delay_ms);
    }
    if (!observations.empty()) {
      it.mean_delay_ms /= static_cast<double>(observations.size());
      it.mean_abs_delay_ms /= static_cast<double>(observations.size());
    }
    it.log_likelihood_per_frame = last_log_likelihood;
    it.seconds = Now() - t0;
    result.iterations.push_back(it);
    if (options.on_iteration) options.on_iteration(it, models);
    if (iteration >= 2 && it.relative_change < options.convergence_threshold) {
      result.converged = true;
      break;
    }
  }
  result.models = std::move(models);
  result.seconds = Now() - start;
  return result;
}

AlignmentBatch AlignWithStaticPhones(const std::vector<TrainingUtterance>& trained_on,
                                     const std::vector<TrainingUtterance>& to_align,
                                     const PhasingTrainingOptions& options) {
  options.Check();
  const int windows = options.windows.num_windows();
  const HmmModelSet set = StaticPhoneModels(
      StaticFeatures(Regularised(trained_on, options.min_segment_frames, options.frame_period_s, nullptr), windows),
      options);
  AlignmentOptions alignment = options.alignment;
  alignment.num_threads = options.training.num_threads;
  const HmmEvaluator evaluator(set);
  return AlignUtterances(evaluator, StaticFeatures(to_align, windows), options.alignment_mode, alignment);
}

int AddModelsForLabels(const std::vector<std::vector<LabelledSegment>>& label_sequences, PhasedModels* models) {
  if (!models->context_dependent || models->trees.trees.empty()) return 0;
  std::vector<std::string> names;
  for (const std::vector<LabelledSegment>& segments : label_sequences) {
    for (const LabelledSegment& s : TriphoneSegments(segments)) names.push_back(s.label);
  }
  return AddTriphoneModels(models->trees, names, &models->set);
}

std::vector<LabelledSegment> PhasedSegments(const std::string& utterance_id,
                                            const std::vector<LabelledSegment>& acoustic, const PhasingModel& phasing,
                                            bool use_lags, double frame_period_s, int min_segment_frames) {
  std::vector<double> lags;
  if (use_lags) lags = phasing.OnsetLagsMs(LabelsOf(TriphoneSegments(acoustic)));
  return PredictGesturalSegments(utterance_id, acoustic, lags, frame_period_s, min_segment_frames);
}

SynthesisResult SynthesizePhased(const std::string& utterance_id, const std::vector<LabelledSegment>& acoustic,
                                 const PhasedModels& models, bool use_lags, double frame_period_s,
                                 int min_segment_frames, const DeltaWindows& windows, const TimeBase& time_base,
                                 const std::vector<std::string>& channel_names, const SynthesisOptions& options) {
  std::vector<LabelledSegment> segments =
      PhasedSegments(utterance_id, acoustic, models.phasing, use_lags, frame_period_s, min_segment_frames);
  if (models.context_dependent) segments = TriphoneSegments(segments);
  return Synthesize(segments, models.set, CentralPhoneLookup(models.set), windows, time_base, channel_names, options);
}

int64_t AddSquaredErrors(const TrainingUtterance& utterance, const Trajectory& generated,
                         std::vector<double>* sum_squares) {
  FACEWORK_CHECK_EQ(generated.num_frames(), utterance.num_frames());
  const int channels = generated.num_channels();
  if (sum_squares->empty()) sum_squares->assign(static_cast<size_t>(channels), 0.0);
  FACEWORK_CHECK_EQ(static_cast<int>(sum_squares->size()), channels);
  int64_t frames = 0;
  for (int64_t t = 0; t < utterance.num_frames(); ++t) {
    if (utterance.valid[static_cast<size_t>(t)] == 0) continue;
    for (int c = 0; c < channels; ++c) {
      const double r = generated.value(t, c) - utterance.features(t, c);
      (*sum_squares)[static_cast<size_t>(c)] += r * r;
    }
    ++frames;
  }
  return frames;
}

void ValidFrameValues(const TrainingUtterance& utterance, const Trajectory& generated, const std::vector<int>& channels,
                      Eigen::MatrixXd* generated_values, Eigen::MatrixXd* original_values) {
  FACEWORK_CHECK_EQ(generated.num_frames(), utterance.num_frames());
  const int64_t rows = utterance.NumValidFrames(), cols = static_cast<int64_t>(channels.size());
  generated_values->resize(rows, cols);
  original_values->resize(rows, cols);
  int64_t row = 0;
  for (int64_t t = 0; t < utterance.num_frames(); ++t) {
    if (utterance.valid[static_cast<size_t>(t)] == 0) continue;
    for (int64_t j = 0; j < cols; ++j) {
      const int c = channels[static_cast<size_t>(j)];
      FACEWORK_CHECK(c >= 0 && c < generated.num_channels());
      (*generated_values)(row, j) = generated.value(t, c);
      (*original_values)(row, j) = utterance.features(t, c);
    }
    ++row;
  }
}

}  // namespace facework
