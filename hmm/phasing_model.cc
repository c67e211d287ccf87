#include "hmm/phasing_model.h"

#include <algorithm>
#include <cmath>
#include <nlohmann/json.hpp>
#include <utility>

#include "core/atomic_file.h"
#include "core/error.h"
#include "core/json_reader.h"
#include "core/strings.h"
#include "hmm/synthesis.h"

namespace facework {
namespace {

constexpr const char* kFormat = "facework-phasing-model";
constexpr int kFormatVersion = 1;
constexpr const char* kNoClass = "?";

void Add(double delay_ms, PhasingModel::Statistics* s) {
  ++s->count;
  s->sum_ms += delay_ms;
  s->sum_squares_ms2 += delay_ms * delay_ms;
}

// (n m + k parent) / (n + k), the parent itself for n = 0.
double Shrink(const PhasingModel::Statistics& s, double k, double parent) {
  const double n = static_cast<double>(s.count);
  if (n + k <= 0) return parent;
  return (s.sum_ms + k * parent) / (n + k);
}

UtterancePosition ParsePosition(const JsonValue& value) {
  const std::string name = value.String();
  if (name == "initial") return UtterancePosition::kInitial;
  if (name == "internal") return UtterancePosition::kInternal;
  if (name == "final") return UtterancePosition::kFinal;
  throw Error(StrCat(value.file(), ": ", value.pointer(), ": expected \"initial\", \"internal\" or \"final\", got ",
                     Quote(name)));
}

}  // namespace

UtterancePosition OnsetPosition(int64_t k, int64_t num_segments) {
  if (k == 1) return UtterancePosition::kInitial;
  if (num_segments > 1 && k == num_segments - 1) return UtterancePosition::kFinal;
  return UtterancePosition::kInternal;
}

std::string_view PositionName(UtterancePosition position) {
  switch (position) {
    case UtterancePosition::kInitial:
      return "initial";
    case UtterancePosition::kFinal:
      return "final";
    case UtterancePosition::kInternal:
      break;
  }
  return "internal";
}

std::vector<PhasingObservation> OnsetDelays(const std::string& utterance_id,
                                            const std::vector<LabelledSegment>& acoustic,
                                            const std::vector<LabelledSegment>& aligned, double frame_period_s) {
  if (!(frame_period_s > 0)) throw Error(StrCat(utterance_id, ": frame period must be > 0, got ", frame_period_s));
  if (acoustic.size() != aligned.size()) {
    throw Error(StrCat(utterance_id, ": ", acoustic.size(), " acoustic segments but ", aligned.size(), " aligned ones"));
  }
  std::vector<PhasingObservation> out;
  const int64_t n = static_cast<int64_t>(acoustic.size());
  for (int64_t k = 1; k < n; ++k) {
    const LabelledSegment& a = acoustic[static_cast<size_t>(k)];
    const LabelledSegment& g = aligned[static_cast<size_t>(k)];
    if (a.label != g.label) {
      throw Error(StrCat(utterance_id, ": segment ", k, " is ", Quote(a.label), " acoustically but ", Quote(g.label),
                         " aligned"));
    }
    out.push_back({a.label, OnsetPosition(k, n),
                   1e3 * frame_period_s * static_cast<double>(g.begin_frame - a.begin_frame)});
  }
  return out;
}

void PhasingModelOptions::Check() const {
  if (!(shrinkage >= 0) || !std::isfinite(shrinkage)) {
    throw Error(StrCat("PhasingModelOptions: shrinkage must be finite and >= 0, got ", shrinkage));
  }
}

std::string PhasingModel::ClassOf(const std::string& phone) const {
  const auto it = phone_classes_.find(phone);
  return it == phone_classes_.end() ? std::string(kNoClass) : it->second;
}

PhasingModel PhasingModel::Estimate(const std::vector<PhasingObservation>& observations,
                                    const PhoneClassMap& classes, const PhasingModelOptions& options) {
  options.Check();
  PhasingModel model;
  model.options_ = options;
  model.phone_classes_ = classes;
  for (const PhasingObservation& o : observations) {
    if (!std::isfinite(o.delay_ms)) throw Error(StrCat("phasing model: delay of ", Quote(o.model), " is not finite"));
    const std::string phone = CentralPhone(o.model);
    Add(o.delay_ms, &model.triphones_[{o.position, o.model}]);
    Add(o.delay_ms, &model.phones_[{o.position, phone}]);
    Add(o.delay_ms, &model.class_table_[{o.position, model.ClassOf(phone)}]);
    Add(o.delay_ms, &model.positions_[{o.position, ""}]);
  }
  return model;
}

PhasingLag PhasingModel::Lag(const std::string& model_name, UtterancePosition position) const {
  const double k = options_.shrinkage;
  PhasingLag lag{0.0, "none", 0};
  const auto pos = positions_.find({position, ""});
  if (pos == positions_.end()) return lag;
  lag = {pos->second.mean_ms(), "position", pos->second.count};
  const std::string phone = CentralPhone(model_name);
  const auto cls = class_table_.find({position, ClassOf(phone)});
  if (cls == class_table_.end()) return lag;
  lag = {Shrink(cls->second, k, lag.lag_ms), "class", cls->second.count};
  const auto ph = phones_.find({position, phone});
  if (ph == phones_.end()) return lag;
  lag = {Shrink(ph->second, k, lag.lag_ms), "phone", ph->second.count};
  const auto tri = triphones_.find({position, model_name});
  if (tri == triphones_.end() || model_name == phone) return lag;
  return {Shrink(tri->second, k, lag.lag_ms), "triphone", tri->second.count};
}

std::vector<double> PhasingModel::OnsetLagsMs(const std::vector<std::string>& labels) const {
  std::vector<double> lags;
  const int64_t n = static_cast<int64_t>(labels.size());
  for (int64_t k = 1; k < n; ++k) lags.push_back(LagMs(labels[static_cast<size_t>(k)], OnsetPosition(k, n)));
  return lags;
}

std::string PhasingModel::ToJson() const {
  nlohmann::json json;
  json["format"] = kFormat;
  json["format_version"] = kFormatVersion;
  json["shrinkage"] = options_.shrinkage;
  nlohmann::json classes = nlohmann::json::object();
  for (const auto& [phone, name] : phone_classes_) classes[phone] = name;
  json["phone_classes"] = classes;
  for (const auto& [key, table] : {std::pair<const char*, const Table*>{"triphones", &triphones_},
                                   {"phones", &phones_},
                                   {"classes", &class_table_},
                                   {"positions", &positions_}}) {
    nlohmann::json rows = nlohmann::json::array();
    for (const auto& [context, s] : *table) {
      rows.push_back({{"position", std::string(PositionName(context.first))},
                      {"name", context.second},
                      {"count", s.count},
                      {"sum_ms", s.sum_ms},
                      {"sum_squares_ms2", s.sum_squares_ms2}});
    }
    json[key] = rows;
  }
  return json.dump(1) + "\n";
}

PhasingModel PhasingModel::FromJson(std::string_view text, const std::string& name_for_errors) {
  const nlohmann::json json = JsonValue::ParseText(text, name_for_errors);
  const JsonValue root(json, name_for_errors, "");
  if (root.Member("format").String() != kFormat) {
    throw Error(StrCat(name_for_errors, ": expected \"format\": \"", kFormat, "\""));
  }
  root.Member("format_version").IntegerInRange(kFormatVersion, kFormatVersion);
  root.ExpectOnlyKeys(
      {"format", "format_version", "shrinkage", "phone_classes", "triphones", "phones", "classes", "positions"});
  PhasingModel model;
  model.options_.shrinkage = root.Member("shrinkage").NumberInRange(0, 1e300);
  const JsonValue classes = root.Member("phone_classes");
  for (const std::string& phone : classes.Keys()) model.phone_classes_[phone] = classes.Member(phone).String();
  for (const auto& [key, table] : {std::pair<const char*, Table*>{"triphones", &model.triphones_},
                                   {"phones", &model.phones_},
                                   {"classes", &model.class_table_},
                                   {"positions", &model.positions_}}) {
    const JsonValue rows = root.Member(key);
    for (size_t i = 0; i < rows.ArraySize(); ++i) {
      const JsonValue row = rows.Element(i);
      row.ExpectOnlyKeys({"position", "name", "count", "sum_ms", "sum_squares_ms2"});
      Statistics s;
      s.count = row.Member("count").IntegerInRange(1, int64_t{1} << 52);
      s.sum_ms = row.Member("sum_ms").Number();
      s.sum_squares_ms2 = row.Member("sum_squares_ms2").NumberInRange(0, 1e300);
      const auto inserted = table->emplace(std::make_pair(ParsePosition(row.Member("position")),
                                                          row.Member("name").String()), s);
      if (!inserted.second) {
        throw Error(StrCat(name_for_errors, ": ", row.pointer(), ": context listed twice"));
      }
    }
  }
  return model;
}

void PhasingModel::Save(const std::filesystem::path& path) const { WriteFileAtomically(path, ToJson()); }

PhasingModel PhasingModel::Load(const std::filesystem::path& path) { return FromJson(ReadFile(path), path.string()); }

bool PhasingModel::operator==(const PhasingModel& other) const {
  return options_.shrinkage == other.options_.shrinkage && phone_classes_ == other.phone_classes_ &&
         triphones_ == other.triphones_ && phones_ == other.phones_ && class_table_ == other.class_table_ &&
         positions_ == other.positions_;
}

std::vector<LabelledSegment> PredictGesturalSegments(const std::string& utterance_id,
                                                     const std::vector<LabelledSegment>& acoustic,
                                                     const std::vector<double>& lags_ms, double frame_period_s,
                                                     int min_segment_frames) {
  const size_t n = acoustic.size();
  if (n == 0) throw Error(StrCat(utterance_id, ": no segments"));
  if (!(frame_period_s > 0)) throw Error(StrCat(utterance_id, ": frame period must be > 0, got ", frame_period_s));
  if (!lags_ms.empty() && lags_ms.size() + 1 != n) {
    throw Error(StrCat(utterance_id, ": ", lags_ms.size(), " lags for ", n, " segments (expected ", n - 1, ")"));
  }
  if (acoustic.front().begin_frame != 0) throw Error(StrCat(utterance_id, ": the first segment must begin at frame 0"));
  for (size_t k = 1; k < n; ++k) {
    if (acoustic[k].begin_frame != acoustic[k - 1].end_frame || acoustic[k].end_frame < acoustic[k].begin_frame) {
      throw Error(StrCat(utterance_id, ": segments do not tile the utterance at segment ", k));
    }
  }
  const int64_t num_frames = acoustic.back().end_frame;
  const int64_t needed = static_cast<int64_t>(n) * min_segment_frames;
  if (num_frames < needed) {
    throw Error(StrCat(utterance_id, ": too short: ", num_frames, " frames for ", n, " segments of >= ",
                       min_segment_frames, " frames (", needed, " needed)"));
  }
  // Work in frames: RepairBoundaries() is unit-free.
  std::vector<double> boundaries(n + 1), lags(n + 1, 0.0);
  for (size_t k = 0; k < n; ++k) boundaries[k] = static_cast<double>(acoustic[k].begin_frame);
  boundaries[n] = static_cast<double>(num_frames);
  for (size_t k = 1; k < n && !lags_ms.empty(); ++k) lags[k] = lags_ms[k - 1] * 1e-3 / frame_period_s;
  BoundaryRepairOptions repair;
  repair.min_segment_s = min_segment_frames;
  repair.keep_ends = true;
  const std::vector<double> repaired = RepairBoundaries(boundaries, lags, repair);
  // Rounding keeps the spacing up to floating-point ties; the two passes
  // make the minimum exact whatever the last bit of the repaired values.
  std::vector<int64_t> frames(n + 1);
  frames[0] = 0;
  frames[n] = num_frames;
  for (size_t k = 1; k < n; ++k) {
    frames[k] = std::max<int64_t>(std::llround(repaired[k]), frames[k - 1] + min_segment_frames);
  }
  for (size_t k = n - 1; k >= 1; --k) frames[k] = std::min<int64_t>(frames[k], frames[k + 1] - min_segment_frames);
  std::vector<LabelledSegment> out = acoustic;
  for (size_t k = 0; k < n; ++k) {
    out[k].begin_frame = frames[k];
    out[k].end_frame = frames[k + 1];
  }
  return out;
}

}  // namespace facework
