#ifndef FACEWORK_HMM_HMM_TRAINING_H_
#define FACEWORK_HMM_HMM_TRAINING_H_

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "core/job.h"
#include "hmm/hmm_model.h"
#include "hmm/hmm_statistics.h"
#include "hmm/training_data.h"

namespace facework {

// Maximum-likelihood training of an HmmModelSet on labelled utterances, the
// three HTK steps (The HTK Book ch. 8; HTS's Training.pl runs the same):
//
//   InitializeModels()      HInit: uniform segmentation of every labelled
//                           segment into the N states, then Viterbi
//                           re-segmentation iterations;
//   ReestimateInSegments()  HRest: Baum-Welch on each segment alone, the
//                           model entered at its first frame and left after
//                           its last one;
//   ReestimateEmbedded()    HERest: Baum-Welch over whole utterances, the
//                           models of the labels joined in sequence, their
//                           boundaries free, or free within ±W frames of the
//                           labelled boundaries (window_frames; see below).
//
// Every iteration is an E-step with the current models (the log-likelihood
// reported is theirs) followed by the M-step (Rabiner 1989, "A tutorial on
// hidden Markov models ...", sections III-C and IV-A):
//   μ = Σ γ_t o_t / Σ γ_t,  σ² = max(Σ γ_t o_t² / Σ γ_t - μ², floor),
//   a_ij = Σ_t ξ_t(i, j) / Σ_t γ_t(i)  (entries: expected entries / occurrences),
// statistics being summed over every occurrence of a pooled state or matrix,
// so tied states and matrices are trained on all their data.
//
// Variance floor: floor_d = variance_floor_fraction × the global variance of
// dimension d over all valid training frames (HCompV -f), and at least 1e-10
// (for dimensions that never vary); the number of
// variances set to it is reported. States whose occupancy is below
// min_occupancy frames keep their Gaussian (reported too).
//
// Durations (HTS, Yoshimura et al. 1998): each occurrence of a model gives,
// for each state j, the sample d_j = expected number of frames in j
// (Σ_t γ_t(j) in Baum-Welch, the frame count of the Viterbi path in HInit);
// the state's duration Gaussian has the mean and variance of these samples
// over all occurrences, the variance floored at duration_variance_floor.
// This is what HTS's HERest accumulates for its duration MMF.
//
// Windowed embedded re-estimation. With window_frames = W >= 0, the states
// of the k-th label's model may only be occupied at frames
//   [begin_k - W, end_k + W)
// (clamped to the utterance), begin_k/end_k its labelled frames: the
// forward-backward sums over exactly the state paths whose phone boundaries
// lie within W frames of the labelled ones (each model still visited once,
// in order). W = 0 pins every model to its
// labelled frames, which makes an embedded iteration equal to one HRest
// iteration on every segment with shared statistics. This is a hard
// constraint on the state lattice, like HERest's pruning to time-stamped
// labels in HTS (its -e option limits how far a model may stray from its
// label times); W < 0 (the default) leaves the boundaries free, which is
// plain HERest.
//
// Convergence: a stage stops after max_iterations, or as soon as the average
// log-likelihood per valid frame has increased by less than
// convergence_threshold since the previous iteration (HRest -e).
//
// Bad input. Masked frames (TrainingUtterance::valid) contribute no
// observation. An utterance with fewer frames than its models have states,
// or, with a window, with no state path inside the windows, is named and
// skipped with a warning (TrainingSummary::warnings) when there are others,
// and an error (facework::Error) when it is the only one. Segments with
// fewer frames than their model's states are skipped by the segment stages
// (counted per model in a warning). Labels the set has no model for are an
// error listing them all.
//
// Threads: E-steps run utterances in parallel (core/parallel.h), each into
// its own HmmStatistics, summed in utterance order: results are bit for bit
// the same for any num_threads.

// One iteration of a stage.
struct TrainingIteration {
  std::string stage;  // "init" (HInit), "segmental" (HRest) or "embedded" (HERest)
  int iteration = 0;  // 1, 2, ... within the stage
  // Average log-likelihood per valid frame of the models before this
  // iteration's update: of the best paths for "init", of all paths
  // otherwise.
  double log_likelihood_per_frame = 0;
  int64_t num_frames = 0;     // valid frames scored
  int64_t num_units = 0;      // segments ("init", "segmental") or utterances ("embedded") used
  int num_floored = 0;        // variance elements at their floor after the update
  int num_low_occupancy = 0;  // states that kept their Gaussian (occupancy < min_occupancy)
  double seconds = 0;         // wall-clock time of the iteration
};

struct TrainingSummary {
  std::vector<TrainingIteration> iterations;
  // True when the last iteration met convergence_threshold.
  bool converged = false;
  // Skipped utterances and segments, models started flat, one line each.
  std::vector<std::string> warnings;
  double seconds = 0;  // wall-clock time of the stage
};

struct HmmTrainingOptions {
  // Emitting states of every model created by InitializeModels() (>= 1).
  int num_states = 3;
  // Self-loop probability of models started flat (no segment long enough),
  // as in HTS's prototype; in (0, 1).
  double initial_self_loop = 0.6;
  // Re-estimation iterations of one stage at most (>= 1). InitializeModels
  // runs the uniform segmentation, then up to this many Viterbi iterations.
  int max_iterations = 10;
  // Stop a stage when the average log-likelihood per frame increased by less
  // than this since the previous iteration (>= 0; 0 runs every iteration).
  double convergence_threshold = 1e-4;
  // Variance floor as a fraction of the global variance (HCompV -f), in [0, 1).
  double variance_floor_fraction = 0.01;
  // States with a smaller occupancy [frames] keep their Gaussian (>= 0).
  double min_occupancy = 3.0;
  // Floor of every duration variance [frames²] (> 0).
  double duration_variance_floor = 1.0;
  // ReestimateEmbedded() and ScoreUtterances(): ±W frames around the labelled
  // boundaries within which models may move (see above); < 0: free.
  int window_frames = -1;
  // Threads over utterances (<= 0: all cores); results do not depend on it.
  int num_threads = 1;
  // Called after every iteration, on the calling thread.
  std::function<void(const TrainingIteration&)> on_iteration;
  // Progress (one unit per utterance and iteration) and cancellation; null:
  // none.
  JobControl* job = nullptr;

