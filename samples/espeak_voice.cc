#include "samples/espeak_voice.h"

#include <espeak-ng/speak_lib.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cmath>
#include <cstring>
#include <map>
#include <mutex>

#include "core/error.h"
#include "core/random.h"
#include "samples/speaker_model.h"

namespace facework {
namespace {

std::mutex espeak_mutex;

struct Capture {
  std::vector<short> audio;
  std::vector<std::pair<std::string, int>> phonemes;  // name, sample index
};
Capture* capture = nullptr;  // guarded by espeak_mutex

int OnSynth(short* wav, int num_samples, espeak_EVENT* events) {
  if (!capture) return 1;
  if (wav && num_samples > 0) capture->audio.insert(capture->audio.end(), wav, wav + num_samples);
  for (espeak_EVENT* e = events; e && e->type != espeakEVENT_LIST_TERMINATED; ++e) {
    if (e->type != espeakEVENT_PHONEME) continue;
    char name[9] = {0};
    std::memcpy(name, e->id.string, 8);
    capture->phonemes.emplace_back(name, e->sample);
  }
  return 0;
}

// Initialises espeak-ng; returns its sample rate, or 0 if unavailable.
int InitializeEspeak() {
  const int r = espeak_Initialize(AUDIO_OUTPUT_SYNCHRONOUS, 0, nullptr, espeakINITIALIZE_PHONEME_EVENTS);
  if (r <= 0 || espeak_SetVoiceByName("fr") != EE_OK) return 0;
  espeak_SetSynthCallback(OnSynth);
  return r;
}

template <typename T>
void Put(std::string* out, const T& value) {
  out->append(reinterpret_cast<const char*>(&value), sizeof(T));
}

template <typename T>
bool Get(const std::string& in, size_t* at, T* value) {
  if (in.size() - *at < sizeof(T)) return false;
  std::memcpy(value, in.data() + *at, sizeof(T));
  *at += sizeof(T);
  return true;
}

bool IsPause(const std::string& name) { return !name.empty() && name[0] == '_'; }

}  // namespace

std::string EspeakPhoneme(const std::string& sampa) {
  static const std::map<std::string, std::string> table = {
      {"2", "Y"}, {"9", "W"}, {"a~", "A~"}, {"e~", "E~"}, {"o~", "O~"}, {"9~", "W~"}, {"J", "n^"}, {"H", "y"}};
  const auto it = table.find(sampa);
  if (it != table.end()) return it->second;
  static const char* same[] = {"i", "e", "E", "a", "y", "u", "o", "O", "@", "j", "w", "p", "b", "m", "f",
                               "v", "t", "d", "n", "s", "z", "l", "S", "Z", "k", "g", "R"};
  for (const char* s : same) {
    if (sampa == s) return sampa;
  }
  return "";
}

namespace {

// Speaks in this process, with a freshly initialised espeak-ng.
std::optional<SpokenUtterance> SpeakHere(const std::vector<std::string>& phones,
                                         const std::vector<double>& silence_durations_s,
                                         double words_per_minute) {
  const int rate = InitializeEspeak();
  if (rate <= 0) return std::nullopt;
  espeak_SetParameter(espeakRATE, static_cast<int>(std::lround(words_per_minute)), 0);
  SpokenUtterance out;
  out.sample_rate_hz = rate;
  out.durations_s.assign(phones.size(), 0.0);
  const auto append_silence = [&](double seconds) {
    out.samples.insert(out.samples.end(), static_cast<size_t>(std::lround(seconds * rate)), 0.0f);
  };
  // Speak each stretch between silences on its own, stressed on its last
  // vowel as French phrases are, and lay the silences in between.
  size_t i = 0;
  while (i < phones.size()) {
    if (phones[i] == "_") {
      append_silence(silence_durations_s[i]);
      out.durations_s[i] = std::round(silence_durations_s[i] * rate) / rate;
      ++i;
      continue;
    }
    size_t end = i;
    while (end < phones.size() && phones[end] != "_") ++end;
    size_t last_vowel = end;
    for (size_t k = i; k < end; ++k) {
      const std::string& p = phones[k];
      if (std::string("ieEay2u9oO@").find(p[0]) != std::string::npos && p != "H") last_vowel = k;
    }
    std::string text = "[[";
    std::vector<std::string> expected;
    for (size_t k = i; k < end; ++k) {
      const std::string mnemonic = EspeakPhoneme(phones[k]);
      if (mnemonic.empty()) return std::nullopt;
      if (k == last_vowel) text += "'";
      text += mnemonic;
      expected.push_back(mnemonic);
    }
    text += "]]";
    Capture captured;
    capture = &captured;
    const espeak_ERROR status = espeak_Synth(text.c_str(), text.size() + 1, 0, POS_CHARACTER, 0,
                                             espeakCHARS_UTF8 | espeakPHONEMES, nullptr, nullptr);
    espeak_Synchronize();
    capture = nullptr;
    if (status != EE_OK) return std::nullopt;
    // Phone k runs from its event to the next; the stretch ends at the
    // first pause after the last phone.
    std::vector<int> starts;
    int stop = -1;
    size_t matched = 0;
    for (const auto& [name, sample] : captured.phonemes) {
      if (IsPause(name)) {
        if (matched == expected.size() && stop < 0) stop = sample;
        continue;
      }
      if (matched >= expected.size() || name != expected[matched]) return std::nullopt;
      starts.push_back(sample);
      ++matched;
    }
    if (matched != expected.size()) return std::nullopt;
    if (stop < 0) stop = static_cast<int>(captured.audio.size());
    for (size_t k = 0; k < expected.size(); ++k) {
      const int next = k + 1 < expected.size() ? starts[k + 1] : stop;
      if (next <= starts[k]) return std::nullopt;
      out.durations_s[i + k] = static_cast<double>(next - starts[k]) / rate;
    }
    for (int s = starts.front(); s < stop && s < static_cast<int>(captured.audio.size()); ++s) {
      out.samples.push_back(static_cast<float>(captured.audio[s]) / 32768.0f);
    }
    i = end;
  }
  return out;
}

}  // namespace

std::optional<SpokenUtterance> SpeakFrench(const std::vector<std::string>& phones,
                                           const std::vector<double>& silence_durations_s,
                                           double words_per_minute) {
  FACEWORK_CHECK_EQ(phones.size(), silence_durations_s.size());
  if (phones.size() < 3 || phones.front() != "_" || phones.back() != "_") return std::nullopt;
  // espeak-ng keeps state from one utterance to the next (its output drifts
  // by a few samples with what it spoke before), so each utterance is
  // spoken by a fresh espeak-ng in a child process: the result then depends
  // on the request alone, whatever else the program has spoken.
  std::lock_guard<std::mutex> lock(espeak_mutex);
  int fds[2];
  if (::pipe(fds) != 0) return std::nullopt;
  const pid_t pid = ::fork();
  if (pid < 0) {
    ::close(fds[0]);
    ::close(fds[1]);
    return std::nullopt;
  }
  if (pid == 0) {
    // The child must never return into the caller's code.
    try {
    ::close(fds[0]);
    std::string message;
    const std::optional<SpokenUtterance> spoken = SpeakHere(phones, silence_durations_s, words_per_minute);
    Put<uint8_t>(&message, spoken ? 1 : 0);
    if (spoken) {
      Put<int32_t>(&message, spoken->sample_rate_hz);
      Put<uint64_t>(&message, spoken->durations_s.size());
      for (const double d : spoken->durations_s) Put(&message, d);
      Put<uint64_t>(&message, spoken->samples.size());
      message.append(reinterpret_cast<const char*>(spoken->samples.data()), spoken->samples.size() * sizeof(float));
    }
    size_t written = 0;
    while (written < message.size()) {
      const ssize_t n = ::write(fds[1], message.data() + written, message.size() - written);
      if (n <= 0) break;
      written += static_cast<size_t>(n);
    }
    ::close(fds[1]);
    } catch (...) {
      ::_exit(1);
    }
    ::_exit(0);
  }
  ::close(fds[1]);
  std::string message;
  char buffer[65536];
  ssize_t n;
  while ((n = ::read(fds[0], buffer, sizeof(buffer))) > 0) message.append(buffer, static_cast<size_t>(n));
  ::close(fds[0]);
  int status = 0;
  ::waitpid(pid, &status, 0);
  size_t at = 0;
  uint8_t ok = 0;
  if (!WIFEXITED(status) || !Get(message, &at, &ok) || !ok) return std::nullopt;
  SpokenUtterance out;
  int32_t rate = 0;
  uint64_t count = 0;
  if (!Get(message, &at, &rate) || !Get(message, &at, &count) || count != phones.size()) return std::nullopt;
  out.sample_rate_hz = rate;
  out.durations_s.resize(count);
  for (double& d : out.durations_s) {
    if (!Get(message, &at, &d)) return std::nullopt;
  }
  if (!Get(message, &at, &count) || message.size() - at != count * sizeof(float)) return std::nullopt;
  out.samples.resize(count);
  std::memcpy(out.samples.data(), message.data() + at, count * sizeof(float));
  return out;
}

}  // namespace facework
