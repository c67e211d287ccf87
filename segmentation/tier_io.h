#ifndef FACEWORK_SEGMENTATION_TIER_IO_H_
#define FACEWORK_SEGMENTATION_TIER_IO_H_

#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "segmentation/eaf_io.h"
#include "segmentation/tier.h"

namespace facework {

// One entry point for every label format, so that any format converts to any
// other: ReadTiers(in) then WriteTiers(doc, out). What each format can hold
// differs (docs/formats.md, "Converting between label formats"):
//   - TextGrid, CSV and JSON hold everything (CSV drops empty tiers);
//     TextGrid pads interval tiers to the document range;
//   - HTK labels and MLF hold nesting interval tiers as levels, without
//     names (levels are read as "level1", "level2", ... unless named) and in
//     100 ns units;
//   - EAF holds interval tiers in whole milliseconds.
// Times convert as docs/formats.md, "Units and rounding" says: seconds are
// rounded to the nearest unit, halves away from zero, and units become
// seconds by a correctly rounded division.
enum class TierFormat {
  kTextGrid,       // Praat TextGrid, long text layout ("textgrid", .TextGrid)
  kTextGridShort,  // Praat TextGrid, short text layout ("textgrid-short"); read like kTextGrid
  kHtkLabel,       // HTK label file with levels ("htk", .lab, .rec)
  kMlf,            // HTK master label file ("mlf", .mlf)
  kEaf,            // ELAN EAF 3.0 ("eaf", .eaf)
  kCsv,            // tier,start_s,end_s,label ("csv", .csv)
  kJson,           // facework-tiers JSON ("json", .json)
};

// The format's name as the CLI spells it ("textgrid", "htk", ...).
std::string TierFormatName(TierFormat format);

// The format of a name ("textgrid", "textgrid-short", "htk" or "lab", "mlf",
// "eaf", "csv", "json"; case-insensitive). Throws facework::Error listing the
// names otherwise.
TierFormat ParseTierFormat(const std::string& name);

// The format of a file from its extension (case-insensitive): .TextGrid,
// .lab, .rec, .mlf, .eaf, .csv, .json. Throws facework::Error naming the path
// and the known extensions otherwise.
TierFormat TierFormatFromPath(const std::filesystem::path& path);

// Options for reading and writing in any format; each field matters to the
// formats its comment names and is ignored by the others.
struct TierIoOptions {
  // HTK, MLF. Reading: the names of levels 1, 2, ... (missing names are
  // "level<k>"). Writing: the tiers to write as levels, level 1 first (empty:
  // every interval tier, see FormatHtkTranscription).
  std::vector<std::string> htk_levels;
  // MLF reading: the utterance to read (an id as MlfUtteranceId gives it, or
  // a pattern exactly); empty: the MLF must hold one transcription. MLF
  // writing: the utterance id of the pattern ("*/<id>.lab"); empty: the
  // output file's stem.
  std::string mlf_utterance;
  // EAF writing.
  EafWriteOptions eaf;
};

// Reads the tiers of one utterance from path, in `format` or the format
// its extension names. Throws facework::Error with file:line on any defect
// (see each format's Parse function), and if an MLF holds several
// transcriptions and options.mlf_utterance does not pick one.
TierDocument ReadTiers(const std::filesystem::path& path, std::optional<TierFormat> format = std::nullopt,
                       const TierIoOptions& options = {});

// Writes doc to path atomically in `format` or the format its extension
// names. Throws facework::Error if the format cannot hold doc (see the
// table above) and leaves no file behind.
void WriteTiers(const TierDocument& doc, const std::filesystem::path& path,
                std::optional<TierFormat> format = std::nullopt, const TierIoOptions& options = {});

}  // namespace facework

#endif  // FACEWORK_SEGMENTATION_TIER_IO_H_
