#include "samples/speaker_model.h"

#include <set>

#include <nlohmann/json.hpp>

#include "core/atomic_file.h"
#include "core/error.h"
#include "core/json_reader.h"
#include "samples/embedded_data.h"

namespace facework {
namespace {

constexpr const char* kClassNames[kNumPhoneClasses] = {
    "silence",  "unrounded_vowel", "rounded_vowel", "semivowel",
    "bilabial", "alveolar",        "labiodental",   "other_consonant"};

PhoneClass ReadClass(const JsonValue& value) {
  const std::optional<PhoneClass> c = ParsePhoneClass(value.String());
  if (!c) {
    value.Fail(StrCat("expected a phone class (", Join(std::vector<std::string>(kClassNames, kClassNames + kNumPhoneClasses), ", "),
                      "), ", value.Got()));
  }
  return *c;
}

SpeechVector ReadVector(const JsonValue& value, double lo, double hi) {
  if (value.ArraySize() != kNumSpeechParams) {
    value.Fail(StrCat("expected ", kNumSpeechParams, " numbers, ", value.Got()));
  }
  SpeechVector v{};
  for (int k = 0; k < kNumSpeechParams; ++k) v[k] = value.Element(k).NumberInRange(lo, hi);
  return v;
}

}  // namespace

const char* PhoneClassName(PhoneClass c) { return kClassNames[static_cast<int>(c)]; }

std::optional<PhoneClass> ParsePhoneClass(std::string_view name) {
  for (int i = 0; i < kNumPhoneClasses; ++i) {
    if (name == kClassNames[i]) return static_cast<PhoneClass>(i);
  }
  return std::nullopt;
}

SpeakerModel SpeakerModel::Default() {
  return Parse(EmbeddedFile("french_speaker.json"), "french_speaker.json");
}

SpeakerModel SpeakerModel::Parse(std::string_view json_text, const std::string& name) {
  const nlohmann::json json = JsonValue::ParseText(json_text, name);
  const JsonValue root(json, name, "");
  root.ExpectOnlyKeys({"format", "format_version", "comment", "parameters", "classes",
                       "class_tau_ms", "phones"});
  if (root.Member("format").String() != "facework-virtual-speaker") {
    root.Member("format").Fail(StrCat("expected \"facework-virtual-speaker\", ", root.Member("format").Got()));
  }
  root.Member("format_version").IntegerInRange(1, 1);
  const JsonValue params = root.Member("parameters");
  const std::vector<std::string> expected = SpeechParamNames();
  if (params.ArraySize() != expected.size()) params.Fail(StrCat("expected ", Join(expected, ", ")));
  for (size_t k = 0; k < expected.size(); ++k) {
    if (params.Element(k).String() != expected[k]) {
      params.Element(k).Fail(StrCat("expected \"", expected[k], "\", ", params.Element(k).Got()));
    }
  }
  SpeakerModel model;
  const JsonValue taus = root.Member("class_tau_ms");
  for (int c = 0; c < kNumPhoneClasses; ++c) {
    model.tau_s_[c] = taus.Member(kClassNames[c]).NumberInRange(1, 1000) / 1000.0;
  }
  const JsonValue phones = root.Member("phones");
  std::set<std::string> symbols;
  bool has_silence = false;
  for (size_t i = 0; i < phones.ArraySize(); ++i) {
    const JsonValue p = phones.Element(i);
    p.ExpectOnlyKeys({"symbol", "class", "duration_ms", "target", "weight"});
    SpeakerPhone phone;
    phone.symbol = p.Member("symbol").String();
    if (phone.symbol.empty() || phone.symbol.find_first_of(" \t\n\"") != std::string::npos) {
      p.Member("symbol").Fail(StrCat("expected a phone symbol without spaces or quotes, ", p.Member("symbol").Got()));
    }
    if (!symbols.insert(phone.symbol).second) {
      p.Member("symbol").Fail(StrCat("duplicate phone ", Quote(phone.symbol)));
    }
    phone.phone_class = ReadClass(p.Member("class"));
    has_silence = has_silence || phone.phone_class == PhoneClass::kSilence;
    phone.duration_ms = p.Member("duration_ms").NumberInRange(10, 2000);
    phone.target = ReadVector(p.Member("target"), -5, 5);
    phone.weight = ReadVector(p.Member("weight"), 1e-3, 1);
    model.phones_.push_back(phone);
  }
  if (!has_silence) phones.Fail("expected a phone of class \"silence\"");
  return model;
}

SpeakerModel SpeakerModel::FromFileOrDefault(const std::string& path) {
  return path.empty() ? Default() : Parse(ReadFile(path), path);
}

const SpeakerPhone* SpeakerModel::Find(std::string_view symbol) const {
  for (const SpeakerPhone& p : phones_) {
    if (p.symbol == symbol) return &p;
  }
  return nullptr;
}

const SpeakerPhone& SpeakerModel::Phone(std::string_view symbol) const {
  const SpeakerPhone* p = Find(symbol);
  if (!p) throw Error(StrCat("virtual speaker: unknown phone ", Quote(symbol)));
  return *p;
}

}  // namespace facework
