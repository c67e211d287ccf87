#ifndef FACEWORK_SEGMENTATION_TIER_H_
#define FACEWORK_SEGMENTATION_TIER_H_

#include <cstddef>
#include <optional>
#include <string>
#include <utility>
#include <variant>
#include <vector>

namespace facework {

// One labelled stretch of time [start_s, end_s) in seconds.
struct Interval {
  double start_s = 0;
  double end_s = 0;
  std::string label;

  // end_s - start_s [s]; positive in every valid IntervalTier.
  double duration_s() const { return end_s - start_s; }

  bool operator==(const Interval& other) const {
    return start_s == other.start_s && end_s == other.end_s && label == other.label;
  }
  bool operator!=(const Interval& other) const { return !(*this == other); }
};

// One labelled instant, time_s in seconds.
struct Point {
  double time_s = 0;
  std::string label;

  bool operator==(const Point& other) const {
    return time_s == other.time_s && label == other.label;
  }
  bool operator!=(const Point& other) const { return !(*this == other); }
};

// An interval tier (Praat's IntervalTier, an HTK label file): a named list of
// labelled intervals that tile a stretch of time without gaps or overlaps.
//
// Invariants, checked by the constructor and Check():
//   - every time is finite;
//   - every interval has a positive duration (end_s > start_s);
//   - intervals are adjacent: intervals[i].start_s == intervals[i-1].end_s,
//     compared exactly (no tolerance), so boundaries are shared values.
// An empty tier (no intervals) is valid. Labels may be any string, including
// the empty string Praat uses for unlabelled stretches.
//
// Error messages number intervals from 1, as Praat does, and name the tier:
//   tier "phones": interval 3: expected start_s = end_s of interval 2 (1.1), got 1
class IntervalTier {
 public:
  IntervalTier() = default;

  // Takes ownership of the intervals. Throws facework::Error naming the tier
  // and the (1-based) interval if an invariant above fails.
  IntervalTier(std::string name, std::vector<Interval> intervals);

  // Builds a tier from n+1 boundaries [s] and n labels: interval i spans
  // [boundaries_s[i], boundaries_s[i+1]). Zero labels with zero or one
  // boundary give an empty tier. Throws facework::Error if the counts do not
  // match or the boundaries are not strictly increasing and finite.
  static IntervalTier FromBoundaries(std::string name, const std::vector<double>& boundaries_s,
                                     const std::vector<std::string>& labels);

  const std::string& name() const { return name_; }
  void set_name(std::string name) { name_ = std::move(name); }

  const std::vector<Interval>& intervals() const { return intervals_; }
  size_t size() const { return intervals_.size(); }
  bool empty() const { return intervals_.empty(); }
  // The i-th interval (0-based). Throws facework::InternalError if i >= size().
  const Interval& operator[](size_t i) const;

  // Start of the first / end of the last interval [s]; 0 when the tier is empty.
  double start_s() const { return intervals_.empty() ? 0.0 : intervals_.front().start_s; }
  double end_s() const { return intervals_.empty() ? 0.0 : intervals_.back().end_s; }

  // The n+1 boundaries [s] of n intervals, in increasing order; empty for an
  // empty tier. FromBoundaries(name, Boundaries(), labels) rebuilds the tier.
  std::vector<double> Boundaries() const;

  // The labels in order (n values).
  std::vector<std::string> Labels() const;

  // Index of the interval that contains t_s, where interval i contains
  // start_s <= t_s < end_s and the last interval also contains its end_s.
  // nullopt when t_s is outside the tier, NaN, or the tier is empty.
  // O(log n) (binary search).
  std::optional<size_t> IntervalAt(double t_s) const;

  // Index b (0..size()) of the boundary nearest to t_s, where boundary b is
  // the start of interval b and boundary size() the end of the last one; ties
  // go to the earlier boundary. nullopt when the tier is empty or t_s is NaN.
  std::optional<size_t> NearestBoundary(double t_s) const;

  // Index of the boundary equal to t_s within tolerance_s (|b - t_s| <=
  // tolerance_s; tolerance 0 asks for exact equality), the nearest one if
  // several are; nullopt if there is none.
  std::optional<size_t> FindBoundary(double t_s, double tolerance_s = 0.0) const;

  // Re-checks the invariants; throws facework::Error describing the first
  // one that fails.
  void Check() const;

  // Exact equality of name and intervals (times compared with ==).
  bool operator==(const IntervalTier& other) const;
  bool operator!=(const IntervalTier& other) const { return !(*this == other); }

 private:
  std::string name_;
  std::vector<Interval> intervals_;
};

// A point tier (Praat's TextTier): a named list of labelled instants.
//
// Invariants, checked by the constructor and Check(): every time is finite and
// times are strictly increasing (no two points at the same time, as in Praat).
// An empty tier is valid. Error messages number points from 1.
class PointTier {
 public:
  PointTier() = default;

