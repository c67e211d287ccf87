#ifndef FACEWORK_HMM_PHASING_MODEL_H_
#define FACEWORK_HMM_PHASING_MODEL_H_

#include <cstdint>
#include <filesystem>
#include <map>
#include <string>
#include <string_view>
#include <vector>

#include "hmm/training_data.h"
#include "segmentation/phone_classes.h"

namespace facework {

// The phasing model of the paper (section 4.3, Figure 1; issue 6, part 6):
// the time lag between acoustic units (the allophones' acoustic boundaries)
// and gestural units (the pieces of the articulatory score that the
// context-dependent HMMs generate).
//
// Lag definition. One lag per context-dependent model, as in the paper: the
// lag of model m is the mean delay of the boundary at which m's segment
// starts, i.e. (gestural onset of m) - (acoustic onset of m), negative when
// the gesture anticipates the sound. A boundary between segments k-1 and k
// is thus attributed to the incoming model k. The triphone l-c+r of the
// incoming model knows the outgoing phone l, so a boundary's delay, which
// is the sum of an onset effect of c and an offset effect of l (this is how
// the virtual speaker phases its gestures, docs/virtual-speaker.md), is
// still a property of one model; one lag per boundary also means that the
// boundaries of synthesis are never predicted twice. The first segment of
// an utterance has no lag (its onset is the utterance start), and the
// utterance's first and last boundaries stay where they are.
//
// Position. The onset of segment 1 (the first phone after the initial
// silence) and of segment n-1 (the final silence) carry the pre- and
// post-phonatory gestures (the paper, Figure 4), which an internal
// occurrence of the same triphone (after or before a pause) does not. Lags
// are therefore kept per (position, model) with position initial (k = 1),
// final (k = n-1) or internal; every level of the back-off is per position.
//
// Back-off with shrinkage. Let n_t, m_t be the number of observed delays
// and their mean for a triphone at a position, n_p, m_p those of its
// central phone and n_c, m_c those of the phone's class (classes from a
// phone-set file, segmentation/phone_classes.h; "?" for a phone without a
// class), m_0 the mean of every delay at the position. With the shrinkage
// constant k (pseudo-occurrences):
//   lag_c = (n_c m_c + k m_0)   / (n_c + k)
//   lag_p = (n_p m_p + k lag_c) / (n_p + k)
//   lag_t = (n_t m_t + k lag_p) / (n_t + k)
// (the posterior mean of a Gaussian hierarchy whose within-context variance
// is k times the between-context variance). An unseen triphone gets lag_p,
// an unseen phone lag_c (n = 0), a position never observed 0.

// Where a segment's onset boundary lies in its utterance.
enum class UtterancePosition { kInitial, kInternal, kFinal };

// The position of segment k of num_segments (k >= 1): kInitial for k = 1,
// kFinal for k = num_segments - 1 (when > 1), kInternal otherwise.
UtterancePosition OnsetPosition(int64_t k, int64_t num_segments);
// "initial", "internal", "final".
std::string_view PositionName(UtterancePosition position);

// One observed onset delay of a model occurrence.
struct PhasingObservation {
  std::string model;  // the model name (triphone "l-c+r" or phone)
  UtterancePosition position = UtterancePosition::kInternal;
  double delay_ms = 0;  // aligned (gestural) onset - acoustic onset
};

// The onset delays of segments 1..n-1 of an utterance: acoustic are its
// labelled segments (frames), aligned the segments found for the same labels
// (e.g. by AlignFree()); delay_ms = (aligned[k].begin_frame -
// acoustic[k].begin_frame) * frame_period_s * 1000. Throws facework::Error
// naming utterance_id when the segment counts or labels differ or the
// period is not > 0.
std::vector<PhasingObservation> OnsetDelays(const std::string& utterance_id,
                                            const std::vector<LabelledSegment>& acoustic,
                                            const std::vector<LabelledSegment>& aligned, double frame_period_s);

struct PhasingModelOptions {
  // k above [pseudo-occurrences] (>= 0; 0: raw means, no shrinkage). Three
  // pseudo-occurrences trust a model's own mean for 3 of 4 parts once it is
  // seen 9 times.
  double shrinkage = 3.0;

