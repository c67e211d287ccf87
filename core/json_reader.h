#ifndef FACEWORK_CORE_JSON_READER_H_
#define FACEWORK_CORE_JSON_READER_H_

#include <cstdint>
#include <filesystem>
#include <initializer_list>
#include <optional>
#include <string>
#include <string_view>

#include <nlohmann/json.hpp>

namespace facework {

// A read-only view of one value inside a parsed JSON document that knows where
// it is, so that every complaint names the file and the JSON pointer:
//   session.json: /cameras/1/fps: expected a number > 0, got 0
// All accessors throw facework::Error with such a message on a missing field,
// a wrong type or an out-of-range number.
class JsonValue {
 public:
  JsonValue(const nlohmann::json& value, std::string file, std::string pointer)
      : value_(&value), file_(std::move(file)), pointer_(std::move(pointer)) {}

  // Parses a file; a syntax error names the line and column.
  static nlohmann::json ParseFile(const std::filesystem::path& path);
  // Parses text held in memory; name_for_errors stands for the file name.
  static nlohmann::json ParseText(std::string_view text, const std::string& name_for_errors);

  const nlohmann::json& raw() const { return *value_; }
  const std::string& pointer() const { return pointer_; }
  const std::string& file() const { return file_; }

  // Object access. Member() requires the key; FindMember() allows it absent.
  JsonValue Member(const std::string& key) const;
  std::optional<JsonValue> FindMember(const std::string& key) const;
  bool HasMember(const std::string& key) const;
  // Fails on any key not in `allowed`, so that a typo is not silently ignored.
  void ExpectOnlyKeys(std::initializer_list<const char*> allowed) const;

  // Array access.
  size_t ArraySize() const;
  JsonValue Element(size_t index) const;
  // Object iteration helpers: the keys in document order.
  std::vector<std::string> Keys() const;

  // Scalars.
  std::string String() const;
  // A non-empty string of letters, digits, '_', '-' and '.' (for ids).
  std::string Identifier() const;
  double Number() const;
  double NumberInRange(double lo, double hi) const;  // lo <= x <= hi
  double PositiveNumber() const;                     // x > 0, finite
  int64_t Integer() const;
  int64_t IntegerInRange(int64_t lo, int64_t hi) const;
  bool Bool() const;

  // Throws facework::Error "<file>: <pointer>: <what>".
  [[noreturn]] void Fail(const std::string& what) const;
  // "got <json>" for messages, shortened.
  std::string Got() const;

 private:
  std::string TypeName() const;
  const nlohmann::json* value_;
  std::string file_;
  std::string pointer_;
};

}  // namespace facework

#endif  // FACEWORK_CORE_JSON_READER_H_
