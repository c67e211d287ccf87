#include "samples/espeak_voice.h"

#include <cmath>

#include <gtest/gtest.h>

#include "samples/speaker_model.h"

namespace facework {
namespace {

double Rms(const std::vector<float>& x, size_t begin, size_t end) {
  double s = 0;
  for (size_t i = begin; i < end; ++i) s += static_cast<double>(x[i]) * x[i];
  return std::sqrt(s / std::max<size_t>(1, end - begin));
}

std::optional<SpokenUtterance> Speak(const std::vector<std::string>& phones) {
  std::vector<double> silences(phones.size(), 0.0);
  for (size_t i = 0; i < phones.size(); ++i) silences[i] = phones[i] == "_" ? 0.3 : 0.0;
  return SpeakFrench(phones, silences, 165);
}

TEST(SpeakFrench, PhoneEventsGiveTheSegmentation) {
  const std::vector<std::string> phones = {"_", "b", "O", "Z", "u", "R", "_", "l", "a", "f", "i", "j", "_"};
  const std::optional<SpokenUtterance> spoken = Speak(phones);
  if (!spoken) GTEST_SKIP() << "espeak-ng or its French voice is not available here";
  ASSERT_EQ(spoken->durations_s.size(), phones.size());
  double total = 0;
  std::vector<size_t> start;
  for (size_t i = 0; i < phones.size(); ++i) {
    start.push_back(static_cast<size_t>(std::lround(total * spoken->sample_rate_hz)));
    total += spoken->durations_s[i];
    if (phones[i] == "_") {
      EXPECT_NEAR(spoken->durations_s[i], 0.3, 1.0 / spoken->sample_rate_hz);
    } else {
      EXPECT_GT(spoken->durations_s[i], 0.01) << phones[i];
      EXPECT_LT(spoken->durations_s[i], 0.4) << phones[i];
    }
  }
  start.push_back(static_cast<size_t>(std::lround(total * spoken->sample_rate_hz)));
  EXPECT_NEAR(static_cast<double>(spoken->samples.size()), total * spoken->sample_rate_hz, 2.0);
  // Silences are silent and vowels are loud, where the labels put them.
  const std::vector<float>& x = spoken->samples;
  EXPECT_LT(Rms(x, start[0], start[1]), 1e-4);
  EXPECT_LT(Rms(x, start[6], start[7]), 1e-4);
  for (const size_t vowel : {2u, 4u, 8u, 10u}) EXPECT_GT(Rms(x, start[vowel], start[vowel + 1]), 0.02) << phones[vowel];
}

TEST(SpeakFrench, EveryPhoneOfTheSpeakerIsSpoken) {
  if (!Speak({"_", "a", "_"})) GTEST_SKIP() << "espeak-ng or its French voice is not available here";
  const SpeakerModel speaker = SpeakerModel::Default();
  for (const SpeakerPhone& p : speaker.phones()) {
    if (p.phone_class == PhoneClass::kSilence) continue;
    EXPECT_FALSE(EspeakPhoneme(p.symbol).empty()) << p.symbol;
    const bool vowel = IsVowel(p.phone_class);
    const std::vector<std::string> phones =
        vowel ? std::vector<std::string>{"_", "t", p.symbol, "_"} : std::vector<std::string>{"_", "a", p.symbol, "a", "_"};
    EXPECT_TRUE(Speak(phones)) << "espeak-ng does not speak " << p.symbol << " as asked";
  }
  EXPECT_EQ(EspeakPhoneme("x"), "");
}

}  // namespace
}  // namespace facework
