#include "segmentation/tier.h"

#include <algorithm>
#include <cmath>

#include "core/error.h"
#include "core/strings.h"

namespace facework {
namespace {

std::string TierPrefix(const std::string& name) { return StrCat("tier ", Quote(name), ": "); }

void CheckIntervals(const std::string& name, const std::vector<Interval>& intervals) {
  for (size_t i = 0; i < intervals.size(); ++i) {
    const Interval& interval = intervals[i];
    const std::string where = StrCat(TierPrefix(name), "interval ", i + 1, ": ");
    if (!std::isfinite(interval.start_s)) {
      throw Error(StrCat(where, "expected a finite start_s, got ", FormatDouble(interval.start_s)));
    }
    if (!std::isfinite(interval.end_s)) {
      throw Error(StrCat(where, "expected a finite end_s, got ", FormatDouble(interval.end_s)));
    }
    if (i > 0 && interval.start_s != intervals[i - 1].end_s) {
      throw Error(StrCat(where, "expected start_s = end_s of interval ", i, " (",
                         FormatDouble(intervals[i - 1].end_s), "), got ",
                         FormatDouble(interval.start_s),
                         interval.start_s < intervals[i - 1].end_s ? " (overlap)" : " (gap)"));
    }
    if (!(interval.end_s > interval.start_s)) {
      throw Error(StrCat(where, "expected end_s > start_s (", FormatDouble(interval.start_s),
                         "), got ", FormatDouble(interval.end_s)));
    }
  }
}

void CheckPoints(const std::string& name, const std::vector<Point>& points) {
  for (size_t i = 0; i < points.size(); ++i) {
    const std::string where = StrCat(TierPrefix(name), "point ", i + 1, ": ");
    if (!std::isfinite(points[i].time_s)) {
      throw Error(StrCat(where, "expected a finite time_s, got ", FormatDouble(points[i].time_s)));
    }
    if (i > 0 && !(points[i].time_s > points[i - 1].time_s)) {
      throw Error(StrCat(where, "expected time_s > time_s of point ", i, " (",
                         FormatDouble(points[i - 1].time_s), "), got ",
                         FormatDouble(points[i].time_s)));
    }
  }
}

}  // namespace

// ---------------------------------------------------------------- IntervalTier

IntervalTier::IntervalTier(std::string name, std::vector<Interval> intervals)
    : name_(std::move(name)), intervals_(std::move(intervals)) {
  CheckIntervals(name_, intervals_);
}

IntervalTier IntervalTier::FromBoundaries(std::string name,
                                          const std::vector<double>& boundaries_s,
                                          const std::vector<std::string>& labels) {
  const bool empty_ok = labels.empty() && boundaries_s.size() <= 1;
  if (!empty_ok && boundaries_s.size() != labels.size() + 1) {
    throw Error(StrCat(TierPrefix(name), "expected ", labels.size() + 1, " boundaries for ",
                       labels.size(), " labels, got ", boundaries_s.size()));
  }
  std::vector<Interval> intervals;
  intervals.reserve(labels.size());
  for (size_t i = 0; i < labels.size(); ++i) {
    intervals.push_back(Interval{boundaries_s[i], boundaries_s[i + 1], labels[i]});
  }
  return IntervalTier(std::move(name), std::move(intervals));
}

const Interval& IntervalTier::operator[](size_t i) const {
  FACEWORK_CHECK_LT(i, intervals_.size());
  return intervals_[i];
}

std::vector<double> IntervalTier::Boundaries() const {
  std::vector<double> boundaries;
  if (intervals_.empty()) return boundaries;
  boundaries.reserve(intervals_.size() + 1);
  for (const Interval& interval : intervals_) boundaries.push_back(interval.start_s);
  boundaries.push_back(intervals_.back().end_s);
  return boundaries;
}

std::vector<std::string> IntervalTier::Labels() const {
  std::vector<std::string> labels;
  labels.reserve(intervals_.size());
  for (const Interval& interval : intervals_) labels.push_back(interval.label);
  return labels;
}

std::optional<size_t> IntervalTier::IntervalAt(double t_s) const {
  // The comparisons are false for NaN, which therefore falls out here.
  if (intervals_.empty() || !(t_s >= start_s() && t_s <= end_s())) return std::nullopt;
  // First interval whose end is > t; for t == end_s() there is none, and the
  // last interval owns its end.
  const auto it = std::upper_bound(intervals_.begin(), intervals_.end(), t_s,
                                   [](double t, const Interval& x) { return t < x.end_s; });
  if (it == intervals_.end()) return intervals_.size() - 1;
  return static_cast<size_t>(it - intervals_.begin());
}

std::optional<size_t> IntervalTier::NearestBoundary(double t_s) const {
  if (intervals_.empty() || std::isnan(t_s)) return std::nullopt;
  // Boundary b is intervals_[b].start_s for b < n and the last end for b = n.
  const size_t n = intervals_.size();
  const auto boundary = [&](size_t b) { return b < n ? intervals_[b].start_s : intervals_.back().end_s; };
  // First boundary >= t_s (binary search on starts, then the end).
  const auto it = std::lower_bound(intervals_.begin(), intervals_.end(), t_s,
                                   [](const Interval& x, double t) { return x.start_s < t; });
  size_t after = static_cast<size_t>(it - intervals_.begin());
  if (after == n && !(intervals_.back().end_s >= t_s)) return n;
  if (after == 0) return 0;
  const size_t before = after - 1;
  return t_s - boundary(before) <= boundary(after) - t_s ? before : after;
}

std::optional<size_t> IntervalTier::FindBoundary(double t_s, double tolerance_s) const {
  const std::optional<size_t> b = NearestBoundary(t_s);
  if (!b) return std::nullopt;
  const double time = *b < intervals_.size() ? intervals_[*b].start_s : intervals_.back().end_s;
  if (!(std::fabs(time - t_s) <= tolerance_s)) return std::nullopt;
  return b;
}

void IntervalTier::Check() const { CheckIntervals(name_, intervals_); }

bool IntervalTier::operator==(const IntervalTier& other) const {
  return name_ == other.name_ && intervals_ == other.intervals_;
}

// ------------------------------------------------------------------- PointTier

PointTier::PointTier(std::string name, std::vector<Point> points)
    : name_(std::move(name)), points_(std::move(points)) {
  CheckPoints(name_, points_);
}

const Point& PointTier::operator[](size_t i) const {
  FACEWORK_CHECK_LT(i, points_.size());
  return points_[i];
}

void PointTier::Check() const { CheckPoints(name_, points_); }

bool PointTier::operator==(const PointTier& other) const {
  return name_ == other.name_ && points_ == other.points_;
}

// ---------------------------------------------------------------- TierDocument

TierDocument::TierDocument(double start_s, double end_s) : start_s_(start_s), end_s_(end_s) {
  if (!std::isfinite(start_s) || !std::isfinite(end_s) || !(start_s <= end_s)) {
    throw Error(StrCat("tier document: expected a finite range start_s <= end_s, got [",
                       FormatDouble(start_s), ", ", FormatDouble(end_s), "]"));
  }
}

void TierDocument::CheckNewTier(const std::string& name, bool empty, double start_s,
                                double end_s, size_t num_earlier) const {
  for (size_t i = 0; i < num_earlier; ++i) {
    if (TierName(i) == name) {
      throw Error(StrCat(TierPrefix(name), "expected a tier name not used by an earlier tier, got ",
                         Quote(name)));
    }
  }
  if (!empty && (start_s < start_s_ || end_s > end_s_)) {
    throw Error(StrCat(TierPrefix(name), "expected times within the document's [",
                       FormatDouble(start_s_), ", ", FormatDouble(end_s_), "] s, got [",
                       FormatDouble(start_s), ", ", FormatDouble(end_s), "] s"));
  }
}

void TierDocument::AddTier(IntervalTier tier) {
  CheckNewTier(tier.name(), tier.empty(), tier.start_s(), tier.end_s(), tiers_.size());
  tiers_.emplace_back(std::move(tier));
}

void TierDocument::AddTier(PointTier tier) {
  CheckNewTier(tier.name(), tier.empty(), tier.start_s(), tier.end_s(), tiers_.size());
  tiers_.emplace_back(std::move(tier));
}

void TierDocument::CheckReplacement(size_t i, const std::string& name, bool empty, double start_s,
                                    double end_s) const {
  for (size_t j = 0; j < tiers_.size(); ++j) {
    if (j != i && TierName(j) == name) {
      throw Error(StrCat(TierPrefix(name), "expected a tier name not used by another tier, got ", Quote(name)));
    }
  }
  CheckNewTier(name, empty, start_s, end_s, 0);
}

void TierDocument::ReplaceTier(size_t i, IntervalTier tier) {
  FACEWORK_CHECK_LT(i, tiers_.size());
  CheckReplacement(i, tier.name(), tier.empty(), tier.start_s(), tier.end_s());
  tiers_[i] = std::move(tier);
}

void TierDocument::ReplaceTier(size_t i, PointTier tier) {
  FACEWORK_CHECK_LT(i, tiers_.size());
  CheckReplacement(i, tier.name(), tier.empty(), tier.start_s(), tier.end_s());
  tiers_[i] = std::move(tier);
}

void TierDocument::RemoveTier(size_t i) {
  FACEWORK_CHECK_LT(i, tiers_.size());
  tiers_.erase(tiers_.begin() + static_cast<std::ptrdiff_t>(i));
}

const std::string& TierDocument::TierName(size_t i) const {
  FACEWORK_CHECK_LT(i, tiers_.size());
  return std::visit([](const auto& tier) -> const std::string& { return tier.name(); },
                    tiers_[i]);
}

bool TierDocument::IsIntervalTier(size_t i) const {
  FACEWORK_CHECK_LT(i, tiers_.size());
  return std::holds_alternative<IntervalTier>(tiers_[i]);
}

const IntervalTier& TierDocument::interval_tier(size_t i) const {
  FACEWORK_CHECK_LT(i, tiers_.size());
  FACEWORK_CHECK_MSG(std::holds_alternative<IntervalTier>(tiers_[i]), "tier ", i, " (",
                     Quote(TierName(i)), ") is a point tier");
  return std::get<IntervalTier>(tiers_[i]);
}

const PointTier& TierDocument::point_tier(size_t i) const {
  FACEWORK_CHECK_LT(i, tiers_.size());
  FACEWORK_CHECK_MSG(std::holds_alternative<PointTier>(tiers_[i]), "tier ", i, " (",
                     Quote(TierName(i)), ") is an interval tier");
  return std::get<PointTier>(tiers_[i]);
}

std::optional<size_t> TierDocument::FindTier(const std::string& name) const {
  for (size_t i = 0; i < tiers_.size(); ++i) {
    if (TierName(i) == name) return i;
  }
  return std::nullopt;
}

const IntervalTier* TierDocument::FindIntervalTier(const std::string& name) const {
  const std::optional<size_t> i = FindTier(name);
  return i ? std::get_if<IntervalTier>(&tiers_[*i]) : nullptr;
}

const PointTier* TierDocument::FindPointTier(const std::string& name) const {
  const std::optional<size_t> i = FindTier(name);
  return i ? std::get_if<PointTier>(&tiers_[*i]) : nullptr;
}

void TierDocument::Check() const {
  if (!std::isfinite(start_s_) || !std::isfinite(end_s_) || !(start_s_ <= end_s_)) {
    throw Error(StrCat("tier document: expected a finite range start_s <= end_s, got [",
                       FormatDouble(start_s_), ", ", FormatDouble(end_s_), "]"));
  }
  for (size_t i = 0; i < tiers_.size(); ++i) {
    std::visit(
        [this, i](const auto& tier) {
          tier.Check();
          CheckNewTier(tier.name(), tier.empty(), tier.start_s(), tier.end_s(), i);
        },
        tiers_[i]);
  }
}

bool TierDocument::operator==(const TierDocument& other) const {
  return start_s_ == other.start_s_ && end_s_ == other.end_s_ && tiers_ == other.tiers_;
}

}  // namespace facework
