#include "segmentation/tier_json_io.h"

#include "core/atomic_file.h"
#include "core/error.h"
#include "core/strings.h"
#include "segmentation/located_json.h"
#include "segmentation/text_decoding.h"
#include "segmentation/textgrid_io.h"
#include "segmentation/tier_builder.h"

namespace facework {
namespace {

constexpr const char* kFormat = "facework-tiers";
constexpr int kFormatVersion = 1;

void CheckText(const std::string& text, const std::string& what) {
  if (!IsValidUtf8(text)) throw Error(StrCat(what, ": expected valid UTF-8 text, got ", Quote(text)));
}

}  // namespace

std::string FormatTiersJson(const TierDocument& doc) {
  doc.Check();
  std::string out = StrCat("{\"format\": \"", kFormat, "\", \"format_version\": ", kFormatVersion,
                           ",\n \"start_s\": ", FormatPraatNumber(doc.start_s()),
                           ", \"end_s\": ", FormatPraatNumber(doc.end_s()), ",\n \"tiers\": [");
  for (size_t t = 0; t < doc.num_tiers(); ++t) {
    const std::string& name = doc.TierName(t);
    const std::string where = StrCat("tier ", Quote(name));
    CheckText(name, where);
    out += t == 0 ? "\n  " : ",\n  ";
    out += StrCat("{\"name\": ", JsonQuote(name), ", \"kind\": ");
    if (doc.IsIntervalTier(t)) {
      const IntervalTier& tier = doc.interval_tier(t);
      out += "\"interval\", \"intervals\": [";
      for (size_t i = 0; i < tier.size(); ++i) {
        CheckText(tier[i].label, StrCat(where, ": interval ", i + 1));
        out +=
            StrCat(i == 0 ? "\n    " : ",\n    ", "{\"start_s\": ", FormatPraatNumber(tier[i].start_s),
                   ", \"end_s\": ", FormatPraatNumber(tier[i].end_s), ", \"label\": ", JsonQuote(tier[i].label), "}");
      }
    } else {
      const PointTier& tier = doc.point_tier(t);
      out += "\"point\", \"points\": [";
      for (size_t i = 0; i < tier.size(); ++i) {
        CheckText(tier[i].label, StrCat(where, ": point ", i + 1));
        out += StrCat(i == 0 ? "\n    " : ",\n    ", "{\"time_s\": ", FormatPraatNumber(tier[i].time_s),
                      ", \"label\": ", JsonQuote(tier[i].label), "}");
      }
    }
    out += "]}";
  }
  out += "]}\n";
  return out;
}

void WriteTiersJson(const TierDocument& doc, const std::filesystem::path& path) {
  const std::string text = FormatTiersJson(doc);
  WriteFileAtomically(path, text);
}

TierDocument ParseTiersJson(std::string_view text, const std::string& name_for_errors) {
  // Decoding first gives JSON files the same encodings and line counting as
  // the other label formats.
  const LocatedJson root = LocatedJson::Parse(DecodeTextFile(text, name_for_errors), name_for_errors);
  if (root.kind() != LocatedJson::Kind::kObject) root.Fail("a JSON object {\"format\": \"facework-tiers\", ...}");
  const LocatedJson& format = root.Member("format");
  if (format.String() != kFormat) format.Fail(StrCat("\"", kFormat, "\""));
  root.Member("format_version").Integer(kFormatVersion, kFormatVersion);
  root.ExpectOnlyKeys({"format", "format_version", "start_s", "end_s", "tiers"});
  const LocatedJson& start = root.Member("start_s");
  const LocatedJson& end = root.Member("end_s");
  const std::pair<double, double> range(start.Number(), end.Number());
  TierBuilder builder(name_for_errors);
  for (const LocatedJson& tier : root.Member("tiers").elements()) {
    if (tier.kind() != LocatedJson::Kind::kObject) tier.Fail("a tier object {\"name\": ..., \"kind\": ...}");
    const std::string& name = tier.Member("name").String();
    const LocatedJson& kind = tier.Member("kind");
    const bool interval = kind.String() == "interval";
    if (!interval && kind.String() != "point") kind.Fail("\"interval\" or \"point\"");
    if (interval) {
      tier.ExpectOnlyKeys({"name", "kind", "intervals"});
    } else {
      tier.ExpectOnlyKeys({"name", "kind", "points"});
    }
    builder.DeclareTier(name, interval, tier.Member("name").line(), true);
    for (const LocatedJson& item : tier.Member(interval ? "intervals" : "points").elements()) {
      if (item.kind() != LocatedJson::Kind::kObject) item.Fail(interval ? "an interval object" : "a point object");
      if (interval) {
        item.ExpectOnlyKeys({"start_s", "end_s", "label"});
        builder.AddInterval(name, item.Member("start_s").Number(), item.Member("end_s").Number(),
                            item.Member("label").String(), item.line());
      } else {
        item.ExpectOnlyKeys({"time_s", "label"});
        builder.AddPoint(name, item.Member("time_s").Number(), item.Member("label").String(), item.line());
      }
    }
  }
  return builder.Build(range, end.line());
}

TierDocument ReadTiersJson(const std::filesystem::path& path) { return ParseTiersJson(ReadFile(path), path.string()); }

}  // namespace facework
