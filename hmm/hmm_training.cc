#include "hmm/hmm_training.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <map>
#include <set>
#include <utility>

#include "core/error.h"
#include "core/parallel.h"
#include "core/strings.h"
#include "hmm/forward_backward.h"
#include "hmm/hmm_statistics.h"

namespace facework {
namespace {

using Clock = std::chrono::steady_clock;

double SecondsSince(Clock::time_point start) { return std::chrono::duration<double>(Clock::now() - start).count(); }

JobControl& JobOf(const HmmTrainingOptions& options) { return options.job != nullptr ? *options.job : NullJob(); }

void CheckUtterances(const std::vector<TrainingUtterance>& utterances, int64_t vector_size) {
  if (utterances.empty()) throw Error("HMM training: no utterances");
  for (const TrainingUtterance& u : utterances) {
    u.Check();
    if (u.features.cols() != vector_size) {
      throw Error(StrCat("utterance ", Quote(u.id), ": ", u.features.cols(), " features per frame, expected ",
                         vector_size, " (the model set's vector size)"));
    }
  }
}

// The model index of every segment; facework::Error listing the labels the
// set has no model for, with how many segments carry each.
std::vector<std::vector<int>> ModelIndices(const HmmModelSet& set, const std::vector<TrainingUtterance>& utterances) {
  std::map<std::string, int> index;
  for (size_t m = 0; m < set.models.size(); ++m) index[set.models[m].name] = static_cast<int>(m);
  std::map<std::string, int> unknown;
  std::vector<std::vector<int>> result(utterances.size());
  for (size_t u = 0; u < utterances.size(); ++u) {
    for (const LabelledSegment& s : utterances[u].segments) {
      const auto it = index.find(s.label);
      if (it == index.end()) {
        ++unknown[s.label];
        result[u].push_back(-1);
      } else {
        result[u].push_back(it->second);
      }
    }
  }
  if (!unknown.empty()) {
    std::vector<std::string> items;
    for (const auto& [label, count] : unknown) items.push_back(StrCat(Quote(label), " (", count, ")"));
    throw Error(StrCat("HMM training: ", unknown.size(), " label(s) have no model in the set: ", Join(items, ", ")));
  }
  return result;
}

// Below this a variance is no longer a number one can divide by: the floor
// of dimensions that never vary (a constant channel, its Δ and ΔΔ).
constexpr double kMinVariance = 1e-10;

Eigen::VectorXd VarianceFloor(const DiagonalGaussian& global, double fraction) {
  return (fraction * global.variance).cwiseMax(kMinVariance);
}

// The M-step (see the header). Returns the counts for the iteration record.
void UpdateModels(const HmmStatistics& total, const Eigen::VectorXd& floor, const HmmTrainingOptions& options,
                  HmmModelSet* set, TrainingIteration* record) {
  for (const auto& [id, acc] : total.states) {
    if (acc.occupancy < options.min_occupancy || acc.occupancy <= 0.0) {
      ++record->num_low_occupancy;
      continue;
    }
    DiagonalGaussian& g = set->states[static_cast<size_t>(id)];
    g.mean = acc.sum / acc.occupancy;
    g.variance = acc.sum_squares / acc.occupancy - g.mean.cwiseProduct(g.mean);
    for (int64_t d = 0; d < g.variance.size(); ++d) {
      // NaN-safe: a variance that is not > floor is the floor.
      if (!(g.variance[d] > floor[d])) {
        g.variance[d] = floor[d];
        ++record->num_floored;
      }
    }
  }
  for (const auto& [id, counts] : total.transitions) {
    Eigen::MatrixXd& a = set->transitions[static_cast<size_t>(id)];
    for (int64_t i = 0; i + 1 < a.rows(); ++i) {
      const double sum = counts.row(i).sum();
      if (sum > 0.0) a.row(i) = counts.row(i) / sum;
    }
  }
  for (const auto& [model_index, d] : total.durations) {
    if (d.count <= 0.0) continue;
    HmmModelSet::Model& m = set->models[static_cast<size_t>(model_index)];
    m.durations.resize(static_cast<size_t>(m.num_states()));
    for (int j = 0; j < m.num_states(); ++j) {
      const double mean = d.sum[j] / d.count;
      const double variance = d.sum_squares[j] / d.count - mean * mean;
      m.durations[static_cast<size_t>(j)] = {mean, std::max(variance, options.duration_variance_floor)};
    }
  }
}

// Runs the E-step of every utterance in parallel and sums the statistics in
// utterance order.
template <typename EStep>
HmmStatistics Accumulate(size_t num_utterances, const HmmTrainingOptions& options, const std::string& stage,
                         EStep&& e_step) {
  std::vector<HmmStatistics> per_utterance(num_utterances);
  JobControl& job = JobOf(options);
  job.Begin(stage, static_cast<int64_t>(num_utterances));
  ParallelFor(0, static_cast<int64_t>(num_utterances), options.num_threads, [&](int64_t u) {
    e_step(static_cast<size_t>(u), &per_utterance[static_cast<size_t>(u)]);
    job.Advance();
  });
  HmmStatistics total;
  for (const HmmStatistics& s : per_utterance) total.Add(s);
  return total;
}

// The EM loop shared by the stages: e_step(evaluator, u, iteration, stats)
// fills the statistics of utterance u with the current models and returns
// how many units (segments, utterances) it used.
template <typename EStep>
void RunIterations(const std::string& stage, const std::vector<TrainingUtterance>& utterances,
                   const HmmTrainingOptions& options, const Eigen::VectorXd& floor, EStep&& e_step, HmmModelSet* set,
                   TrainingSummary* summary) {
  double previous = -std::numeric_limits<double>::infinity();
  for (int iteration = 1; iteration <= options.max_iterations; ++iteration) {
    const Clock::time_point start = Clock::now();
    const HmmEvaluator evaluator(*set);
    std::vector<int64_t> units(utterances.size(), 0);
    HmmStatistics total = Accumulate(utterances.size(), options, stage, [&](size_t u, HmmStatistics* stats) {
      units[u] = e_step(evaluator, u, iteration, stats);
    });
    TrainingIteration record;
    record.stage = stage;
    record.iteration = iteration;
    record.num_frames = total.num_valid_frames;
    for (const int64_t n : units) record.num_units += n;
    if (record.num_units == 0) {
      throw Error(StrCat("HMM training (", stage, "): no ", stage == "embedded" ? "utterance" : "segment",
                         " could be used: every one is shorter than its states or has no state path"));
    }
    record.log_likelihood_per_frame =
        total.num_valid_frames > 0 ? total.log_likelihood / static_cast<double>(total.num_valid_frames) : 0.0;
    UpdateModels(total, floor, options, set, &record);
    record.seconds = SecondsSince(start);
    summary->iterations.push_back(record);
    if (options.on_iteration) options.on_iteration(record);
    const double gain = record.log_likelihood_per_frame - previous;
    previous = record.log_likelihood_per_frame;
    summary->converged = iteration > 1 && gain < options.convergence_threshold;
    if (summary->converged) break;
  }
}

// Warnings that an E-step raises once per utterance or segment, collected
// across threads and iterations, reported in utterance order.
class SkipLog {
 public:
  explicit SkipLog(size_t num_utterances) : messages_(num_utterances) {}
  // Thread-safe for distinct u.
  void Note(size_t u, const std::string& message) {
    if (messages_[u].empty()) messages_[u] = message;
  }
  void AppendTo(std::vector<std::string>* warnings) const {
    for (const std::string& m : messages_) {
      if (!m.empty()) warnings->push_back(m);
    }
  }
  bool Any() const {
    for (const std::string& m : messages_) {
      if (!m.empty()) return true;
    }
    return false;
  }
  const std::string& message(size_t u) const { return messages_[u]; }

