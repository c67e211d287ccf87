#ifndef FACEWORK_SEGMENTATION_HTK_LABEL_IO_H_
#define FACEWORK_SEGMENTATION_HTK_LABEL_IO_H_

#include <cstdint>
#include <filesystem>
#include <string>
#include <string_view>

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

}  // namespace facework

#endif  // FACEWORK_SEGMENTATION_HTK_LABEL_IO_H_
