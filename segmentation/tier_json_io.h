#ifndef FACEWORK_SEGMENTATION_TIER_JSON_IO_H_
#define FACEWORK_SEGMENTATION_TIER_JSON_IO_H_

#include <filesystem>
#include <string>
#include <string_view>

#include "segmentation/tier.h"

namespace facework {

// facework's JSON form of a TierDocument (docs/formats.md, "Tiers as JSON"):
//
//   {"format": "facework-tiers", "format_version": 1,
//    "start_s": 0, "end_s": 1.2,
//    "tiers": [
//      {"name": "phones", "kind": "interval", "intervals": [
//        {"start_s": 0, "end_s": 0.1, "label": "_"}, ...]},
//      {"name": "events", "kind": "point", "points": [
//        {"time_s": 0.5, "label": "click"}]}]}
//
// Times are seconds, written in the shortest form that reads back to the same
// double (FormatPraatNumber), so a round trip is exact. Every member is
// required and no other member is allowed (a typo is an error, not ignored).

// Formats doc as JSON text (UTF-8, one interval or point per line, LF).
// Throws facework::Error if a name or label is not valid UTF-8, and what
// doc.Check() throws.
std::string FormatTiersJson(const TierDocument& doc);

// Writes FormatTiersJson(doc) to path atomically.
void WriteTiersJson(const TierDocument& doc, const std::filesystem::path& path);

// Parses the JSON form. Throws facework::Error "<name_for_errors>:<line>:
// expected ..., got ..." on a syntax error (see LocatedJson), a missing,
// unknown or mistyped member, a wrong format or version, and a document that
// breaks a TierDocument invariant (overlapping or non-adjacent intervals,
// durations <= 0, points not strictly increasing, tiers outside
// [start_s, end_s], duplicate names), naming the line of the offending value.
TierDocument ParseTiersJson(std::string_view text, const std::string& name_for_errors);

// Reads and parses the file at path; errors start with path.string().
TierDocument ReadTiersJson(const std::filesystem::path& path);

}  // namespace facework

#endif  // FACEWORK_SEGMENTATION_TIER_JSON_IO_H_