 private:
  std::vector<std::string> messages_;
};

// Per-model tallies of segments skipped by the segment stages (in the
// first iteration).
class SegmentSkips {
 public:
  explicit SegmentSkips(size_t num_utterances) : per_utterance_(num_utterances) {}
  void Note(size_t u, int model_index) { ++per_utterance_[u][model_index]; }
  void AppendTo(const HmmModelSet& set, const std::string& stage, std::vector<std::string>* warnings) const {
    std::map<int, int64_t> total;
    for (const auto& m : per_utterance_) {
      for (const auto& [model, count] : m) total[model] += count;
    }
    for (const auto& [model, count] : total) {
      warnings->push_back(StrCat(stage, ": model ", Quote(set.models[static_cast<size_t>(model)].name), ": ", count,
                                 " segment(s) too short for its ", set.models[static_cast<size_t>(model)].num_states(),
                                 " states or without a state path, skipped"));
    }
  }

 private:
  std::vector<std::map<int, int64_t>> per_utterance_;
};

// The occurrences of one segment alone: the model, pinned to the segment.
std::vector<ModelOccurrence> SegmentOccurrence(int model_index, const LabelledSegment& s) {
  return {ModelOccurrence{model_index, 0, s.num_frames()}};
}

// The occurrences of a whole utterance, free (window < 0) or within ±window
// frames of the labels.
std::vector<ModelOccurrence> UtteranceOccurrences(const TrainingUtterance& u, const std::vector<int>& models,
                                                  int window) {
  std::vector<ModelOccurrence> occurrences;
  const int64_t total = u.num_frames();
  for (size_t k = 0; k < u.segments.size(); ++k) {
    ModelOccurrence o;
    o.model_index = models[k];
    if (window < 0) {
      o.first_frame = 0;
      o.end_frame = total;
    } else {
      o.first_frame = std::max<int64_t>(0, u.segments[k].begin_frame - window);
      o.end_frame = std::min<int64_t>(total, u.segments[k].end_frame + window);
    }
    occurrences.push_back(o);
  }
  return occurrences;
}

// Why utterance u cannot be aligned at all, or "" if it has enough frames.
std::string TooShort(const HmmModelSet& set, const TrainingUtterance& u, const std::vector<int>& models) {
  int64_t states = 0;
  for (const int m : models) states += set.models[static_cast<size_t>(m)].num_states();
  if (u.num_frames() >= states && !u.segments.empty()) return "";
  return StrCat("utterance ", Quote(u.id), ": ", u.num_frames(), " frames for ", u.segments.size(),
                " labels whose models have ", states, " states; expected at least one frame per state, skipped");
}

void FailIfAlone(const std::vector<TrainingUtterance>& utterances, const SkipLog& skips) {
  if (utterances.size() == 1 && skips.Any()) {
    std::string message = skips.message(0);
    const std::string suffix = ", skipped";
    if (message.size() > suffix.size() && message.compare(message.size() - suffix.size(), suffix.size(), suffix) == 0) {
      message.resize(message.size() - suffix.size());
    }
    throw Error(message);
  }
}

TrainingSummary SegmentStage(const std::string& stage, bool viterbi, const std::vector<TrainingUtterance>& utterances,
                             const HmmTrainingOptions& options, const Eigen::VectorXd& floor, HmmModelSet* set,
                             TrainingSummary summary) {
  const std::vector<std::vector<int>> models = ModelIndices(*set, utterances);
  SegmentSkips skips(utterances.size());
  auto e_step = [&](const HmmEvaluator& evaluator, size_t u, int iteration, HmmStatistics* stats) -> int64_t {
    const TrainingUtterance& utt = utterances[u];
    int64_t used = 0;
    for (size_t k = 0; k < utt.segments.size(); ++k) {
      const LabelledSegment& s = utt.segments[k];
      const int m = models[u][k];
      if (s.num_frames() < set->models[static_cast<size_t>(m)].num_states()) {
        if (iteration == 1) skips.Note(u, m);
        continue;
      }
      const std::vector<ModelOccurrence> occurrence = SegmentOccurrence(m, s);
      bool ok = false;
      if (viterbi) {
        const std::optional<StatePath> path =
            evaluator.Viterbi(utt.features, utt.valid, s.begin_frame, s.end_frame, occurrence);
        if (path) {
          evaluator.AccumulatePath(utt.features, utt.valid, s.begin_frame, occurrence, *path, stats);
          ok = true;
        }
      } else {
        ok = std::isfinite(
            evaluator.ForwardBackward(utt.features, utt.valid, s.begin_frame, s.end_frame, occurrence, stats));
      }
      if (ok) {
        ++used;
      } else if (iteration == 1) {
        skips.Note(u, m);
      }
    }
    return used;
  };
  const Clock::time_point start = Clock::now();
  RunIterations(stage, utterances, options, floor, e_step, set, &summary);
  skips.AppendTo(*set, stage, &summary.warnings);
  summary.seconds += SecondsSince(start);
  return summary;
}

// One utterance's embedded E-step (forward-backward over its whole label
// sequence, each model within `window` frames of its labels; < 0: free), as
// ReestimateEmbedded and AccumulateEmbedded share it. Skipped utterances and
// those with no state path give false (the latter noted in `skips`, an
// Error when it is the only utterance); otherwise *stats holds its
// statistics.
bool EmbeddedEStep(const HmmEvaluator& evaluator, const std::vector<TrainingUtterance>& utterances,
                   const std::vector<std::vector<int>>& models, int window, size_t u, SkipLog* skips,
                   HmmStatistics* stats) {
  if (!skips->message(u).empty()) return false;
  const TrainingUtterance& utt = utterances[u];
  HmmStatistics local;
  const double log_p = evaluator.ForwardBackward(utt.features, utt.valid, 0, utt.num_frames(),
                                                 UtteranceOccurrences(utt, models[u], window), &local);
  if (!std::isfinite(log_p)) {
    const std::string message = StrCat("utterance ", Quote(utt.id), ": no state path keeps every model within ",
                                       window, " frames of its labels");
    if (utterances.size() == 1) throw Error(message);
    skips->Note(u, message + ", skipped");
    return false;
  }
  local.num_utterances = 1;
  *stats = std::move(local);
  return true;
}

}  // namespace

void HmmTrainingOptions::Check() const {
  auto fail = [](const std::string& field, const std::string& expected, double got) {
    throw Error(StrCat("HMM training options: ", field, " must be ", expected, ", got ", got));
  };
  if (num_states < 1) fail("num_states", ">= 1", num_states);
  if (!(initial_self_loop > 0.0 && initial_self_loop < 1.0)) fail("initial_self_loop", "in (0, 1)", initial_self_loop);
  if (max_iterations < 1) fail("max_iterations", ">= 1", max_iterations);
  if (!(convergence_threshold >= 0.0)) fail("convergence_threshold", ">= 0", convergence_threshold);
  if (!(variance_floor_fraction >= 0.0 && variance_floor_fraction < 1.0)) {
    fail("variance_floor_fraction", "in [0, 1)", variance_floor_fraction);
  }
  if (!(min_occupancy >= 0.0)) fail("min_occupancy", ">= 0", min_occupancy);
  if (!(duration_variance_floor > 0.0 && std::isfinite(duration_variance_floor))) {
    fail("duration_variance_floor", "finite and > 0", duration_variance_floor);
  }
}

TrainingSummary InitializeModels(const std::vector<TrainingUtterance>& utterances,
                                 const std::vector<std::string>& model_names, const HmmTrainingOptions& options,
                                 HmmModelSet* set) {
  FACEWORK_CHECK(set != nullptr);
  options.Check();
  if (utterances.empty()) throw Error("HMM training: no utterances");
  const int64_t dims = utterances.front().features.cols();
  if (dims <= 0) throw Error(StrCat("utterance ", Quote(utterances.front().id), ": no features"));
  CheckUtterances(utterances, dims);
  const Clock::time_point start = Clock::now();
  const DiagonalGaussian global = GlobalStatistics(utterances);
  const Eigen::VectorXd floor = VarianceFloor(global, options.variance_floor_fraction);
  DiagonalGaussian flat = global;
  flat.variance = flat.variance.cwiseMax(floor);

  const int n = options.num_states;
  HmmModelSet result;
  result.vector_size = static_cast<int>(dims);
  result.stream_widths = {static_cast<int>(dims)};
  result.parameter_kind = kHtkUser;
  const std::vector<std::string> names = model_names.empty() ? DistinctLabels(utterances) : model_names;
  for (const std::string& name : names) {
    HmmModelSet::Model m;
    m.name = name;
    for (int j = 0; j < n; ++j) {
      m.state_ids.push_back(static_cast<int>(result.states.size()));
      result.states.push_back(flat);
    }
    m.transition_id = static_cast<int>(result.transitions.size());
    result.transitions.push_back(LeftToRightTransitions(n, options.initial_self_loop));
    result.models.push_back(std::move(m));
  }
  result.Check();
  const std::vector<std::vector<int>> models = ModelIndices(result, utterances);

  // The uniform segmentation.
  HmmStatistics uniform;
  {
    const HmmEvaluator evaluator(result);
    uniform = Accumulate(utterances.size(), options, "init (uniform)", [&](size_t u, HmmStatistics* stats) {
      const TrainingUtterance& utt = utterances[u];
      for (size_t k = 0; k < utt.segments.size(); ++k) {
        const LabelledSegment& s = utt.segments[k];
        const int64_t length = s.num_frames();
        if (length < n) continue;
        StatePath path;
        for (int64_t f = 0; f < length; ++f) {
          path.occurrence.push_back(0);
          path.state.push_back(static_cast<int>(f * n / length));
        }
        evaluator.AccumulatePath(utt.features, utt.valid, s.begin_frame, SegmentOccurrence(models[u][k], s), path,
                                 stats);
      }
    });
  }
  TrainingSummary summary;
  std::set<int> seen;
  for (const auto& [model_index, d] : uniform.durations) seen.insert(model_index);
  for (size_t m = 0; m < result.models.size(); ++m) {
    if (seen.count(static_cast<int>(m)) == 0) {
      summary.warnings.push_back(StrCat("init: model ", Quote(result.models[m].name), ": no segment of at least ", n,
                                        " frames; started flat (global mean and variance)"));
    }
  }
  TrainingIteration ignored;
  UpdateModels(uniform, floor, options, &result, &ignored);
  summary.seconds = SecondsSince(start);
  summary = SegmentStage("init", true, utterances, options, floor, &result, std::move(summary));
  *set = std::move(result);
  return summary;
}

TrainingSummary ReestimateInSegments(const std::vector<TrainingUtterance>& utterances,
                                     const HmmTrainingOptions& options, HmmModelSet* set) {
  FACEWORK_CHECK(set != nullptr);
  options.Check();
  set->Check();
  CheckUtterances(utterances, set->vector_size);
  const Eigen::VectorXd floor = VarianceFloor(GlobalStatistics(utterances), options.variance_floor_fraction);
  HmmModelSet result = *set;
  TrainingSummary summary = SegmentStage("segmental", false, utterances, options, floor, &result, TrainingSummary());
  *set = std::move(result);
  return summary;
}

TrainingSummary ReestimateEmbedded(const std::vector<TrainingUtterance>& utterances, const HmmTrainingOptions& options,
                                   HmmModelSet* set) {
  FACEWORK_CHECK(set != nullptr);
  options.Check();
  set->Check();
  CheckUtterances(utterances, set->vector_size);
  const Clock::time_point start = Clock::now();
  const Eigen::VectorXd floor = VarianceFloor(GlobalStatistics(utterances), options.variance_floor_fraction);
  HmmModelSet result = *set;
  const std::vector<std::vector<int>> models = ModelIndices(result, utterances);
  SkipLog skips(utterances.size());
  for (size_t u = 0; u < utterances.size(); ++u) skips.Note(u, TooShort(result, utterances[u], models[u]));
  FailIfAlone(utterances, skips);
  const int window = options.window_frames;
  auto e_step = [&](const HmmEvaluator& evaluator, size_t u, int, HmmStatistics* stats) -> int64_t {
    return EmbeddedEStep(evaluator, utterances, models, window, u, &skips, stats) ? 1 : 0;
  };
  TrainingSummary summary;
  RunIterations("embedded", utterances, options, floor, e_step, &result, &summary);
  skips.AppendTo(&summary.warnings);
  summary.seconds = SecondsSince(start);
  *set = std::move(result);
  return summary;
}

HmmStatistics AccumulateEmbedded(const std::vector<TrainingUtterance>& utterances, const HmmTrainingOptions& options,
                                 const HmmModelSet& set, std::vector<std::string>* warnings) {
  options.Check();
  set.Check();
  CheckUtterances(utterances, set.vector_size);
  const std::vector<std::vector<int>> models = ModelIndices(set, utterances);
  SkipLog skips(utterances.size());
  for (size_t u = 0; u < utterances.size(); ++u) skips.Note(u, TooShort(set, utterances[u], models[u]));
  FailIfAlone(utterances, skips);
  const HmmEvaluator evaluator(set);
  const int window = options.window_frames;
  HmmStatistics total = Accumulate(utterances.size(), options, "embedded statistics", [&](size_t u,
                                                                                          HmmStatistics* stats) {
    EmbeddedEStep(evaluator, utterances, models, window, u, &skips, stats);
  });
  if (total.num_utterances == 0) {
    throw Error("HMM statistics: no utterance could be used: every one is shorter than its states or has no state path");
  }
  if (warnings != nullptr) skips.AppendTo(warnings);
  return total;
}

ScoreSummary ScoreUtterances(const HmmModelSet& set, const std::vector<TrainingUtterance>& utterances,
                             const HmmTrainingOptions& options) {
  set.Check();
  CheckUtterances(utterances, set.vector_size);
  const std::vector<std::vector<int>> models = ModelIndices(set, utterances);
  const HmmEvaluator evaluator(set);
  std::vector<double> log_p(utterances.size(), 0.0);
  std::vector<int64_t> frames(utterances.size(), 0);
  SkipLog skips(utterances.size());
  ParallelFor(0, static_cast<int64_t>(utterances.size()), options.num_threads, [&](int64_t i) {
    const size_t u = static_cast<size_t>(i);
    const TrainingUtterance& utt = utterances[u];
    const std::string too_short = TooShort(set, utt, models[u]);
    if (!too_short.empty()) {
      skips.Note(u, too_short);
      return;
    }
    const double value =
        evaluator.ForwardBackward(utt.features, utt.valid, 0, utt.num_frames(),
                                  UtteranceOccurrences(utt, models[u], options.window_frames), nullptr);
    if (!std::isfinite(value)) {
      skips.Note(u, StrCat("utterance ", Quote(utt.id), ": no state path keeps every model within ",
                           options.window_frames, " frames of its labels, skipped"));
      return;
    }
    log_p[u] = value;
    frames[u] = utt.NumValidFrames();
  });
  ScoreSummary summary;
  double total = 0;
  for (size_t u = 0; u < utterances.size(); ++u) {
    if (!skips.message(u).empty()) continue;
    total += log_p[u];
    summary.num_frames += frames[u];
    ++summary.num_utterances;
  }
  skips.AppendTo(&summary.warnings);
  if (summary.num_utterances == 0) {
    throw Error(StrCat("HMM scoring: every utterance was skipped (", summary.warnings.front(), ")"));
  }
  summary.log_likelihood_per_frame = summary.num_frames > 0 ? total / static_cast<double>(summary.num_frames) : 0.0;
  return summary;
}

HmmModelSet CloneTriphones(const HmmModelSet& monophones, const std::vector<std::string>& triphone_names) {
  monophones.Check();
  HmmModelSet set = monophones;
  if (set.transition_names.empty()) set.transition_names.assign(set.transitions.size(), "");
  std::set<std::string> names;
  for (const HmmModelSet::Model& m : set.models) names.insert(m.name);
  std::vector<std::string> missing;
  for (const std::string& name : triphone_names) {
    if (names.count(name) != 0) continue;
    const std::string phone = CentralPhone(name);
    const HmmModelSet::Model* mono = monophones.Find(phone);
    if (mono == nullptr) {
      missing.push_back(Quote(name));
      continue;
    }
    HmmModelSet::Model m;
    m.name = name;
    for (const int id : mono->state_ids) {
      m.state_ids.push_back(static_cast<int>(set.states.size()));
      set.states.push_back(monophones.states[static_cast<size_t>(id)]);
      if (!set.state_names.empty()) set.state_names.emplace_back();
    }
    m.transition_id = mono->transition_id;
    std::string& transition_name = set.transition_names[static_cast<size_t>(m.transition_id)];
    if (transition_name.empty()) transition_name = "T_" + phone;
    m.durations = mono->durations;
    names.insert(name);
    set.models.push_back(std::move(m));
  }
  if (!missing.empty()) {
    throw Error(StrCat("triphone cloning: the central phone of ", missing.size(),
                       " model(s) has no model: ", Join(missing, ", ")));
  }
  set.Check();
  return set;
}

}  // namespace facework
