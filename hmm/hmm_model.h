#ifndef FACEWORK_HMM_HMM_MODEL_H_
#define FACEWORK_HMM_HMM_MODEL_H_

#include <Eigen/Core>
#include <cstdint>
#include <string>
#include <vector>

#include "hmm/htk_param_io.h"

namespace facework {

// One output distribution: a Gaussian with diagonal covariance over the whole
// observation vector (every stream), in the units of the features.
//   log N(o; μ, σ²) = -1/2 (g + Σ_d (o_d - μ_d)² / σ²_d),
//   g = Σ_d log(2π σ²_d)      (HTK's <GCONST>, The HTK Book §7.2).
struct DiagonalGaussian {
  Eigen::VectorXd mean;
  Eigen::VectorXd variance;  // σ²_d > 0

  // g above. Requires finite positive variances.
  double GConst() const;
  // log N(o; μ, σ²) of an observation of the same size.
  double LogDensity(const Eigen::Ref<const Eigen::VectorXd>& observation) const;
};

// The duration model of one state: a Gaussian over the number of frames
// spent in it, as in HTS (Yoshimura et al. 1998, "Duration modeling for
// HMM-based speech synthesis").
struct DurationGaussian {
  double mean_frames = 0;
  double variance_frames = 0;  // > 0

  bool operator==(const DurationGaussian& other) const {
    return mean_frames == other.mean_frames && variance_frames == other.variance_frames;
  }
};

// A set of N-state HMMs with one diagonal Gaussian per emitting state,
// with HTK's conventions (The HTK Book, ch. 7):
//
// - A model with N emitting states has an (N+2) x (N+2) transition matrix
//   A: row/column 0 is the non-emitting entry state, N+1 the non-emitting exit
//   state, 1..N the emitting states, A(i, j) = P(next = j | current = i).
//   Rows 0..N sum to 1, row N+1 is zero; A(0, N+1) (a "tee" model that emits
//   nothing) is allowed by the format, refused by training.
// - States and transition matrices live in pools, models refer to them by
//   index, so that tied states (one ~s macro, HTK's TI command) and tied
//   transitions (one ~t macro) are one entry used by several models.
// - Observations are vector_size values split into streams of the given
//   widths (HTK <STREAMINFO>); one stream by default. A Gaussian covers all
//   streams (its mean is the concatenation of the streams' means).
//
// Model names are phones ("a", "_" for silence) or triphones in HTS/HTK
// notation "l-c+r" (see training_data.h).
struct HmmModelSet {
  struct Model {
    std::string name;
    // Indices into `states`, one per emitting state (N >= 1).
    std::vector<int> state_ids;
    // Index into `transitions`, an (N+2) x (N+2) matrix.
    int transition_id = 0;
    // Empty (no duration model) or one Gaussian per emitting state.
    std::vector<DurationGaussian> durations;

    int num_states() const { return static_cast<int>(state_ids.size()); }
  };

  int vector_size = 0;
  // Widths of the streams, summing to vector_size; {vector_size} by default.
  std::vector<int> stream_widths;
  // HTK parameter kind of the observations (see htk_param_io.h), written as
  // e.g. <USER_D_A> so that HTK tools accept the set with feature files of
  // that kind.
  uint16_t parameter_kind = kHtkUser;
  std::vector<DiagonalGaussian> states;
  // Optional names of pooled states and transitions (HTK macro names, kept
  // by MMF reading and used by writing); empty or one per pool entry, and an
  // empty string is an unnamed entry. Non-empty names are unique per pool.
  std::vector<std::string> state_names;
  std::vector<Eigen::MatrixXd> transitions;
  std::vector<std::string> transition_names;
  std::vector<Model> models;

  // The model of that name, or nullptr. O(number of models).
  const Model* Find(const std::string& name) const;
  Model* Find(const std::string& name);
  // Index of the model of that name, or -1.
  int FindIndex(const std::string& name) const;

  // Throws facework::Error naming the model, state or matrix when: vector_size
  // <= 0; stream widths are not positive or do not sum to vector_size; a
  // Gaussian has the wrong size, a non-finite mean or a variance that is not
  // finite and > 0; a name list has the wrong size; a model has an empty or
  // duplicate name, no states, or an index outside a pool; a transition matrix
  // is not square or of a size that differs from a model using it, has an
  // entry outside [0, 1] or a row 0..N that does not sum to 1 (within 1e-6),
  // or a non-zero exit row or entry column; durations are neither empty nor
  // one per state, or have a non-finite mean or non-positive variance.
  void Check() const;

  // Exact equality of every field (values compared with ==); a missing
  // name list equals a list of empty names.
  bool operator==(const HmmModelSet& other) const;
  bool operator!=(const HmmModelSet& other) const { return !(*this == other); }
};

// A left-to-right transition matrix for num_states emitting states: entry
// into state 1, self loops of probability self_loop, the rest to the next
// state (the exit after state N). HTS's prototype uses self_loop = 0.6.
Eigen::MatrixXd LeftToRightTransitions(int num_states, double self_loop);

}  // namespace facework

#endif  // FACEWORK_HMM_HMM_MODEL_H_