  // Takes ownership of the points. Throws facework::Error naming the tier and
  // the (1-based) point if an invariant fails.
  PointTier(std::string name, std::vector<Point> points);

  const std::string& name() const { return name_; }
  void set_name(std::string name) { name_ = std::move(name); }

  const std::vector<Point>& points() const { return points_; }
  size_t size() const { return points_.size(); }
  bool empty() const { return points_.empty(); }
  // The i-th point (0-based). Throws facework::InternalError if i >= size().
  const Point& operator[](size_t i) const;

  // Time of the first / last point [s]; 0 when the tier is empty.
  double start_s() const { return points_.empty() ? 0.0 : points_.front().time_s; }
  double end_s() const { return points_.empty() ? 0.0 : points_.back().time_s; }

  // Re-checks the invariants; throws facework::Error on the first failure.
  void Check() const;

  // Exact equality of name and points.
  bool operator==(const PointTier& other) const;
  bool operator!=(const PointTier& other) const { return !(*this == other); }

 private:
  std::string name_;
  std::vector<Point> points_;
};

// The tiers of one utterance (one Praat TextGrid) over a common time range
// [start_s, end_s] in seconds, kept in document order.
//
// Invariants: start_s and end_s are finite with start_s <= end_s; tier names
// are unique; every non-empty tier lies within [start_s, end_s]. A tier may
// cover less than the whole range (TextGrid writing pads it, see
// textgrid_io.h).
class TierDocument {
 public:
  // An empty document over [0, 0].
  TierDocument() = default;

  // An empty document over [start_s, end_s]. Throws facework::Error unless
  // both are finite and start_s <= end_s.
  TierDocument(double start_s, double end_s);

  double start_s() const { return start_s_; }
  double end_s() const { return end_s_; }

  // Appends a tier. Throws facework::Error (and leaves the document as it
  // was) if a tier of that name exists or the tier reaches outside
  // [start_s, end_s].
  void AddTier(IntervalTier tier);
  void AddTier(PointTier tier);

  size_t num_tiers() const { return tiers_.size(); }
  // Name of tier i. Throws facework::InternalError if i >= num_tiers().
  const std::string& TierName(size_t i) const;
  // True if tier i is an IntervalTier, false for a PointTier. Throws
  // facework::InternalError if i >= num_tiers().
  bool IsIntervalTier(size_t i) const;
  // Tier i as its kind. Throws facework::InternalError (FACEWORK_CHECK) if i
  // is out of range or the tier is of the other kind.
  const IntervalTier& interval_tier(size_t i) const;
  const PointTier& point_tier(size_t i) const;

  // The tier of that name and kind, or nullptr if there is none (a tier of
  // that name but the other kind also gives nullptr).
  const IntervalTier* FindIntervalTier(const std::string& name) const;
  const PointTier* FindPointTier(const std::string& name) const;
  // Index of the tier of that name, or nullopt.
  std::optional<size_t> FindTier(const std::string& name) const;

  // Replaces tier i by a tier of either kind (the kind may change). Throws
  // facework::Error, leaving the document as it was, if another tier has the
  // new tier's name or the new tier reaches outside [start_s, end_s];
  // facework::InternalError if i >= num_tiers(). The edit commands of
  // edit_commands.h are built on this.
  void ReplaceTier(size_t i, IntervalTier tier);
  void ReplaceTier(size_t i, PointTier tier);

  // Removes tier i; later tiers move up by one. Throws
  // facework::InternalError if i >= num_tiers().
  void RemoveTier(size_t i);

  // Re-checks every invariant, of the document and of each tier; throws
  // facework::Error on the first failure.
  void Check() const;

  // Exact equality of the range and of the tiers, in order.
  bool operator==(const TierDocument& other) const;
  bool operator!=(const TierDocument& other) const { return !(*this == other); }

 private:
  using Tier = std::variant<IntervalTier, PointTier>;
  // Throws facework::Error if a tier named `name` with times [start_s, end_s]
  // (ignored when empty) cannot follow the first num_earlier tiers.
  void CheckNewTier(const std::string& name, bool empty, double start_s, double end_s,
                    size_t num_earlier) const;
  // Throws facework::Error if a tier named `name` with times [start_s, end_s]
  // cannot stand in place of tier i (a name clash with any other tier, or
  // times outside the range).
  void CheckReplacement(size_t i, const std::string& name, bool empty, double start_s,
                        double end_s) const;

  double start_s_ = 0;
  double end_s_ = 0;
  std::vector<Tier> tiers_;
};

}  // namespace facework

#endif  // FACEWORK_SEGMENTATION_TIER_H_
