#ifndef FACEWORK_HMM_SYNTHESIS_H_
#define FACEWORK_HMM_SYNTHESIS_H_

#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "core/time_base.h"
#include "core/trajectory.h"
#include "hmm/alignment.h"
#include "hmm/delta_windows.h"
#include "hmm/global_variance.h"
#include "hmm/hmm_model.h"
#include "hmm/mlpg.h"
#include "hmm/training_data.h"

namespace facework {

// Parameter generation from a label sequence (issue 6, part 7; the paper,
// section 4.1 and Figure 1):
//
//   labels + (gestural) segment durations in frames
//     -> state durations inside each segment (ρ allocation or exact ML DP)
//     -> per-frame state Gaussians (static and dynamic means and variances)
//     -> MLPG (mlpg.h) with the windows the features were computed with
//     -> the static trajectory.
//
// RepairBoundaries() turns acoustic boundaries plus predicted lags into
// ordered gestural boundaries with minimum durations, the first step of
// synthesis with the phasing model.

// How a label finds its model. Returns a model of the set passed along
// with it (its state and matrix indices refer to that set's pools), or
// nullptr when there is none. A std::function so that a decision-tree
// lookup for unseen triphones can replace the default.
using ModelLookup = std::function<const HmmModelSet::Model*(const std::string& label)>;

// The default lookup: the model of that name, else the model of its
// CentralPhone() (so an unseen triphone "l-c+r" falls back to phone c),
// else nullptr. Keeps a reference to set.
ModelLookup CentralPhoneLookup(const HmmModelSet& set);

// The duration Gaussians of a model: its own (HmmModelSet::Model::durations)
// or, when it has none, those of the geometric distribution its self loops
// imply, mean 1 / (1 - a_jj) and variance a_jj / (1 - a_jj)² (floored at
// 1e-2 frames²; Rabiner 1989, eq. (8)-(9)).
std::vector<DurationGaussian> StateDurationModels(const HmmModelSet& set, const HmmModelSet::Model& model);

// Σ_i log N(d_i; μ_i, σ_i²) of integer durations under the duration
// Gaussians (the criterion both allocations below maximise).
double DurationLogLikelihood(const std::vector<DurationGaussian>& durations, const std::vector<int64_t>& frames);

// HTS's state duration allocation (Yoshimura et al. 1998, eq. (5)-(6);
// HTS_engine's HTS_set_specified_duration): d_i = μ_i + ρ σ_i² with ρ such
// that Σ d_i = num_frames, the maximiser of Σ log N(d_i; μ_i, σ_i²) over
// real d subject to the sum. We add the constraint d_i >= 1 exactly: by the
// KKT conditions the maximiser is then d_i = max(1, μ_i + ρ σ_i²), and ρ
// is found exactly from the piecewise-linear, increasing Σ_i d_i(ρ) (sorted
// breakpoints). Rounding: largest remainders (Hamilton's method) — each d_i
// is floored (>= 1 since d_i >= 1), and the num_frames - Σ floor(d_i) < n
// missing frames go to the largest fractional parts (ties to the earlier
// state), so the total is exact and every state has >= 1 frame. Throws
// facework::Error when num_frames < n or a variance is not > 0.
std::vector<int64_t> AllocateDurationsRho(const std::vector<DurationGaussian>& durations, int64_t num_frames);

// The exact maximum-likelihood integer durations: maximises Σ_i log N(d_i;
// μ_i, σ_i²) subject to Σ_i d_i = num_frames, d_i >= 1 integer, by dynamic
// programming over (state, frames used): V_i(s) = max_d V_{i-1}(s - d) +
// log N(d; μ_i, σ_i²), O(n num_frames²). Ties go to the shorter earlier
// state. DurationLogLikelihood of the result is >= that of
// AllocateDurationsRho (tested). Throws as AllocateDurationsRho.
std::vector<int64_t> AllocateDurationsMl(const std::vector<DurationGaussian>& durations, int64_t num_frames);

enum class DurationAllocation { kRho, kMaximumLikelihood };

struct SynthesisOptions {
  // How each segment's frames are shared among its model's states.
  DurationAllocation allocation = DurationAllocation::kMaximumLikelihood;
  // Parameter generation (boundary convention, threads).
  MlpgOptions mlpg;
  // When set, generation considers global variance
  // (GenerateParametersWithGv(), options gv) instead of plain MLPG; its
  // dimensions must be the channels'.
  std::optional<GlobalVariance> global_variance;
  GvGenerationOptions gv;

