#include "segmentation/located_json.h"

#include <charconv>
#include <cmath>
#include <cstdio>

#include "core/error.h"
#include "core/strings.h"
#include "segmentation/text_decoding.h"

namespace facework {

class LocatedJsonParser {
 public:
  LocatedJsonParser(std::string_view text, std::shared_ptr<const std::string> name)
      : text_(text), name_(std::move(name)) {}

  LocatedJson ParseDocument() {
    SkipSpace();
    LocatedJson value = ParseValue(0);
    SkipSpace();
    if (pos_ < text_.size()) Fail("end of file after the JSON value", Here());
    return value;
  }

 private:
  [[noreturn]] void Fail(const std::string& expected, const std::string& got) const {
    throw Error(StrCat(*name_, ":", line_, ": expected ", expected, ", got ", got));
  }

  std::string Here() const {
    if (pos_ >= text_.size()) return "end of file";
    const char c = text_[pos_];
    if (c == '\n') return "end of line";
    return Quote(text_.substr(pos_, 1));
  }

  void SkipSpace() {
    while (pos_ < text_.size()) {
      const char c = text_[pos_];
      if (c == '\n') {
        ++line_;
      } else if (c != ' ' && c != '\t' && c != '\r') {
        return;
      }
      ++pos_;
    }
  }

  LocatedJson Make(LocatedJson::Kind kind, int line) const {
    LocatedJson value;
    value.kind_ = kind;
    value.line_ = line;
    value.file_ = name_;
    return value;
  }

  LocatedJson ParseValue(int depth) {
    if (pos_ >= text_.size()) Fail("a JSON value", "end of file");
    const char c = text_[pos_];
    const int line = line_;
    if (c == '{' || c == '[') {
      if (depth >= kMaxJsonDepth) Fail(StrCat("at most ", kMaxJsonDepth, " nested arrays and objects"), "more");
      return c == '{' ? ParseObject(depth + 1) : ParseArray(depth + 1);
    }
    if (c == '"') {
      LocatedJson value = Make(LocatedJson::Kind::kString, line);
      value.string_ = ParseString();
      return value;
    }
    if (c == '-' || (c >= '0' && c <= '9')) return ParseNumber();
    for (const std::string_view word : {"true", "false", "null"}) {
      if (text_.substr(pos_, word.size()) == word) {
        pos_ += word.size();
        LocatedJson value = Make(word == "null" ? LocatedJson::Kind::kNull : LocatedJson::Kind::kBool, line);
        value.bool_ = word == "true";
        return value;
      }
    }
    Fail("a JSON value (an object, array, string, number, true, false or null)", Here());
  }

  LocatedJson ParseObject(int depth) {
    LocatedJson value = Make(LocatedJson::Kind::kObject, line_);
    ++pos_;  // '{'
    SkipSpace();
    if (pos_ < text_.size() && text_[pos_] == '}') {
      ++pos_;
      return value;
    }
    while (true) {
      SkipSpace();
      if (pos_ >= text_.size() || text_[pos_] != '"') Fail("a member name in double quotes", Here());
      const int key_line = line_;
      std::string key = ParseString();
      for (const auto& member : value.members_) {
        if (member.first == key) {
          throw Error(StrCat(*name_, ":", key_line, ": expected each member name once in an object, got ", Quote(key),
                             " again"));
        }
      }
      SkipSpace();
      if (pos_ >= text_.size() || text_[pos_] != ':') Fail(StrCat("':' after the member name ", Quote(key)), Here());
      ++pos_;
      SkipSpace();
      LocatedJson member = ParseValue(depth);
      value.members_.emplace_back(std::move(key), std::move(member));
      SkipSpace();
      if (pos_ < text_.size() && text_[pos_] == ',') {
        ++pos_;
        continue;
      }
      if (pos_ < text_.size() && text_[pos_] == '}') {
        ++pos_;
        return value;
      }
      Fail("',' or '}' in an object", Here());
    }
  }

  LocatedJson ParseArray(int depth) {
    LocatedJson value = Make(LocatedJson::Kind::kArray, line_);
    ++pos_;  // '['
    SkipSpace();
    if (pos_ < text_.size() && text_[pos_] == ']') {
      ++pos_;
      return value;
    }
    while (true) {
      SkipSpace();
      value.elements_.push_back(ParseValue(depth));
      SkipSpace();
      if (pos_ < text_.size() && text_[pos_] == ',') {
        ++pos_;
        continue;
      }
      if (pos_ < text_.size() && text_[pos_] == ']') {
        ++pos_;
        return value;
      }
      Fail("',' or ']' in an array", Here());
    }
  }

