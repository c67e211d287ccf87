#ifndef FACEWORK_SEGMENTATION_TIER_BUILDER_H_
#define FACEWORK_SEGMENTATION_TIER_BUILDER_H_

#include <optional>
#include <string>
#include <vector>

#include "segmentation/tier.h"

namespace facework {

// Collects the tiers of a document while a reader parses a file, checking
// each interval and point as it arrives so that a broken invariant is
// reported with the line it came from:
//   a.csv:7: expected start_s = the end_s of the previous interval of tier
//   "phones" (0.25), got 0.2 (overlapping intervals)
// Used by the CSV, JSON, EAF and MLF readers; the TextGrid and HTK readers
// predate it and check in place.
class TierBuilder {
 public:
  // name_for_errors starts every message (usually the path).
  explicit TierBuilder(std::string name_for_errors);

  // Declares a tier (so that an empty tier exists, and its kind is fixed).
  // Throws facework::Error "<name>:<line>: ..." if a tier of that name was
  // already declared with another kind, or `unique` and it was declared at
  // all (formats where each tier appears once).
  void DeclareTier(const std::string& tier, bool interval_tier, int line, bool unique);

  // Appends an interval (a point) to a tier, declaring the tier on first use.
  // Throws facework::Error naming line if a time is not finite, the interval
  // does not start where the tier's previous one ended, its duration is not
  // positive, a point is not later than the previous one, or the tier is of
  // the other kind.
  void AddInterval(const std::string& tier, double start_s, double end_s, std::string label, int line);
  void AddPoint(const std::string& tier, double time_s, std::string label, int line);

  // True if no tier was declared.
  bool empty() const { return tiers_.empty(); }

  // The document over range (when given; range_line names it in messages),
  // else over the smallest range holding every tier ([0, 0] when all tiers
  // are empty). Throws facework::Error naming the line of the first interval
  // or point outside the given range.
  TierDocument Build(std::optional<std::pair<double, double>> range, int range_line) const;

 private:
  struct PendingTier {
    std::string name;
    bool interval_tier = true;
    int line = 0;
    std::vector<Interval> intervals;
    std::vector<Point> points;
    std::vector<int> lines;  // the line of each interval or point
  };
  [[noreturn]] void Fail(int line, const std::string& expected, const std::string& got) const;
  PendingTier* Find(const std::string& tier);

  std::string name_;
  std::vector<PendingTier> tiers_;
};

}  // namespace facework

#endif  // FACEWORK_SEGMENTATION_TIER_BUILDER_H_
