#include "hmm/forward_backward.h"

#include <cmath>
#include <limits>

#include "core/error.h"
#include "core/strings.h"

namespace facework {
namespace {

constexpr double kLogZero = -std::numeric_limits<double>::infinity();

// log(e^a + e^b) without overflow or underflow.
inline double LogAdd(double a, double b) {
  if (a < b) std::swap(a, b);
  if (b == kLogZero) return a;
  return a + std::log1p(std::exp(b - a));
}

// The flattened composite of one pass over frames [begin, end): occurrence
// k's emitting states are composite states offset[k] .. offset[k] +
// size[k] - 1, and its arcs those of matrix transition_id[k].
struct Composite {
  int64_t num_frames = 0;  // end - begin
  int num_occurrences = 0;
  std::vector<int> offset;            // per occurrence
  std::vector<int> size;              // per occurrence
  std::vector<size_t> transition_id;  // per occurrence
  std::vector<int> state_id;          // per composite state
  int num_states = 0;
};

// The set-up of ForwardBackward and Viterbi: checks that frames [begin, end)
// lie in features, that valid and the feature width fit, and that every
// occurrence names a model of set and a range inside the frames (throws
// facework::InternalError otherwise), then flattens the composite.
Composite Flatten(const HmmModelSet& set, const FrameMatrix& features, const std::vector<uint8_t>& valid, int64_t begin,
                  int64_t end, const std::vector<ModelOccurrence>& occurrences) {
  FACEWORK_CHECK(begin >= 0 && begin < end && end <= features.rows());
  FACEWORK_CHECK_EQ(static_cast<int64_t>(valid.size()), features.rows());
  FACEWORK_CHECK_EQ(features.cols(), static_cast<int64_t>(set.vector_size));
  Composite c;
  c.num_frames = end - begin;
  FACEWORK_CHECK(!occurrences.empty());
  for (const ModelOccurrence& o : occurrences) {
    FACEWORK_CHECK(o.model_index >= 0 && static_cast<size_t>(o.model_index) < set.models.size());
    FACEWORK_CHECK(o.first_frame >= 0 && o.end_frame <= c.num_frames);
    const HmmModelSet::Model& m = set.models[static_cast<size_t>(o.model_index)];
    c.offset.push_back(c.num_states);
    c.size.push_back(m.num_states());
    c.transition_id.push_back(static_cast<size_t>(m.transition_id));
    for (const int id : m.state_ids) c.state_id.push_back(id);
    c.num_states += m.num_states();
  }
  c.num_occurrences = static_cast<int>(occurrences.size());
  return c;
}

inline bool Allowed(const ModelOccurrence& o, int64_t t) { return t >= o.first_frame && t < o.end_frame; }

}  // namespace

HmmEvaluator::HmmEvaluator(const HmmModelSet& set) : set_(set) {
  set.Check();
  for (size_t i = 0; i < set.transitions.size(); ++i) {
    const Eigen::MatrixXd& a = set.transitions[i];
    const int n = static_cast<int>(a.rows()) - 2;
    LogTransitions lt;
    for (int from = 0; from <= n; ++from) {
      for (int to = 1; to <= n + 1; ++to) {
        if (a(from, to) <= 0.0) continue;
        const Arc arc{from - 1, to - 1, std::log(a(from, to))};
        if (from == 0 && to == n + 1) {
          for (const HmmModelSet::Model& m : set.models) {
            if (m.transition_id == static_cast<int>(i)) {
              throw Error(StrCat("model ", Quote(m.name), ": has a tee transition (entry to exit, probability ",
                                 a(from, to), "); expected every model to emit at least one frame"));
            }
          }
          continue;
        }
        if (from == 0) {
          lt.entries.push_back(arc);
        } else if (to == n + 1) {
          lt.exits.push_back(arc);
        } else {
          lt.within.push_back(arc);
        }
      }
    }
    transitions_.push_back(std::move(lt));
  }
  for (const DiagonalGaussian& g : set.states) {
    inverse_variances_.push_back(g.variance.cwiseInverse());
    gconsts_.push_back(g.GConst());
  }
}

double HmmEvaluator::LogDensity(int state_id, const Eigen::Ref<const Eigen::VectorXd>& observation) const {
  const size_t s = static_cast<size_t>(state_id);
  const Eigen::VectorXd& mean = set_.states[s].mean;
  const Eigen::VectorXd& inverse = inverse_variances_[s];
  double q = 0.0;
  for (int64_t d = 0; d < mean.size(); ++d) {
    const double e = observation[d] - mean[d];
    q += e * e * inverse[d];
  }
  return -0.5 * (gconsts_[s] + q);
}

double HmmEvaluator::ForwardBackward(const FrameMatrix& features, const std::vector<uint8_t>& valid, int64_t begin,
                                     int64_t end, const std::vector<ModelOccurrence>& occurrences,
                                     HmmStatistics* stats) const {
  const Composite c = Flatten(set_, features, valid, begin, end, occurrences);
  const int64_t num_frames = c.num_frames, S = c.num_states, K = c.num_occurrences;
  const int num_occurrences = c.num_occurrences;
  auto transitions_of = [&](int k) -> const auto& { return transitions_[c.transition_id[static_cast<size_t>(k)]]; };

  // log b per frame and composite state (-inf outside an occurrence's range).
  std::vector<double> log_b(static_cast<size_t>(num_frames * S), kLogZero);
  for (int64_t t = 0; t < num_frames; ++t) {
    const bool is_valid = valid[static_cast<size_t>(begin + t)] != 0;
    for (int k = 0; k < num_occurrences; ++k) {
      if (!Allowed(occurrences[static_cast<size_t>(k)], t)) continue;
      for (int j = 0; j < c.size[static_cast<size_t>(k)]; ++j) {
        const int g = c.offset[static_cast<size_t>(k)] + j;
        log_b[static_cast<size_t>(t * S + g)] =
            is_valid ? LogDensity(c.state_id[static_cast<size_t>(g)], features.row(begin + t).transpose()) : 0.0;
      }
    }
  }
  auto B = [&](int64_t t, int64_t g) -> double { return log_b[static_cast<size_t>(t * S + g)]; };

  // Forward: alpha and the log-probability of leaving occurrence k after t.
  std::vector<double> alpha(static_cast<size_t>(num_frames * S), kLogZero);
  std::vector<double> exit_alpha(static_cast<size_t>(num_frames * K), kLogZero);
  auto A = [&](int64_t t, int64_t g) -> double& { return alpha[static_cast<size_t>(t * S + g)]; };
  auto compute_exits = [&](int64_t t) {
    for (int k = 0; k < num_occurrences; ++k) {
      double v = kLogZero;
      for (const Arc& arc : transitions_of(k).exits)
        v = LogAdd(v, A(t, c.offset[static_cast<size_t>(k)] + arc.from) + arc.log_p);
      exit_alpha[static_cast<size_t>(t * K + k)] = v;
    }
  };
  if (Allowed(occurrences[0], 0)) {
    for (const Arc& arc : transitions_of(0).entries) A(0, arc.to) = arc.log_p + B(0, arc.to);
  }
  compute_exits(0);
  for (int64_t t = 1; t < num_frames; ++t) {
    for (int k = 0; k < num_occurrences; ++k) {
      if (!Allowed(occurrences[static_cast<size_t>(k)], t)) continue;
      const int off = c.offset[static_cast<size_t>(k)];
      const LogTransitions& lt = transitions_of(k);
      for (const Arc& arc : lt.within)
        A(t, off + arc.to) = LogAdd(A(t, off + arc.to), A(t - 1, off + arc.from) + arc.log_p);
      if (k > 0) {
        const double enter = exit_alpha[static_cast<size_t>((t - 1) * K + k - 1)];
        if (enter != kLogZero) {
          for (const Arc& arc : lt.entries) A(t, off + arc.to) = LogAdd(A(t, off + arc.to), enter + arc.log_p);
        }
      }
      for (int j = 0; j < c.size[static_cast<size_t>(k)]; ++j) {
        if (A(t, off + j) != kLogZero) A(t, off + j) += B(t, off + j);
      }
    }
    compute_exits(t);
  }
  const double log_p = exit_alpha[static_cast<size_t>((num_frames - 1) * K + K - 1)];
  if (log_p == kLogZero || std::isnan(log_p)) return kLogZero;
  if (stats == nullptr) return log_p;

  // Backward: beta and the log-probability of entering occurrence k at t.
  std::vector<double> beta(static_cast<size_t>(num_frames * S), kLogZero);
  std::vector<double> entry_beta(static_cast<size_t>(num_frames * K), kLogZero);
  auto Be = [&](int64_t t, int64_t g) -> double& { return beta[static_cast<size_t>(t * S + g)]; };
  auto compute_entries = [&](int64_t t) {
    for (int k = 0; k < num_occurrences; ++k) {
      double v = kLogZero;
      const int off = c.offset[static_cast<size_t>(k)];
      for (const Arc& arc : transitions_of(k).entries)
        v = LogAdd(v, arc.log_p + B(t, off + arc.to) + Be(t, off + arc.to));
      entry_beta[static_cast<size_t>(t * K + k)] = v;
    }
  };
  if (Allowed(occurrences[static_cast<size_t>(K - 1)], num_frames - 1)) {
    const int off = c.offset[static_cast<size_t>(K - 1)];
    for (const Arc& arc : transitions_of(static_cast<int>(K - 1)).exits) Be(num_frames - 1, off + arc.from) = arc.log_p;
  }
  compute_entries(num_frames - 1);
  for (int64_t t = num_frames - 2; t >= 0; --t) {
    for (int k = 0; k < num_occurrences; ++k) {
      if (!Allowed(occurrences[static_cast<size_t>(k)], t)) continue;
      const int off = c.offset[static_cast<size_t>(k)];
      const LogTransitions& lt = transitions_of(k);
      for (const Arc& arc : lt.within) {
        Be(t, off + arc.from) =
            LogAdd(Be(t, off + arc.from), arc.log_p + B(t + 1, off + arc.to) + Be(t + 1, off + arc.to));
      }
      if (k + 1 < num_occurrences) {
        const double next = entry_beta[static_cast<size_t>((t + 1) * K + k + 1)];
        if (next != kLogZero) {
          for (const Arc& arc : lt.exits) Be(t, off + arc.from) = LogAdd(Be(t, off + arc.from), arc.log_p + next);
        }
      }
    }
    compute_entries(t);
  }

  // Occupation, Gaussian and duration statistics.
  const int64_t dims = set_.vector_size;
  std::vector<StateAccumulator*> state_acc(static_cast<size_t>(S));
  for (int64_t g = 0; g < S; ++g)
    state_acc[static_cast<size_t>(g)] = &stats->State(c.state_id[static_cast<size_t>(g)], dims);
  std::vector<double> durations(static_cast<size_t>(S), 0.0);
  int64_t num_valid = 0;
  for (int64_t t = 0; t < num_frames; ++t) {
    const bool is_valid = valid[static_cast<size_t>(begin + t)] != 0;
    num_valid += is_valid ? 1 : 0;
    for (int k = 0; k < num_occurrences; ++k) {
      if (!Allowed(occurrences[static_cast<size_t>(k)], t)) continue;
      for (int j = 0; j < c.size[static_cast<size_t>(k)]; ++j) {
        const int64_t g = c.offset[static_cast<size_t>(k)] + j;
        const double log_gamma = A(t, g) + Be(t, g) - log_p;
        if (log_gamma == kLogZero) continue;
        const double gamma = std::exp(log_gamma);
        durations[static_cast<size_t>(g)] += gamma;
        if (!is_valid) continue;
        StateAccumulator& acc = *state_acc[static_cast<size_t>(g)];
        acc.occupancy += gamma;
        const auto x = features.row(begin + t).transpose();
        acc.sum += gamma * x;
        acc.sum_squares += gamma * x.cwiseProduct(x);
      }
    }
  }
  for (int k = 0; k < num_occurrences; ++k) {
    const int model_index = occurrences[static_cast<size_t>(k)].model_index;
    const int n = c.size[static_cast<size_t>(k)];
    DurationAccumulator& d = stats->Durations(model_index, n);
    d.count += 1.0;
    for (int j = 0; j < n; ++j) {
      const double v = durations[static_cast<size_t>(c.offset[static_cast<size_t>(k)] + j)];
      d.sum[j] += v;
      d.sum_squares[j] += v * v;
    }
  }

  // Transition statistics per occurrence, then into its matrix's counts.
  for (int k = 0; k < num_occurrences; ++k) {
    const ModelOccurrence& o = occurrences[static_cast<size_t>(k)];
    const HmmModelSet::Model& m = set_.models[static_cast<size_t>(o.model_index)];
    const int n = m.num_states();
    const int off = c.offset[static_cast<size_t>(k)];
    const LogTransitions& lt = transitions_of(k);
    Eigen::MatrixXd& counts = stats->Transitions(m.transition_id, n + 2);
    for (int64_t t = std::max<int64_t>(o.first_frame, 0); t < o.end_frame; ++t) {
      if (t + 1 < num_frames) {
        for (const Arc& arc : lt.within) {
          const double v = A(t, off + arc.from) + arc.log_p + B(t + 1, off + arc.to) + Be(t + 1, off + arc.to) - log_p;
          if (v != kLogZero) counts(arc.from + 1, arc.to + 1) += std::exp(v);
        }
      }
      double next = kLogZero;
      if (t == num_frames - 1) {
        next = k == num_occurrences - 1 ? 0.0 : kLogZero;
      } else if (k + 1 < num_occurrences) {
        next = entry_beta[static_cast<size_t>((t + 1) * K + k + 1)];
      }
      if (next != kLogZero) {
        for (const Arc& arc : lt.exits) {
          const double v = A(t, off + arc.from) + arc.log_p + next - log_p;
          if (v != kLogZero) counts(arc.from + 1, n + 1) += std::exp(v);
        }
      }
      double previous = kLogZero;
      if (t == 0) {
        previous = k == 0 ? 0.0 : kLogZero;
      } else if (k > 0) {
        previous = exit_alpha[static_cast<size_t>((t - 1) * K + k - 1)];
      }
      if (previous != kLogZero) {
        for (const Arc& arc : lt.entries) {
          const double v = previous + arc.log_p + B(t, off + arc.to) + Be(t, off + arc.to) - log_p;
          if (v != kLogZero) counts(0, arc.to + 1) += std::exp(v);
        }
      }
    }
  }
  stats->log_likelihood += log_p;
  stats->num_valid_frames += num_valid;
  return log_p;
}

std::optional<StatePath> HmmEvaluator::Viterbi(const FrameMatrix& features, const std::vector<uint8_t>& valid,
                                               int64_t begin, int64_t end,
                                               const std::vector<ModelOccurrence>& occurrences) const {
  const Composite c = Flatten(set_, features, valid, begin, end, occurrences);
  const int64_t num_frames = c.num_frames, S = c.num_states, K = c.num_occurrences;
  const int num_occurrences = c.num_occurrences;
  auto transitions_of = [&](int k) -> const auto& { return transitions_[c.transition_id[static_cast<size_t>(k)]]; };
  std::vector<double> delta(static_cast<size_t>(num_frames * S), kLogZero);
  std::vector<int> back(static_cast<size_t>(num_frames * S), -1);
  std::vector<double> exit_best(static_cast<size_t>(num_frames * K), kLogZero);
  std::vector<int> exit_arg(static_cast<size_t>(num_frames * K), -1);
  auto D = [&](int64_t t, int64_t g) -> double& { return delta[static_cast<size_t>(t * S + g)]; };
  auto log_b = [&](int64_t t, int g) {
    return valid[static_cast<size_t>(begin + t)] != 0
               ? LogDensity(c.state_id[static_cast<size_t>(g)], features.row(begin + t).transpose())
               : 0.0;
  };
  auto compute_exits = [&](int64_t t) {
    for (int k = 0; k < num_occurrences; ++k) {
      double best = kLogZero;
      int arg = -1;
      for (const Arc& arc : transitions_of(k).exits) {
        const double v = D(t, c.offset[static_cast<size_t>(k)] + arc.from) + arc.log_p;
        if (v > best) {
          best = v;
          arg = c.offset[static_cast<size_t>(k)] + arc.from;
        }
      }
      exit_best[static_cast<size_t>(t * K + k)] = best;
      exit_arg[static_cast<size_t>(t * K + k)] = arg;
    }
  };
  if (Allowed(occurrences[0], 0)) {
    for (const Arc& arc : transitions_of(0).entries) D(0, arc.to) = arc.log_p + log_b(0, arc.to);
  }
  compute_exits(0);
  for (int64_t t = 1; t < num_frames; ++t) {
    for (int k = 0; k < num_occurrences; ++k) {
      if (!Allowed(occurrences[static_cast<size_t>(k)], t)) continue;
      const int off = c.offset[static_cast<size_t>(k)];
      const LogTransitions& lt = transitions_of(k);
      for (const Arc& arc : lt.within) {
        const double v = D(t - 1, off + arc.from) + arc.log_p;
        if (v > D(t, off + arc.to)) {
          D(t, off + arc.to) = v;
          back[static_cast<size_t>(t * S + off + arc.to)] = off + arc.from;
        }
      }
      if (k > 0) {
        const double enter = exit_best[static_cast<size_t>((t - 1) * K + k - 1)];
        if (enter != kLogZero) {
          for (const Arc& arc : lt.entries) {
            const double v = enter + arc.log_p;
            if (v > D(t, off + arc.to)) {
              D(t, off + arc.to) = v;
              back[static_cast<size_t>(t * S + off + arc.to)] = exit_arg[static_cast<size_t>((t - 1) * K + k - 1)];
            }
          }
        }
      }
      for (int j = 0; j < c.size[static_cast<size_t>(k)]; ++j) {
        if (D(t, off + j) != kLogZero) D(t, off + j) += log_b(t, off + j);
      }
    }
    compute_exits(t);
  }
  const double best = exit_best[static_cast<size_t>((num_frames - 1) * K + K - 1)];
  if (best == kLogZero || std::isnan(best)) return std::nullopt;
  StatePath path;
  path.log_likelihood = best;
  path.occurrence.resize(static_cast<size_t>(num_frames));
  path.state.resize(static_cast<size_t>(num_frames));
  // Composite state -> (occurrence, state).
  std::vector<int> occurrence_of(static_cast<size_t>(S));
  for (int k = 0; k < num_occurrences; ++k) {
    for (int j = 0; j < c.size[static_cast<size_t>(k)]; ++j)
      occurrence_of[static_cast<size_t>(c.offset[static_cast<size_t>(k)] + j)] = k;
  }
  int g = exit_arg[static_cast<size_t>((num_frames - 1) * K + K - 1)];
  for (int64_t t = num_frames - 1; t >= 0; --t) {
    FACEWORK_CHECK_GE(g, 0);
    const int k = occurrence_of[static_cast<size_t>(g)];
    path.occurrence[static_cast<size_t>(t)] = k;
    path.state[static_cast<size_t>(t)] = g - c.offset[static_cast<size_t>(k)];
    g = back[static_cast<size_t>(t * S + g)];
  }
  return path;
}

void HmmEvaluator::AccumulatePath(const FrameMatrix& features, const std::vector<uint8_t>& valid, int64_t begin,
                                  const std::vector<ModelOccurrence>& occurrences, const StatePath& path,
                                  HmmStatistics* stats) const {
  FACEWORK_CHECK(stats != nullptr);
  const int64_t num_frames = static_cast<int64_t>(path.state.size());
  FACEWORK_CHECK(num_frames > 0 && begin + num_frames <= features.rows());
  FACEWORK_CHECK_EQ(path.occurrence.size(), path.state.size());
  const int64_t dims = set_.vector_size;
  const int num_occurrences = static_cast<int>(occurrences.size());
  std::vector<Eigen::VectorXd> durations(static_cast<size_t>(num_occurrences));
  for (int k = 0; k < num_occurrences; ++k) {
    durations[static_cast<size_t>(k)] = Eigen::VectorXd::Zero(
        set_.models[static_cast<size_t>(occurrences[static_cast<size_t>(k)].model_index)].num_states());
  }
  auto model_of = [&](int k) -> const HmmModelSet::Model& {
    return set_.models[static_cast<size_t>(occurrences[static_cast<size_t>(k)].model_index)];
  };
  int64_t num_valid = 0;
  for (int64_t t = 0; t < num_frames; ++t) {
    const int k = path.occurrence[static_cast<size_t>(t)];
    const int j = path.state[static_cast<size_t>(t)];
    FACEWORK_CHECK(k >= 0 && k < num_occurrences && j >= 0 && j < model_of(k).num_states());
    const HmmModelSet::Model& m = model_of(k);
    durations[static_cast<size_t>(k)][j] += 1.0;
    Eigen::MatrixXd& counts = stats->Transitions(m.transition_id, m.num_states() + 2);
    if (t == 0 || path.occurrence[static_cast<size_t>(t - 1)] != k) counts(0, j + 1) += 1.0;
    if (t + 1 == num_frames || path.occurrence[static_cast<size_t>(t + 1)] != k) {
      counts(j + 1, m.num_states() + 1) += 1.0;
    } else {
      counts(j + 1, path.state[static_cast<size_t>(t + 1)] + 1) += 1.0;
    }
    if (valid[static_cast<size_t>(begin + t)] == 0) continue;
    ++num_valid;
    StateAccumulator& acc = stats->State(m.state_ids[static_cast<size_t>(j)], dims);
    const auto x = features.row(begin + t).transpose();
    acc.occupancy += 1.0;
    acc.sum += x;
    acc.sum_squares += x.cwiseProduct(x);
  }
  for (int k = 0; k < num_occurrences; ++k) {
    DurationAccumulator& d =
        stats->Durations(occurrences[static_cast<size_t>(k)].model_index, durations[static_cast<size_t>(k)].size());
    d.count += 1.0;
    d.sum += durations[static_cast<size_t>(k)];
    d.sum_squares += durations[static_cast<size_t>(k)].cwiseProduct(durations[static_cast<size_t>(k)]);
  }
  stats->log_likelihood += path.log_likelihood;
  stats->num_valid_frames += num_valid;
}

}  // namespace facework
