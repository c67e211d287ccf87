#ifndef FACEWORK_SAMPLES_TRUTH_WRITER_H_
#define FACEWORK_SAMPLES_TRUTH_WRITER_H_

#include <filesystem>
#include <vector>

#include "segmentation/tier.h"
#include "samples/utterance_script.h"

namespace facework {

// The acoustic segmentation of an utterance as a real session holds it: one
// interval tier "phones".
TierDocument AcousticTiers(const UtteranceScript& script);

// The ground truth: tiers "acoustic" and "gestural" (the realised gestural
// segmentation) side by side.
TierDocument TruthTiers(const UtteranceScript& script);

// Writes every boundary's phasing truth as CSV, one row per boundary:
// utterance,segment,left,phone,context,kind,left_class,class,acoustic_s,
// gestural_s,drawn_lag_ms,realised_lag_ms.
void WriteBoundaryTruthCsv(const std::vector<UtteranceScript>& scripts,
                           const std::filesystem::path& path);

}  // namespace facework

#endif  // FACEWORK_SAMPLES_TRUTH_WRITER_H_
