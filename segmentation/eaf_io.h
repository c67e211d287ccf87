#ifndef FACEWORK_SEGMENTATION_EAF_IO_H_
#define FACEWORK_SEGMENTATION_EAF_IO_H_

#include <cstdint>
#include <filesystem>
#include <string>
#include <string_view>

#include "segmentation/tier.h"

namespace facework {

// ELAN annotation files, EAF 3.0 (Max Planck Institute for Psycholinguistics,
// "EAF Annotation Format 3.0 and ELAN", schema EAFv3.0.xsd): XML with a
// TIME_ORDER of TIME_SLOTs (times in whole milliseconds) and TIERs of
// ANNOTATIONs, each an ALIGNABLE_ANNOTATION between two time slots or a
// REF_ANNOTATION that refers to an annotation of a parent tier.
//
// Mapping onto a TierDocument:
//   - each TIER is an interval tier named by its TIER_ID, in file order;
//   - an annotation is an interval labelled with its ANNOTATION_VALUE; a gap
//     between two annotations of a tier becomes an unlabelled ("") interval,
//     as Praat does when it imports EAF; a tier starts at its first
//     annotation and ends at its last;
//   - point tiers have no EAF counterpart and cannot be written;
//   - the document range is stored in two HEADER properties,
//     "facework:start_ms" and "facework:end_ms", which ELAN keeps and ignores;
//     without them the range is [0, the latest time].

// Converts seconds to EAF milliseconds: llround(seconds * 1000), halves away
// from zero (the rule of SecondsToHtkUnits, at 1 ms). Throws facework::Error
// unless the result lies in [0, 4294967295] (EAF's xsd:unsignedInt).
int64_t SecondsToEafMs(double seconds);

// Options of FormatEaf.
struct EafWriteOptions {
  // The DATE attribute (xsd:dateTime). Fixed by default, so that the same
  // document always gives the same bytes.
  std::string date = "1970-01-01T00:00:00+00:00";
  // The AUTHOR attribute.
  std::string author;
  // A MEDIA_DESCRIPTOR MEDIA_URL (e.g. "file:///data/utt01.wav"); none when
  // empty. The MIME_TYPE is chosen from its extension (.wav: audio/x-wav,
  // .mp4: video/mp4, other: application/octet-stream).
  std::string media_url;
  // Leave out unlabelled ("") intervals instead of writing empty
  // annotations. Reading fills the gaps again, except at the ends of a tier.
  bool skip_empty_labels = false;
};

// Formats doc as an EAF 3.0 file that ELAN opens: the header, one TIME_SLOT
// per boundary of each tier (adjacent intervals share theirs), one TIER per
// interval tier with the linguistic type "default-lt" (time-alignable, no
// parent), and ELAN's four standard CONSTRAINTs. UTF-8, LF.
// Throws facework::Error naming the tier if doc has a point tier, a time is
// negative or beyond the EAF range, an interval is shorter than 1 ms after
// rounding, or a name or label is not valid UTF-8 or has a control
// character XML cannot hold; and what doc.Check() throws.
std::string FormatEaf(const TierDocument& doc, const EafWriteOptions& options = {});

// Writes FormatEaf(doc, options) to path atomically.
void WriteEaf(const TierDocument& doc, const std::filesystem::path& path, const EafWriteOptions& options = {});

// Parses an EAF file (EAF 2.x and 3.0 alike; any encoding expat reads:
// UTF-8, UTF-16 with a byte-order mark, ISO-8859-1, US-ASCII).
//   - Time slots without a TIME_VALUE (unaligned slots, as ELAN makes for
//     subdivisions) get times by linear interpolation, per tier, between the
//     tier's nearest aligned slots before and after them in TIME_ORDER
//     order, evenly spaced, as ELAN displays them. A tier whose unaligned
//     slot has no aligned slot on one side is an error.
//   - A REF_ANNOTATION takes the time span of the annotation it refers to;
//     several REF_ANNOTATIONs of one tier that refer to the same annotation
//     (a symbolic subdivision) split its span evenly, in the order of their
//     PREVIOUS_ANNOTATION chain (else file order).
// Throws facework::Error "<name_for_errors>:<line>: expected ..., got ..."
// on malformed XML (expat's message and line), a DOCTYPE (not used by EAF;
// refused so that no entity can expand), a root other than
// ANNOTATION_DOCUMENT, TIME_UNITS other than milliseconds, missing or
// duplicate ids, references to unknown slots or annotations, reference
// cycles, times that are not whole numbers in range, annotations of zero or
// negative duration, overlapping annotations in a tier, and annotations
// outside the range of the facework properties.
TierDocument ParseEaf(std::string_view bytes, const std::string& name_for_errors);

// Reads and parses the EAF file at path; errors start with path.string().
TierDocument ReadEaf(const std::filesystem::path& path);

}  // namespace facework

#endif  // FACEWORK_SEGMENTATION_EAF_IO_H_
