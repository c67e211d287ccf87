#ifndef FACEWORK_SAMPLES_SPEAKER_MODEL_H_
#define FACEWORK_SAMPLES_SPEAKER_MODEL_H_

#include <array>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "samples/face_params.h"

namespace facework {

// The phone classes of the paper's Figure 4 (plus silence).
enum class PhoneClass : int {
  kSilence = 0,
  kUnroundedVowel,
  kRoundedVowel,
  kSemivowel,
  kBilabial,
  kAlveolar,
  kLabiodental,
  kOtherConsonant,
  kNumClasses
};
inline constexpr int kNumPhoneClasses = static_cast<int>(PhoneClass::kNumClasses);

// "silence", "unrounded_vowel", ... as in the data files.
const char* PhoneClassName(PhoneClass c);
std::optional<PhoneClass> ParsePhoneClass(std::string_view name);
inline bool IsVowel(PhoneClass c) {
  return c == PhoneClass::kUnroundedVowel || c == PhoneClass::kRoundedVowel;
}

using SpeechVector = std::array<double, kNumSpeechParams>;

// One phone of the virtual speaker: its articulatory targets and Cohen &
// Massaro (1993) dominance weights per speech parameter, and its timing.
struct SpeakerPhone {
  std::string symbol;  // SAMPA
  PhoneClass phone_class = PhoneClass::kSilence;
  double duration_ms = 0.0;  // mean acoustic duration at a normal rate
  SpeechVector target{};
  SpeechVector weight{};
};

// The virtual speaker's phone set and articulatory targets, read from a JSON
// file (samples/data/french_speaker.json is the default; docs/virtual-speaker.md).
class SpeakerModel {
 public:
  // The default French speaker, embedded in the binary.
  static SpeakerModel Default();
  // Parses a speaker file; errors name the file, the JSON pointer and what
  // was expected.
  static SpeakerModel Parse(std::string_view json_text, const std::string& name);
  // Reads a speaker file; an empty path gives Default().
  static SpeakerModel FromFileOrDefault(const std::string& path);

  const std::vector<SpeakerPhone>& phones() const { return phones_; }
  // The phone with a symbol, or nullptr.
  const SpeakerPhone* Find(std::string_view symbol) const;
  // As Find, throwing facework::Error naming the symbol when absent.
  const SpeakerPhone& Phone(std::string_view symbol) const;
  // Dominance time constant [s] outside the gestural segment, per class.
  double TauSeconds(PhoneClass c) const { return tau_s_[static_cast<int>(c)]; }

 private:
  std::vector<SpeakerPhone> phones_;
  std::array<double, kNumPhoneClasses> tau_s_{};
};

}  // namespace facework

#endif  // FACEWORK_SAMPLES_SPEAKER_MODEL_H_
