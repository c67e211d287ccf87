#ifndef FACEWORK_SAMPLES_ESPEAK_VOICE_H_
#define FACEWORK_SAMPLES_ESPEAK_VOICE_H_

#include <optional>
#include <string>
#include <vector>

namespace facework {

// French speech for a phone string, from espeak-ng's French voice, with the
// phone timing taken from espeak-ng's phoneme events.
struct SpokenUtterance {
  std::vector<float> samples;       // mono, [-1, 1]
  int sample_rate_hz = 0;
  std::vector<double> durations_s;  // one per phone of the request
};

// The espeak-ng mnemonic of a SAMPA phone of the French speaker ("2" -> "Y",
// "9~" -> "W~", "R" -> "R", "J" -> "n^", "H" -> "y"), or "" if none.
std::string EspeakPhoneme(const std::string& sampa);

// Speaks `phones` (SAMPA, starting and ending with silence "_", with "_" for
// pauses between words) with espeak-ng at `words_per_minute`. The silences
// get the given durations (durations_s[i] for each "_"; other entries are
// ignored), the phones espeak-ng's own: each phone lasts from its phoneme
// event to the next. Returns nullopt when espeak-ng or its French voice is
// not available, or when its phoneme events do not match the phones asked
// for (it may re-analyse a string); the caller then falls back to the
// formant synthesiser. Thread-safe (calls are serialised).
std::optional<SpokenUtterance> SpeakFrench(const std::vector<std::string>& phones,
                                           const std::vector<double>& silence_durations_s,
                                           double words_per_minute);

}  // namespace facework

#endif  // FACEWORK_SAMPLES_ESPEAK_VOICE_H_
