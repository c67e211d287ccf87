#ifndef FACEWORK_HMM_TRAINING_DATA_H_
#define FACEWORK_HMM_TRAINING_DATA_H_

#include <cstdint>
#include <string>
#include <vector>

#include "core/trajectory.h"
#include "hmm/delta_windows.h"
#include "hmm/hmm_model.h"
#include "segmentation/tier.h"

namespace facework {

// One labelled stretch of an utterance in frames: [begin_frame, end_frame),
// possibly empty when the label is shorter than a frame.
struct LabelledSegment {
  std::string label;  // a model name: a phone, or a triphone "l-c+r"
  int64_t begin_frame = 0;
  int64_t end_frame = 0;

  int64_t num_frames() const { return end_frame - begin_frame; }
};

// What HMM training sees of one utterance: observation vectors (static and
// dynamic features, one row per frame), a validity mask, and the labels.
// Invariants (Check()): valid has one entry per frame; the segments tile
// [0, num_frames()) in order (the first begins at 0, each begins where the
// previous one ends, the last ends at num_frames()); features of valid frames
// are finite. Invalid frames are masked: they emit with probability 1 under
// every state, so they add nothing to likelihoods or to the Gaussians'
// statistics, but they still take time (state occupancy, durations).
struct TrainingUtterance {
  std::string id;
  FrameMatrix features;
  std::vector<uint8_t> valid;
  std::vector<LabelledSegment> segments;

  int64_t num_frames() const { return features.rows(); }
  int64_t NumValidFrames() const;
  // Throws facework::Error naming the utterance and the segment or frame.
  void Check() const;
};

// Builds the training view of an utterance from its articulatory parameters
// (K channels, e.g. 7 at 100 Hz) and its phone tier (times in seconds on the
// same clock; silences are phones like any other).
//
// Features: ComputeDynamicFeatures(statics, windows), K W columns laid out
// [static | Δ | ΔΔ] (delta_windows.h).
//
// Frame rounding. A label boundary at b seconds becomes the index of the
// first frame sampled at or after it, TimeBase::CeilFrame(b) (a frame within
// 1e-6 frames of b counts as at b). Interval [s, e) therefore holds exactly
// the frames sampled in [s, e) (TimeBase::FramesIn), adjacent intervals
// share their boundary frame index, and every frame from the first to the
// last boundary belongs to exactly one interval. The utterance is cropped to
// those frames; boundaries are clamped to [0, T].
//
// Masking. A frame of the utterance is invalid when one of its channels is
// invalid in the trajectory (Trajectory::FrameValid), or when a dynamic
// window of a valid frame reaches an invalid one (its Δ would mix in a
// missing value): frame t is kept only if every frame ForEachWindowTap()
// visits from t is valid. Invalid statics are never read into a kept frame.
//
// Throws facework::Error naming id when: the tier is empty; the tier starts
// more than one frame period before the first frame or ends more than one
// period after the last one; the windows are invalid.
TrainingUtterance MakeTrainingUtterance(const std::string& id, const Trajectory& parameters, const IntervalTier& phones,
                                        const DeltaWindows& windows);

// HTS/HTK triphone names: "l-c+r" for phone c between l and r, with "x" for
// a missing neighbour at either end of the utterance ("x-_+b").
std::string TriphoneName(const std::string& left, const std::string& centre, const std::string& right);

// The phone a model name is about: the text between the first '-' and the
// last '+' of "l-c+r" (either part optional, as in HTK's "l-c" and "c+r"),
// the name itself for a phone.
std::string CentralPhone(const std::string& model_name);

// The utterances with every phone label replaced by its triphone, the
// contexts being the neighbouring segments' labels.
std::vector<TrainingUtterance> WithTriphoneLabels(std::vector<TrainingUtterance> utterances);

// Replaces every label of `utterances` that set has no model for by its
// CentralPhone() (a back-off for triphones unseen in training); returns how
// many segments were changed. Labels whose central phone is unknown as well
// are left as they are (training and scoring will list them).
int64_t BackOffUnknownLabels(const HmmModelSet& set, std::vector<TrainingUtterance>* utterances);

// The labels of utterances in order of first appearance, without repeats.
std::vector<std::string> DistinctLabels(const std::vector<TrainingUtterance>& utterances);

// Mean and variance of every feature dimension over the valid frames of all
// utterances, as HCompV computes them (The HTK Book, HCompV). Throws
// facework::Error when there are no valid frames or utterances differ in
// feature size.
DiagonalGaussian GlobalStatistics(const std::vector<TrainingUtterance>& utterances);

}  // namespace facework

#endif  // FACEWORK_HMM_TRAINING_DATA_H_
