#ifndef FACEWORK_SEGMENTATION_MLF_IO_H_
#define FACEWORK_SEGMENTATION_MLF_IO_H_

#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

#include "segmentation/tier.h"

namespace facework {

// HTK master label files (The HTK Book, 6.3 "Master Label Files"): the
// transcriptions of many utterances in one file.
//
//   #!MLF!#
//   "*/utt01.lab"
//   0 1200000 _
//   1200000 2100000 b ba
//   ...
//   .
//   "*/utt02.lab"
//   ...
//   .
//
// Supported: the "#!MLF!#" first line, immediate transcriptions (a pattern
// line, HTK label lines with every level, see htk_label_io.h, and a line
// holding only "."), blank lines, alternatives ("///": only the first is
// kept). Not supported, and refused with a clear message: sub-directory
// definitions (a pattern followed by "->" or "=>" and a folder), label lines
// without times.

// One transcription of an MLF: its pattern (e.g. "*/utt01.lab", as written,
// without the quotes) and its levels as interval tiers.
struct MlfEntry {
  std::string pattern;
  TierDocument tiers;

  bool operator==(const MlfEntry& other) const { return pattern == other.pattern && tiers == other.tiers; }
};

// The pattern facework writes for an utterance: "*/<utterance_id>.lab",
// which HTK tools match against any folder.
std::string MlfPattern(const std::string& utterance_id);

// The utterance id a pattern names: the file name without folders and
// extension ("*/utt01.lab" -> "utt01", "utt01" -> "utt01").
std::string MlfUtteranceId(const std::string& pattern);

// Formats entries as an MLF (UTF-8, LF). Each entry's tiers are written as
// levels (tier_names as in FormatHtkTranscription; empty: every interval
// tier). Patterns are written in double quotes. Throws facework::Error
// naming the pattern for what FormatHtkTranscription rejects, or a pattern
// that is empty or not valid UTF-8.
std::string FormatMlf(const std::vector<MlfEntry>& entries, const std::vector<std::string>& tier_names = {});

// Writes FormatMlf(entries, tier_names) to path atomically.
void WriteMlf(const std::vector<MlfEntry>& entries, const std::filesystem::path& path,
              const std::vector<std::string>& tier_names = {});

// Parses an MLF (decoded as by DecodeTextFile). Levels are named by
// HtkLevelName(level_names, k). Throws facework::Error "<name>:<line>:
// expected ..., got ..." on a missing "#!MLF!#" line, a pattern that is not a
// string, a sub-directory definition, a transcription without its "."
// terminator (a truncated file), the same pattern twice, and any defect of a
// label line (see ParseHtkTranscription).
std::vector<MlfEntry> ParseMlf(std::string_view bytes, const std::string& name_for_errors,
                               const std::vector<std::string>& level_names = {});

// Reads and parses the MLF at path; errors start with path.string().
std::vector<MlfEntry> ReadMlf(const std::filesystem::path& path, const std::vector<std::string>& level_names = {});

}  // namespace facework

#endif  // FACEWORK_SEGMENTATION_MLF_IO_H_