  uint32_t Hex4() {
    if (pos_ + 4 > text_.size()) Fail("4 hexadecimal digits after \\u", "end of file");
    uint32_t value = 0;
    for (int i = 0; i < 4; ++i) {
      const char c = text_[pos_ + static_cast<size_t>(i)];
      value <<= 4;
      if (c >= '0' && c <= '9') {
        value |= static_cast<uint32_t>(c - '0');
      } else if (c >= 'a' && c <= 'f') {
        value |= static_cast<uint32_t>(c - 'a' + 10);
      } else if (c >= 'A' && c <= 'F') {
        value |= static_cast<uint32_t>(c - 'A' + 10);
      } else {
        Fail("4 hexadecimal digits after \\u", Quote(text_.substr(pos_, 4)));
      }
    }
    pos_ += 4;
    return value;
  }

  static void AppendUtf8(uint32_t c, std::string* out) {
    if (c < 0x80) {
      out->push_back(static_cast<char>(c));
    } else if (c < 0x800) {
      out->push_back(static_cast<char>(0xC0 | (c >> 6)));
      out->push_back(static_cast<char>(0x80 | (c & 0x3F)));
    } else if (c < 0x10000) {
      out->push_back(static_cast<char>(0xE0 | (c >> 12)));
      out->push_back(static_cast<char>(0x80 | ((c >> 6) & 0x3F)));
      out->push_back(static_cast<char>(0x80 | (c & 0x3F)));
    } else {
      out->push_back(static_cast<char>(0xF0 | (c >> 18)));
      out->push_back(static_cast<char>(0x80 | ((c >> 12) & 0x3F)));
      out->push_back(static_cast<char>(0x80 | ((c >> 6) & 0x3F)));
      out->push_back(static_cast<char>(0x80 | (c & 0x3F)));
    }
  }

  std::string ParseString() {
    ++pos_;  // opening '"'
    std::string out;
    while (true) {
      if (pos_ >= text_.size()) Fail("a closing '\"' for the string", "end of file");
      const char c = text_[pos_];
      if (c == '"') {
        ++pos_;
        break;
      }
      if (static_cast<unsigned char>(c) < 0x20) {
        Fail("a string without raw control characters (write \\n, \\t, ...)",
             c == '\n' ? std::string("end of line") : StrCat("byte ", static_cast<int>(c)));
      }
      if (c != '\\') {
        out.push_back(c);
        ++pos_;
        continue;
      }
      if (++pos_ >= text_.size()) Fail("an escape after '\\'", "end of file");
      const char e = text_[pos_++];
      switch (e) {
        case '"':
        case '\\':
        case '/':
          out.push_back(e);
          break;
        case 'b':
          out.push_back('\b');
          break;
        case 'f':
          out.push_back('\f');
          break;
        case 'n':
          out.push_back('\n');
          break;
        case 'r':
          out.push_back('\r');
          break;
        case 't':
          out.push_back('\t');
          break;
        case 'u': {
          uint32_t code = Hex4();
          if (code >= 0xDC00 && code <= 0xDFFF) Fail("a high surrogate before a low one", "a lone low surrogate");
          if (code >= 0xD800 && code <= 0xDBFF) {
            if (text_.substr(pos_, 2) != "\\u") Fail("a \\u low surrogate after a high one", Here());
            pos_ += 2;
            const uint32_t low = Hex4();
            if (low < 0xDC00 || low > 0xDFFF) Fail("a low surrogate after a high one", StrCat("\\u", low));
            code = 0x10000 + ((code - 0xD800) << 10) + (low - 0xDC00);
          }
          AppendUtf8(code, &out);
          break;
        }
        default:
          Fail("one of \\\" \\\\ \\/ \\b \\f \\n \\r \\t \\uXXXX", Quote(std::string("\\") + e));
      }
    }
    if (!IsValidUtf8(out)) Fail("a string of valid UTF-8", Quote(out));
    return out;
  }

  LocatedJson ParseNumber() {
    const size_t begin = pos_;
    const auto digits = [&] {
      const size_t start = pos_;
      while (pos_ < text_.size() && text_[pos_] >= '0' && text_[pos_] <= '9') ++pos_;
      return pos_ - start;
    };
    if (text_[pos_] == '-') ++pos_;
    bool ok = true;
    if (pos_ < text_.size() && text_[pos_] == '0') {
      ++pos_;
    } else {
      ok = digits() > 0;
    }
    if (ok && pos_ < text_.size() && text_[pos_] == '.') {
      ++pos_;
      ok = digits() > 0;
    }
    if (ok && pos_ < text_.size() && (text_[pos_] == 'e' || text_[pos_] == 'E')) {
      ++pos_;
      if (pos_ < text_.size() && (text_[pos_] == '+' || text_[pos_] == '-')) ++pos_;
      ok = digits() > 0;
    }
    // A number runs up to a delimiter; "01", "1.", "1x" are errors.
    size_t end = pos_;
    while (end < text_.size() && std::string_view(" \t\r\n,]}:").find(text_[end]) == std::string_view::npos) ++end;
    const std::string_view word = text_.substr(begin, end - begin);
    if (!ok || end != pos_) Fail("a JSON number", Quote(word, 40));
    LocatedJson value = Make(LocatedJson::Kind::kNumber, line_);
    value.string_ = std::string(word);
    const auto [ptr, ec] = std::from_chars(word.data(), word.data() + word.size(), value.number_);
    if (ec != std::errc() || ptr != word.data() + word.size() || !std::isfinite(value.number_)) {
      Fail("a number within the range of a double (about 1e-308 to 1.8e308 in magnitude, or 0)", Quote(word, 40));
    }
    return value;
  }

