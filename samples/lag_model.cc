#include "samples/lag_model.h"

#include <algorithm>

#include "core/atomic_file.h"
#include "core/error.h"
#include "core/json_reader.h"
#include "samples/embedded_data.h"

namespace facework {
namespace {

LagDistribution ReadDistribution(const JsonValue& value) {
  value.ExpectOnlyKeys({"mean", "sd", "min", "max"});
  LagDistribution d;
  d.mean_ms = value.Member("mean").NumberInRange(-1000, 1000);
  d.sd_ms = value.Member("sd").NumberInRange(0, 1000);
  d.min_ms = value.Member("min").NumberInRange(-1000, 1000);
  d.max_ms = value.Member("max").NumberInRange(-1000, 1000);
  if (d.min_ms > d.max_ms) value.Member("max").Fail(StrCat("expected max >= min (", d.min_ms, ")"));
  if (d.mean_ms < d.min_ms || d.mean_ms > d.max_ms) {
    value.Member("mean").Fail(StrCat("expected the mean inside [min, max] = [", d.min_ms, ", ",
                                     d.max_ms, "]"));
  }
  return d;
}

}  // namespace

double LagDistribution::Draw(Rng* rng) const {
  for (int i = 0; i < 100; ++i) {
    const double x = rng->Normal(mean_ms, sd_ms);
    if (x >= min_ms && x <= max_ms) return x;
  }
  return std::clamp(rng->Normal(mean_ms, sd_ms), min_ms, max_ms);
}

uint64_t HashString(std::string_view text) {
  uint64_t h = 0xcbf29ce484222325ULL;
  for (const char c : text) {
    h ^= static_cast<unsigned char>(c);
    h *= 0x100000001b3ULL;
  }
  return h;
}

LagModel LagModel::Default() { return Parse(EmbeddedFile("phasing.json"), "phasing.json"); }

LagModel LagModel::Parse(std::string_view json_text, const std::string& name) {
  const nlohmann::json json = JsonValue::ParseText(json_text, name);
  const JsonValue root(json, name, "");
  root.ExpectOnlyKeys({"format", "format_version", "comment", "onset", "offset",
                       "utterance_initial", "utterance_final", "occurrence_sd",
                       "min_gestural_ms"});
  if (root.Member("format").String() != "facework-phasing-lags") {
    root.Member("format").Fail(StrCat("expected \"facework-phasing-lags\", ", root.Member("format").Got()));
  }
  root.Member("format_version").IntegerInRange(1, 1);
  LagModel model;
  for (int c = 0; c < kNumPhoneClasses; ++c) {
    const char* cls = PhoneClassName(static_cast<PhoneClass>(c));
    model.onset_[c] = ReadDistribution(root.Member("onset").Member(cls));
    model.offset_[c] = ReadDistribution(root.Member("offset").Member(cls));
  }
  model.initial_ = ReadDistribution(root.Member("utterance_initial"));
  model.final_ = ReadDistribution(root.Member("utterance_final"));
  model.occurrence_sd_ms_ = root.Member("occurrence_sd").NumberInRange(0, 100);
  model.min_gestural_ms_ = root.Member("min_gestural_ms").NumberInRange(1, 200);
  return model;
}

LagModel LagModel::FromFileOrDefault(const std::string& path) {
  return path.empty() ? Default() : Parse(ReadFile(path), path);
}

double LagModel::ContextLagMs(uint64_t seed, std::string_view kind, std::string_view context,
                              const LagDistribution& distribution) const {
  Rng rng(DeriveSeed(seed, HashString(kind), HashString(context)));
  return distribution.Draw(&rng);
}

}  // namespace facework
