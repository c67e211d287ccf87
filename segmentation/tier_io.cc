#include "segmentation/tier_io.h"

#include "core/atomic_file.h"
#include "core/error.h"
#include "core/strings.h"
#include "segmentation/htk_label_io.h"
#include "segmentation/mlf_io.h"
#include "segmentation/textgrid_io.h"
#include "segmentation/tier_csv_io.h"
#include "segmentation/tier_json_io.h"

namespace facework {
namespace {

std::string Lower(std::string text) {
  for (char& c : text) {
    if (c >= 'A' && c <= 'Z') c = static_cast<char>(c - 'A' + 'a');
  }
  return text;
}

}  // namespace

std::string TierFormatName(TierFormat format) {
  switch (format) {
    case TierFormat::kTextGrid:
      return "textgrid";
    case TierFormat::kTextGridShort:
      return "textgrid-short";
    case TierFormat::kHtkLabel:
      return "htk";
    case TierFormat::kMlf:
      return "mlf";
    case TierFormat::kEaf:
      return "eaf";
    case TierFormat::kCsv:
      return "csv";
    case TierFormat::kJson:
      return "json";
  }
  return "";
}

TierFormat ParseTierFormat(const std::string& name) {
  const std::string lower = Lower(name);
  for (const TierFormat f : {TierFormat::kTextGrid, TierFormat::kTextGridShort, TierFormat::kHtkLabel, TierFormat::kMlf,
                             TierFormat::kEaf, TierFormat::kCsv, TierFormat::kJson}) {
    if (lower == TierFormatName(f)) return f;
  }
  if (lower == "lab") return TierFormat::kHtkLabel;
  throw Error(StrCat("expected a label format textgrid, textgrid-short, htk (or lab), mlf, eaf, csv or json, got ",
                     Quote(name)));
}

TierFormat TierFormatFromPath(const std::filesystem::path& path) {
  const std::string ext = Lower(path.extension().string());
  if (ext == ".textgrid") return TierFormat::kTextGrid;
  if (ext == ".lab" || ext == ".rec") return TierFormat::kHtkLabel;
  if (ext == ".mlf") return TierFormat::kMlf;
  if (ext == ".eaf") return TierFormat::kEaf;
  if (ext == ".csv") return TierFormat::kCsv;
  if (ext == ".json") return TierFormat::kJson;
  throw Error(StrCat(path.string(),
                     ": expected a label file extension .TextGrid, .lab, .rec, .mlf, .eaf, .csv or .json (or name "
                     "the format), got ",
                     ext.empty() ? std::string("none") : Quote(path.extension().string())));
}

TierDocument ReadTiers(const std::filesystem::path& path, std::optional<TierFormat> format,
                       const TierIoOptions& options) {
  const TierFormat f = format ? *format : TierFormatFromPath(path);
  switch (f) {
    case TierFormat::kTextGrid:
    case TierFormat::kTextGridShort:
      return ReadTextGrid(path);
    case TierFormat::kHtkLabel:
      return ReadHtkLabelLevels(path, options.htk_levels);
    case TierFormat::kMlf: {
      std::vector<MlfEntry> entries = ReadMlf(path, options.htk_levels);
      if (options.mlf_utterance.empty()) {
        if (entries.size() != 1) {
          throw Error(StrCat(path.string(), ": expected one transcription in the MLF (or the utterance to read), got ",
                             entries.size()));
        }
        return std::move(entries[0].tiers);
      }
      for (MlfEntry& entry : entries) {
        if (entry.pattern == options.mlf_utterance || MlfUtteranceId(entry.pattern) == options.mlf_utterance) {
          return std::move(entry.tiers);
        }
      }
      throw Error(StrCat(path.string(), ": expected a transcription of utterance ", Quote(options.mlf_utterance),
                         " in the MLF, found none among ", entries.size()));
    }
    case TierFormat::kEaf:
      return ReadEaf(path);
    case TierFormat::kCsv:
      return ReadTiersCsv(path);
    case TierFormat::kJson:
      return ReadTiersJson(path);
  }
  throw InternalError("ReadTiers: unknown format");
}

void WriteTiers(const TierDocument& doc, const std::filesystem::path& path, std::optional<TierFormat> format,
                const TierIoOptions& options) {
  const TierFormat f = format ? *format : TierFormatFromPath(path);
  switch (f) {
    case TierFormat::kTextGrid:
      return WriteTextGrid(doc, path, TextGridFormat::kLong);
    case TierFormat::kTextGridShort:
      return WriteTextGrid(doc, path, TextGridFormat::kShort);
    case TierFormat::kHtkLabel:
      return WriteHtkLabelLevels(doc, path, options.htk_levels);
    case TierFormat::kMlf: {
      const std::string id = options.mlf_utterance.empty() ? path.stem().string() : options.mlf_utterance;
      return WriteMlf({MlfEntry{MlfPattern(id), doc}}, path, options.htk_levels);
    }
    case TierFormat::kEaf:
      return WriteEaf(doc, path, options.eaf);
    case TierFormat::kCsv:
      return WriteTiersCsv(doc, path);
    case TierFormat::kJson:
      return WriteTiersJson(doc, path);
  }
  throw InternalError("WriteTiers: unknown format");
}

}  // namespace facework
