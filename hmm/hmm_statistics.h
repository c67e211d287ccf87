#ifndef FACEWORK_HMM_HMM_STATISTICS_H_
#define FACEWORK_HMM_HMM_STATISTICS_H_

#include <Eigen/Core>
#include <cstdint>
#include <map>

namespace facework {

// Sufficient statistics of one pooled state for re-estimating its Gaussian
// (Rabiner 1989, section IV-A): with γ_t the state's occupation probability
// at frame t, summed over the valid (unmasked) frames only,
//   occupancy = Σ γ_t,  sum = Σ γ_t o_t,  sum_squares = Σ γ_t o_t²,
// so that μ = sum / occupancy and σ² = sum_squares / occupancy - μ².
struct StateAccumulator {
  double occupancy = 0;
  Eigen::VectorXd sum;
  Eigen::VectorXd sum_squares;
};

// Duration statistics of one model (HTS: every occurrence of the model in
// the data is one duration sample per state, the state's expected number of
// frames d_j = Σ_t γ_t(j), masked frames included):
//   count = number of occurrences,  sum_j = Σ d_j,  sum_squares_j = Σ d_j².
struct DurationAccumulator {
  double count = 0;
  Eigen::VectorXd sum;
  Eigen::VectorXd sum_squares;
};

// Everything an E-step gathers, for one utterance or summed over many:
// statistics per pooled state and per transition matrix (expected counts of
// every transition i -> j, an (N+2) x (N+2) matrix in the layout of
// HmmModelSet::transitions, row 0 the entries), durations per model index,
// and the total log-likelihood over the valid frames they come from.
//
// Sparse (ordered maps by index), so that one utterance holds only what it
// touches, and Add() visits entries in index order: summing per-utterance
// statistics in a fixed utterance order gives bit-identical totals whatever
// the threads that computed them.
struct HmmStatistics {
  std::map<int, StateAccumulator> states;
  std::map<int, Eigen::MatrixXd> transitions;
  std::map<int, DurationAccumulator> durations;
  double log_likelihood = 0;
  int64_t num_valid_frames = 0;
  int64_t num_utterances = 0;

  // The accumulators of state / matrix / model id, created zero on first use.
  StateAccumulator& State(int id, int64_t vector_size);
  Eigen::MatrixXd& Transitions(int id, int64_t size);
  DurationAccumulator& Durations(int model_index, int64_t num_states);

  // Adds other entry by entry; sizes of shared entries must agree
  // (facework::InternalError otherwise).
  void Add(const HmmStatistics& other);
};

}  // namespace facework

#endif  // FACEWORK_HMM_HMM_STATISTICS_H_
