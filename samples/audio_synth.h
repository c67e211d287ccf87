#ifndef FACEWORK_SAMPLES_AUDIO_SYNTH_H_
#define FACEWORK_SAMPLES_AUDIO_SYNTH_H_

#include <cstdint>
#include <filesystem>
#include <vector>

#include "samples/utterance_script.h"

namespace facework {

// A buzz-and-noise formant synthesiser that voices an utterance's acoustic
// segmentation, so that the session has an audio track whose events line up
// with its acoustic labels: vowels, glides, nasals and liquids are a glottal
// pulse train (F0 falling from 220 to 180 Hz over an utterance) through three
// cascaded Klatt (1980) resonators at the phone's formants, with 30 ms
// formant transitions; fricatives are band-passed noise; stops are a closure
// (a voice bar when voiced) and a 12 ms release burst; silence is a faint
// noise floor. Not speech anyone would mistake for French, but its
// boundaries are exactly the labels'. Returns samples in [-1, 1].
std::vector<float> SynthesizeUtteranceAudio(const UtteranceScript& script, int sample_rate_hz,
                                            uint64_t seed);

// Writes mono 16-bit PCM WAV, atomically.
void WriteWav(const std::filesystem::path& path, const std::vector<float>& samples,
              int sample_rate_hz);
// Reads a mono 16-bit PCM WAV written by WriteWav (or any such file).
std::vector<float> ReadWav(const std::filesystem::path& path, int* sample_rate_hz);

}  // namespace facework

#endif  // FACEWORK_SAMPLES_AUDIO_SYNTH_H_