  std::string_view text_;
  std::shared_ptr<const std::string> name_;
  size_t pos_ = 0;
  int line_ = 1;
};

LocatedJson LocatedJson::Parse(std::string_view text, const std::string& name_for_errors) {
  if (text.substr(0, 3) == "\xEF\xBB\xBF") text.remove_prefix(3);
  return LocatedJsonParser(text, std::make_shared<const std::string>(name_for_errors)).ParseDocument();
}

std::string LocatedJson::Describe() const {
  switch (kind_) {
    case Kind::kNull:
      return "null";
    case Kind::kBool:
      return bool_ ? "true" : "false";
    case Kind::kNumber:
      return string_.size() <= 40 ? string_ : Quote(string_, 40);
    case Kind::kString:
      return Quote(string_);
    case Kind::kArray:
      return "an array";
    case Kind::kObject:
      return "an object";
  }
  return "";
}

void LocatedJson::Fail(const std::string& expected) const {
  throw Error(StrCat(file(), ":", line_, ": expected ", expected, ", got ", Describe()));
}

void LocatedJson::ExpectKind(Kind kind, const char* what) const {
  if (kind_ != kind) Fail(what);
}

const LocatedJson* LocatedJson::Find(const std::string& key) const {
  ExpectKind(Kind::kObject, "an object");
  for (const auto& member : members_) {
    if (member.first == key) return &member.second;
  }
  return nullptr;
}

const LocatedJson& LocatedJson::Member(const std::string& key) const {
  const LocatedJson* member = Find(key);
  if (!member) throw Error(StrCat(file(), ":", line_, ": expected a member ", Quote(key), " in this object"));
  return *member;
}

const std::vector<std::pair<std::string, LocatedJson>>& LocatedJson::members() const {
  ExpectKind(Kind::kObject, "an object");
  return members_;
}

void LocatedJson::ExpectOnlyKeys(std::initializer_list<const char*> allowed) const {
  for (const auto& member : members()) {
    bool known = false;
    for (const char* key : allowed) known = known || member.first == key;
    if (!known) {
      std::vector<std::string> names;
      for (const char* key : allowed) names.push_back(Quote(key));
      throw Error(StrCat(file(), ":", member.second.line(), ": expected one of the members ", Join(names, ", "),
                         ", got ", Quote(member.first)));
    }
  }
}

const std::vector<LocatedJson>& LocatedJson::elements() const {
  ExpectKind(Kind::kArray, "an array");
  return elements_;
}

const std::string& LocatedJson::String() const {
  ExpectKind(Kind::kString, "a string");
  return string_;
}

double LocatedJson::Number() const {
  ExpectKind(Kind::kNumber, "a number");
  return number_;
}

bool LocatedJson::Bool() const {
  ExpectKind(Kind::kBool, "true or false");
  return bool_;
}

int64_t LocatedJson::Integer(int64_t lo, int64_t hi) const {
  const std::string expected = StrCat("a whole number from ", lo, " to ", hi);
  if (kind_ != Kind::kNumber || !(number_ == std::floor(number_)) || !(number_ >= static_cast<double>(lo)) ||
      !(number_ <= static_cast<double>(hi))) {
    Fail(expected);
  }
  return static_cast<int64_t>(number_);
}

std::string JsonQuote(std::string_view text) {
  std::string out = "\"";
  for (const char c : text) {
    switch (c) {
      case '"':
        out += "\\\"";
        break;
      case '\\':
        out += "\\\\";
        break;
      case '\n':
        out += "\\n";
        break;
      case '\r':
        out += "\\r";
        break;
      case '\t':
        out += "\\t";
        break;
      case '\b':
        out += "\\b";
        break;
      case '\f':
        out += "\\f";
        break;
      default:
        if (static_cast<unsigned char>(c) < 0x20 || c == 0x7f) {
          char buffer[8];
          std::snprintf(buffer, sizeof(buffer), "\\u%04x", static_cast<unsigned>(static_cast<unsigned char>(c)));
          out += buffer;
        } else {
          out += c;
        }
    }
  }
  out += '"';
  return out;
}

}  // namespace facework
