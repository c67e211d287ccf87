#ifndef FACEWORK_SEGMENTATION_LOCATED_JSON_H_
#define FACEWORK_SEGMENTATION_LOCATED_JSON_H_

#include <cstdint>
#include <initializer_list>
#include <memory>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

namespace facework {

// A JSON value that remembers the line it starts on, so that a complaint
// about a label file's content can name file:line as the other label
// formats do ("a.json:12: expected end_s > start_s (0.5), got 0.4").
// (core/json_reader.h names JSON pointers instead; label files are edited by
// hand and in diffs, where lines help more.)
//
// The parser is strict RFC 8259: one value, optional white space around it,
// no comments, no trailing commas, strings of valid UTF-8 with \uXXXX escapes
// (surrogate pairs combined; a lone surrogate is an error), numbers in the
// JSON grammar that fit a finite double. Objects keep their members in
// document order; a duplicate key is an error. Nesting deeper than
// kMaxJsonDepth is an error (so hostile input cannot overflow the stack).
class LocatedJson {
 public:
  enum class Kind { kNull, kBool, kNumber, kString, kArray, kObject };

  // Parses text (UTF-8, an optional byte-order mark) or throws
  // facework::Error "<name_for_errors>:<line>: expected ..., got ...".
  static LocatedJson Parse(std::string_view text, const std::string& name_for_errors);

  Kind kind() const { return kind_; }
  int line() const { return line_; }
  // The name given to Parse() (for messages about this value).
  const std::string& file() const { return *file_; }

  // Object members: Member() throws if the key is missing; Find() returns
  // nullptr. Both throw if this is not an object.
  const LocatedJson& Member(const std::string& key) const;
  const LocatedJson* Find(const std::string& key) const;
  const std::vector<std::pair<std::string, LocatedJson>>& members() const;
  // Throws on any key not in allowed, naming the line of its value.
  void ExpectOnlyKeys(std::initializer_list<const char*> allowed) const;

  // Array elements; throws if this is not an array.
  const std::vector<LocatedJson>& elements() const;

  // Scalars; each throws if the value has another kind.
  const std::string& String() const;
  double Number() const;
  bool Bool() const;
  // A number that is a whole number in [lo, hi].
  int64_t Integer(int64_t lo, int64_t hi) const;

  // Throws facework::Error "<file>:<line>: expected <expected>, got <the
  // value, shortened>".
  [[noreturn]] void Fail(const std::string& expected) const;
  // A short description of the value for messages: 12, "abc", an array...
  std::string Describe() const;

 private:
  friend class LocatedJsonParser;
  void ExpectKind(Kind kind, const char* what) const;

  Kind kind_ = Kind::kNull;
  int line_ = 1;
  std::shared_ptr<const std::string> file_;
  bool bool_ = false;
  double number_ = 0;
  std::string string_;  // a string's value, or a number's text
  std::vector<LocatedJson> elements_;
  std::vector<std::pair<std::string, LocatedJson>> members_;
};

// Deepest nesting of arrays and objects LocatedJson::Parse() accepts.
inline constexpr int kMaxJsonDepth = 64;

// Formats text as a JSON string literal: '"' and '\' escaped, control
// characters as \n, \t... or \u00XX; other UTF-8 written as is.
std::string JsonQuote(std::string_view text);

}  // namespace facework

#endif  // FACEWORK_SEGMENTATION_LOCATED_JSON_H_
