#ifndef FACEWORK_HMM_FORWARD_BACKWARD_H_
#define FACEWORK_HMM_FORWARD_BACKWARD_H_

#include <cstdint>
#include <optional>
#include <vector>

#include "hmm/delta_windows.h"
#include "hmm/hmm_model.h"
#include "hmm/hmm_statistics.h"

namespace facework {

// One model in a composite HMM (the models of an utterance's labels joined
// exit to entry, as HERest builds them, The HTK Book §8.5), with the frames
// where its emitting states may be occupied: [first_frame, end_frame),
// relative to the first frame of the composite. A range covering the whole
// stretch leaves the model free; the label's own frames pin it to them.
struct ModelOccurrence {
  int model_index = 0;
  int64_t first_frame = 0;
  int64_t end_frame = 0;
};

// A state path: for each frame, the occurrence and the emitting state
// (0-based within its model) that emits it.
struct StatePath {
  double log_likelihood = 0;
  std::vector<int> occurrence;
  std::vector<int> state;
};

// Log-domain forward-backward and Viterbi over composite HMMs of one model
// set (Rabiner 1989, section III; HTK's HRest/HERest, The HTK Book ch. 8).
// All probabilities are logarithms, sums are log-sum-exp (log(e^a + e^b) =
// a + log1p(e^(b-a)), a >= b), so no scaling is needed and nothing
// underflows.
//
// Composite topology: occurrence k is entered from the non-emitting exit of
// occurrence k-1 (from the start for k = 0) through row 0 of its matrix,
// within it A(i, j) applies, and the path must leave the last occurrence
// through its exit after the last frame. Masked frames (valid == 0) emit
// with log-probability 0 in every state. States of occurrence k are only
// occupied at frames of its range.
//
// The evaluator keeps a reference to the set, and precomputes logarithms and
// inverse variances: rebuild it after changing the set. Thread-safe: const
// methods may run concurrently on different utterances.
class HmmEvaluator {
 public:
  // Throws facework::Error if set.Check() fails or a model has a tee
  // transition A(0, N+1) > 0 (a model that emits nothing cannot be
  // trained or aligned here).
  explicit HmmEvaluator(const HmmModelSet& set);

  const HmmModelSet& set() const { return set_; }

  // log b_s(o) of pooled state s.
  double LogDensity(int state_id, const Eigen::Ref<const Eigen::VectorXd>& observation) const;

  // The E-step on frames [begin, end) of features (valid has one flag per
  // row of features): returns log P(O | composite), the sum over all state
  // paths that obey the ranges, or -infinity when no path does (then stats
  // is untouched). When stats is not null, adds to it
  //   γ_t(s) = α_t(s) β_t(s) / P                      state occupation
  //   ξ_t(i, j) = α_t(i) a_ij b_j(o_t+1) β_t+1(j) / P  transitions,
  // exits and entries through the non-emitting states likewise (The HTK
  // Book ch. 8, embedded re-estimation), per pooled state, per matrix and, for
  // durations, per model occurrence; plus log P and the number of valid
  // frames. Throws facework::InternalError on inconsistent inputs (empty
  // composite, ranges or sizes out of bounds).
  double ForwardBackward(const FrameMatrix& features, const std::vector<uint8_t>& valid, int64_t begin, int64_t end,
                         const std::vector<ModelOccurrence>& occurrences, HmmStatistics* stats) const;

  // The most likely state path through the composite on frames [begin,
  // end) (ties go to the earlier state or occurrence), or nullopt when no
  // path obeys the ranges. log_likelihood is the path's log-probability.
  std::optional<StatePath> Viterbi(const FrameMatrix& features, const std::vector<uint8_t>& valid, int64_t begin,
                                   int64_t end, const std::vector<ModelOccurrence>& occurrences) const;

  // Adds the statistics of a hard path to stats (occupation 1 per frame of
  // its state, one count per transition taken, entry and exit included):
  // the E-step of Viterbi training (HInit). Adds path.log_likelihood as the
  // log-likelihood.
  void AccumulatePath(const FrameMatrix& features, const std::vector<uint8_t>& valid, int64_t begin,
                      const std::vector<ModelOccurrence>& occurrences, const StatePath& path,
                      HmmStatistics* stats) const;

 private:
  struct Arc {
    int from;  // emitting state, 0-based (-1: the entry)
    int to;    // emitting state, 0-based (N: the exit)
    double log_p;
  };
  struct LogTransitions {
    std::vector<Arc> within;  // between emitting states
    std::vector<Arc> entries;
    std::vector<Arc> exits;
  };

  const HmmModelSet& set_;
  std::vector<LogTransitions> transitions_;
  std::vector<Eigen::VectorXd> inverse_variances_;
  std::vector<double> gconsts_;
};

}  // namespace facework

#endif  // FACEWORK_HMM_FORWARD_BACKWARD_H_
