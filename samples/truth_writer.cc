#include "samples/truth_writer.h"

#include <sstream>

#include "core/atomic_file.h"
#include "core/strings.h"

namespace facework {
namespace {

IntervalTier Tier(const UtteranceScript& script, const std::string& name, bool gestural) {
  std::vector<Interval> intervals;
  for (const ScriptSegment& s : script.segments) {
    intervals.push_back({gestural ? s.gestural_start_s : s.acoustic_start_s,
                         gestural ? s.gestural_end_s : s.acoustic_end_s, s.phone});
  }
  return IntervalTier(name, intervals);
}

}  // namespace

TierDocument AcousticTiers(const UtteranceScript& script) {
  TierDocument doc(script.start_s, script.end_s);
  doc.AddTier(Tier(script, "phones", false));
  return doc;
}

TierDocument TruthTiers(const UtteranceScript& script) {
  TierDocument doc(script.start_s, script.end_s);
  doc.AddTier(Tier(script, "acoustic", false));
  doc.AddTier(Tier(script, "gestural", true));
  return doc;
}

void WriteBoundaryTruthCsv(const std::vector<UtteranceScript>& scripts, const std::filesystem::path& path) {
  std::ostringstream out;
  out << "utterance,segment,left,phone,context,kind,left_class,class,acoustic_s,gestural_s,"
         "drawn_lag_ms,realised_lag_ms\n";
  for (const UtteranceScript& script : scripts) {
    for (const BoundaryTruth& b : script.boundaries) {
      const ScriptSegment& left = script.segments[b.segment - 1];
      const ScriptSegment& seg = script.segments[b.segment];
      out << script.id << "," << b.segment << "," << left.phone << "," << seg.phone << "," << b.context << ","
          << b.kind << "," << PhoneClassName(left.phone_class) << "," << PhoneClassName(seg.phone_class) << ","
          << FormatDouble(b.acoustic_s) << "," << FormatDouble(b.gestural_s) << ","
          << FormatDouble(b.drawn_lag_ms) << "," << FormatDouble(b.realised_lag_ms) << "\n";
    }
  }
  WriteFileAtomically(path, out.str());
}

}  // namespace facework
