#ifndef FACEWORK_HMM_PHASING_TRAINING_H_
#define FACEWORK_HMM_PHASING_TRAINING_H_

#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "core/time_base.h"
#include "hmm/alignment.h"
#include "hmm/decision_tree.h"
#include "hmm/delta_windows.h"
#include "hmm/hmm_model.h"
#include "hmm/hmm_training.h"
#include "hmm/phasing_model.h"
#include "hmm/phone_questions.h"
#include "hmm/synthesis.h"
#include "hmm/training_data.h"

namespace facework {

// The training loop of the phasing model (the paper, Figure 1; issue 6,
// part 6), on utterances labelled with phones at their acoustic boundaries:
//
//   0. train HMMs on the acoustic boundaries (TrainOnBoundaries());
//   for i = 1, 2, ..., max_iterations:
//   1. align the label sequences with the models of iteration i-1 without
//      boundary constraints (AlignFree(), minimum durations; for
//      context-dependent sets, with their phone models by default, see
//      align_with_phones);
//   2. estimate the phasing model from the onset delays aligned - acoustic
//      (PhasingModel::Estimate(), lags per triphone context with back-off);
//   3. retrain the HMMs from scratch on the gestural boundaries, which are
//      either the alignment itself (GesturalBoundaryMode::kAlignment) or the
//      acoustic boundaries plus the predicted lags, repaired
//      (kPredictedLags, PredictGesturalSegments());
//   4. stop when the training RMSE of phased synthesis (acoustic labels ->
//      predicted gestural segments -> durations -> MLPG, against the
//      original trajectories) changed by less than convergence_threshold
//      relative to the previous iteration, from iteration 2 on.
// Lags are always measured against the acoustic boundaries, never against
// the previous iteration's gestural ones, so the phasing model of
// iteration i describes gestural - acoustic of the models of i-1.
//
// Minimum-duration regularisation. Every segmentation the HMMs are trained
// on (acoustic at iteration 0, gestural afterwards) is first repaired to
// segments of >= min_segment_frames frames (RepairBoundaries(), least
// squared change), and the unconstrained alignment obeys the minimum
// durations of `alignment`, so no segment degenerates to fewer frames than
// its model has states however the boundaries drift; synthesis uses the same
// minimum.
//
// HMMs (TrainOnBoundaries()): context-independent phones by HInit (uniform
// segmentation + Viterbi) and HRest (Baum-Welch in the segments); then for
// context_dependent, triphones cloned from the phones, the statistics of one
// embedded pass pinned to the boundaries (W = 0), decision-tree state tying
// (decision_tree.h, the questions given) and HERest pinned to the
// boundaries (W = 0) of the tied set; otherwise HERest pinned (W = 0) of the
// phones. Pinning is what "training on the boundaries" means here.
//
// Bad input. An utterance too short for its labels under the minimum
// durations (fewer than n * min_segment_frames frames) is named and skipped
// with a warning when there are others, an error (facework::Error) when it
// is the only one. An utterance that cannot be aligned at some iteration
// keeps its predicted gestural segments (kAlignment) and adds no
// observations, with a warning.
//
// Threads: training, alignment and synthesis run utterances in parallel
// (training.num_threads; alignment.num_threads is overridden by it) and
// every result is bit-identical for any number of threads.

enum class GesturalBoundaryMode {
  kAlignment,      // the unconstrained alignment's boundaries
  kPredictedLags,  // acoustic boundaries + the phasing model's lags, repaired
};

// The models the unconstrained alignment of step 1 uses. The lags are per
// triphone context whichever it is, and the retrained and synthesising models
// are those of the loop (tied triphones or phones).
enum class AlignmentModels {
  // The phone models trained on the same boundaries (the first stage of a
  // context-dependent set). Tied triphones absorb the anticipation into their
  // contexts and barely move from the boundaries they were trained on;
  // phones cannot, and do move (docs/RESULTS.md, "Phasing model").
  kPhones,
  // The loop's own models (tied triphones for a context-dependent set).
  kTriphones,
  // Separate phone models on the static features only, with
  // static_alignment_states states, trained (HInit, HRest) on the same
  // boundaries (the default). Without dynamic features a model cannot learn
  // the start of the next movement in its last state (the direction of a
  // movement is in the deltas), so a boundary goes where the frames'
  // likelihood passes from one phone's targets to the next one's, about
  // midway in the movement, where the movement's boundary is.
  kStaticPhones,
};

// "static-phones", "phones" or "triphones" (the CLI's and the benches'
// spelling); nullopt for anything else.
std::optional<AlignmentModels> ParseAlignmentModels(std::string_view name);

// What synthesis with the phasing model needs.
struct PhasedModels {
  HmmModelSet set;
  // The state-tying trees (context-dependent sets; empty otherwise), to give
  // unseen triphones models (AddTriphoneModels()).
  StateTyingTrees trees;
  bool context_dependent = false;
  PhasingModel phasing;
  // The phone (context-independent) models trained on the same boundaries
  // (the first stage of a context-dependent set; equal to set otherwise).
  HmmModelSet phone_set;
};

// One iteration of the loop (0: the models trained on acoustic boundaries,
// synthesised without lags).
struct PhasingIteration {
  int iteration = 0;
  double train_rmse = 0;  // RMSE of phased synthesis over the training utterances [parameter units]
  double relative_change = 0;  // |rmse_i - rmse_{i-1}| / rmse_{i-1} (0 at iteration 0)
  int64_t num_observations = 0;  // onset delays the phasing model was estimated from
  double mean_delay_ms = 0;      // their mean
  double mean_abs_delay_ms = 0;  // and mean absolute value
  double log_likelihood_per_frame = 0;  // of the last training stage
  double seconds = 0;                   // wall-clock time of the iteration
};

struct PhasingTrainingResult {
  PhasedModels models;  // of the last iteration
  std::vector<PhasingIteration> iterations;
  bool converged = false;
  std::vector<std::string> warnings;  // skipped utterances, one line each
  double seconds = 0;
};

struct PhasingTrainingOptions {
  // HMM options (states, floors, threads). max_iterations and window_frames
  // are set per stage by the fields below; on_iteration is passed on.
  HmmTrainingOptions training;
  int init_iterations = 5;       // HInit Viterbi iterations (>= 1)
  int segmental_iterations = 5;  // HRest iterations (>= 1)
  int embedded_iterations = 3;   // pinned HERest iterations of the final set (>= 1)
  // Triphones with tied states (true) or phones (false).
  bool context_dependent = true;
  // Questions for tying (MakePhoneQuestions()); required when
  // context_dependent.
  std::vector<PhoneQuestion> questions;
  StateTyingOptions tying;
  // Context-dependent sets: after the final HERest, one more embedded pass
  // gathers duration statistics and the triphones' duration models are
  // tied by a decision tree (TieTriphoneDurations(), as HTS does), so that
  // rare and unseen triphones get the durations of contexts alike rather
  // than their own few samples or their central phone's. False keeps each
  // seen triphone's own durations (unseen: the central phone's).
  bool tie_durations = true;
  DurationTyingOptions duration_tying;
  // HERest of the final stage (and the tying statistics) within ±W frames
  // of the training boundaries: 0 pins every model to its segment (the
  // boundaries are imposed), W > 0 lets them move by up to W frames, < 0
  // frees them.
  int boundary_window_frames = 0;
  // The models step 1 aligns with (AlignmentModels); for kStaticPhones,
  // their number of states (>= 1).
  AlignmentModels align_with = AlignmentModels::kStaticPhones;
  int static_alignment_states = 3;
  // Minimum durations of the unconstrained alignment.
  AlignmentOptions alignment;
  // Step 1's alignment: kFree (Viterbi on the HMMs' own transitions, the
  // default) or kFreeWithDurations (HSMM: the states' duration Gaussians).
  AlignmentMode alignment_mode = AlignmentMode::kFree;
  // Frames every training and synthesis segment keeps (>= training.num_states).
  int min_segment_frames = 3;
  // Phasing model estimation and the phone classes of its back-off.
  PhasingModelOptions phasing;
  PhoneClassMap phone_classes;
  GesturalBoundaryMode boundaries = GesturalBoundaryMode::kPredictedLags;
  // Phasing iterations at most (>= 0; 0 trains on acoustic boundaries only).
  int max_iterations = 3;
  // Relative change of the training RMSE below which the loop stops, from
  // iteration 2 on (>= 0; 0 runs every iteration).
  double convergence_threshold = 0.01;
  // Frame period of the utterances [s] (lags are in ms).
  double frame_period_s = 0.01;
  // The windows the features were computed with, and synthesis options.
  DeltaWindows windows;
  SynthesisOptions synthesis;
  // Called after every iteration with its models, on the calling thread.
  std::function<void(const PhasingIteration&, const PhasedModels&)> on_iteration;

