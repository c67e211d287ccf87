#ifndef FACEWORK_SAMPLES_LAG_MODEL_H_
#define FACEWORK_SAMPLES_LAG_MODEL_H_

#include <array>
#include <cstdint>
#include <string>
#include <string_view>

#include "core/random.h"
#include "samples/speaker_model.h"

namespace facework {

// A normal distribution of lags [ms] cut to [min, max] (by redrawing, then
// clamping after 100 draws).
struct LagDistribution {
  double mean_ms = 0.0;
  double sd_ms = 0.0;
  double min_ms = 0.0;
  double max_ms = 0.0;
  double Draw(Rng* rng) const;
};

// How the virtual speaker phases gestures against acoustic segments
// (samples/data/phasing.json; docs/virtual-speaker.md). The gestural boundary
// between phones A and B is
//   acoustic boundary + onset_lag(context of B) + offset_lag(context of A)
// where each context's mean lag is drawn once per corpus from its class
// distribution, plus per-occurrence jitter. The first boundary after an
// utterance-initial silence uses `utterance_initial`, the last before the
// final silence `utterance_final`, alone.
class LagModel {
 public:
  static LagModel Default();
  static LagModel Parse(std::string_view json_text, const std::string& name);
  // Reads a lag file; an empty path gives Default().
  static LagModel FromFileOrDefault(const std::string& path);

  const LagDistribution& onset(PhoneClass c) const { return onset_[static_cast<int>(c)]; }
  const LagDistribution& offset(PhoneClass c) const { return offset_[static_cast<int>(c)]; }
  const LagDistribution& utterance_initial() const { return initial_; }
  const LagDistribution& utterance_final() const { return final_; }
  double occurrence_sd_ms() const { return occurrence_sd_ms_; }
  double min_gestural_ms() const { return min_gestural_ms_; }

  // The mean lag of a context, drawn deterministically from (seed, kind,
  // context) so that every occurrence of the context in a corpus shares it.
  // kind is "onset", "offset", "initial" or "final"; context a triphone key.
  double ContextLagMs(uint64_t seed, std::string_view kind, std::string_view context,
                      const LagDistribution& distribution) const;

 private:
  std::array<LagDistribution, kNumPhoneClasses> onset_{};
  std::array<LagDistribution, kNumPhoneClasses> offset_{};
  LagDistribution initial_;
  LagDistribution final_;
  double occurrence_sd_ms_ = 0.0;
  double min_gestural_ms_ = 0.0;
};

// 64-bit FNV-1a of a string, for deriving seeds from names.
uint64_t HashString(std::string_view text);

}  // namespace facework

#endif  // FACEWORK_SAMPLES_LAG_MODEL_H_
