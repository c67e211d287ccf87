#ifndef FACEWORK_HMM_ALIGNMENT_H_
#define FACEWORK_HMM_ALIGNMENT_H_

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "core/time_base.h"
#include "core/trajectory.h"
#include "hmm/forward_backward.h"
#include "hmm/training_data.h"
#include "segmentation/tier.h"

namespace facework {

// Viterbi alignment of an utterance's label sequence with its observations
// (issue 6, part 5), at the level of segments (one per label) and of HMM
// states:
//
//   AlignInSegments()  constrained ("forced") alignment: every label's model
//                      is confined to the label's own frames, so only the
//                      states move (HVite -a with time-stamped labels, one
//                      Viterbi per segment);
//   AlignFree()        unconstrained alignment: the labels' models joined in
//                      sequence, exit to entry, the segment boundaries free
//                      (HVite -a without time stamps). This is how the
//                      phasing model finds gestural boundaries (the paper,
//                      section 4.3).
//
// Minimum durations. Every visited state must last at least
// min_state_frames frames and every segment at least min_segment_frames.
// These are hard constraints on the state lattice, solved exactly: the
// Viterbi runs on an expanded state space whose node (k, j, a, b) is state j
// of the k-th label's model with a = min(frames spent in j so far,
// min_state_frames) and b = min(frames spent in segment k so far,
// min_segment_frames). A transition j -> j' != j is only allowed from
// a = min_state_frames, the exit of segment k only from a =
// min_state_frames and b = min_segment_frames; self loops advance the
// counters (saturating). Arc weights are the model's own log a_ij, so the
// result is the most likely path of the original HMMs among the paths that
// obey the minima (the counters add no probability; unlike HTK's
// expanded-topology trick, the paths' scores are not renormalised). Cost:
// O(T Σ_k N_k min_state_frames min_segment_frames · arcs per state).
//
// Masked frames (TrainingUtterance::valid == 0) emit with log-probability 0
// in every state, exactly as in training: they take time and count towards
// the durations, but carry no observation.
//
// Bad input. An utterance whose frames are too few for its labels under the
// minimum durations (Σ_k max(N_k^min min_state_frames, min_segment_frames)
// frames, N_k^min the fewest emitting states on a path through model k; for
// AlignInSegments() each segment on its own) is a facework::Error naming
// the utterance (and the segment); AlignUtterances() skips it with a warning
// instead. Labels without a model are an error listing them.
struct AlignmentOptions {
  // Frames every visited emitting state lasts at least (>= 1).
  int min_state_frames = 1;
  // Frames every segment (label) lasts at least (>= 1); 2 frames = 20 ms at
  // 100 Hz. Only the free boundaries of AlignFree() are subject to it in
  // effect, but AlignInSegments() refuses segments shorter than it too.
  int min_segment_frames = 2;
  // Threads over utterances for AlignUtterances() (<= 0: all cores); the
  // results do not depend on it.
  int num_threads = 1;

  // Throws facework::Error naming the bad field.
  void Check() const;
};

// One state's stretch of an alignment: emitting state `state` (0-based) of
// the model of segment `segment` emits frames [begin_frame, end_frame).
struct AlignedState {
  int segment = 0;
  int state = 0;
  int64_t begin_frame = 0;
  int64_t end_frame = 0;

