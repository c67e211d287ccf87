#ifndef FACEWORK_SEGMENTATION_HTK_LABEL_IO_H_
#define FACEWORK_SEGMENTATION_HTK_LABEL_IO_H_

#include <cstdint>
#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

#include "segmentation/tier.h"

namespace facework {

// HTK label files (Young et al., The HTK Book, section 6.1 "Label File
// Formats", HTK format): one interval per line,
//   <start> <end> <label> [<score>] [<auxiliary labels and scores> ...]
// with start and end as whole numbers of 100 ns units (10^7 units per second).
//
// Labels are HTK strings: written bare when they are non-empty and contain no
// white space, control character or '\', and do not start with '"' or '\'';
// otherwise written in double quotes, with '"' and '\' escaped by a '\' and
// control characters as 3-digit octal escapes ("\012"). Non-ASCII UTF-8 is
// written as is. So empty labels (Praat's unlabelled intervals) survive as "".

// Number of HTK units (100 ns) per second.
inline constexpr double kHtkUnitsPerSecond = 1e7;

// Converts seconds to HTK units: the double product seconds * 10^7 rounded to
// the nearest integer, halves away from zero (std::llround), e.g.
// 1.5e-7 s -> 2, -1.5e-7 s -> -2, 0.1 s -> 1000000. The product is rounded
// to a double before llround, so a time written as a decimal multiple of
// 100 ns gives that multiple, and a decimal half unit (1.5e-7) rounds away
// from zero even though its double lies a little below it. Throws facework::Error if seconds is not finite or
// |seconds| * 10^7 >= 9.2e18 (outside int64).
int64_t SecondsToHtkUnits(double seconds);

// Converts HTK units to seconds: units / 10^7, correctly rounded, so
// SecondsToHtkUnits(HtkUnitsToSeconds(u)) == u for |u| <= 2^50 (3.5 years;
// beyond that the double's spacing approaches one unit) and
// HtkUnitsToSeconds(1000000) == 0.1 exactly (the double nearest to 0.1).
double HtkUnitsToSeconds(int64_t units);

// Formats tier as an HTK label file: one "start end label" line per interval,
// LF line endings. An empty tier gives an empty text. Throws facework::Error
// naming the tier and the (1-based) interval if an interval is shorter than
// one unit after rounding (start and end would coincide) or a time is out of
// range (see SecondsToHtkUnits).
std::string FormatHtkLabel(const IntervalTier& tier);

// Writes FormatHtkLabel(tier) to path atomically (see WriteFileAtomically).
void WriteHtkLabel(const IntervalTier& tier, const std::filesystem::path& path);

// Parses the text of an HTK label file into an IntervalTier named tier_name.
//   - The text is decoded as by DecodeTextFile (UTF-8 with or without a
//     byte-order mark, UTF-16 with a mark; LF, CRLF or CR line endings).
//   - Blank lines are ignored. Fields are separated by spaces or tabs.
//   - The 4th and later fields (score, auxiliary labels) are ignored.
//   - Only the first transcription is read: a line "///" separates
//     alternative transcriptions and ends reading.
//   - Each line's start must equal the previous line's end (an IntervalTier
//     has no gaps or overlaps) and its end must be greater than its start.
// Times without start and end, HTK master label files (#!MLF!#) and other
// formats (TIMIT, ESPS) are not supported. Throws facework::Error
// "<name_for_errors>:<line>: expected ..., got ..." on the first defect.
IntervalTier ParseHtkLabel(std::string_view text, const std::string& tier_name,
                           const std::string& name_for_errors);

// Reads and parses the HTK label file at path; errors start with path.string().
IntervalTier ReadHtkLabel(const std::filesystem::path& path, const std::string& tier_name);

// ------------------------------------------------------------ multiple levels
//
// HTK label files hold several levels of one segmentation (The HTK Book,
// 6.2.1): each line is
//   <start> <end> <name> [<score>] { <auxname> [<auxscore>] }
// where <name> is level 1 (the lowest, shortest segments, e.g. phones) and
// the k-th auxiliary name is level k+1 (e.g. words). A level-k label on a
// line starts a level-k segment at that line's start; it lasts until the
// next line with a level-k label, or to the end of the last line. So the
// boundaries of every level are boundaries of level 1, and a level-(k+1)
// segment can only start where a level-k segment starts.
//
// Levels map onto the interval tiers of a TierDocument, level 1 first. A
// field that is not quoted and reads entirely as a decimal number (e.g.
// "-12.5", "3e2") is a score, never a label: the writer quotes labels that
// would read as numbers. Scores are not kept.

// The name of level `level` (0-based) when reading: level_names[level] if
// given, else "level1", "level2", ...
std::string HtkLevelName(const std::vector<std::string>& level_names, size_t level);

// Formats the listed interval tiers of doc as the levels of one HTK
// transcription (the first tier is level 1), one line per level-1 interval,
// LF line endings; an empty tier_names means every interval tier in document
// order. Throws facework::Error naming the tier if a named tier is missing or
// a point tier, tier_names is empty but doc has a point tier (HTK cannot hold
// points; name the tiers to leave it out), a level is empty, a boundary of a
// higher level is not a boundary of level 1 after rounding to 100 ns units
// (the levels do not nest), a level does not end with level 1, a level starts
// a segment where the level below it does not, or as FormatHtkLabel for
// level 1.
std::string FormatHtkTranscription(const TierDocument& doc, const std::vector<std::string>& tier_names = {});

// Parses one HTK transcription with all its levels: decoded is UTF-8 text
// with LF line endings (see DecodeTextFile), whose first line is line
// first_line of the file named name_for_errors. Reading stops at a "///"
// line (only the first alternative is read). Levels become interval tiers
// named by HtkLevelName(); the document spans level 1 ([0, 0] and one empty
// tier when there are no lines). Throws facework::Error
// "<name>:<line>: expected ..., got ..." for the defects ParseHtkLabel
// rejects (and quoted times, and two scores in a row), and facework::Error if
// two levels get the same name.
TierDocument ParseHtkTranscription(std::string_view decoded, const std::vector<std::string>& level_names,
                                   const std::string& name_for_errors, int first_line = 1);

// Decodes and parses an HTK label file with all its levels (see
// ParseHtkTranscription); errors name name_for_errors.
TierDocument ParseHtkLabelLevels(std::string_view bytes, const std::vector<std::string>& level_names,
                                 const std::string& name_for_errors);

// Reads a label file with all its levels; errors start with path.string().
TierDocument ReadHtkLabelLevels(const std::filesystem::path& path, const std::vector<std::string>& level_names = {});

// Writes FormatHtkTranscription(doc, tier_names) to path atomically.
void WriteHtkLabelLevels(const TierDocument& doc, const std::filesystem::path& path,
                         const std::vector<std::string>& tier_names = {});

}  // namespace facework

#endif  // FACEWORK_SEGMENTATION_HTK_LABEL_IO_H_