  // Throws facework::Error naming the bad field.
  void Check() const;
};

// Step 0/3 above: HMMs trained on the segments of utterances (phone labels;
// they must tile every utterance), regularised to min_segment_frames first.
// Too-short utterances are skipped with a warning appended to *warnings (an
// error when none is left). The phasing model of the result is empty.
PhasedModels TrainOnBoundaries(const std::vector<TrainingUtterance>& utterances,
                               const PhasingTrainingOptions& options, std::vector<std::string>* warnings = nullptr);

// The loop above. utterances carry phone labels at the acoustic boundaries.
// Throws facework::Error on invalid options or when no utterance is usable.
PhasingTrainingResult TrainPhasingModel(const std::vector<TrainingUtterance>& utterances,
                                        const PhasingTrainingOptions& options);

// The free alignment of the loop's step 1 with AlignmentModels::kStaticPhones:
// phone models with options.static_alignment_states states on the static
// features (the first 1 / options.windows.num_windows() of the columns),
// trained (HInit, HRest) on the segments of `trained_on` (phone labels,
// regularised to options.min_segment_frames; too-short utterances skipped),
// then every utterance of `to_align` (phone labels) aligned with its free
// boundaries (options.alignment, options.alignment_mode, threads from
// options.training). Its mean delay per phone is less biased than the
// phone or triphone models', its boundary per occurrence noisier
// (docs/RESULTS.md, Phasing model, session 7). Throws facework::Error as the
// training does.
AlignmentBatch AlignWithStaticPhones(const std::vector<TrainingUtterance>& trained_on,
                                     const std::vector<TrainingUtterance>& to_align,
                                     const PhasingTrainingOptions& options);

// Gives models->set a model for every triphone of the label sequences that it
// lacks (from the trees; context-dependent sets only), so that
// SynthesizePhased() finds the context-dependent states of unseen triphones.
// Returns the number of models added.
int AddModelsForLabels(const std::vector<std::vector<LabelledSegment>>& label_sequences, PhasedModels* models);

// Synthesis with the phasing model (the paper, Figure 1, dotted lines):
// acoustic segments (phone labels, frames tiling [0, T)) -> gestural
// segments (acoustic + the phasing model's lags, repaired to >=
// min_segment_frames, PredictGesturalSegments(); with use_lags false the
// acoustic segments, regularised alike) -> state durations -> MLPG
// (Synthesize()), with the triphone or phone models of models.set (a
// triphone missing from the set falls back to its phone; call
// AddModelsForLabels() first to use the trees). The result's segments are
// in SynthesisResult::states. Throws as PredictGesturalSegments() and
// Synthesize().
SynthesisResult SynthesizePhased(const std::string& utterance_id, const std::vector<LabelledSegment>& acoustic,
                                 const PhasedModels& models, bool use_lags, double frame_period_s,
                                 int min_segment_frames, const DeltaWindows& windows, const TimeBase& time_base,
                                 const std::vector<std::string>& channel_names, const SynthesisOptions& options = {});

// The segments SynthesizePhased() generates from (phone labels).
std::vector<LabelledSegment> PhasedSegments(const std::string& utterance_id,
                                            const std::vector<LabelledSegment>& acoustic, const PhasingModel& phasing,
                                            bool use_lags, double frame_period_s, int min_segment_frames);

// Squared error between a generated trajectory and the static features
// (the first generated.num_channels() columns) of an utterance, over its
// valid frames: adds Σ (generated - original)² per channel to
// *sum_squares (resized to the channel count when empty) and returns the
// number of frames used. Throws facework::InternalError when the frame
// counts differ.
int64_t AddSquaredErrors(const TrainingUtterance& utterance, const Trajectory& generated,
                         std::vector<double>* sum_squares);

// The generated and the original static values of an utterance's valid
// frames (rows) for the given channels (columns, in that order), e.g. to
// measure the error on beads through an articulatory model.
void ValidFrameValues(const TrainingUtterance& utterance, const Trajectory& generated, const std::vector<int>& channels,
                      Eigen::MatrixXd* generated_values, Eigen::MatrixXd* original_values);

}  // namespace facework

#endif  // FACEWORK_HMM_PHASING_TRAINING_H_