  // Throws facework::Error naming the bad field.
  void Check() const;
};

// A lag and where it came from.
struct PhasingLag {
  double lag_ms = 0;
  // The level of the most specific statistics used: "triphone", "phone",
  // "class", "position" or "none".
  std::string level;
  int64_t count = 0;  // observations at that level
};

class PhasingModel {
 public:
  // Running statistics of the delays of one context.
  struct Statistics {
    int64_t count = 0;
    double sum_ms = 0;
    double sum_squares_ms2 = 0;

    double mean_ms() const { return count > 0 ? sum_ms / static_cast<double>(count) : 0.0; }
    bool operator==(const Statistics& other) const {
      return count == other.count && sum_ms == other.sum_ms && sum_squares_ms2 == other.sum_squares_ms2;
    }
  };

  PhasingModel() = default;

  // The model of these observations (summed in order, so the same
  // observations give bit-identical models). classes maps phones to classes
  // for the class level of the back-off. Throws facework::Error on invalid
  // options or a non-finite delay (naming the model).
  static PhasingModel Estimate(const std::vector<PhasingObservation>& observations, const PhoneClassMap& classes,
                               const PhasingModelOptions& options = {});

  // The lag [ms] of model_name (a triphone "l-c+r" or a phone) at a
  // position, with the back-off above.
  PhasingLag Lag(const std::string& model_name, UtterancePosition position) const;
  double LagMs(const std::string& model_name, UtterancePosition position) const {
    return Lag(model_name, position).lag_ms;
  }

  // Lags of segments 1..n-1 of a label sequence, in ms: element k - 1 is
  // the lag of labels[k] at OnsetPosition(k, n).
  std::vector<double> OnsetLagsMs(const std::vector<std::string>& labels) const;

  // Statistics per (position, name) at each level; class names at the class
  // level, "" at the position level.
  using Table = std::map<std::pair<UtterancePosition, std::string>, Statistics>;
  const Table& triphones() const { return triphones_; }
  const Table& phones() const { return phones_; }
  const Table& classes() const { return class_table_; }
  const Table& positions() const { return positions_; }
  const PhoneClassMap& phone_classes() const { return phone_classes_; }
  const PhasingModelOptions& options() const { return options_; }

  // JSON text (format "facework-phasing-model", format_version 1): the
  // options, the phone classes and every table's statistics; numbers are
  // written so that they read back exactly.
  std::string ToJson() const;
  // Parses ToJson()'s text. Throws facework::Error "<name>: ..." naming
  // the member on a wrong format, version or value.
  static PhasingModel FromJson(std::string_view text, const std::string& name_for_errors);
  // Atomic write / read of the JSON file; errors name the path.
  void Save(const std::filesystem::path& path) const;
  static PhasingModel Load(const std::filesystem::path& path);

  bool operator==(const PhasingModel& other) const;
  bool operator!=(const PhasingModel& other) const { return !(*this == other); }

 private:
  std::string ClassOf(const std::string& phone) const;

  PhasingModelOptions options_;
  PhoneClassMap phone_classes_;
  Table triphones_;
  Table phones_;
  Table class_table_;
  Table positions_;
};

// The gestural segments of an utterance predicted from its acoustic ones:
// onset boundary k (1 <= k < n) moves to b_k + lag_k (lags in ms, e.g.
// PhasingModel::OnsetLagsMs()), the first and last boundaries stay, and the
// result is repaired by RepairBoundaries() (synthesis.h) to keep the
// boundaries ordered with every segment >= min_segment_frames, with the
// least squared change, then rounded to frames (rounding keeps the minimum
// since the repaired boundaries are >= min_segment_frames apart). lags_ms
// empty: all 0 (the acoustic segments, regularised). Labels are kept.
// Throws facework::Error naming utterance_id when it has fewer than
// n * min_segment_frames frames ("too short"), when lags_ms has neither 0
// nor n - 1 elements, or the segments do not tile [0, T).
std::vector<LabelledSegment> PredictGesturalSegments(const std::string& utterance_id,
                                                     const std::vector<LabelledSegment>& acoustic,
                                                     const std::vector<double>& lags_ms, double frame_period_s,
                                                     int min_segment_frames);

}  // namespace facework

#endif  // FACEWORK_HMM_PHASING_MODEL_H_