  // Throws facework::Error naming the bad field.
  void Check() const;
};

// HInit for every model of model_names at once: creates options.num_states
// states and a left-to-right matrix per model, sets each model from the
// uniform segmentation of its segments (frame f of a segment of L >= N
// frames goes to state floor(f N / L)), then iterates Viterbi alignment of
// each segment and re-estimation from the best paths. A model without any
// usable segment starts flat (global mean and variance, self loops
// initial_self_loop) with a warning. The set gets one stream, the
// utterances' feature size and parameter kind USER (set it to match the
// features, e.g. USER_D_A, before writing an MMF for HTK); existing contents
// of *set are replaced. model_names empty: DistinctLabels(utterances). Throws
// facework::Error on invalid options, no utterances, utterances that fail
// Check() or differ in feature size, and labels not in model_names.
TrainingSummary InitializeModels(const std::vector<TrainingUtterance>& utterances,
                                 const std::vector<std::string>& model_names, const HmmTrainingOptions& options,
                                 HmmModelSet* set);

// HRest for every model of *set at once (see above). Throws as
// InitializeModels does, and on a tee model.
TrainingSummary ReestimateInSegments(const std::vector<TrainingUtterance>& utterances,
                                     const HmmTrainingOptions& options, HmmModelSet* set);

// HERest, optionally windowed (see above). Throws as ReestimateInSegments.
TrainingSummary ReestimateEmbedded(const std::vector<TrainingUtterance>& utterances, const HmmTrainingOptions& options,
                                   HmmModelSet* set);

// The E-step of one embedded (HERest) iteration without the M-step: the
// sufficient statistics of every pooled state, matrix and model of set over
// the utterances (free boundaries or within options.window_frames), as
// ReestimateEmbedded() gathers them before updating, summed in utterance
// order so that they are bit-identical for any options.num_threads. Used to
// grow the state-tying trees (decision_tree.h) from the untied
// triphones. Skipped utterances (too short, no path) are appended to
// *warnings when it is not null. Throws as ReestimateEmbedded().
HmmStatistics AccumulateEmbedded(const std::vector<TrainingUtterance>& utterances, const HmmTrainingOptions& options,
                                 const HmmModelSet& set, std::vector<std::string>* warnings = nullptr);

// The log-likelihood of utterances under set: each utterance's composite of
// its labels' models, boundaries free or within options.window_frames, by
// the forward algorithm.
struct ScoreSummary {
  double log_likelihood_per_frame = 0;  // total log-likelihood / num_frames
  int64_t num_frames = 0;               // valid frames of the scored utterances
  int64_t num_utterances = 0;
  std::vector<std::string> warnings;  // utterances skipped (too short, no path)
};
// Uses options.window_frames and num_threads only. Throws facework::Error
// listing labels the set has no model for, and when every utterance is
// skipped.
ScoreSummary ScoreUtterances(const HmmModelSet& set, const std::vector<TrainingUtterance>& utterances,
                             const HmmTrainingOptions& options);

// Context-dependent models cloned from context-independent ones (HTK's HHEd
// CL): every triphone "l-c+r" of triphone_names gets copies of the states
// and the durations of the model of its CentralPhone() c, and shares c's
// transition matrix (tied per central phone, HTK's TI "T_c" step; unnamed
// matrices are named "T_<c>"). The monophones stay in the set, first, as
// the back-off for triphones unseen in training; names already in the set
// are not cloned again. Tying states comes later: the pool keeps one state
// per triphone state. Throws facework::Error listing the triphones whose
// central phone has no model.
HmmModelSet CloneTriphones(const HmmModelSet& monophones, const std::vector<std::string>& triphone_names);

}  // namespace facework

#endif  // FACEWORK_HMM_HMM_TRAINING_H_
