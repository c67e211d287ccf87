#ifndef FACEWORK_SEGMENTATION_TIER_COMPARISON_H_
#define FACEWORK_SEGMENTATION_TIER_COMPARISON_H_

#include <cstddef>
#include <set>
#include <string>
#include <vector>

#include "segmentation/phone_classes.h"
#include "segmentation/tier.h"

namespace facework {

// Comparison of an acoustic segmentation with a gestural one of the same
// utterance: how much earlier or later each articulatory gesture starts and
// ends than its acoustic segment (anticipation and carry-over), the input of
// the lag analysis by phone class and position (Figure 4 of RESULTS.md).
//
// The two tiers are matched segment by segment: they must have the same
// label sequence. All offsets are gestural - acoustic, in seconds: a
// negative start offset means the gesture starts before the sound.

// Where a segment stands in its utterance. Pauses (see
// TierComparisonOptions::pause_labels) are kPause; of the other segments,
// the first is kInitial, the last kFinal, the rest kMedial (a single
// non-pause segment is kInitial).
enum class SegmentPosition { kInitial, kMedial, kFinal, kPause };

// "initial", "medial", "final", "pause".
std::string SegmentPositionName(SegmentPosition position);

struct TierComparisonOptions {
  // Label -> phone class. Labels not in the map get unknown_class (or an
  // error, see require_classes). May be empty: every segment is then of
  // unknown_class.
  PhoneClassMap phone_classes;
  // The class of labels missing from phone_classes.
  std::string unknown_class = "unknown";
  // Throw facework::Error for a label missing from a non-empty
  // phone_classes instead of using unknown_class.
  bool require_classes = false;
  // Labels that are pauses, not phones, for SegmentPosition.
  std::set<std::string> pause_labels = {"", "_", "#", "sil", "sp", "pau"};
};

// One segment seen in both tiers.
struct SegmentComparison {
  size_t index = 0;  // 0-based interval number in both tiers
  std::string label;
  std::string phone_class;
  SegmentPosition position = SegmentPosition::kMedial;
  double acoustic_start_s = 0, acoustic_end_s = 0;
  double gestural_start_s = 0, gestural_end_s = 0;
  double start_offset_s = 0;     // gestural_start_s - acoustic_start_s
  double end_offset_s = 0;       // gestural_end_s - acoustic_end_s
  double duration_change_s = 0;  // gestural duration - acoustic duration
};

// One boundary of the matched tiers: boundary b separates segments b-1 and
// b (boundary 0 starts the first segment, boundary n ends the last).
struct BoundaryOffset {
  size_t index = 0;
  std::string left_label;   // "" for boundary 0
  std::string right_label;  // "" for boundary n
  double acoustic_s = 0;
  double gestural_s = 0;
  double offset_s = 0;  // gestural_s - acoustic_s
};

// Summary of a set of values [s]. With count 0 every other field is 0; with
// count 1 the standard deviation is 0.
struct OffsetStatistics {
  size_t count = 0;
  double mean_s = 0;
  double sd_s = 0;  // sample standard deviation (n - 1)
  double median_s = 0;
  double min_s = 0;
  double max_s = 0;
};

// The statistics of one group of segments (all, a phone class, a position).
struct GroupStatistics {
  std::string group;
  OffsetStatistics start_offset;
  OffsetStatistics end_offset;
  OffsetStatistics duration_change;
};

struct TierComparison {
  std::vector<SegmentComparison> segments;
  std::vector<BoundaryOffset> boundaries;
  GroupStatistics all;                                 // group "all"
  std::vector<GroupStatistics> by_class;               // sorted by class name
  std::vector<GroupStatistics> by_position;            // initial, medial, final, pause (those present)
  std::vector<GroupStatistics> by_class_and_position;  // group "<class>/<position>", sorted
};

// Summarises values (any order). Linear interpolation of the two middle
// values gives the median of an even count.
OffsetStatistics ComputeOffsetStatistics(std::vector<double> values_s);

// Compares two interval tiers. Throws facework::Error if the label sequences
// differ, naming the first mismatch ("segment 4: acoustic \"a\" (0.3-0.4 s)
// vs gestural \"e\" (0.28-0.41 s)") or the counts; if a tier is empty; or,
// with require_classes, naming the first label without a class.
TierComparison CompareTiers(const IntervalTier& acoustic, const IntervalTier& gestural,
                            const TierComparisonOptions& options = {});

// Comparisons of several utterances pooled into one: segments and
// boundaries concatenated (indices kept per utterance), statistics
// recomputed over the pool.
TierComparison PoolComparisons(const std::vector<TierComparison>& comparisons);

// The segments as CSV, one row each: index,label,class,position,
// acoustic_start_s,acoustic_end_s,gestural_start_s,gestural_end_s,
// start_offset_s,end_offset_s,duration_change_s (times in the shortest exact
// form). utterance, when not empty, adds a first column "utterance".
std::string FormatSegmentComparisonCsv(const TierComparison& comparison, const std::string& utterance = "");

// The statistics as CSV: grouping,group,quantity,count,mean_s,sd_s,
// median_s,min_s,max_s with grouping "all", "class", "position" or
// "class_position" and quantity start_offset, end_offset or duration_change.
std::string FormatComparisonStatisticsCsv(const TierComparison& comparison);

}  // namespace facework

#endif  // FACEWORK_SEGMENTATION_TIER_COMPARISON_H_