  // Throws facework::Error naming the bad field.
  void Check() const;
};

struct SynthesisResult {
  // The static parameters, T x D, at the given time base and channel names.
  Trajectory parameters;
  // The state sequence used (segment index, state, frames), tiling [0, T).
  std::vector<AlignedState> states;
  // Per-frame means and variances of every feature (T x D W), the MLPG input.
  FrameMatrix means;
  FrameMatrix variances;
};

// Generates the trajectory of a label sequence: segments tile [0, T) in
// order (as TrainingUtterance::segments), each label a model name found by
// lookup in set (e.g. a triphone "l-c+r" from TriphoneName()). Each segment's
// frames are allocated to its model's states in order (left to right, every
// state visited), the frames take the state's Gaussian, and
// GenerateParameters() gives the static parameters, D = vector_size / W
// channels named channel_names. The trajectory's frame 0 is at
// time_base.SecondsAt(0).
//
// Throws facework::Error when: options or windows are invalid; the segments
// do not tile [0, T) or are empty (T = 0); labels have no model (listing them
// all); a segment has fewer frames than its model has states (naming it);
// vector_size is not a multiple of the number of windows or channel_names
// does not have vector_size / W names.
SynthesisResult Synthesize(const std::vector<LabelledSegment>& segments, const HmmModelSet& set,
                           const ModelLookup& lookup, const DeltaWindows& windows, const TimeBase& time_base,
                           const std::vector<std::string>& channel_names, const SynthesisOptions& options = {});

// The segments of labels between boundaries [s] in the frames of
// MakeTrainingUtterance(): boundary b becomes time_base.CeilFrame(b) minus
// that of boundaries_s[0] (so segment 0 starts at frame 0), the inverse of the
// time convention of AlignmentTiers(). Throws facework::Error unless there are
// labels.size() + 1 non-decreasing finite boundaries.
std::vector<LabelledSegment> SegmentsFromBoundaries(const std::vector<double>& boundaries_s,
                                                    const std::vector<std::string>& labels,
                                                    const TimeBase& time_base);

// The labels as triphones "l-c+r" of their neighbours (TriphoneName(), "x"
// at the ends), frames unchanged.
std::vector<LabelledSegment> WithTriphoneContext(std::vector<LabelledSegment> segments);

struct BoundaryRepairOptions {
  // Every repaired segment lasts at least this long [s] (>= 0). With
  // min_segment_s >= k frame periods, SegmentsFromBoundaries() gives every
  // segment >= k frames (CeilFrame(x + k P) = CeilFrame(x) + k).
  double min_segment_s = 0.02;
  // Keep the first and the last boundary where they are (the utterance's
  // extent; their lags are then ignored). Otherwise they move as well.
  bool keep_ends = true;

  // Throws facework::Error naming the bad field.
  void Check() const;
};

// Gestural boundaries from acoustic ones (the phasing model's synthesis
// step, issue 6, part 7.1). Given n + 1 acoustic boundaries b_0 <= ... <= b_n
// [s] and a predicted lag λ_k [s] per boundary, the targets are
// g_k = b_k + λ_k; the result x minimises
//   Σ_k (x_k - g_k)²  subject to  x_{k+1} - x_k >= m  (m = min_segment_s),
// (with x_0 = b_0, x_n = b_n under keep_ends), the least squared change that
// keeps the boundaries ordered and every segment >= m. With y_k = x_k - k m
// this is isotonic regression of g_k - k m, solved exactly by the pool-
// adjacent-violators algorithm (Barlow et al. 1972; Best & Chakravarti 1990)
// in O(n); fixed ends clip the isotonic solution of the interior to
// [y_0, y_n], which is exact for isotonic regression under box bounds.
// Throws facework::Error when the sizes differ, a value is not finite, there
// are fewer than 2 boundaries, or (keep_ends) b_n - b_0 < n m, naming the
// numbers.
std::vector<double> RepairBoundaries(const std::vector<double>& acoustic_s, const std::vector<double>& lags_s,
                                     const BoundaryRepairOptions& options = {});

}  // namespace facework

#endif  // FACEWORK_HMM_SYNTHESIS_H_
