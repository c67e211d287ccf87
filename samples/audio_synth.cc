#include "samples/audio_synth.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <map>
#include <string>

#include "core/atomic_file.h"
#include "core/error.h"
#include "core/random.h"

namespace facework {
namespace {

struct Formants {
  double f1, f2, f3;
};

// Rough formants of a female French speaker [Hz].
const std::map<std::string, Formants>& FormantTable() {
  static const std::map<std::string, Formants> table = {
      {"i", {300, 2500, 3200}}, {"e", {400, 2300, 2900}}, {"E", {550, 2000, 2800}},
      {"a", {800, 1500, 2700}}, {"e~", {550, 1900, 2700}}, {"a~", {700, 1200, 2600}},
      {"y", {310, 1900, 2500}}, {"2", {420, 1600, 2500}}, {"9", {550, 1500, 2500}},
      {"u", {330, 800, 2500}},  {"o", {420, 850, 2600}},  {"O", {550, 1000, 2600}},
      {"@", {500, 1500, 2600}}, {"o~", {450, 900, 2600}}, {"9~", {550, 1400, 2500}},
      {"j", {280, 2400, 3100}}, {"w", {320, 750, 2400}},  {"H", {300, 1900, 2500}},
      {"m", {300, 1200, 2500}}, {"n", {300, 1600, 2600}}, {"J", {300, 2000, 2700}},
      {"l", {350, 1400, 2700}}, {"R", {450, 1300, 2500}}};
  return table;
}

enum class Source { kSilence, kVoiced, kFricative, kStop };

struct PhoneSound {
  Source source = Source::kSilence;
  bool voiced = false;
  Formants formants{500, 1500, 2500};
  double noise_centre_hz = 0, noise_width_hz = 0;  // fricatives
  double amplitude = 0.0;
};

PhoneSound SoundOf(const std::string& phone, PhoneClass c) {
  PhoneSound s;
  const auto f = FormantTable().find(phone);
  if (f != FormantTable().end()) s.formants = f->second;
  if (c == PhoneClass::kSilence) return s;
  if (phone == "s" || phone == "z") {
    s = {Source::kFricative, phone == "z", s.formants, 6000, 2000, 0.25};
  } else if (phone == "S" || phone == "Z") {
    s = {Source::kFricative, phone == "Z", s.formants, 3500, 1500, 0.3};
  } else if (phone == "f" || phone == "v") {
    s = {Source::kFricative, phone == "v", s.formants, 4000, 3500, 0.08};
  } else if (phone == "p" || phone == "t" || phone == "k" || phone == "b" || phone == "d" || phone == "g") {
    s = {Source::kStop, phone == "b" || phone == "d" || phone == "g", s.formants, 3000, 3000, 0.3};
  } else {
    const bool vowel = IsVowel(c) || c == PhoneClass::kSemivowel;
    s = {Source::kVoiced, true, s.formants, 0, 0, vowel ? 0.9 : 0.35};
  }
  return s;
}

// Klatt's second-order resonator: y[n] = A x[n] + B y[n-1] + C y[n-2].
struct Resonator {
  double y1 = 0, y2 = 0;
  double Run(double x, double f, double bw, double rate) {
    const double c = -std::exp(-2.0 * M_PI * bw / rate);
    const double b = 2.0 * std::exp(-M_PI * bw / rate) * std::cos(2.0 * M_PI * f / rate);
    const double a = 1.0 - b - c;
    const double y = a * x + b * y1 + c * y2;
    y2 = y1;
    y1 = y;
    return y;
  }
};

}  // namespace

std::vector<float> SynthesizeUtteranceAudio(const UtteranceScript& script, int rate, uint64_t seed) {
  FACEWORK_CHECK_GT(rate, 1000);
  Rng rng(seed);
  const double duration = script.end_s - script.start_s;
  const auto n = static_cast<size_t>(std::ceil(duration * rate));
  std::vector<float> out(n, 0.0f);
  std::vector<PhoneSound> sounds;
  for (const ScriptSegment& s : script.segments) sounds.push_back(SoundOf(s.phone, s.phone_class));
  Resonator r1, r2, r3, noise_lo, noise_hi;
  double phase = 0.0;
  size_t seg = 0;
  double amplitude = 0.0;
  for (size_t i = 0; i < n; ++i) {
    const double t = script.start_s + static_cast<double>(i) / rate;
    while (seg + 1 < script.segments.size() && t >= script.segments[seg].acoustic_end_s) ++seg;
    const ScriptSegment& s = script.segments[seg];
    const PhoneSound& sound = sounds[seg];
    // Formants glide over 30 ms into the next segment's.
    Formants f = sound.formants;
    const double to_end = s.acoustic_end_s - t;
    if (to_end < 0.015 && seg + 1 < sounds.size()) {
      const double u = 0.5 * (1.0 - to_end / 0.015);
      const Formants& g = sounds[seg + 1].formants;
      f = {f.f1 + u * (g.f1 - f.f1), f.f2 + u * (g.f2 - f.f2), f.f3 + u * (g.f3 - f.f3)};
    }
    const double progress = (t - script.start_s) / duration;
    const double f0 = 220.0 - 40.0 * progress;
    phase += f0 / rate;
    const bool pulse = phase >= 1.0;
    if (pulse) phase -= 1.0;
    // Amplitude follows the sound with a 5 ms envelope (no clicks).
    double target = sound.amplitude;
    double excitation = 0.0;
    const double noise = rng.Normal();
    switch (sound.source) {
      case Source::kSilence:
        excitation = 0.002 * noise;
        target = 1.0;
        break;
      case Source::kVoiced:
        excitation = pulse ? 1.0 : 0.0;
        break;
      case Source::kFricative: {
        const double band = noise_hi.Run(noise_lo.Run(noise, sound.noise_centre_hz, sound.noise_width_hz, rate),
                                         sound.noise_centre_hz, sound.noise_width_hz, rate);
        excitation = 3.0 * band + (sound.voiced && pulse ? 0.3 : 0.0);
        break;
      }
      case Source::kStop: {
        const bool burst = to_end < 0.012;
        excitation = burst ? noise : (sound.voiced && pulse ? 0.15 : 0.0);
        break;
      }
    }
    amplitude += (target - amplitude) * (1.0 - std::exp(-1.0 / (0.005 * rate)));
    double y = excitation;
    if (sound.source == Source::kVoiced || (sound.source == Source::kStop && to_end >= 0.012)) {
      y = r3.Run(r2.Run(r1.Run(excitation, f.f1, 80, rate), f.f2, 120, rate), f.f3, 180, rate) * 8.0;
    }
    out[i] = static_cast<float>(std::clamp(amplitude * y, -1.0, 1.0));
  }
  return out;
}

void WriteWav(const std::filesystem::path& path, const std::vector<float>& samples, int rate) {
  std::string data;
  const auto put32 = [&](uint32_t v) { data.append(reinterpret_cast<const char*>(&v), 4); };
  const auto put16 = [&](uint16_t v) { data.append(reinterpret_cast<const char*>(&v), 2); };
  const auto bytes = static_cast<uint32_t>(samples.size() * 2);
  data += "RIFF";
  put32(36 + bytes);
  data += "WAVEfmt ";
  put32(16);
  put16(1);  // PCM
  put16(1);  // mono
  put32(static_cast<uint32_t>(rate));
  put32(static_cast<uint32_t>(rate * 2));
  put16(2);
  put16(16);
  data += "data";
  put32(bytes);
  for (const float s : samples) {
    put16(static_cast<uint16_t>(static_cast<int16_t>(std::lround(std::clamp(s, -1.0f, 1.0f) * 32767.0f))));
  }
  WriteFileAtomically(path, data);
}

std::vector<float> ReadWav(const std::filesystem::path& path, int* rate) {
  const std::string data = ReadFile(path);
  const auto u32 = [&](size_t at) {
    uint32_t v;
    std::memcpy(&v, data.data() + at, 4);
    return v;
  };
  const auto u16 = [&](size_t at) {
    uint16_t v;
    std::memcpy(&v, data.data() + at, 2);
    return v;
  };
  if (data.size() < 44 || data.compare(0, 4, "RIFF") != 0 || data.compare(8, 4, "WAVE") != 0) {
    throw Error(StrCat(path.string(), ": not a RIFF WAVE file (bad header at byte 0)"));
  }
  size_t at = 12;
  int channels = 0, bits = 0;
  while (at + 8 <= data.size()) {
    const std::string id = data.substr(at, 4);
    const uint32_t size = u32(at + 4);
    if (at + 8 + size > data.size()) throw Error(StrCat(path.string(), ": chunk \"", id, "\" at byte ", at, " runs past the end"));
    if (id == "fmt ") {
      if (size < 16) throw Error(StrCat(path.string(), ": byte ", at, ": \"fmt \" chunk of ", size, " bytes, expected 16"));
      if (u16(at + 8) != 1) throw Error(StrCat(path.string(), ": expected PCM audio (format 1)"));
      channels = u16(at + 10);
      *rate = static_cast<int>(u32(at + 12));
      bits = u16(at + 22);
      if (*rate <= 0) throw Error(StrCat(path.string(), ": byte ", at + 12, ": sample rate must be > 0"));
    } else if (id == "data") {
      if (channels != 1 || bits != 16) {
        throw Error(StrCat(path.string(), ": expected mono 16-bit PCM, got ", channels, " channels of ", bits, " bits"));
      }
      std::vector<float> samples(size / 2);
      for (size_t i = 0; i < samples.size(); ++i) {
        samples[i] = static_cast<float>(static_cast<int16_t>(u16(at + 8 + 2 * i))) / 32767.0f;
      }
      return samples;
    }
    at += 8 + size + (size & 1);
  }
  throw Error(StrCat(path.string(), ": no \"data\" chunk"));
}

}  // namespace facework
