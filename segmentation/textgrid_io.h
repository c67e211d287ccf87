#ifndef FACEWORK_SEGMENTATION_TEXTGRID_IO_H_
#define FACEWORK_SEGMENTATION_TEXTGRID_IO_H_

#include <filesystem>
#include <string>
#include <string_view>

#include "segmentation/tier.h"

namespace facework {

// Reading and writing Praat TextGrid files (Boersma & Weenink, Praat,
// https://www.fon.hum.uva.nl/praat/manual/TextGrid_file_formats.html).
//
// A TierDocument maps onto a TextGrid as follows: the document range is the
// TextGrid's xmin/xmax; an IntervalTier is an "IntervalTier" item and a
// PointTier a "TextTier" item, in document order; times are in seconds.

// The two text layouts Praat writes: kLong is "Save as text file" (every
// value named, "xmin = 0 "), kShort is "Save as short text file" (values only,
// one per line). Both carry the same values and read back identically.
enum class TextGridFormat { kLong, kShort };

// Formats a number as Praat does in text files and in its Info window
// (Praat's Melder_double): the shortest of "%.15g", "%.16g", "%.17g" that reads
// back to the same double, e.g. 0 -> "0", 0.1 -> "0.1", 1.0/3 ->
// "0.3333333333333333", 1e-4 -> "0.0001", 1e15 -> "1e+15". Every output reads
// back exactly. Non-finite values give Praat's "--undefined--". Independent of
// the C locale (uses std::to_chars).
//
// This differs from facework::FormatDouble, which picks the shortest string
// overall ("1e-04" for 1e-4, "1000000000000000" for 1e15); the two read back to
// the same double, but only this one reproduces Praat's files byte for byte.
std::string FormatPraatNumber(double value);

// Formats text as a Praat string literal: in double quotes, each '"' inside
// doubled (say "hi" -> "say ""hi"""); the bytes are otherwise kept as they are.
// RFC 4180 quotes a CSV field the same way (FormatCsvField).
std::string FormatPraatString(std::string_view text);

// Formats doc as the text of a TextGrid file, byte for byte as Praat 6 writes
// it for ASCII content: LF line endings, the long layout's trailing spaces
// ("xmin = 0 "), labels and names in double quotes with internal '"' doubled,
// numbers by FormatPraatNumber. Unlike Praat, which switches to UTF-16 when
// a label is not ASCII, the text is always UTF-8 (no byte-order mark); Praat
// reads it fine.
//
// Praat requires every tier to span the whole TextGrid, so an interval tier
// that starts after doc.start_s() or ends before doc.end_s() (or is empty) is
// padded with unlabelled ("") intervals up to the document range. Reading the
// file back therefore gives the padded tier. Point tiers are written with the
// document range as their xmin/xmax.
//
// Throws facework::Error naming the tier if a name or label is not valid
// UTF-8 or contains a NUL character (it could not be read back), and
// anything doc.Check() throws.
std::string FormatTextGrid(const TierDocument& doc, TextGridFormat format);

// Writes FormatTextGrid(doc, format) to path atomically (a failed write leaves
// any existing file untouched). Throws facework::Error naming the path on I/O
// failure, and the errors of FormatTextGrid.
void WriteTextGrid(const TierDocument& doc, const std::filesystem::path& path,
                   TextGridFormat format = TextGridFormat::kLong);

// Parses the bytes of a TextGrid file in the long or the short text layout
// (the same reader serves both, as in Praat). name_for_errors (usually the
// path) starts every error message.
//
// Accepted, as Praat accepts them:
//   - UTF-8 with or without a byte-order mark, UTF-16 LE or BE with a
//     byte-order mark (see DecodeTextFile); LF, CRLF or CR line endings;
//   - a first line containing "ooTextFile" (Praat's 'File type = "ooTextFile"',
//     also the older "ooTextFile short"), then the class string "TextGrid";
//   - Praat's lexical rule: the reader looks for the next number, string
//     ("..." with "" standing for one '"'; strings may span lines) or
//     <enum>, and skips any other word (a run of characters up to white
//     space), so "xmin = 0", "intervals [1]:" and "0" alone all read; a word
//     starting with '!' starts a comment that runs to the end of the line;
//   - "tiers? <absent>" for a TextGrid without tiers;
//   - an interval tier that covers only part of the TextGrid's range (Praat
//     never writes one, other tools do) and an interval tier of size 0.
//
// Throws facework::Error "<name_for_errors>:<line>: expected <what>, got
// <what was found>" (line numbers from 1, counting LF, CRLF or CR) on any
// defect, and never crashes or hangs: a binary or chronological TextGrid,
// bad encodings, truncation ("got end of file"), a value of the wrong kind, a
// count that does not match the items, numbers that are not finite (NaN,
// "inf", Praat's "--undefined--", 1e999) or do not parse, sizes that are
// negative or not integers, overlapping, non-adjacent or zero/negative-length
// intervals, an interval tier whose intervals do not start at its xmin and end
// at its xmax, point times that do not increase strictly or lie outside
// their tier, tiers outside the TextGrid's range, duplicate tier names, and
// numbers, strings or enums left after the last tier.
TierDocument ParseTextGrid(std::string_view bytes, const std::string& name_for_errors);

// Reads and parses the TextGrid file at path; errors start with path.string().
TierDocument ReadTextGrid(const std::filesystem::path& path);

}  // namespace facework

#endif  // FACEWORK_SEGMENTATION_TEXTGRID_IO_H_
