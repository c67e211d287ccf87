#ifndef FACEWORK_SAMPLES_UTTERANCE_SCRIPT_H_
#define FACEWORK_SAMPLES_UTTERANCE_SCRIPT_H_

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "core/random.h"
#include "samples/lag_model.h"
#include "samples/speaker_model.h"

namespace facework {

// One phone of an utterance as the virtual speaker realises it: its acoustic
// segment, its gestural segment (phased by the lag model) and the targets and
// dominance weights of this occurrence.
struct ScriptSegment {
  std::string phone;
  PhoneClass phone_class = PhoneClass::kSilence;
  double acoustic_start_s = 0.0;
  double acoustic_end_s = 0.0;
  double gestural_start_s = 0.0;
  double gestural_end_s = 0.0;
  SpeechVector target{};
  SpeechVector weight{};
  double tau_s = 0.05;
  // Per parameter, the interval where the dominance is at its full weight:
  // the gestural segment with each edge moved (by up to 3 tau) so that the
  // trajectory is midway between the two targets at the gestural boundary,
  // or, where the targets hardly differ, so that the two dominances are
  // equal there (see UtteranceScript::SpeechAt). It may be empty (start >
  // end): a short, dominant gesture peaks below its full weight. Infinite
  // outwards for the first and the last segment.
  SpeechVector plateau_start_s{};
  SpeechVector plateau_end_s{};
};

// The ground truth of one boundary between segments segment-1 and segment.
struct BoundaryTruth {
  int segment = 0;          // the segment this boundary opens (>= 1)
  std::string context;      // that segment's triphone, "L-B+R"
  std::string kind;         // "initial", "final" or "internal"
  double acoustic_s = 0.0;
  double gestural_s = 0.0;
  double drawn_lag_ms = 0.0;     // context mean lags + jitter, before repair
  double realised_lag_ms = 0.0;  // gestural_s - acoustic_s, after repair
};

// The timed phone sequence of one utterance and its articulation.
struct UtteranceScript {
  std::string id;
  double start_s = 0.0;  // start of the initial silence
  double end_s = 0.0;    // end of the final silence
  std::vector<ScriptSegment> segments;
  std::vector<BoundaryTruth> boundaries;

  // The six speech parameters at time t by Cohen & Massaro's (1993)
  // coarticulation model: each parameter is the dominance-weighted mean of
  // the targets of all segments,
  //   F_k(t) = sum_s D_sk(t) T_sk / sum_s D_sk(t),
  //   D_sk(t) = w_sk                                 on s's plateau for k,
  //           = w_sk exp(-(d(t) / tau_s)^2)          at distance d(t) from it.
  // The plateaus are placed so that at each gestural boundary the trajectory
  // is midway between the outgoing and the incoming targets on every
  // parameter where they differ (where they hardly differ, the two
  // dominances are equal there), which is where a movement's boundary is
  // seen and where an HMM alignment puts it. With the plateau on the whole gestural segment
  // instead, a heavy gesture (a bilabial's 0.95 on the lips against a
  // vowel's 0.3) would take over tau * sqrt(ln(w_in / w_out)), about 40 ms,
  // before its boundary, and its visible movement would outlast its segment.
  SpeechVector SpeechAt(double t_s) const;
  std::vector<std::string> Phones() const;
};

struct UtteranceOptions {
  double rate_sd = 0.10;            // log speaking rate, per utterance
  double duration_sd = 0.18;        // log duration, per phone
  double final_lengthening = 1.35;  // last syllable's stretch
  double pause_probability = 0.12;  // pause at a word boundary
  double target_scale_sd = 0.05;    // per utterance and parameter (physiology)
  double target_noise_sd = 0.04;    // per occurrence
  double tau_sd = 0.08;             // log time-constant variation, per utterance
  int min_words = 3;
  int max_words = 7;
  // The speaker's phones and targets, and the phasing lags: JSON files laid
  // out like samples/data/french_speaker.json and phasing.json; empty for
  // those (embedded in the binary).
  std::string speaker_file;
  std::string phasing_file;
  void Check() const;
};

// A phonotactically plausible French-like phone string of whole words, with
// "_" (silence) at both ends and at occasional pauses between words.
// Syllables are CV, CVC, V, CCV (obstruent + liquid) and CGV (glide) with
// rough French phone frequencies.
std::vector<std::string> GeneratePhoneString(Rng* rng, const UtteranceOptions& options);

// Times and phases a phone string. Acoustic durations come from each phone's
// mean duration, the utterance's speaking rate, per-phone log-normal
// variation and final lengthening, unless `durations_s` gives them. Gestural
// boundaries are the acoustic ones plus lags from `lags` (context lags drawn
// with corpus_seed, jitter with utterance_seed), repaired by isotonic
// regression (pool-adjacent-violators) to keep each gestural segment at least
// lags.min_gestural_ms() long with the least squared change.
// Throws facework::Error on an unknown phone or a string that does not start
// and end with silence.
UtteranceScript BuildUtterance(const std::vector<std::string>& phones, const SpeakerModel& speaker,
                               const LagModel& lags, uint64_t corpus_seed, uint64_t utterance_seed,
                               const std::string& id, double start_s,
                               const UtteranceOptions& options,
                               const std::optional<std::vector<double>>& durations_s = std::nullopt);

// Throws facework::Error naming `file` unless the speaker has every phone the
// phone-string generator uses, and "_" as silence.
void CheckGeneratorPhones(const SpeakerModel& speaker, const std::string& file);

// The speaker and the lag model an UtteranceOptions names (the embedded
// defaults for empty file names), the speaker's phones checked with
// CheckGeneratorPhones: what a generator loads before it creates anything.
struct GeneratorModels {
  SpeakerModel speaker;
  LagModel lags;
};
GeneratorModels LoadGeneratorModels(const UtteranceOptions& options);

// Projects boundaries onto the set where consecutive values (including the
// fixed first and last) are at least `min_gap` apart, with the least squared
// change (pool-adjacent-violators on b_i - i * min_gap). Exposed for tests.
std::vector<double> RepairBoundaries(const std::vector<double>& boundaries, double min_gap);

}  // namespace facework

#endif  // FACEWORK_SAMPLES_UTTERANCE_SCRIPT_H_
