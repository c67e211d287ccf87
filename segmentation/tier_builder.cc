#include "segmentation/tier_builder.h"

#include <algorithm>
#include <cmath>

#include "core/error.h"
#include "core/strings.h"
#include "segmentation/textgrid_io.h"

namespace facework {

TierBuilder::TierBuilder(std::string name_for_errors) : name_(std::move(name_for_errors)) {}

void TierBuilder::Fail(int line, const std::string& expected, const std::string& got) const {
  throw Error(StrCat(name_, ":", line, ": expected ", expected, ", got ", got));
}

TierBuilder::PendingTier* TierBuilder::Find(const std::string& tier) {
  for (PendingTier& t : tiers_) {
    if (t.name == tier) return &t;
  }
  return nullptr;
}

void TierBuilder::DeclareTier(const std::string& tier, bool interval_tier, int line, bool unique) {
  if (PendingTier* t = Find(tier)) {
    if (unique) Fail(line, "a tier name not used by an earlier tier", Quote(tier));
    if (t->interval_tier != interval_tier) {
      Fail(line,
           StrCat(t->interval_tier ? "an interval" : "a point", " of tier ", Quote(tier), " (its kind since line ",
                  t->line, ")"),
           interval_tier ? "an interval" : "a point");
    }
    return;
  }
  PendingTier t;
  t.name = tier;
  t.interval_tier = interval_tier;
  t.line = line;
  tiers_.push_back(std::move(t));
}

void TierBuilder::AddInterval(const std::string& tier, double start_s, double end_s, std::string label, int line) {
  DeclareTier(tier, true, line, false);
  PendingTier& t = *Find(tier);
  if (!std::isfinite(start_s)) Fail(line, "a finite start time", FormatPraatNumber(start_s));
  if (!std::isfinite(end_s)) Fail(line, "a finite end time", FormatPraatNumber(end_s));
  if (!t.intervals.empty() && start_s != t.intervals.back().end_s) {
    const double previous = t.intervals.back().end_s;
    Fail(line,
         StrCat("a start time = the end of the previous interval of tier ", Quote(tier), " (",
                FormatPraatNumber(previous), ")"),
         StrCat(FormatPraatNumber(start_s),
                start_s < previous ? " (overlapping intervals)" : " (a gap between intervals)"));
  }
  if (!(end_s > start_s)) {
    Fail(line, StrCat("an end time > the start time ", FormatPraatNumber(start_s)),
         StrCat(FormatPraatNumber(end_s), end_s < start_s ? " (a negative duration)" : " (a zero duration)"));
  }
  t.intervals.push_back(Interval{start_s, end_s, std::move(label)});
  t.lines.push_back(line);
}

void TierBuilder::AddPoint(const std::string& tier, double time_s, std::string label, int line) {
  DeclareTier(tier, false, line, false);
  PendingTier& t = *Find(tier);
  if (!std::isfinite(time_s)) Fail(line, "a finite time", FormatPraatNumber(time_s));
  if (!t.points.empty() && !(time_s > t.points.back().time_s)) {
    Fail(line,
         StrCat("a time > that of the previous point of tier ", Quote(tier), " (",
                FormatPraatNumber(t.points.back().time_s), ")"),
         FormatPraatNumber(time_s));
  }
  t.points.push_back(Point{time_s, std::move(label)});
  t.lines.push_back(line);
}

TierDocument TierBuilder::Build(std::optional<std::pair<double, double>> range, int range_line) const {
  double start = 0;
  double end = 0;
  if (range) {
    start = range->first;
    end = range->second;
    if (!std::isfinite(start) || !std::isfinite(end) || !(start <= end)) {
      Fail(range_line, "a finite document range start_s <= end_s",
           StrCat("[", FormatPraatNumber(start), ", ", FormatPraatNumber(end), "]"));
    }
  } else {
    bool first = true;
    for (const PendingTier& t : tiers_) {
      if (t.lines.empty()) continue;
      const double s = t.interval_tier ? t.intervals.front().start_s : t.points.front().time_s;
      const double e = t.interval_tier ? t.intervals.back().end_s : t.points.back().time_s;
      start = first ? s : std::min(start, s);
      end = first ? e : std::max(end, e);
      first = false;
    }
  }
  TierDocument doc(start, end);
  for (const PendingTier& t : tiers_) {
    const std::string within =
        StrCat("a time within the document's range [", FormatPraatNumber(start), ", ", FormatPraatNumber(end), "]");
    for (size_t i = 0; i < t.lines.size(); ++i) {
      const double s = t.interval_tier ? t.intervals[i].start_s : t.points[i].time_s;
      const double e = t.interval_tier ? t.intervals[i].end_s : t.points[i].time_s;
      if (s < start) Fail(t.lines[i], within, FormatPraatNumber(s));
      if (e > end) Fail(t.lines[i], within, FormatPraatNumber(e));
    }
    if (t.interval_tier) {
      doc.AddTier(IntervalTier(t.name, t.intervals));
    } else {
      doc.AddTier(PointTier(t.name, t.points));
    }
  }
  return doc;
}

}  // namespace facework