  int64_t num_frames() const { return end_frame - begin_frame; }
};

// The result of aligning one utterance; frames are the utterance's.
struct Alignment {
  std::string id;
  // log P(O, path | models) of the best path: Σ log a_ij + Σ log b_j(o_t)
  // over the valid frames.
  double log_likelihood = 0;
  // One segment per label, in order, tiling [0, T), each non-empty.
  std::vector<LabelledSegment> segments;
  // The visited states in order, tiling [0, T); a state left and re-entered
  // (possible with backward arcs) appears once per visit.
  std::vector<AlignedState> states;
};

// Constrained alignment (see above). Throws facework::Error naming the
// utterance when it fails Check(), or naming the segment when a segment is
// shorter than its model allows under the minimum durations; labels without
// a model are an error listing them.
Alignment AlignInSegments(const HmmEvaluator& evaluator, const TrainingUtterance& utterance,
                          const AlignmentOptions& options = {});

// Unconstrained alignment of the utterance's label sequence (its
// boundaries are ignored). Throws facework::Error naming the utterance when
// it is too short for its labels under the minimum durations (with the
// number of frames needed), when it fails Check(), and listing labels
// without a model.
Alignment AlignFree(const HmmEvaluator& evaluator, const TrainingUtterance& utterance,
                    const AlignmentOptions& options = {});

// Duration-weighted ("HSMM") unconstrained alignment (issue 6, part 5c):
// the labels' models joined in sequence as in AlignFree(), but every
// emitting state is visited once, in order, and lasts d frames with the
// probability of its model's state-duration Gaussian
// (HmmModelSet::Model::durations, as HTS trains them) instead of the
// geometric duration its self loop implies; transition probabilities are not
// used, skip arcs neither. The explicit-duration Viterbi
//   δ_s(t) = max_d δ_{s-1}(t - d) + log N(d; m_s, v_s) + Σ_{τ = t-d}^{t-1} log b_s(o_τ)
// over the concatenated states s is solved exactly for d in [d_min, d_max]:
// d_min = max(min_state_frames, ⌈min_segment_frames / N_k⌉) (the segment
// minimum spread over the model's N_k states, a little stricter than
// AlignFree()'s), d_max = ⌈m_s + 8 √v_s⌉ + 10, and d_max = T where no
// path fits within those. log_likelihood counts the emissions and the
// duration log-densities. Masked frames emit with log-probability 0. Errors
// as AlignFree(), and a label whose model has no durations is an error
// naming it.
Alignment AlignFreeWithDurations(const HmmEvaluator& evaluator, const TrainingUtterance& utterance,
                                 const AlignmentOptions& options = {});

enum class AlignmentMode { kInSegments, kFree, kFreeWithDurations };

// Aligns every utterance (threads over utterances, options.num_threads).
// An utterance that cannot be aligned (too short, no path) gets nullopt and
// a warning naming it; labels without a model are an error listing them
// all, as is a batch where no utterance could be aligned.
struct AlignmentBatch {
  std::vector<std::optional<Alignment>> alignments;  // one per utterance
  std::vector<std::string> warnings;
};
AlignmentBatch AlignUtterances(const HmmEvaluator& evaluator, const std::vector<TrainingUtterance>& utterances,
                               AlignmentMode mode, const AlignmentOptions& options = {});

// Time convention of alignment tiers. Frames [a, b) of an utterance span
// the times [t(a), t(b)) [s], t(f) = time_base.SecondsAt(f) the instant
// frame f was sampled, t(T) one period after the last frame. This inverts
// the frame rounding of MakeTrainingUtterance(): TimeBase::CeilFrame(t(a))
// == a, so an aligned tier turned back into a TrainingUtterance gives the
// aligned frames exactly (tested).
//
// The time base of an utterance made by MakeTrainingUtterance(id,
// parameters, phones, windows): frame 0 is the trajectory frame
// CeilFrame(phones.start_s()) (clamped to the trajectory), same rate.
TimeBase UtteranceTimeBase(const Trajectory& parameters, const IntervalTier& phones);

// The segment tier (named segment_tier, the labels as aligned) and the state
// tier (named state_tier, labels "<model>[<s>]" with s = 2..N+1, HTK's and
// HTS's numbering of emitting states) of an alignment, in a document over
// [t(0), t(T)] with the convention above. Throws facework::Error when the
// names are equal or empty.
TierDocument AlignmentTiers(const Alignment& alignment, const TimeBase& time_base,
                            const std::string& segment_tier = "phones", const std::string& state_tier = "states");

// The emitting states on the shortest path from entry to exit through a
// model's transition matrix (N for a left-to-right model without skips;
// breadth-first search on the arcs with a_ij > 0). Throws facework::Error
// naming the model when the exit cannot be reached.
int MinimumStatesOnPath(const HmmModelSet& set, int model_index);

}  // namespace facework

#endif  // FACEWORK_HMM_ALIGNMENT_H_
