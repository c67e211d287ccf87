// facework labels convert|compare: label files in and out of every format,
// and the comparison of an acoustic with a gestural segmentation.
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <optional>
#include <set>
#include <string>
#include <vector>

#include "cli/command.h"
#include "core/atomic_file.h"
#include "core/error.h"
#include "core/strings.h"
#include "segmentation/phone_classes.h"
#include "segmentation/tier_comparison.h"
#include "segmentation/tier_io.h"

namespace facework {
namespace {

namespace fs = std::filesystem;

constexpr const char* kFormats = "textgrid, textgrid-short, htk (.lab), mlf, eaf, csv, json";

struct ConvertOptions {
  CommonOptions common;
  std::string in;
  std::string out;
  std::string from;
  std::string to;
  std::vector<std::string> htk_levels;
  std::vector<std::string> write_levels;
  std::string utterance;
};

struct CompareOptions {
  CommonOptions common;
  std::string acoustic;
  std::string gestural;
  std::string from;
  std::string tier;
  std::string acoustic_tier;
  std::string gestural_tier;
  std::string classes;
  std::string csv;
  std::string stats_csv;
  std::vector<std::string> pauses;
  bool require_classes = false;
};

std::optional<TierFormat> FormatOption(const std::string& name) {
  if (name.empty()) return std::nullopt;
  return ParseTierFormat(name);
}

void RunConvert(const ConvertOptions& o) {
  TierIoOptions read;
  read.htk_levels = o.htk_levels;
  read.mlf_utterance = o.utterance;
  const TierDocument doc = ReadTiers(o.in, FormatOption(o.from), read);
  TierIoOptions write;
  write.htk_levels = o.write_levels;
  write.mlf_utterance = o.utterance;
  const TierFormat to = o.to.empty() ? TierFormatFromPath(o.out) : ParseTierFormat(o.to);
  WriteTiers(doc, o.out, to, write);
  Say(o.common, StrCat("labels convert: ", o.in, " -> ", o.out, " (", TierFormatName(to), "): ", doc.num_tiers(),
                       doc.num_tiers() == 1 ? " tier" : " tiers", " over ", FormatDouble(doc.start_s()), " to ",
                       FormatDouble(doc.end_s()), " s"));
}

// The interval tier to compare: the one named, else the only interval tier,
// else the first of `preferred` present.
const IntervalTier& ChooseTier(const TierDocument& doc, const std::string& path, const std::string& name,
                               const std::vector<std::string>& preferred, const char* role) {
  std::vector<std::string> interval_tiers;
  for (size_t t = 0; t < doc.num_tiers(); ++t) {
    if (doc.IsIntervalTier(t)) interval_tiers.push_back(Quote(doc.TierName(t)));
  }
  if (!name.empty()) {
    if (const IntervalTier* tier = doc.FindIntervalTier(name)) return *tier;
    throw Error(StrCat(path, ": expected an interval tier ", Quote(name), " (the ", role, " tier), got tiers ",
                       interval_tiers.empty() ? std::string("none") : Join(interval_tiers, ", ")));
  }
  if (interval_tiers.size() == 1) {
    for (size_t t = 0; t < doc.num_tiers(); ++t) {
      if (doc.IsIntervalTier(t)) return doc.interval_tier(t);
    }
  }
  for (const std::string& p : preferred) {
    if (const IntervalTier* tier = doc.FindIntervalTier(p)) return *tier;
  }
  throw Error(StrCat(path, ": expected one interval tier, or one named ", Join(preferred, " or "), ", for the ", role,
                     " tier (choose it with --", role, "-tier), got ",
                     interval_tiers.empty() ? std::string("none") : Join(interval_tiers, ", ")));
}

std::string Ms(double seconds) {
  char buffer[32];
  std::snprintf(buffer, sizeof(buffer), "%+.1f", seconds * 1000.0);
  return buffer;
}

std::string StatsLine(const GroupStatistics& g) {
  char buffer[160];
  std::snprintf(buffer, sizeof(buffer), "  %-28s %4zu  %8s %6.1f  %8s %6.1f  %8s %6.1f", g.group.c_str(),
                g.start_offset.count, Ms(g.start_offset.mean_s).c_str(), g.start_offset.sd_s * 1000.0,
                Ms(g.end_offset.mean_s).c_str(), g.end_offset.sd_s * 1000.0, Ms(g.duration_change.mean_s).c_str(),
                g.duration_change.sd_s * 1000.0);
  return buffer;
}

void RunCompare(const CompareOptions& o) {
  const std::optional<TierFormat> from = FormatOption(o.from);
  const TierDocument acoustic_doc = ReadTiers(o.acoustic, from);
  const TierDocument gestural_doc = ReadTiers(o.gestural, from);
  const std::string acoustic_name = o.acoustic_tier.empty() ? o.tier : o.acoustic_tier;
  const std::string gestural_name = o.gestural_tier.empty() ? o.tier : o.gestural_tier;
  const IntervalTier& acoustic =
      ChooseTier(acoustic_doc, o.acoustic, acoustic_name, {"phones", "acoustic"}, "acoustic");
  const IntervalTier& gestural = ChooseTier(gestural_doc, o.gestural, gestural_name, {"gestural"}, "gestural");
  TierComparisonOptions options;
  if (!o.classes.empty()) options.phone_classes = ReadPhoneClasses(o.classes);
  options.require_classes = o.require_classes;
  if (!o.pauses.empty()) options.pause_labels = std::set<std::string>(o.pauses.begin(), o.pauses.end());
  const TierComparison c = CompareTiers(acoustic, gestural, options);
  if (!o.csv.empty()) WriteFileAtomically(o.csv, FormatSegmentComparisonCsv(c));
  if (!o.stats_csv.empty()) WriteFileAtomically(o.stats_csv, FormatComparisonStatisticsCsv(c));
  std::vector<double> offsets;
  for (const BoundaryOffset& b : c.boundaries) offsets.push_back(b.offset_s);
  const OffsetStatistics boundaries = ComputeOffsetStatistics(offsets);
  Say(o.common, StrCat("labels compare: ", c.segments.size(), " segments, ", c.boundaries.size(),
                       " boundaries; gestural - acoustic offset ", Ms(boundaries.mean_s), " ms on average (sd ",
                       FormatDouble(std::round(boundaries.sd_s * 1e4) / 10), " ms)"));
  Say(o.common, "  group                           n  start ms   sd    end ms     sd    dur ms    sd");
  Say(o.common, StatsLine(c.all));
  for (const GroupStatistics& g : c.by_class) Say(o.common, StatsLine(g));
  for (const GroupStatistics& g : c.by_position) Say(o.common, StatsLine(g));
  if (o.common.verbose) {
    for (const GroupStatistics& g : c.by_class_and_position) Say(o.common, StatsLine(g));
  }
}

}  // namespace

void AddLabelsCommands(CLI::App* app) {
  CLI::App* labels = app->add_subcommand("labels", "Label files: convert between formats, compare segmentations");
  labels->require_subcommand(1);

  auto convert = std::make_shared<ConvertOptions>();
  CLI::App* c = labels->add_subcommand(
      "convert", StrCat("Convert a label file to another format (", kFormats,
                        "). Formats follow the extensions unless --from/--to name them; see docs/formats.md for "
                        "what each format can hold"));
  c->add_option("IN", convert->in, "Label file to read")->required();
  c->add_option("OUT", convert->out, "Label file to write (atomically)")->required();
  c->add_option("--from", convert->from, StrCat("Format of IN: ", kFormats));
  c->add_option("--to", convert->to, StrCat("Format of OUT: ", kFormats));
  c->add_option("--htk-levels", convert->htk_levels,
                "Names for the levels of an HTK/MLF input, level 1 first (default level1, level2, ...)")
      ->delimiter(',');
  c->add_option("--write-levels", convert->write_levels,
                "Tiers to write as the levels of an HTK/MLF output, level 1 first (default: every interval tier)")
      ->delimiter(',');
  c->add_option("--utterance", convert->utterance,
                "MLF input: the utterance to read (id or pattern); MLF output: its id (default: OUT's stem)");
  AddCommonOptions(c, &convert->common, false);
  c->callback([convert]() { RunConvert(*convert); });

  auto compare = std::make_shared<CompareOptions>();
  CLI::App* m = labels->add_subcommand(
      "compare",
      "Compare an acoustic with a gestural segmentation of one utterance: per-boundary offsets and per-segment "
      "duration changes (gestural - acoustic), with statistics by phone class and by position. The tiers must have "
      "the same label sequence");
  m->add_option("ACOUSTIC", compare->acoustic, "Label file with the acoustic segmentation")->required();
  m->add_option("GESTURAL", compare->gestural, "Label file with the gestural segmentation (may be ACOUSTIC)")
      ->required();
  m->add_option("--from", compare->from, StrCat("Format of both files (default: by extension): ", kFormats));
  m->add_option("--tier", compare->tier,
                "Tier to compare in both files (default: the only interval tier, "
                "else phones/acoustic and gestural)");
  m->add_option("--acoustic-tier", compare->acoustic_tier, "Tier of ACOUSTIC (overrides --tier)");
  m->add_option("--gestural-tier", compare->gestural_tier, "Tier of GESTURAL (overrides --tier)");
  m->add_option("--classes", compare->classes,
                "Phone-set JSON with {\"phones\": [{\"symbol\", \"class\"}, ...]}, e.g. the virtual speaker's "
                "samples/data/french_speaker.json (default: every phone of class unknown)");
  m->add_flag("--require-classes", compare->require_classes, "Fail on a label that --classes does not list");
  m->add_option("--pauses", compare->pauses, "Labels that are pauses, comma-separated (default: \"\",_,#,sil,sp,pau)")
      ->delimiter(',');
  m->add_option("--csv", compare->csv, "Write the per-segment comparison as CSV");
  m->add_option("--stats-csv", compare->stats_csv, "Write the statistics as CSV");
  AddCommonOptions(m, &compare->common, false);
  m->callback([compare]() { RunCompare(*compare); });
}

}  // namespace facework
