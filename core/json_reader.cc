#include "core/json_reader.h"

#include <cctype>
#include <cmath>
#include <vector>

#include "core/atomic_file.h"
#include "core/error.h"
#include "core/strings.h"

namespace facework {
namespace {

// Escapes a key for a JSON pointer (RFC 6901).
std::string EscapePointerToken(const std::string& key) {
  std::string out;
  for (const char c : key) {
    if (c == '~') {
      out += "~0";
    } else if (c == '/') {
      out += "~1";
    } else {
      out += c;
    }
  }
  return out;
}

}  // namespace

nlohmann::json JsonValue::ParseFile(const std::filesystem::path& path) {
  return ParseText(ReadFile(path), path.string());
}

nlohmann::json JsonValue::ParseText(std::string_view text, const std::string& name) {
  try {
    return nlohmann::json::parse(text);
  } catch (const nlohmann::json::parse_error& e) {
    // Turn the byte offset into line:column.
    size_t line = 1, column = 1;
    for (size_t i = 0; i + 1 < e.byte && i < text.size(); ++i) {
      if (text[i] == '\n') {
        ++line;
        column = 1;
      } else {
        ++column;
      }
    }
    std::string what = e.what();
    const size_t pos = what.find("parse error");
    if (pos != std::string::npos) what = what.substr(pos);
    throw Error(StrCat(name, ":", line, ":", column, ": invalid JSON: ", what));
  }
}

std::string JsonValue::TypeName() const {
  switch (value_->type()) {
    case nlohmann::json::value_t::null: return "null";
    case nlohmann::json::value_t::object: return "an object";
    case nlohmann::json::value_t::array: return "an array";
    case nlohmann::json::value_t::string: return "a string";
    case nlohmann::json::value_t::boolean: return "a boolean";
    case nlohmann::json::value_t::number_integer:
    case nlohmann::json::value_t::number_unsigned:
    case nlohmann::json::value_t::number_float: return "a number";
    default: return "an unsupported value";
  }
}

std::string JsonValue::Got() const {
  std::string text = value_->dump();
  if (text.size() > 40) text = text.substr(0, 37) + "...";
  if (value_->is_object() || value_->is_array()) return StrCat("got ", TypeName());
  return StrCat("got ", text);
}

void JsonValue::Fail(const std::string& what) const {
  throw Error(StrCat(file_, ": ", pointer_.empty() ? "/" : pointer_, ": ", what));
}

JsonValue JsonValue::Member(const std::string& key) const {
  if (!value_->is_object()) Fail(StrCat("expected an object, ", Got()));
  const auto it = value_->find(key);
  if (it == value_->end()) Fail(StrCat("missing required field \"", key, "\""));
  return JsonValue(*it, file_, pointer_ + "/" + EscapePointerToken(key));
}

std::optional<JsonValue> JsonValue::FindMember(const std::string& key) const {
  if (!value_->is_object()) Fail(StrCat("expected an object, ", Got()));
  const auto it = value_->find(key);
  if (it == value_->end()) return std::nullopt;
  return JsonValue(*it, file_, pointer_ + "/" + EscapePointerToken(key));
}

bool JsonValue::HasMember(const std::string& key) const {
  return value_->is_object() && value_->contains(key);
}

void JsonValue::ExpectOnlyKeys(std::initializer_list<const char*> allowed) const {
  if (!value_->is_object()) Fail(StrCat("expected an object, ", Got()));
  for (auto it = value_->begin(); it != value_->end(); ++it) {
    bool known = false;
    for (const char* key : allowed) known = known || it.key() == key;
    if (!known) {
      std::vector<std::string> names(allowed.begin(), allowed.end());
      Fail(StrCat("unknown field \"", it.key(), "\" (expected one of: ", Join(names, ", "), ")"));
    }
  }
}

size_t JsonValue::ArraySize() const {
  if (!value_->is_array()) Fail(StrCat("expected an array, ", Got()));
  return value_->size();
}

JsonValue JsonValue::Element(size_t index) const {
  if (!value_->is_array()) Fail(StrCat("expected an array, ", Got()));
  if (index >= value_->size()) Fail(StrCat("expected at least ", index + 1, " elements"));
  return JsonValue((*value_)[index], file_, StrCat(pointer_, "/", index));
}

std::vector<std::string> JsonValue::Keys() const {
  if (!value_->is_object()) Fail(StrCat("expected an object, ", Got()));
  std::vector<std::string> keys;
  for (auto it = value_->begin(); it != value_->end(); ++it) keys.push_back(it.key());
  return keys;
}

std::string JsonValue::String() const {
  if (!value_->is_string()) Fail(StrCat("expected a string, ", Got()));
  return value_->get<std::string>();
}

std::string JsonValue::Identifier() const {
  const std::string s = String();
  bool ok = !s.empty() && s.size() <= 64;
  for (const char c : s) {
    ok = ok && (std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '-' || c == '.');
  }
  if (!ok) {
    Fail(StrCat("expected an identifier of 1-64 letters, digits, '_', '-' or '.', ", Got()));
  }
  return s;
}

double JsonValue::Number() const {
  if (!value_->is_number()) Fail(StrCat("expected a number, ", Got()));
  const double x = value_->get<double>();
  if (!std::isfinite(x)) Fail(StrCat("expected a finite number, ", Got()));
  return x;
}

double JsonValue::NumberInRange(double lo, double hi) const {
  const double x = Number();
  if (x < lo || x > hi) Fail(StrCat("expected a number in [", lo, ", ", hi, "], ", Got()));
  return x;
}

double JsonValue::PositiveNumber() const {
  if (!value_->is_number()) Fail(StrCat("expected a number > 0, ", Got()));
  const double x = value_->get<double>();
  if (!std::isfinite(x) || x <= 0) Fail(StrCat("expected a number > 0, ", Got()));
  return x;
}

int64_t JsonValue::Integer() const {
  if (!value_->is_number_integer()) Fail(StrCat("expected an integer, ", Got()));
  return value_->get<int64_t>();
}

int64_t JsonValue::IntegerInRange(int64_t lo, int64_t hi) const {
  if (!value_->is_number_integer()) {
    Fail(StrCat("expected an integer in [", lo, ", ", hi, "], ", Got()));
  }
  const int64_t x = value_->get<int64_t>();
  if (x < lo || x > hi) Fail(StrCat("expected an integer in [", lo, ", ", hi, "], ", Got()));
  return x;
}

bool JsonValue::Bool() const {
  if (!value_->is_boolean()) Fail(StrCat("expected true or false, ", Got()));
  return value_->get<bool>();
}

}  // namespace facework
