#include "samples/utterance_script.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <utility>

#include "core/error.h"
#include "core/strings.h"

namespace facework {
namespace {

struct Weighted {
  const char* symbol;
  double weight;
};

// Rough French phone frequencies (onsets, codas, nuclei).
constexpr Weighted kOnsets[] = {{"t", 8}, {"s", 9}, {"l", 9}, {"R", 8}, {"p", 7}, {"k", 7},
                                {"m", 7}, {"d", 7}, {"n", 5}, {"v", 5}, {"b", 4}, {"Z", 4},
                                {"f", 4}, {"g", 2}, {"S", 3}, {"z", 3}, {"J", 1}};
constexpr Weighted kCodas[] = {{"R", 30}, {"l", 15}, {"s", 15}, {"k", 10}, {"t", 10},
                               {"m", 5},  {"n", 5},  {"p", 5},  {"f", 5}};
constexpr Weighted kVowels[] = {{"a", 14}, {"e", 10}, {"i", 10}, {"E", 9},  {"@", 7},
                                {"o", 6},  {"O", 6},  {"u", 7},  {"y", 6},  {"a~", 6},
                                {"o~", 5}, {"e~", 4}, {"2", 3},  {"9", 3},  {"9~", 1}};
constexpr Weighted kClusterFirst[] = {{"p", 3}, {"b", 2}, {"t", 3}, {"d", 2},
                                      {"k", 3}, {"g", 2}, {"f", 2}, {"v", 1}};
constexpr Weighted kGlides[] = {{"j", 5}, {"w", 4}, {"H", 2}};

template <size_t N>
const char* Choose(const Weighted (&table)[N], Rng* rng) {
  double total = 0;
  for (const Weighted& w : table) total += w.weight;
  double x = rng->Uniform() * total;
  for (const Weighted& w : table) {
    if ((x -= w.weight) < 0) return w.symbol;
  }
  return table[N - 1].symbol;
}

bool IsVowelSymbol(const std::string& s) {
  for (const Weighted& w : kVowels) {
    if (s == w.symbol) return true;
  }
  return false;
}

// exp(-(d / tau)^2) at a distance d from the plateau [start, end]; an empty
// plateau (start > end) peaks at its midpoint below 1.
double Dominance(double start_s, double end_s, double tau_s, double t) {
  const double d = std::max({start_s - t, t - end_s, 0.0});
  const double u = d / tau_s;
  return u > 6.0 ? 0.0 : std::exp(-u * u);
}

// Parameter k at time t from the segments first..last (UtteranceScript::
// SpeechAt takes them all; PlacePlateaus the 5 on either side of a boundary,
// as farther ones weigh little there, and the tests check the full sum).
double SpeechAt(const std::vector<ScriptSegment>& s, size_t first, size_t last, int k, double t) {
  double numerator = 0, denominator = 0;
  for (size_t j = first; j <= last; ++j) {
    const double d = s[j].weight[k] * Dominance(s[j].plateau_start_s[k], s[j].plateau_end_s[k], s[j].tau_s, t);
    numerator += d * s[j].target[k];
    denominator += d;
  }
  return numerator / denominator;
}

// Places each segment's plateaus (ScriptSegment::plateau_start_s) so that at
// each gestural boundary g between a and b every parameter is midway between
// a's and b's targets. One edge moves per boundary and parameter: b's plateau
// starts at g + x (x > 0) or a's ends at g + x (x < 0), x in [-3 tau_a,
// 3 tau_b]; the midway value is monotonic in x, so bisection finds it, and
// Gauss-Seidel sweeps settle the interactions of neighbouring boundaries. A
// parameter the two targets hardly differ on gets the plateau edges where
// the two dominances are equal instead (x = tau sqrt(ln(w_hi / w_lo))), the
// same rule where other segments do not matter. A boundary whose midway
// cannot be reached (a gesture too short to get there) keeps the nearest
// bound. The first and last plateaus are infinite outwards.
void PlacePlateaus(std::vector<ScriptSegment>* segments) {
  std::vector<ScriptSegment>& s = *segments;
  const size_t n = s.size();
  const double inf = std::numeric_limits<double>::infinity();
  for (ScriptSegment& seg : s) {
    seg.plateau_start_s.fill(seg.gestural_start_s);
    seg.plateau_end_s.fill(seg.gestural_end_s);
  }
  s.front().plateau_start_s.fill(-inf);
  s.back().plateau_end_s.fill(inf);
  constexpr size_t kReach = 5;       // segments either side that count
  constexpr double kVisible = 0.05;  // target difference worth a midway
  constexpr int kSweeps = 3, kBisections = 30;
  for (int k = 0; k < kNumSpeechParams; ++k) {
    for (int sweep = 0; sweep < kSweeps; ++sweep) {
      for (size_t i = 1; i < n; ++i) {
        ScriptSegment& a = s[i - 1];
        ScriptSegment& b = s[i];
        const double g = b.gestural_start_s;
        const auto place = [&](double x) {
          a.plateau_end_s[k] = g + std::min(x, 0.0);
          b.plateau_start_s[k] = g + std::max(x, 0.0);
        };
        const double wa = a.weight[k], wb = b.weight[k];
        const double diff = b.target[k] - a.target[k];
        if (std::abs(diff) < kVisible) {
          place(wb > wa ? b.tau_s * std::sqrt(std::log(wb / wa)) : -a.tau_s * std::sqrt(std::log(wa / wb)));
          continue;
        }
        const double mid = 0.5 * (a.target[k] + b.target[k]);
        const size_t first = i - 1 >= kReach ? i - 1 - kReach : 0, last = std::min(n - 1, i + kReach);
        // +1/2 when the trajectory at g is at b's target, -1/2 at a's.
        const auto error = [&](double x) {
          place(x);
          return (SpeechAt(s, first, last, k, g) - mid) / diff;
        };
        double lo = -3 * a.tau_s, hi = 3 * b.tau_s;
        if (error(lo) <= 0) {
          place(lo);
          continue;
        }
        if (error(hi) >= 0) {
          place(hi);
          continue;
        }
        for (int it = 0; it < kBisections; ++it) {
          const double x = 0.5 * (lo + hi);
          (error(x) > 0 ? lo : hi) = x;
        }
        place(0.5 * (lo + hi));
      }
    }
  }
}

std::string Triphone(const std::vector<std::string>& phones, size_t i) {
  const std::string& left = i > 0 ? phones[i - 1] : phones[i];
  const std::string& right = i + 1 < phones.size() ? phones[i + 1] : phones[i];
  return StrCat(left, "-", phones[i], "+", right);
}

}  // namespace

void UtteranceOptions::Check() const {
  if (min_words < 1 || max_words < min_words) {
    throw Error(StrCat("utterance options: expected 1 <= min_words <= max_words, got ", min_words,
                       " and ", max_words));
  }
  for (const double sd : {rate_sd, duration_sd, target_scale_sd, target_noise_sd, tau_sd}) {
    if (!(sd >= 0 && sd < 1)) throw Error(StrCat("utterance options: spreads must be in [0, 1), got ", sd));
  }
  if (!(pause_probability >= 0 && pause_probability <= 1)) {
    throw Error(StrCat("utterance options: pause_probability must be in [0, 1], got ", pause_probability));
  }
}

std::vector<std::string> GeneratePhoneString(Rng* rng, const UtteranceOptions& options) {
  std::vector<std::string> phones = {"_"};
  const int num_words =
      options.min_words + static_cast<int>(rng->UniformInt(options.max_words - options.min_words + 1));
  for (int w = 0; w < num_words; ++w) {
    if (w > 0 && rng->Bernoulli(options.pause_probability)) phones.push_back("_");
    const double r = rng->Uniform();
    const int syllables = r < 0.35 ? 1 : (r < 0.75 ? 2 : 3);
    for (int s = 0; s < syllables; ++s) {
      double type = rng->Uniform();
      // No vowel-vowel hiatus: a V syllable after a vowel becomes CV.
      if (type >= 0.55 && type < 0.63 && IsVowelSymbol(phones.back())) type = 0.0;
      if (type < 0.55) {  // CV
        phones.push_back(Choose(kOnsets, rng));
        phones.push_back(Choose(kVowels, rng));
      } else if (type < 0.63) {  // V
        phones.push_back(Choose(kVowels, rng));
      } else if (type < 0.78) {  // CVC
        phones.push_back(Choose(kOnsets, rng));
        phones.push_back(Choose(kVowels, rng));
        phones.push_back(Choose(kCodas, rng));
      } else if (type < 0.88) {  // CCV: obstruent + liquid (no tl, dl)
        const std::string first = Choose(kClusterFirst, rng);
        phones.push_back(first);
        phones.push_back((first == "t" || first == "d" || rng->Bernoulli(0.6)) ? "R" : "l");
        phones.push_back(Choose(kVowels, rng));
      } else {  // CGV
        phones.push_back(Choose(kOnsets, rng));
        const std::string glide = Choose(kGlides, rng);
        phones.push_back(glide);
        if (glide == "H") {
          phones.push_back(rng->Bernoulli(0.7) ? "i" : "e");
        } else if (glide == "w") {
          const char* nuclei[] = {"a", "E", "e~"};
          phones.push_back(nuclei[rng->UniformInt(3)]);
        } else {
          std::string v;
          do {
            v = Choose(kVowels, rng);
          } while (v == "i");
          phones.push_back(v);
        }
      }
    }
  }
  phones.push_back("_");
  return phones;
}

GeneratorModels LoadGeneratorModels(const UtteranceOptions& options) {
  GeneratorModels models{SpeakerModel::FromFileOrDefault(options.speaker_file),
                         LagModel::FromFileOrDefault(options.phasing_file)};
  CheckGeneratorPhones(models.speaker, options.speaker_file.empty() ? "french_speaker.json" : options.speaker_file);
  return models;
}

void CheckGeneratorPhones(const SpeakerModel& speaker, const std::string& file) {
  std::vector<std::string> needed = {"_", "R", "l", "i", "e", "a", "E", "e~"};
  for (const Weighted& w : kOnsets) needed.push_back(w.symbol);
  for (const Weighted& w : kCodas) needed.push_back(w.symbol);
  for (const Weighted& w : kVowels) needed.push_back(w.symbol);
  for (const Weighted& w : kClusterFirst) needed.push_back(w.symbol);
  for (const Weighted& w : kGlides) needed.push_back(w.symbol);
  for (const std::string& p : needed) {
    if (!speaker.Find(p)) {
      throw Error(StrCat(file, ": /phones: missing phone ", Quote(p), " that the phone-string generator uses"));
    }
  }
  if (speaker.Phone("_").phone_class != PhoneClass::kSilence) {
    throw Error(StrCat(file, ": /phones: \"_\" must be of class \"silence\""));
  }
}

std::vector<double> RepairBoundaries(const std::vector<double>& boundaries, double min_gap) {
  const size_t n = boundaries.size();
  if (n <= 2) return boundaries;
  // c_i = b_i - i * gap must be non-decreasing; pool adjacent violators on
  // the free values 1..n-2, then clamp to the fixed ends.
  std::vector<double> c(n);
  for (size_t i = 0; i < n; ++i) c[i] = boundaries[i] - static_cast<double>(i) * min_gap;
  FACEWORK_CHECK_MSG(c[0] <= c[n - 1], "no room for ", n - 1, " segments of ", min_gap, " s");
  std::vector<std::pair<double, int>> blocks;  // (mean, count)
  for (size_t i = 1; i + 1 < n; ++i) {
    blocks.emplace_back(c[i], 1);
    while (blocks.size() >= 2 && blocks[blocks.size() - 2].first > blocks.back().first) {
      const auto [m2, n2] = blocks.back();
      blocks.pop_back();
      auto& [m1, n1] = blocks.back();
      m1 = (m1 * n1 + m2 * n2) / (n1 + n2);
      n1 += n2;
    }
  }
  std::vector<double> out(n);
  out[0] = boundaries[0];
  out[n - 1] = boundaries[n - 1];
  size_t i = 1;
  for (const auto& [mean, count] : blocks) {
    for (int k = 0; k < count; ++k, ++i) {
      const double ci = std::clamp(mean, c[0], c[n - 1]);
      out[i] = ci + static_cast<double>(i) * min_gap;
    }
  }
  return out;
}

UtteranceScript BuildUtterance(const std::vector<std::string>& phones, const SpeakerModel& speaker,
                               const LagModel& lags, uint64_t corpus_seed, uint64_t utterance_seed,
                               const std::string& id, double start_s,
                               const UtteranceOptions& options,
                               const std::optional<std::vector<double>>& durations_s) {
  options.Check();
  const size_t n = phones.size();
  if (n < 3) throw Error(StrCat("utterance ", Quote(id), ": expected at least silence, a phone and silence"));
  std::vector<const SpeakerPhone*> info;
  for (const std::string& p : phones) info.push_back(&speaker.Phone(p));
  if (info.front()->phone_class != PhoneClass::kSilence || info.back()->phone_class != PhoneClass::kSilence) {
    throw Error(StrCat("utterance ", Quote(id), ": expected the phone string to start and end with silence"));
  }
  if (durations_s && durations_s->size() != n) {
    throw Error(StrCat("utterance ", Quote(id), ": ", durations_s->size(), " durations for ", n, " phones"));
  }
  Rng rng(utterance_seed);
  // Physiology of the day: target scale and offset, dominance speed.
  SpeechVector scale{}, shift{};
  for (int k = 0; k < kNumSpeechParams; ++k) {
    scale[k] = 1.0 + options.target_scale_sd * rng.Normal();
    shift[k] = 0.5 * options.target_scale_sd * rng.Normal();
  }
  const double tau_scale = std::exp(options.tau_sd * rng.Normal());
  const double rate = std::exp(options.rate_sd * rng.Normal());
  // The last syllable: from the last vowel's onset consonants to the end.
  size_t final_syllable = n - 1;
  for (size_t i = n - 2; i > 0; --i) {
    if (IsVowel(info[i]->phone_class)) {
      final_syllable = i;
      while (final_syllable > 1 && !IsVowel(info[final_syllable - 1]->phone_class) &&
             info[final_syllable - 1]->phone_class != PhoneClass::kSilence) {
        --final_syllable;
      }
      break;
    }
  }
  UtteranceScript script;
  script.id = id;
  script.start_s = start_s;
  std::vector<double> acoustic = {start_s};
  for (size_t i = 0; i < n; ++i) {
    double d;
    if (durations_s) {
      d = (*durations_s)[i];
      if (!(d > 0)) throw Error(StrCat("utterance ", Quote(id), ": duration ", i, " must be > 0"));
    } else if (i == 0 || i + 1 == n) {
      d = rng.Uniform(0.40, 0.65);
    } else if (info[i]->phone_class == PhoneClass::kSilence) {
      d = rng.Uniform(0.12, 0.25);
    } else {
      d = info[i]->duration_ms / 1000.0 * rate * std::exp(options.duration_sd * rng.Normal());
      if (i >= final_syllable) d *= options.final_lengthening;
      d = std::max(d, 0.030);
    }
    // Acoustic boundaries on a 0.1 ms grid, like a hand-corrected label file.
    acoustic.push_back(std::round((acoustic.back() + d) * 1e4) / 1e4);
  }
  script.end_s = acoustic.back();
  // Gestural boundaries: acoustic + context lags + jitter, then repaired.
  std::vector<double> gestural = acoustic;
  for (size_t i = 1; i < n; ++i) {
    BoundaryTruth b;
    b.segment = static_cast<int>(i);
    b.context = Triphone(phones, i);
    b.acoustic_s = acoustic[i];
    double lag_ms;
    if (i == 1) {
      b.kind = "initial";
      lag_ms = lags.ContextLagMs(corpus_seed, "initial", b.context, lags.utterance_initial());
    } else if (i + 1 == n) {
      b.kind = "final";
      lag_ms = lags.ContextLagMs(corpus_seed, "final", Triphone(phones, i - 1), lags.utterance_final());
    } else {
      b.kind = "internal";
      lag_ms = lags.ContextLagMs(corpus_seed, "onset", b.context, lags.onset(info[i]->phone_class)) +
               lags.ContextLagMs(corpus_seed, "offset", Triphone(phones, i - 1),
                                 lags.offset(info[i - 1]->phone_class));
    }
    lag_ms += lags.occurrence_sd_ms() * rng.Normal();
    b.drawn_lag_ms = lag_ms;
    gestural[i] = acoustic[i] + lag_ms / 1000.0;
    script.boundaries.push_back(b);
  }
  const double min_gap = lags.min_gestural_ms() / 1000.0;
  if (script.end_s - start_s < static_cast<double>(n) * min_gap) {
    throw Error(StrCat("utterance ", Quote(id), ": ", n, " segments cannot each last the minimum gestural duration (",
                       lags.min_gestural_ms(), " ms) in ", script.end_s - start_s, " s"));
  }
  gestural = RepairBoundaries(gestural, min_gap);
  for (BoundaryTruth& b : script.boundaries) {
    b.gestural_s = gestural[b.segment];
    b.realised_lag_ms = (b.gestural_s - b.acoustic_s) * 1000.0;
  }
  for (size_t i = 0; i < n; ++i) {
    ScriptSegment s;
    s.phone = phones[i];
    s.phone_class = info[i]->phone_class;
    s.acoustic_start_s = acoustic[i];
    s.acoustic_end_s = acoustic[i + 1];
    s.gestural_start_s = gestural[i];
    s.gestural_end_s = gestural[i + 1];
    s.tau_s = speaker.TauSeconds(s.phone_class) * tau_scale;
    for (int k = 0; k < kNumSpeechParams; ++k) {
      s.target[k] = info[i]->target[k] * scale[k] + shift[k] + options.target_noise_sd * rng.Normal();
      s.weight[k] = info[i]->weight[k];
    }
    script.segments.push_back(s);
  }
  PlacePlateaus(&script.segments);
  return script;
}

SpeechVector UtteranceScript::SpeechAt(double t) const {
  SpeechVector out{};
  for (int k = 0; k < kNumSpeechParams; ++k) out[k] = facework::SpeechAt(segments, 0, segments.size() - 1, k, t);
  return out;
}

std::vector<std::string> UtteranceScript::Phones() const {
  std::vector<std::string> out;
  for (const ScriptSegment& s : segments) out.push_back(s.phone);
  return out;
}

}  // namespace facework
