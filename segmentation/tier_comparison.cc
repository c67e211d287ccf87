#include "segmentation/tier_comparison.h"

#include <algorithm>
#include <cmath>
#include <map>

#include "core/error.h"
#include "core/strings.h"
#include "segmentation/textgrid_io.h"
#include "segmentation/tier_csv_io.h"

namespace facework {
namespace {

std::string Span(const Interval& x) {
  return StrCat("(", FormatPraatNumber(x.start_s), "-", FormatPraatNumber(x.end_s), " s)");
}

GroupStatistics Group(const std::string& name, const std::vector<const SegmentComparison*>& segments) {
  std::vector<double> start, end, change;
  for (const SegmentComparison* s : segments) {
    start.push_back(s->start_offset_s);
    end.push_back(s->end_offset_s);
    change.push_back(s->duration_change_s);
  }
  return GroupStatistics{name, ComputeOffsetStatistics(start), ComputeOffsetStatistics(end),
                         ComputeOffsetStatistics(change)};
}

// Fills the statistics of comparison from its segments.
void ComputeGroups(TierComparison* comparison) {
  std::vector<const SegmentComparison*> all;
  std::map<std::string, std::vector<const SegmentComparison*>> by_class, by_class_position;
  std::map<SegmentPosition, std::vector<const SegmentComparison*>> by_position;
  for (const SegmentComparison& s : comparison->segments) {
    all.push_back(&s);
    by_class[s.phone_class].push_back(&s);
    by_position[s.position].push_back(&s);
    by_class_position[s.phone_class + "/" + SegmentPositionName(s.position)].push_back(&s);
  }
  comparison->all = Group("all", all);
  comparison->by_class.clear();
  comparison->by_position.clear();
  comparison->by_class_and_position.clear();
  for (const auto& [name, segments] : by_class) comparison->by_class.push_back(Group(name, segments));
  for (const auto& [position, segments] : by_position) {
    comparison->by_position.push_back(Group(SegmentPositionName(position), segments));
  }
  for (const auto& [name, segments] : by_class_position) {
    comparison->by_class_and_position.push_back(Group(name, segments));
  }
}

}  // namespace

std::string SegmentPositionName(SegmentPosition position) {
  switch (position) {
    case SegmentPosition::kInitial:
      return "initial";
    case SegmentPosition::kMedial:
      return "medial";
    case SegmentPosition::kFinal:
      return "final";
    case SegmentPosition::kPause:
      return "pause";
  }
  return "";
}

OffsetStatistics ComputeOffsetStatistics(std::vector<double> values_s) {
  OffsetStatistics s;
  s.count = values_s.size();
  if (values_s.empty()) return s;
  std::sort(values_s.begin(), values_s.end());
  double sum = 0;
  for (const double v : values_s) sum += v;
  s.mean_s = sum / static_cast<double>(s.count);
  double squares = 0;
  for (const double v : values_s) squares += (v - s.mean_s) * (v - s.mean_s);
  s.sd_s = s.count > 1 ? std::sqrt(squares / static_cast<double>(s.count - 1)) : 0.0;
  const size_t mid = s.count / 2;
  s.median_s = s.count % 2 == 1 ? values_s[mid] : 0.5 * (values_s[mid - 1] + values_s[mid]);
  s.min_s = values_s.front();
  s.max_s = values_s.back();
  return s;
}

TierComparison CompareTiers(const IntervalTier& acoustic, const IntervalTier& gestural,
                            const TierComparisonOptions& options) {
  if (acoustic.empty() || gestural.empty()) {
    throw Error(StrCat("comparing tier ", Quote(acoustic.name()), " (acoustic) with tier ", Quote(gestural.name()),
                       " (gestural): expected two non-empty tiers, got ", acoustic.size(), " and ", gestural.size(),
                       " segments"));
  }
  const size_t n = std::min(acoustic.size(), gestural.size());
  for (size_t i = 0; i <= n; ++i) {
    if (i == n) {
      if (acoustic.size() == gestural.size()) break;
      const bool acoustic_longer = acoustic.size() > gestural.size();
      const Interval& extra = acoustic_longer ? acoustic[n] : gestural[n];
      throw Error(StrCat("comparing tier ", Quote(acoustic.name()), " with tier ", Quote(gestural.name()),
                         ": expected the same label sequence, got ", acoustic.size(), " acoustic and ", gestural.size(),
                         " gestural segments; segment ", n + 1, " ", Quote(extra.label), " ", Span(extra),
                         " is only in the ", acoustic_longer ? "acoustic" : "gestural", " tier"));
    }
    if (acoustic[i].label != gestural[i].label) {
      throw Error(StrCat("comparing tier ", Quote(acoustic.name()), " with tier ", Quote(gestural.name()),
                         ": expected the same label sequence, got a first mismatch at segment ", i + 1, ": acoustic ",
                         Quote(acoustic[i].label), " ", Span(acoustic[i]), " vs gestural ", Quote(gestural[i].label),
                         " ", Span(gestural[i])));
    }
  }
  TierComparison result;
  std::vector<size_t> speech;  // indices of non-pause segments
  for (size_t i = 0; i < n; ++i) {
    if (!options.pause_labels.count(acoustic[i].label)) speech.push_back(i);
  }
  for (size_t i = 0; i < n; ++i) {
    const Interval& a = acoustic[i];
    const Interval& g = gestural[i];
    SegmentComparison s;
    s.index = i;
    s.label = a.label;
    const auto it = options.phone_classes.find(a.label);
    if (it != options.phone_classes.end()) {
      s.phone_class = it->second;
    } else if (options.require_classes && !options.phone_classes.empty()) {
      throw Error(StrCat("tier ", Quote(acoustic.name()), ": segment ", i + 1,
                         ": expected a label of the phone set, got ", Quote(a.label), " (no class)"));
    } else {
      s.phone_class = options.unknown_class;
    }
    if (options.pause_labels.count(a.label)) {
      s.position = SegmentPosition::kPause;
    } else if (i == speech.front()) {
      s.position = SegmentPosition::kInitial;
    } else if (i == speech.back()) {
      s.position = SegmentPosition::kFinal;
    } else {
      s.position = SegmentPosition::kMedial;
    }
    s.acoustic_start_s = a.start_s;
    s.acoustic_end_s = a.end_s;
    s.gestural_start_s = g.start_s;
    s.gestural_end_s = g.end_s;
    s.start_offset_s = g.start_s - a.start_s;
    s.end_offset_s = g.end_s - a.end_s;
    s.duration_change_s = g.duration_s() - a.duration_s();
    result.segments.push_back(std::move(s));
  }
  for (size_t b = 0; b <= n; ++b) {
    BoundaryOffset offset;
    offset.index = b;
    offset.left_label = b > 0 ? acoustic[b - 1].label : "";
    offset.right_label = b < n ? acoustic[b].label : "";
    offset.acoustic_s = b < n ? acoustic[b].start_s : acoustic[n - 1].end_s;
    offset.gestural_s = b < n ? gestural[b].start_s : gestural[n - 1].end_s;
    offset.offset_s = offset.gestural_s - offset.acoustic_s;
    result.boundaries.push_back(std::move(offset));
  }
  ComputeGroups(&result);
  return result;
}

TierComparison PoolComparisons(const std::vector<TierComparison>& comparisons) {
  TierComparison pooled;
  for (const TierComparison& c : comparisons) {
    pooled.segments.insert(pooled.segments.end(), c.segments.begin(), c.segments.end());
    pooled.boundaries.insert(pooled.boundaries.end(), c.boundaries.begin(), c.boundaries.end());
  }
  ComputeGroups(&pooled);
  return pooled;
}

std::string FormatSegmentComparisonCsv(const TierComparison& comparison, const std::string& utterance) {
  const std::string prefix = utterance.empty() ? "" : FormatCsvField(utterance) + ",";
  std::string out = StrCat(utterance.empty() ? "" : "utterance,",
                           "index,label,class,position,acoustic_start_s,acoustic_end_s,gestural_start_s,"
                           "gestural_end_s,start_offset_s,end_offset_s,duration_change_s\n");
  for (const SegmentComparison& s : comparison.segments) {
    out += StrCat(prefix, s.index, ",", FormatCsvField(s.label), ",", FormatCsvField(s.phone_class), ",",
                  SegmentPositionName(s.position), ",", FormatPraatNumber(s.acoustic_start_s), ",",
                  FormatPraatNumber(s.acoustic_end_s), ",", FormatPraatNumber(s.gestural_start_s), ",",
                  FormatPraatNumber(s.gestural_end_s), ",", FormatPraatNumber(s.start_offset_s), ",",
                  FormatPraatNumber(s.end_offset_s), ",", FormatPraatNumber(s.duration_change_s), "\n");
  }
  return out;
}

std::string FormatComparisonStatisticsCsv(const TierComparison& comparison) {
  std::string out = "grouping,group,quantity,count,mean_s,sd_s,median_s,min_s,max_s\n";
  const auto rows = [&](const char* grouping, const GroupStatistics& g) {
    for (const auto& [quantity, s] : {std::pair<const char*, const OffsetStatistics*>{"start_offset", &g.start_offset},
                                      {"end_offset", &g.end_offset},
                                      {"duration_change", &g.duration_change}}) {
      out += StrCat(grouping, ",", FormatCsvField(g.group), ",", quantity, ",", s->count, ",",
                    FormatPraatNumber(s->mean_s), ",", FormatPraatNumber(s->sd_s), ",", FormatPraatNumber(s->median_s),
                    ",", FormatPraatNumber(s->min_s), ",", FormatPraatNumber(s->max_s), "\n");
    }
  };
  rows("all", comparison.all);
  for (const GroupStatistics& g : comparison.by_class) rows("class", g);
  for (const GroupStatistics& g : comparison.by_position) rows("position", g);
  for (const GroupStatistics& g : comparison.by_class_and_position) rows("class_position", g);
  return out;
}

}  // namespace facework
