#include "segmentation/edit_commands.h"

#include <cmath>

#include "core/error.h"
#include "core/strings.h"

namespace facework {
namespace {

std::string TierPrefix(const std::string& name) { return StrCat("tier ", Quote(name), ": "); }

size_t TierIndex(const TierDocument& doc, const std::string& name) {
  const std::optional<size_t> i = doc.FindTier(name);
  if (!i) throw Error(StrCat("expected the name of a tier of the document, got ", Quote(name)));
  return *i;
}

size_t IntervalTierIndex(const TierDocument& doc, const std::string& name) {
  const size_t i = TierIndex(doc, name);
  if (!doc.IsIntervalTier(i)) {
    throw Error(StrCat(TierPrefix(name), "expected an interval tier, got a point tier"));
  }
  return i;
}

std::variant<IntervalTier, PointTier> CopyTier(const TierDocument& doc, size_t i) {
  if (doc.IsIntervalTier(i)) return doc.interval_tier(i);
  return doc.point_tier(i);
}

void Restore(TierDocument* doc, size_t i, std::variant<IntervalTier, PointTier> tier) {
  std::visit([&](auto& t) { doc->ReplaceTier(i, std::move(t)); }, tier);
}

double Boundary(const IntervalTier& tier, size_t b) {
  return b < tier.size() ? tier[b].start_s : tier[tier.size() - 1].end_s;
}

// The tier with boundary b moved to t_s, after checking that t_s lies strictly
// between the neighbouring boundaries (or the document's range at the ends).
IntervalTier WithBoundaryAt(const TierDocument& doc, const IntervalTier& tier, size_t b, double t_s) {
  const size_t n = tier.size();
  if (n == 0 || b > n) {
    throw Error(StrCat(TierPrefix(tier.name()), "expected a boundary number 1..", n + 1, ", got ", b + 1));
  }
  if (!std::isfinite(t_s)) {
    throw Error(
        StrCat(TierPrefix(tier.name()), "boundary ", b + 1, ": expected a finite time, got ", FormatDouble(t_s)));
  }
  const double lo = b == 0 ? doc.start_s() : Boundary(tier, b - 1);
  const double hi = b == n ? doc.end_s() : Boundary(tier, b + 1);
  const bool lo_open = b > 0;  // the document's start itself is a valid place for the first boundary
  const bool hi_open = b < n;
  if ((lo_open ? !(t_s > lo) : !(t_s >= lo)) || (hi_open ? !(t_s < hi) : !(t_s <= hi))) {
    throw Error(StrCat(TierPrefix(tier.name()), "boundary ", b + 1, ": expected a time in ", lo_open ? "(" : "[",
                       FormatDouble(lo), ", ", FormatDouble(hi), hi_open ? ")" : "]", " (bounded by its neighbours",
                       b == 0 || b == n ? " and the document" : "", "), got ", FormatDouble(t_s)));
  }
  std::vector<Interval> intervals = tier.intervals();
  if (b < n) intervals[b].start_s = t_s;
  if (b > 0) intervals[b - 1].end_s = t_s;
  return IntervalTier(tier.name(), std::move(intervals));
}

}  // namespace

void SnapOptions::Check() const {
  if (!(std::isfinite(tolerance_s) && tolerance_s >= 0)) {
    throw Error(StrCat("snap options: expected a finite tolerance_s >= 0, got ", FormatDouble(tolerance_s)));
  }
}

double SnapTime(const TierDocument& doc, double t_s, const SnapOptions& options) {
  options.Check();
  if (!options.to_tier.empty()) {
    const IntervalTier& other = doc.interval_tier(IntervalTierIndex(doc, options.to_tier));
    if (const std::optional<size_t> b = other.FindBoundary(t_s, options.tolerance_s)) return Boundary(other, *b);
  }
  if (options.frame_grid) {
    return options.frame_grid->SecondsAt(static_cast<double>(options.frame_grid->NearestFrame(t_s)));
  }
  return t_s;
}

// ---------------------------------------------------------------- MoveBoundary

MoveBoundary::MoveBoundary(std::string tier, size_t boundary, double new_time_s, SnapOptions snap)
    : tier_(std::move(tier)), boundary_(boundary), new_time_s_(new_time_s), snap_(std::move(snap)) {}

void MoveBoundary::Apply(TierDocument* doc) {
  const size_t i = IntervalTierIndex(*doc, tier_);
  const IntervalTier& tier = doc->interval_tier(i);
  const double t = SnapTime(*doc, new_time_s_, snap_);
  IntervalTier moved = WithBoundaryAt(*doc, tier, boundary_, t);
  IntervalTier before = tier;
  doc->ReplaceTier(i, std::move(moved));
  before_ = std::move(before);
  applied_time_s_ = t;
}

void MoveBoundary::Undo(TierDocument* doc) {
  FACEWORK_CHECK_MSG(before_.has_value(), "MoveBoundary::Undo without Apply");
  doc->ReplaceTier(IntervalTierIndex(*doc, tier_), *before_);
}

std::string MoveBoundary::Text() const { return StrCat("Move boundary ", boundary_ + 1, " of ", Quote(tier_)); }

bool MoveBoundary::MergeWith(const TierEdit& next) {
  const auto* move = dynamic_cast<const MoveBoundary*>(&next);
  if (!move || move->tier_ != tier_ || move->boundary_ != boundary_) return false;
  new_time_s_ = move->new_time_s_;
  snap_ = move->snap_;
  applied_time_s_ = move->applied_time_s_;
  return true;
}

// -------------------------------------------------------------- InsertBoundary

InsertBoundary::InsertBoundary(std::string tier, double time_s, std::optional<std::string> left_label,
                               std::optional<std::string> right_label)
    : tier_(std::move(tier)),
      time_s_(time_s),
      left_label_(std::move(left_label)),
      right_label_(std::move(right_label)) {}

void InsertBoundary::Apply(TierDocument* doc) {
  const size_t i = IntervalTierIndex(*doc, tier_);
  const IntervalTier& tier = doc->interval_tier(i);
  const std::optional<size_t> at = tier.IntervalAt(time_s_);
  if (!at || !(time_s_ > tier[*at].start_s && time_s_ < tier[*at].end_s)) {
    throw Error(StrCat(TierPrefix(tier_), "expected a time strictly inside one of its intervals (",
                       FormatDouble(tier.start_s()), " to ", FormatDouble(tier.end_s()),
                       " s, not on a boundary) to insert a boundary at, got ", FormatDouble(time_s_)));
  }
  std::vector<Interval> intervals = tier.intervals();
  const Interval old = intervals[*at];
  intervals[*at] = Interval{old.start_s, time_s_, left_label_ ? *left_label_ : old.label};
  intervals.insert(intervals.begin() + static_cast<std::ptrdiff_t>(*at) + 1,
                   Interval{time_s_, old.end_s, right_label_ ? *right_label_ : old.label});
  IntervalTier inserted(tier_, std::move(intervals));
  IntervalTier before = tier;
  doc->ReplaceTier(i, std::move(inserted));
  before_ = std::move(before);
}

void InsertBoundary::Undo(TierDocument* doc) {
  FACEWORK_CHECK_MSG(before_.has_value(), "InsertBoundary::Undo without Apply");
  doc->ReplaceTier(IntervalTierIndex(*doc, tier_), *before_);
}

std::string InsertBoundary::Text() const {
  return StrCat("Insert boundary at ", FormatDouble(time_s_), " s in ", Quote(tier_));
}

// -------------------------------------------------------------- RemoveBoundary

RemoveBoundary::RemoveBoundary(std::string tier, size_t boundary, MergedLabel merged, std::string separator)
    : tier_(std::move(tier)), boundary_(boundary), merged_(merged), separator_(std::move(separator)) {}

void RemoveBoundary::Apply(TierDocument* doc) {
  const size_t i = IntervalTierIndex(*doc, tier_);
  const IntervalTier& tier = doc->interval_tier(i);
  const size_t n = tier.size();
  if (n < 2 || boundary_ < 1 || boundary_ >= n) {
    throw Error(StrCat(TierPrefix(tier_), "expected an interior boundary number ",
                       n < 2 ? std::string("(the tier has none)") : StrCat("2..", n), " to remove, got ",
                       boundary_ + 1));
  }
  std::vector<Interval> intervals = tier.intervals();
  const Interval& left = intervals[boundary_ - 1];
  const Interval& right = intervals[boundary_];
  std::string label;
  switch (merged_) {
    case MergedLabel::kLeft:
      label = left.label;
      break;
    case MergedLabel::kRight:
      label = right.label;
      break;
    case MergedLabel::kConcatenate:
      label = left.label + separator_ + right.label;
      break;
  }
  const Interval joined{left.start_s, right.end_s, std::move(label)};
  intervals[boundary_ - 1] = joined;
  intervals.erase(intervals.begin() + static_cast<std::ptrdiff_t>(boundary_));
  IntervalTier removed(tier_, std::move(intervals));
  IntervalTier before = tier;
  doc->ReplaceTier(i, std::move(removed));
  before_ = std::move(before);
}

void RemoveBoundary::Undo(TierDocument* doc) {
  FACEWORK_CHECK_MSG(before_.has_value(), "RemoveBoundary::Undo without Apply");
  doc->ReplaceTier(IntervalTierIndex(*doc, tier_), *before_);
}

std::string RemoveBoundary::Text() const { return StrCat("Remove boundary ", boundary_ + 1, " of ", Quote(tier_)); }

// --------------------------------------------------------------------- Relabel

Relabel::Relabel(std::string tier, size_t index, std::string label)
    : tier_(std::move(tier)), index_(index), label_(std::move(label)) {}

void Relabel::Apply(TierDocument* doc) {
  const size_t i = TierIndex(*doc, tier_);
  auto before = CopyTier(*doc, i);
  if (doc->IsIntervalTier(i)) {
    const IntervalTier& tier = doc->interval_tier(i);
    if (index_ >= tier.size()) {
      throw Error(StrCat(TierPrefix(tier_), "expected an interval number 1..", tier.size(), ", got ", index_ + 1));
    }
    std::vector<Interval> intervals = tier.intervals();
    intervals[index_].label = label_;
    doc->ReplaceTier(i, IntervalTier(tier_, std::move(intervals)));
  } else {
    const PointTier& tier = doc->point_tier(i);
    if (index_ >= tier.size()) {
      throw Error(StrCat(TierPrefix(tier_), "expected a point number 1..", tier.size(), ", got ", index_ + 1));
    }
    std::vector<Point> points = tier.points();
    points[index_].label = label_;
    doc->ReplaceTier(i, PointTier(tier_, std::move(points)));
  }
  before_ = std::move(before);
}

void Relabel::Undo(TierDocument* doc) {
  FACEWORK_CHECK_MSG(before_.has_value(), "Relabel::Undo without Apply");
  Restore(doc, TierIndex(*doc, tier_), *before_);
}

std::string Relabel::Text() const { return StrCat("Relabel ", index_ + 1, " of ", Quote(tier_)); }

// ------------------------------------------------------------------- ShiftTier

ShiftTier::ShiftTier(std::string tier, double offset_s) : tier_(std::move(tier)), offset_s_(offset_s) {}

void ShiftTier::Apply(TierDocument* doc) {
  if (!std::isfinite(offset_s_)) {
    throw Error(StrCat(TierPrefix(tier_), "expected a finite shift, got ", FormatDouble(offset_s_)));
  }
  const size_t i = TierIndex(*doc, tier_);
  auto before = CopyTier(*doc, i);
  // ReplaceTier() checks that the shifted tier stays within the document.
  if (doc->IsIntervalTier(i)) {
    std::vector<Interval> intervals = doc->interval_tier(i).intervals();
    for (Interval& x : intervals) {
      x.start_s += offset_s_;
      x.end_s += offset_s_;
    }
    // The same double is added to each shared boundary, so adjacency holds.
    doc->ReplaceTier(i, IntervalTier(tier_, std::move(intervals)));
  } else {
    std::vector<Point> points = doc->point_tier(i).points();
    for (Point& p : points) p.time_s += offset_s_;
    doc->ReplaceTier(i, PointTier(tier_, std::move(points)));
  }
  before_ = std::move(before);
}

void ShiftTier::Undo(TierDocument* doc) {
  FACEWORK_CHECK_MSG(before_.has_value(), "ShiftTier::Undo without Apply");
  Restore(doc, TierIndex(*doc, tier_), *before_);
}

std::string ShiftTier::Text() const { return StrCat("Shift ", Quote(tier_), " by ", FormatDouble(offset_s_), " s"); }

// ---------------------------------------------------------- MoveLinkedBoundary

MoveLinkedBoundary::MoveLinkedBoundary(std::string reference_tier, size_t boundary,
                                       std::vector<std::string> linked_tiers, double new_time_s, SnapOptions snap,
                                       double link_tolerance_s, bool skip_unlinked)
    : reference_(std::move(reference_tier)),
      boundary_(boundary),
      linked_(std::move(linked_tiers)),
      new_time_s_(new_time_s),
      snap_(std::move(snap)),
      link_tolerance_s_(link_tolerance_s),
      skip_unlinked_(skip_unlinked) {}

void MoveLinkedBoundary::Apply(TierDocument* doc) {
  if (!(std::isfinite(link_tolerance_s_) && link_tolerance_s_ >= 0)) {
    throw Error(
        StrCat("linked boundary move: expected a finite link tolerance >= 0 s, got ", FormatDouble(link_tolerance_s_)));
  }
  const size_t ref = IntervalTierIndex(*doc, reference_);
  const IntervalTier& reference = doc->interval_tier(ref);
  if (reference.empty() || boundary_ > reference.size()) {
    throw Error(StrCat(TierPrefix(reference_), "expected a boundary number 1..", reference.size() + 1, ", got ",
                       boundary_ + 1));
  }
  const double old_time = Boundary(reference, boundary_);
  const double t = SnapTime(*doc, new_time_s_, snap_);
  // Every new tier is built (and so validated) before the document changes.
  std::vector<std::pair<size_t, IntervalTier>> moved;
  moved.emplace_back(ref, WithBoundaryAt(*doc, reference, boundary_, t));
  for (const std::string& name : linked_) {
    const size_t i = IntervalTierIndex(*doc, name);
    if (i == ref) continue;
    bool seen = false;
    for (const auto& m : moved) seen = seen || m.first == i;
    if (seen) continue;
    const IntervalTier& tier = doc->interval_tier(i);
    const std::optional<size_t> b = tier.FindBoundary(old_time, link_tolerance_s_);
    if (!b) {
      if (skip_unlinked_) continue;
      throw Error(StrCat(TierPrefix(name), "expected a boundary at ", FormatDouble(old_time), " s (within ",
                         FormatDouble(link_tolerance_s_), " s) to move with boundary ", boundary_ + 1, " of ",
                         Quote(reference_), ", found none"));
    }
    moved.emplace_back(i, WithBoundaryAt(*doc, tier, *b, t));
  }
  std::vector<std::pair<size_t, IntervalTier>> before;
  for (const auto& m : moved) before.emplace_back(m.first, doc->interval_tier(m.first));
  // Names and ranges were checked by WithBoundaryAt(); ReplaceTier() cannot fail now.
  for (auto& m : moved) doc->ReplaceTier(m.first, std::move(m.second));
  before_ = std::move(before);
}

void MoveLinkedBoundary::Undo(TierDocument* doc) {
  FACEWORK_CHECK_MSG(!before_.empty(), "MoveLinkedBoundary::Undo without Apply");
  for (const auto& b : before_) doc->ReplaceTier(b.first, b.second);
}

std::string MoveLinkedBoundary::Text() const {
  return StrCat("Move boundary ", boundary_ + 1, " of ", Quote(reference_), " and ", linked_.size(),
                linked_.size() == 1 ? " linked tier" : " linked tiers");
}

bool MoveLinkedBoundary::MergeWith(const TierEdit& next) {
  const auto* move = dynamic_cast<const MoveLinkedBoundary*>(&next);
  if (!move || move->reference_ != reference_ || move->boundary_ != boundary_ || move->linked_ != linked_ ||
      move->link_tolerance_s_ != link_tolerance_s_ || move->skip_unlinked_ != skip_unlinked_) {
    return false;
  }
  new_time_s_ = move->new_time_s_;
  snap_ = move->snap_;
  return true;
}

}  // namespace facework
