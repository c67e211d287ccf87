#ifndef FACEWORK_SEGMENTATION_TIER_CSV_IO_H_
#define FACEWORK_SEGMENTATION_TIER_CSV_IO_H_

#include <filesystem>
#include <string>
#include <string_view>

#include "segmentation/tier.h"

namespace facework {

// Tiers as CSV (docs/formats.md, "Tiers as CSV"), one row per interval or
// point, for spreadsheets and data-frame tools:
//
//   # facework tiers start_s=0 end_s=1.2
//   tier,start_s,end_s,label
//   phones,0,0.1,_
//   phones,0.1,0.25,b
//   events,0.5,,click
//
// - The first line, optional when reading, gives the document range; without
//   it the range is the smallest one holding every tier.
// - The header is exactly "tier,start_s,end_s,label".
// - A point has an empty end_s. A tier's kind is that of its first row.
// - A tier's rows are in time order; rows of different tiers may interleave;
//   tiers keep the order of their first rows.
// - Fields follow RFC 4180: a field holding ',', '"', CR or LF is written in
//   double quotes with '"' doubled; quoted fields may span lines.
// - Times are seconds in the shortest form that reads back exactly.
// - CSV cannot express a tier without intervals or points: writing drops
//   empty tiers.

// Formats text as one RFC 4180 CSV field: as it is, or, when it holds ',',
// '"', CR or LF, as FormatPraatString(text) (in double quotes, '"' doubled).
// Every CSV file facework writes quotes its fields this way.
std::string FormatCsvField(std::string_view text);

// Formats doc as CSV text (UTF-8, LF). Throws facework::Error if a name or
// label is not valid UTF-8, and what doc.Check() throws.
std::string FormatTiersCsv(const TierDocument& doc);

// Writes FormatTiersCsv(doc) to path atomically.
void WriteTiersCsv(const TierDocument& doc, const std::filesystem::path& path);

// Parses CSV tiers. The bytes are decoded as by DecodeTextFile (UTF-8 with or
// without BOM, UTF-16 with BOM, any line ending). Throws facework::Error
// "<name_for_errors>:<line>: expected ..., got ..." on a bad header, a row
// with other than 4 fields, an unterminated quote, a time that is not a
// finite number, a tier that changes kind, intervals that overlap, leave a
// gap or have a duration <= 0, points out of order, and tiers outside the
// range of the first line.
TierDocument ParseTiersCsv(std::string_view bytes, const std::string& name_for_errors);

// Reads and parses the file at path; errors start with path.string().
TierDocument ReadTiersCsv(const std::filesystem::path& path);

}  // namespace facework

#endif  // FACEWORK_SEGMENTATION_TIER_CSV_IO_H_
