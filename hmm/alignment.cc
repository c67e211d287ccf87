#include "hmm/alignment.h"

#include <algorithm>
#include <cmath>
#include <deque>
#include <limits>
#include <set>
#include <utility>

#include "core/error.h"
#include "core/parallel.h"
#include "core/strings.h"

namespace facework {
namespace {

constexpr double kLogZero = -std::numeric_limits<double>::infinity();

double SafeLog(double p) { return p > 0 ? std::log(p) : kLogZero; }

// The arcs of one model's (N+2) x (N+2) matrix with a_ij > 0, in logarithms.
struct ModelArcs {
  std::vector<std::pair<int, double>> entries;              // (emitting state, log a_0j)
  std::vector<std::vector<std::pair<int, double>>> within;  // per state: (to, log a_ij), self loop included
  std::vector<double> exit;                                 // per state: log a_i,N+1
};

ModelArcs ArcsOf(const HmmModelSet& set, int model_index) {
  const HmmModelSet::Model& model = set.models[static_cast<size_t>(model_index)];
  const Eigen::MatrixXd& a = set.transitions[static_cast<size_t>(model.transition_id)];
  const int n = model.num_states();
  ModelArcs arcs;
  arcs.within.resize(static_cast<size_t>(n));
  arcs.exit.assign(static_cast<size_t>(n), kLogZero);
  for (int j = 0; j < n; ++j) {
    if (a(0, j + 1) > 0) arcs.entries.emplace_back(j, std::log(a(0, j + 1)));
  }
  for (int i = 0; i < n; ++i) {
    for (int j = 0; j < n; ++j) {
      if (a(i + 1, j + 1) > 0) arcs.within[static_cast<size_t>(i)].emplace_back(j, std::log(a(i + 1, j + 1)));
    }
    arcs.exit[static_cast<size_t>(i)] = SafeLog(a(i + 1, n + 1));
  }
  return arcs;
}

// Model indices of the utterance's labels; throws listing the unknown ones.
std::vector<int> ModelIndices(const HmmModelSet& set, const TrainingUtterance& utterance) {
  std::vector<int> indices;
  std::vector<std::string> unknown;
  for (const LabelledSegment& s : utterance.segments) {
    const int index = set.FindIndex(s.label);
    if (index < 0 && std::find(unknown.begin(), unknown.end(), s.label) == unknown.end()) unknown.push_back(s.label);
    indices.push_back(index);
  }
  if (!unknown.empty()) {
    std::string list;
    for (const std::string& u : unknown) list += (list.empty() ? "" : ", ") + Quote(u);
    throw Error(StrCat("utterance ", Quote(utterance.id), ": no model for the labels ", list));
  }
  return indices;
}

// Frames a segment of model m needs at least under the options.
int64_t MinimumFrames(const HmmModelSet& set, int model_index, const AlignmentOptions& options) {
  return std::max<int64_t>(static_cast<int64_t>(MinimumStatesOnPath(set, model_index)) * options.min_state_frames,
                           options.min_segment_frames);
}

std::string MinimaText(const AlignmentOptions& options) {
  return StrCat("at least ", options.min_state_frames, " frame(s) per state and ", options.min_segment_frames,
                " per segment");
}

// The segments of an alignment from its states (which tile the frames in
// label order): one per label of the utterance, from its first state's
// first frame to its last state's end.
void SetSegmentsFromStates(const TrainingUtterance& utterance, Alignment* alignment) {
  alignment->segments.clear();
  for (const LabelledSegment& g : utterance.segments) alignment->segments.push_back({g.label, 0, 0});
  for (const AlignedState& s : alignment->states) {
    LabelledSegment& segment = alignment->segments[static_cast<size_t>(s.segment)];
    if (segment.num_frames() == 0) segment.begin_frame = s.begin_frame;
    segment.end_frame = s.end_frame;
  }
}

// The checks every alignment starts with; the model index of each label.
std::vector<int> CheckedModels(const HmmEvaluator& evaluator, const TrainingUtterance& utterance,
                               const AlignmentOptions& options) {
  options.Check();
  utterance.Check();
  std::vector<int> models = ModelIndices(evaluator.set(), utterance);
  if (utterance.segments.empty()) throw Error(StrCat("utterance ", Quote(utterance.id), ": no labels to align"));
  return models;
}

// The Viterbi on the expanded lattice described in alignment.h. Occurrence
// k may only be occupied at frames [ranges[k].first, ranges[k].second).
std::optional<Alignment> BestPath(const HmmEvaluator& evaluator, const TrainingUtterance& utterance,
                                  const std::vector<int>& models,
                                  const std::vector<std::pair<int64_t, int64_t>>& ranges,
                                  const AlignmentOptions& options) {
  const HmmModelSet& set = evaluator.set();
  const int64_t num_frames = utterance.num_frames();
  const int num_occurrences = static_cast<int>(models.size());
  const int ms = options.min_state_frames;
  const int mg = options.min_segment_frames;
  // Node (k, j, a, b) -> base[k] + (j ms + a) mg + b.
  std::vector<int> base(static_cast<size_t>(num_occurrences) + 1, 0);
  std::vector<ModelArcs> arcs;
  std::vector<const HmmModelSet::Model*> model_of;
  for (int k = 0; k < num_occurrences; ++k) {
    model_of.push_back(&set.models[static_cast<size_t>(models[static_cast<size_t>(k)])]);
    arcs.push_back(ArcsOf(set, models[static_cast<size_t>(k)]));
    base[static_cast<size_t>(k) + 1] = base[static_cast<size_t>(k)] + model_of.back()->num_states() * ms * mg;
  }
  const int num_nodes = base.back();
  auto node = [&](int k, int j, int a, int b) { return base[static_cast<size_t>(k)] + (j * ms + a) * mg + b; };
  auto allowed = [&](int k, int64_t t) {
    return t >= ranges[static_cast<size_t>(k)].first && t < ranges[static_cast<size_t>(k)].second;
  };

  std::vector<double> previous(static_cast<size_t>(num_nodes), kLogZero);
  std::vector<double> current(static_cast<size_t>(num_nodes), kLogZero);
  std::vector<int> back(static_cast<size_t>(num_frames * num_nodes), -1);
  auto relax = [&](int64_t t, int to, double score, int from) {
    double& slot = current[static_cast<size_t>(to)];
    if (score > slot) {
      slot = score;
      back[static_cast<size_t>(t * num_nodes + to)] = from;
    }
  };
  for (int64_t t = 0; t < num_frames; ++t) {
    std::fill(current.begin(), current.end(), kLogZero);
    if (t == 0) {
      if (allowed(0, 0)) {
        for (const auto& [to, log_p] : arcs[0].entries) relax(0, node(0, to, 0, 0), log_p, -1);
      }
    } else {
      for (int k = 0; k < num_occurrences; ++k) {
        if (!allowed(k, t - 1)) continue;
        const int n = model_of[static_cast<size_t>(k)]->num_states();
        const bool stay = allowed(k, t);
        const bool enter_next = k + 1 < num_occurrences && allowed(k + 1, t);
        for (int j = 0; j < n; ++j) {
          for (int a = 0; a < ms; ++a) {
            for (int b = 0; b < mg; ++b) {
              const int from = node(k, j, a, b);
              const double score = previous[static_cast<size_t>(from)];
              if (score == kLogZero) continue;
              const int b_next = std::min(b + 1, mg - 1);
              if (stay) {
                for (const auto& [to, log_p] : arcs[static_cast<size_t>(k)].within[static_cast<size_t>(j)]) {
                  if (to == j) {
                    relax(t, node(k, j, std::min(a + 1, ms - 1), b_next), score + log_p, from);
                  } else if (a == ms - 1) {
                    relax(t, node(k, to, 0, b_next), score + log_p, from);
                  }
                }
              }
              const double exit = arcs[static_cast<size_t>(k)].exit[static_cast<size_t>(j)];
              if (enter_next && a == ms - 1 && b == mg - 1 && exit != kLogZero) {
                for (const auto& [to, log_p] : arcs[static_cast<size_t>(k) + 1].entries) {
                  relax(t, node(k + 1, to, 0, 0), score + exit + log_p, from);
                }
              }
            }
          }
        }
      }
    }
    // Observation log-densities, once per state of each occupiable model.
    const bool valid = utterance.valid[static_cast<size_t>(t)] != 0;
    for (int k = 0; k < num_occurrences; ++k) {
      if (!allowed(k, t)) continue;
      const HmmModelSet::Model& model = *model_of[static_cast<size_t>(k)];
      for (int j = 0; j < model.num_states(); ++j) {
        double log_b = 0;
        bool computed = false;
        for (int a = 0; a < ms; ++a) {
          for (int b = 0; b < mg; ++b) {
            double& slot = current[static_cast<size_t>(node(k, j, a, b))];
            if (slot == kLogZero) continue;
            if (valid && !computed) {
              log_b = evaluator.LogDensity(model.state_ids[static_cast<size_t>(j)],
                                           utterance.features.row(t).transpose());
              computed = true;
            }
            slot += log_b;
          }
        }
      }
    }
    std::swap(previous, current);
  }

  // Leave the last model through its exit after the last frame.
  const int last = num_occurrences - 1;
  double best = kLogZero;
  int best_node = -1;
  for (int j = 0; j < model_of[static_cast<size_t>(last)]->num_states(); ++j) {
    const int n = node(last, j, ms - 1, mg - 1);
    const double score =
        previous[static_cast<size_t>(n)] + arcs[static_cast<size_t>(last)].exit[static_cast<size_t>(j)];
    if (score > best) {
      best = score;
      best_node = n;
    }
  }
  if (best_node < 0 || std::isnan(best)) return std::nullopt;

  // Back-trace; node -> (occurrence, state).
  std::vector<int> occurrence_of(static_cast<size_t>(num_nodes));
  for (int k = 0; k < num_occurrences; ++k) {
    for (int n = base[static_cast<size_t>(k)]; n < base[static_cast<size_t>(k) + 1]; ++n) {
      occurrence_of[static_cast<size_t>(n)] = k;
    }
  }
  std::vector<int> frame_occurrence(static_cast<size_t>(num_frames));
  std::vector<int> frame_state(static_cast<size_t>(num_frames));
  int n = best_node;
  for (int64_t t = num_frames - 1; t >= 0; --t) {
    FACEWORK_CHECK_GE(n, 0);
    const int k = occurrence_of[static_cast<size_t>(n)];
    frame_occurrence[static_cast<size_t>(t)] = k;
    frame_state[static_cast<size_t>(t)] = (n - base[static_cast<size_t>(k)]) / (ms * mg);
    n = back[static_cast<size_t>(t * num_nodes + n)];
  }
  FACEWORK_CHECK_EQ(n, -1);

  Alignment alignment;
  alignment.id = utterance.id;
  alignment.log_likelihood = best;
  int64_t begin = 0;
  for (int64_t t = 1; t <= num_frames; ++t) {
    const bool change = t == num_frames ||
                        frame_occurrence[static_cast<size_t>(t)] != frame_occurrence[static_cast<size_t>(t - 1)] ||
                        frame_state[static_cast<size_t>(t)] != frame_state[static_cast<size_t>(t - 1)];
    if (!change) continue;
    alignment.states.push_back(
        {frame_occurrence[static_cast<size_t>(begin)], frame_state[static_cast<size_t>(begin)], begin, t});
    begin = t;
  }
  SetSegmentsFromStates(utterance, &alignment);
  return alignment;
}

}  // namespace

void AlignmentOptions::Check() const {
  if (min_state_frames < 1) {
    throw Error(StrCat("alignment options: min_state_frames must be >= 1, got ", min_state_frames));
  }
  if (min_segment_frames < 1) {
    throw Error(StrCat("alignment options: min_segment_frames must be >= 1, got ", min_segment_frames));
  }
}

int MinimumStatesOnPath(const HmmModelSet& set, int model_index) {
  FACEWORK_CHECK(model_index >= 0 && model_index < static_cast<int>(set.models.size()));
  const HmmModelSet::Model& model = set.models[static_cast<size_t>(model_index)];
  const Eigen::MatrixXd& a = set.transitions[static_cast<size_t>(model.transition_id)];
  const int n = model.num_states();
  // Breadth-first search from the entry: depth(j) = emitting states visited
  // up to and including j.
  std::vector<int> depth(static_cast<size_t>(n), -1);
  std::deque<int> queue;
  for (int j = 0; j < n; ++j) {
    if (a(0, j + 1) > 0) {
      depth[static_cast<size_t>(j)] = 1;
      queue.push_back(j);
    }
  }
  while (!queue.empty()) {
    const int i = queue.front();
    queue.pop_front();
    if (a(i + 1, n + 1) > 0) return depth[static_cast<size_t>(i)];  // BFS: the first exit found is the nearest
    for (int j = 0; j < n; ++j) {
      if (a(i + 1, j + 1) > 0 && depth[static_cast<size_t>(j)] < 0) {
        depth[static_cast<size_t>(j)] = depth[static_cast<size_t>(i)] + 1;
        queue.push_back(j);
      }
    }
  }
  throw Error(StrCat("model ", Quote(model.name), ": its exit cannot be reached from its entry"));
}

Alignment AlignInSegments(const HmmEvaluator& evaluator, const TrainingUtterance& utterance,
                          const AlignmentOptions& options) {
  const std::vector<int> models = CheckedModels(evaluator, utterance, options);
  const std::string what = StrCat("utterance ", Quote(utterance.id));
  std::vector<std::pair<int64_t, int64_t>> ranges;
  for (size_t k = 0; k < models.size(); ++k) {
    const LabelledSegment& s = utterance.segments[k];
    const int64_t needed = MinimumFrames(evaluator.set(), models[k], options);
    if (s.num_frames() < needed) {
      throw Error(StrCat(what, ": segment ", k + 1, " ", Quote(s.label), " has ", s.num_frames(),
                         " frame(s), expected at least ", needed, " for its model under ", MinimaText(options)));
    }
    ranges.emplace_back(s.begin_frame, s.end_frame);
  }
  std::optional<Alignment> alignment = BestPath(evaluator, utterance, models, ranges, options);
  if (!alignment) throw Error(StrCat(what, ": no state path stays inside the segments"));
  return std::move(*alignment);
}

Alignment AlignFree(const HmmEvaluator& evaluator, const TrainingUtterance& utterance,
                    const AlignmentOptions& options) {
  const std::vector<int> models = CheckedModels(evaluator, utterance, options);
  const std::string what = StrCat("utterance ", Quote(utterance.id));
  const int64_t num_frames = utterance.num_frames();
  std::vector<int64_t> needed;
  int64_t total = 0;
  for (const int m : models) {
    needed.push_back(MinimumFrames(evaluator.set(), m, options));
    total += needed.back();
  }
  if (total > num_frames) {
    throw Error(StrCat(what, ": ", num_frames, " frames are too few for its ", models.size(), " labels under ",
                       MinimaText(options), ": expected at least ", total));
  }
  // Occurrence k can only be occupied after its predecessors' minima and
  // before its successors' (pruning that changes no path).
  std::vector<std::pair<int64_t, int64_t>> ranges;
  int64_t before = 0;
  for (size_t k = 0; k < models.size(); ++k) {
    const int64_t after = total - before - needed[k];
    ranges.emplace_back(before, num_frames - after);
    before += needed[k];
  }
  std::optional<Alignment> alignment = BestPath(evaluator, utterance, models, ranges, options);
  if (!alignment) throw Error(StrCat(what, ": no state path through its labels' models"));
  return std::move(*alignment);
}

namespace {

// One emitting state of AlignFreeWithDurations()'s sequence.
struct DurationState {
  int segment = 0;
  int state = 0;
  int state_id = 0;
  int min_frames = 1;
  double mean = 0;
  double variance = 1;
};

// The explicit-duration Viterbi of AlignFreeWithDurations(), durations up to
// ⌈m + 8 √v⌉ + 10 frames when capped, else up to T; nullopt when no path fits.
std::optional<Alignment> BestDurationPath(const HmmEvaluator& evaluator, const TrainingUtterance& utterance,
                                          const std::vector<DurationState>& states, bool capped) {
  const int64_t num_frames = utterance.num_frames();
  const size_t num_states = states.size();
  // Cumulative emission log-densities per state: c[s][t] = Σ_{τ < t} log b_s(o_τ).
  std::vector<std::vector<double>> c(num_states, std::vector<double>(static_cast<size_t>(num_frames) + 1, 0.0));
  for (size_t s = 0; s < num_states; ++s) {
    for (int64_t t = 0; t < num_frames; ++t) {
      const double b = utterance.valid[static_cast<size_t>(t)] != 0
                           ? evaluator.LogDensity(states[s].state_id, utterance.features.row(t).transpose())
                           : 0.0;
      c[s][static_cast<size_t>(t) + 1] = c[s][static_cast<size_t>(t)] + b;
    }
  }
  // Earliest and latest end of each state under the minima.
  std::vector<int64_t> earliest(num_states), latest(num_states);
  int64_t before = 0, total = 0;
  for (const DurationState& d : states) total += d.min_frames;
  for (size_t s = 0; s < num_states; ++s) {
    before += states[s].min_frames;
    earliest[s] = before;
    latest[s] = num_frames - (total - before);
  }
  // delta[s][t]: best log-probability of states 0..s tiling [0, t).
  std::vector<std::vector<double>> delta(num_states,
                                         std::vector<double>(static_cast<size_t>(num_frames) + 1, kLogZero));
  std::vector<std::vector<int32_t>> length(num_states, std::vector<int32_t>(static_cast<size_t>(num_frames) + 1, 0));
  for (size_t s = 0; s < num_states; ++s) {
    const DurationState& d = states[s];
    const int64_t max_d =
        capped ? static_cast<int64_t>(std::ceil(d.mean + 8 * std::sqrt(d.variance))) + 10 : num_frames;
    const double log_norm = -0.5 * std::log(2 * M_PI * d.variance);
    for (int64_t t = earliest[s]; t <= latest[s]; ++t) {
      double best = kLogZero;
      int32_t best_d = 0;
      for (int64_t k = d.min_frames; k <= std::min(max_d, t); ++k) {
        const double previous = s == 0 ? (t - k == 0 ? 0.0 : kLogZero) : delta[s - 1][static_cast<size_t>(t - k)];
        if (previous == kLogZero) continue;
        const double dk = static_cast<double>(k) - d.mean;
        const double score = previous + log_norm - 0.5 * dk * dk / d.variance + c[s][static_cast<size_t>(t)] -
                             c[s][static_cast<size_t>(t - k)];
        if (score > best) best = score, best_d = static_cast<int32_t>(k);  // ties: the shortest
      }
      delta[s][static_cast<size_t>(t)] = best;
      length[s][static_cast<size_t>(t)] = best_d;
    }
  }
  if (delta[num_states - 1][static_cast<size_t>(num_frames)] == kLogZero) return std::nullopt;
  Alignment out;
  out.id = utterance.id;
  out.log_likelihood = delta[num_states - 1][static_cast<size_t>(num_frames)];
  int64_t t = num_frames;
  for (size_t s = num_states; s-- > 0;) {
    const int64_t k = length[s][static_cast<size_t>(t)];
    out.states.push_back({states[s].segment, states[s].state, t - k, t});
    t -= k;
  }
  std::reverse(out.states.begin(), out.states.end());
  SetSegmentsFromStates(utterance, &out);
  return out;
}

}  // namespace

Alignment AlignFreeWithDurations(const HmmEvaluator& evaluator, const TrainingUtterance& utterance,
                                 const AlignmentOptions& options) {
  const std::vector<int> models = CheckedModels(evaluator, utterance, options);
  const std::string what = StrCat("utterance ", Quote(utterance.id));
  std::vector<DurationState> states;
  int64_t needed = 0;
  for (size_t k = 0; k < models.size(); ++k) {
    const HmmModelSet::Model& m = evaluator.set().models[static_cast<size_t>(models[k])];
    if (m.durations.size() != m.state_ids.size()) {
      throw Error(StrCat(what, ": model ", Quote(m.name), " has no state durations; expected one per state (dur.mmf)"));
    }
    const int n = m.num_states();
    const int min_frames = std::max(options.min_state_frames, (options.min_segment_frames + n - 1) / n);
    for (int j = 0; j < n; ++j) {
      const DurationGaussian& g = m.durations[static_cast<size_t>(j)];
      states.push_back({static_cast<int>(k), j, m.state_ids[static_cast<size_t>(j)], min_frames, g.mean_frames,
                        std::max(g.variance_frames, 1e-6)});
      needed += min_frames;
    }
  }
  if (needed > utterance.num_frames()) {
    throw Error(StrCat(what, ": ", utterance.num_frames(), " frames are too few for its ", models.size(),
                       " labels under ", MinimaText(options), " (every state visited): expected at least ", needed));
  }
  std::optional<Alignment> alignment = BestDurationPath(evaluator, utterance, states, true);
  if (!alignment) alignment = BestDurationPath(evaluator, utterance, states, false);
  if (!alignment) throw Error(StrCat(what, ": no state path through its labels' models"));
  return std::move(*alignment);
}

AlignmentBatch AlignUtterances(const HmmEvaluator& evaluator, const std::vector<TrainingUtterance>& utterances,
                               AlignmentMode mode, const AlignmentOptions& options) {
  options.Check();
  // Unknown labels of the whole batch first, listed together.
  std::vector<std::string> unknown;
  std::set<std::string> seen;
  for (const TrainingUtterance& u : utterances) {
    for (const LabelledSegment& s : u.segments) {
      if (evaluator.set().Find(s.label) == nullptr && seen.insert(s.label).second) unknown.push_back(s.label);
    }
  }
  if (!unknown.empty()) {
    std::string list;
    for (const std::string& u : unknown) list += (list.empty() ? "" : ", ") + Quote(u);
    throw Error(StrCat("alignment: no model for the labels ", list));
  }
  AlignmentBatch batch;
  batch.alignments.resize(utterances.size());
  std::vector<std::string> messages(utterances.size());
  ParallelFor(0, static_cast<int64_t>(utterances.size()), options.num_threads, [&](int64_t i) {
    const size_t u = static_cast<size_t>(i);
    try {
      switch (mode) {
        case AlignmentMode::kFree:
          batch.alignments[u] = AlignFree(evaluator, utterances[u], options);
          break;
        case AlignmentMode::kFreeWithDurations:
          batch.alignments[u] = AlignFreeWithDurations(evaluator, utterances[u], options);
          break;
        case AlignmentMode::kInSegments:
          batch.alignments[u] = AlignInSegments(evaluator, utterances[u], options);
          break;
      }
    } catch (const Error& e) {
      messages[u] = StrCat(e.what(), "; skipped");
    }
  });
  bool any = false;
  for (size_t u = 0; u < utterances.size(); ++u) {
    if (!messages[u].empty()) batch.warnings.push_back(messages[u]);
    any = any || batch.alignments[u].has_value();
  }
  if (!any) {
    throw Error(StrCat("alignment: none of the ", utterances.size(), " utterances could be aligned",
                       batch.warnings.empty() ? std::string() : StrCat(" (first: ", batch.warnings.front(), ")")));
  }
  return batch;
}

TimeBase UtteranceTimeBase(const Trajectory& parameters, const IntervalTier& phones) {
  const TimeBase& time_base = parameters.time_base();
  const int64_t begin = std::clamp<int64_t>(time_base.CeilFrame(phones.start_s()), 0, parameters.num_frames());
  return TimeBase(time_base.rate_hz(), time_base.SecondsAt(static_cast<double>(begin)));
}

TierDocument AlignmentTiers(const Alignment& alignment, const TimeBase& time_base, const std::string& segment_tier,
                            const std::string& state_tier) {
  if (segment_tier.empty() || state_tier.empty() || segment_tier == state_tier) {
    throw Error(StrCat("alignment tiers: expected two different non-empty tier names, got ", Quote(segment_tier),
                       " and ", Quote(state_tier)));
  }
  auto t = [&](int64_t frame) { return time_base.SecondsAt(static_cast<double>(frame)); };
  std::vector<Interval> segments;
  for (const LabelledSegment& s : alignment.segments) segments.push_back({t(s.begin_frame), t(s.end_frame), s.label});
  std::vector<Interval> states;
  for (const AlignedState& s : alignment.states) {
    states.push_back({t(s.begin_frame), t(s.end_frame),
                      StrCat(alignment.segments[static_cast<size_t>(s.segment)].label, "[", s.state + 2, "]")});
  }
  const int64_t end = alignment.segments.empty() ? 0 : alignment.segments.back().end_frame;
  TierDocument doc(t(0), t(end));
  doc.AddTier(IntervalTier(segment_tier, std::move(segments)));
  doc.AddTier(IntervalTier(state_tier, std::move(states)));
  return doc;
}

}  // namespace facework
