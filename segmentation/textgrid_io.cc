#include "segmentation/textgrid_io.h"

#include <charconv>
#include <cmath>
#include <cstdint>
#include <utility>
#include <vector>

#include "core/atomic_file.h"
#include "core/error.h"
#include "core/strings.h"
#include "segmentation/text_decoding.h"

namespace facework {
namespace {

// ------------------------------------------------------------------- writing

void CheckWritable(const std::string& text, const std::string& what) {
  if (!IsValidUtf8(text) || text.find('\0') != std::string::npos) {
    throw Error(StrCat(what, ": expected valid UTF-8 text without NUL characters, got ", Quote(text)));
  }
}

// Mirrors Praat's texput* functions: every value starts a new line; the long
// layout indents it and names it ("xmin = 0 "), the short one writes the value
// alone. Section headers ("item [1]:") exist only in the long layout.
class TextGridWriter {
 public:
  explicit TextGridWriter(bool long_format) : long_(long_format) {
    out_ = "File type = \"ooTextFile\"\nObject class = \"TextGrid\"\n";
  }

  void Number(int indent, std::string_view name, double value) { Value(indent, name, " = ", FormatPraatNumber(value)); }
  void Integer(int indent, std::string_view name, size_t value) { Value(indent, name, " = ", std::to_string(value)); }
  void String(int indent, std::string_view name, std::string_view value) {
    Value(indent, name, " = ", FormatPraatString(value));
  }
  void Exists(int indent, std::string_view name) { Value(indent, name, "? ", "<exists>"); }
  void Intro(int indent, std::string_view text) {
    if (!long_) return;
    out_ += '\n';
    out_.append(static_cast<size_t>(indent), ' ');
    out_ += text;
  }

  std::string Finish() { return std::move(out_) + "\n"; }

 private:
  void Value(int indent, std::string_view name, std::string_view separator, const std::string& value) {
    out_ += '\n';
    if (long_) {
      out_.append(static_cast<size_t>(indent), ' ');
      out_ += name;
      out_ += separator;
      out_ += value;
      out_ += ' ';
    } else {
      out_ += value;
    }
  }

  bool long_;
  std::string out_;
};

// The intervals of tier as written into a TextGrid over [start_s, end_s]:
// padded with "" intervals where the tier does not reach the range.
std::vector<Interval> PaddedIntervals(const IntervalTier& tier, double start_s, double end_s) {
  std::vector<Interval> intervals;
  if (tier.empty()) {
    if (end_s > start_s) intervals.push_back(Interval{start_s, end_s, ""});
    return intervals;
  }
  if (tier.start_s() > start_s) intervals.push_back(Interval{start_s, tier.start_s(), ""});
  intervals.insert(intervals.end(), tier.intervals().begin(), tier.intervals().end());
  if (tier.end_s() < end_s) intervals.push_back(Interval{tier.end_s(), end_s, ""});
  return intervals;
}

// ------------------------------------------------------------------- reading

struct Token {
  enum class Kind { kEnd, kNumber, kString, kEnum };
  Kind kind = Kind::kEnd;
  std::string text;  // number or <enum> as written; a string's content unescaped
  int line = 0;
};

bool IsPraatSpace(char c) { return c == ' ' || c == '\t' || c == '\n'; }

bool IsDigit(char c) { return c >= '0' && c <= '9'; }

// Words that mean a non-finite number but, not starting with a digit or sign,
// would be skipped as free text by Praat's rule.
bool IsNonFiniteWord(std::string_view word) {
  std::string lower(word);
  for (char& c : lower) {
    if (c >= 'A' && c <= 'Z') c = static_cast<char>(c - 'A' + 'a');
  }
  return lower == "nan" || lower == "inf" || lower == "infinity" || lower == "undefined";
}

// Parses decoded TextGrid text (UTF-8, LF line endings) with Praat's lexical
// rules (Praat: sys/abcio.cpp, getReal/getString/getEnum).
class TextGridParser {
 public:
  TextGridParser(std::string_view text, const std::string& name) : text_(text), name_(name) {
    int lines = 1;
    for (const char c : text_) lines += c == '\n';
    // A final LF ends the last line rather than starting an empty one.
    end_line_ = (!text_.empty() && text_.back() == '\n') ? lines - 1 : lines;
    if (end_line_ < 1) end_line_ = 1;
  }

  TierDocument Parse() {
    ReadHeader();
    const Token klass = ExpectString("the object class \"TextGrid\"");
    if (klass.text != "TextGrid") Fail(klass.line, "Object class \"TextGrid\"", Quote(klass.text));
    const auto [xmin, xmin_line] = ExpectNumber("the TextGrid's xmin");
    const auto [xmax, xmax_line] = ExpectNumber("the TextGrid's xmax");
    if (!(xmax >= xmin)) {
      Fail(xmax_line, StrCat("the TextGrid's xmax >= its xmin ", FormatPraatNumber(xmin)), FormatPraatNumber(xmax));
    }
    TierDocument doc(xmin, xmax);
    const Token exists = Expect(Token::Kind::kEnum, "<exists> or <absent> (tiers?)");
    if (exists.text != "<exists>" && exists.text != "<absent>") {
      Fail(exists.line, "<exists> or <absent> (tiers?)", exists.text);
    }
    int64_t num_tiers = 0;
    if (exists.text == "<exists>") num_tiers = ExpectCount("the number of tiers");
    for (int64_t t = 1; t <= num_tiers; ++t) ReadTier(t, &doc);
    const Token rest = Next(false);
    if (rest.kind != Token::Kind::kEnd) {
      Fail(rest.line, StrCat("end of file after ", num_tiers, num_tiers == 1 ? " tier" : " tiers"), Describe(rest));
    }
    return doc;
  }

 private:
  [[noreturn]] void Fail(int line, const std::string& expected, const std::string& got) const {
    throw Error(StrCat(name_, ":", line, ": expected ", expected, ", got ", got));
  }

  static std::string Describe(const Token& token) {
    switch (token.kind) {
      case Token::Kind::kEnd:
        return "end of file";
      case Token::Kind::kString:
        return Quote(token.text);
      case Token::Kind::kNumber:
      case Token::Kind::kEnum:
        return token.text.size() <= 40 ? token.text : Quote(token.text, 40);
    }
    return "";
  }

  static const char* KindName(Token::Kind kind) {
    switch (kind) {
      case Token::Kind::kEnd:
        return "end of file";
      case Token::Kind::kNumber:
        return "a number";
      case Token::Kind::kString:
        return "a string";
      case Token::Kind::kEnum:
        return "an enumerated value";
    }
    return "";
  }

  // Line 1 must name the format. Praat checks only that it contains
  // "ooTextFile"; the binary and chronological formats get a specific message.
  void ReadHeader() {
    const size_t eol = text_.find('\n');
    const std::string_view first = text_.substr(0, eol);
    if (first.find("ooTextFile") == std::string_view::npos) {
      if (first.find("chronological") != std::string_view::npos) {
        Fail(1, "a TextGrid text file (File type = \"ooTextFile\")",
             "a chronological TextGrid, which is not supported (save it from Praat with \"Save "
             "as text file\")");
      }
      Fail(1, "File type = \"ooTextFile\" on the first line",
           text_.empty()   ? std::string("end of file")
           : first.empty() ? std::string("an empty line")
                           : Quote(first));
    }
    pos_ = eol == std::string_view::npos ? text_.size() : eol + 1;
    line_ = 2;
  }

  // Skips white space, '!' comments and free words up to the next number,
  // string or <enum>. With want_number, the words nan/inf/infinity/undefined
  // count as (non-finite) numbers so that they get a clear message rather
  // than being skipped.
  Token Next(bool want_number) {
    while (true) {
      while (pos_ < text_.size() && IsPraatSpace(text_[pos_])) {
        if (text_[pos_] == '\n') ++line_;
        ++pos_;
      }
      if (pos_ >= text_.size()) return Token{Token::Kind::kEnd, "", end_line_};
      const char c = text_[pos_];
      const int line = line_;
      if (c == '!') {
        while (pos_ < text_.size() && text_[pos_] != '\n') ++pos_;
        continue;
      }
      if (c == '"') return ReadStringToken();
      if (c == '<') return ReadEnumToken();
      const size_t begin = pos_;
      while (pos_ < text_.size() && !IsPraatSpace(text_[pos_])) ++pos_;
      const std::string_view word = text_.substr(begin, pos_ - begin);
      if (c == '-' || c == '+' || IsDigit(c) || (want_number && IsNonFiniteWord(word))) {
        return Token{Token::Kind::kNumber, std::string(word), line};
      }
    }
  }

  Token ReadStringToken() {
    const int start_line = line_;
    Token token{Token::Kind::kString, "", start_line};
    ++pos_;  // opening quote
    while (true) {
      if (pos_ >= text_.size()) {
        Fail(start_line, "a closing '\"' for the string that starts on this line", "end of file");
      }
      const char c = text_[pos_];
      if (c == '"') {
        if (pos_ + 1 < text_.size() && text_[pos_ + 1] == '"') {
          token.text += '"';
          pos_ += 2;
          continue;
        }
        ++pos_;
        if (pos_ < text_.size() && !IsPraatSpace(text_[pos_])) {
          Fail(line_,
               "white space after the closing '\"' of a string (a '\"' inside a string is "
               "written \"\")",
               Quote(text_.substr(pos_, 1)));
        }
        return token;
      }
      if (c == '\n') ++line_;
      token.text += c;
      ++pos_;
    }
  }

  Token ReadEnumToken() {
    const int line = line_;
    const size_t begin = pos_;
    ++pos_;  // '<'
    while (pos_ < text_.size() && text_[pos_] != '>') {
      if (IsPraatSpace(text_[pos_])) break;
      ++pos_;
    }
    if (pos_ >= text_.size() || text_[pos_] != '>') {
      Fail(line, "a '>' closing the enumerated value",
           pos_ >= text_.size() ? std::string("end of file") : Quote(text_.substr(begin, pos_ - begin)));
    }
    ++pos_;
    return Token{Token::Kind::kEnum, std::string(text_.substr(begin, pos_ - begin)), line};
  }

  Token Expect(Token::Kind kind, const std::string& what) {
    Token token = Next(kind == Token::Kind::kNumber);
    if (token.kind != kind) {
      Fail(token.line, StrCat(KindName(kind), " (", what, ")"), Describe(token));
    }
    return token;
  }

  Token ExpectString(const std::string& what) { return Expect(Token::Kind::kString, what); }

  // A finite double and the line it is on.
  std::pair<double, int> ExpectNumber(const std::string& what) {
    const Token token = Expect(Token::Kind::kNumber, what);
    std::string_view digits = token.text;
    if (digits.size() > 1 && digits[0] == '+' && digits[1] != '-' && digits[1] != '+') {
      digits.remove_prefix(1);  // strtod, which Praat uses, accepts a '+'
    }
    double value = 0;
    const auto [end, ec] = std::from_chars(digits.data(), digits.data() + digits.size(), value);
    if (ec != std::errc() || end != digits.data() + digits.size() || !std::isfinite(value)) {
      Fail(token.line, StrCat("a finite number (", what, ")"), Describe(token));
    }
    return {value, token.line};
  }

  int64_t ExpectCount(const std::string& what) {
    const Token token = Expect(Token::Kind::kNumber, what);
    int64_t value = 0;
    const char* first = token.text.data();
    const char* last = first + token.text.size();
    if (first != last && *first == '+') ++first;
    const auto [end, ec] = std::from_chars(first, last, value);
    if (ec != std::errc() || end != last || value < 0) {
      Fail(token.line, StrCat("a whole number >= 0 (", what, ")"), Describe(token));
    }
    return value;
  }

  void ReadTier(int64_t t, TierDocument* doc) {
    const std::string tier = StrCat("tier ", t);
    const Token klass = ExpectString(StrCat("the class of ", tier));
    const bool is_interval_tier = klass.text == "IntervalTier";
    if (!is_interval_tier && klass.text != "TextTier") {
      Fail(klass.line, StrCat("\"IntervalTier\" or \"TextTier\" (the class of ", tier, ")"), Quote(klass.text));
    }
    const Token name = ExpectString(StrCat("the name of ", tier));
    if (doc->FindTier(name.text)) {
      Fail(name.line, StrCat("a name for ", tier, " not used by an earlier tier"), Quote(name.text));
    }
    const std::string desc = StrCat(tier, " ", Quote(name.text));
    const auto [xmin, xmin_line] = ExpectNumber(StrCat("the xmin of ", desc));
    if (xmin < doc->start_s()) {
      Fail(xmin_line, StrCat("the xmin of ", desc, " >= the TextGrid's xmin ", FormatPraatNumber(doc->start_s())),
           FormatPraatNumber(xmin));
    }
    const auto [xmax, xmax_line] = ExpectNumber(StrCat("the xmax of ", desc));
    if (!(xmax >= xmin && xmax <= doc->end_s())) {
      Fail(xmax_line,
           StrCat("the xmax of ", desc, " between its xmin ", FormatPraatNumber(xmin), " and the TextGrid's xmax ",
                  FormatPraatNumber(doc->end_s())),
           FormatPraatNumber(xmax));
    }
    if (is_interval_tier) {
      const int64_t n = ExpectCount(StrCat("the number of intervals of ", desc));
      std::vector<Interval> intervals;
      for (int64_t j = 1; j <= n; ++j) {
        intervals.push_back(ReadInterval(desc, j, n, xmin, xmax, intervals));
      }
      doc->AddTier(IntervalTier(name.text, std::move(intervals)));
    } else {
      const int64_t n = ExpectCount(StrCat("the number of points of ", desc));
      std::vector<Point> points;
      for (int64_t j = 1; j <= n; ++j) {
        const std::string what = StrCat("the time of ", desc, " point ", j);
        const auto [time, line] = ExpectNumber(what);
        if (!points.empty() && !(time > points.back().time_s)) {
          Fail(line, StrCat(what, " > the time of point ", j - 1, " (", FormatPraatNumber(points.back().time_s), ")"),
               FormatPraatNumber(time));
        }
        if (time < xmin || time > xmax) {
          Fail(line, StrCat(what, " within the tier's [", FormatPraatNumber(xmin), ", ", FormatPraatNumber(xmax), "]"),
               FormatPraatNumber(time));
        }
        Token mark = ExpectString(StrCat("the mark of ", desc, " point ", j));
        points.push_back(Point{time, std::move(mark.text)});
      }
      doc->AddTier(PointTier(name.text, std::move(points)));
    }
  }

  Interval ReadInterval(const std::string& desc, int64_t j, int64_t n, double tier_xmin, double tier_xmax,
                        const std::vector<Interval>& previous) {
    const std::string interval = StrCat(desc, " interval ", j);
    const auto [start, start_line] = ExpectNumber(StrCat("the xmin of ", interval));
    if (j == 1 && start != tier_xmin) {
      Fail(start_line, StrCat("the xmin of ", interval, " = the tier's xmin ", FormatPraatNumber(tier_xmin)),
           FormatPraatNumber(start));
    }
    if (j > 1 && start != previous.back().end_s) {
      const double previous_end = previous.back().end_s;
      Fail(start_line,
           StrCat("the xmin of ", interval, " = the xmax of interval ", j - 1, " (", FormatPraatNumber(previous_end),
                  ")"),
           StrCat(FormatPraatNumber(start),
                  start < previous_end ? " (overlapping intervals)" : " (a gap between intervals)"));
    }
    const auto [end, end_line] = ExpectNumber(StrCat("the xmax of ", interval));
    if (!(end > start)) {
      Fail(end_line, StrCat("the xmax of ", interval, " > its xmin ", FormatPraatNumber(start)),
           StrCat(FormatPraatNumber(end), end < start ? " (a negative duration)" : " (a zero duration)"));
    }
    if (j == n && end != tier_xmax) {
      Fail(end_line,
           StrCat("the xmax of ", interval, ", the tier's last, = the tier's xmax ", FormatPraatNumber(tier_xmax)),
           FormatPraatNumber(end));
    }
    Token text = ExpectString(StrCat("the text of ", interval));
    return Interval{start, end, std::move(text.text)};
  }

  std::string_view text_;
  const std::string& name_;
  size_t pos_ = 0;
  int line_ = 1;
  int end_line_ = 1;
};

}  // namespace

std::string FormatPraatNumber(double value) {
  if (!std::isfinite(value)) return "--undefined--";
  char buffer[64];
  for (const int precision : {15, 16, 17}) {
    const auto result = std::to_chars(buffer, buffer + sizeof(buffer), value, std::chars_format::general, precision);
    double back = 0;
    std::from_chars(buffer, result.ptr, back);
    if (back == value || precision == 17) return std::string(buffer, result.ptr);
  }
  return "";  // not reached
}

std::string FormatPraatString(std::string_view text) {
  std::string out = "\"";
  for (const char c : text) {
    out += c;
    if (c == '"') out += '"';
  }
  out += '"';
  return out;
}

std::string FormatTextGrid(const TierDocument& doc, TextGridFormat format) {
  doc.Check();
  TextGridWriter out(format == TextGridFormat::kLong);
  out.Number(0, "xmin", doc.start_s());
  out.Number(0, "xmax", doc.end_s());
  out.Exists(0, "tiers");
  out.Integer(0, "size", doc.num_tiers());
  out.Intro(0, doc.num_tiers() > 0 ? "item []: " : "item []: (empty)");
  for (size_t t = 0; t < doc.num_tiers(); ++t) {
    const std::string tier_desc = StrCat("tier ", Quote(doc.TierName(t)));
    CheckWritable(doc.TierName(t), tier_desc);
    out.Intro(4, StrCat("item [", t + 1, "]:"));
    if (doc.IsIntervalTier(t)) {
      const std::vector<Interval> intervals = PaddedIntervals(doc.interval_tier(t), doc.start_s(), doc.end_s());
      out.String(8, "class", "IntervalTier");
      out.String(8, "name", doc.TierName(t));
      out.Number(8, "xmin", doc.start_s());
      out.Number(8, "xmax", doc.end_s());
      out.Integer(8, "intervals: size", intervals.size());
      for (size_t i = 0; i < intervals.size(); ++i) {
        CheckWritable(intervals[i].label, StrCat(tier_desc, ": interval ", i + 1));
        out.Intro(8, StrCat("intervals [", i + 1, "]:"));
        out.Number(12, "xmin", intervals[i].start_s);
        out.Number(12, "xmax", intervals[i].end_s);
        out.String(12, "text", intervals[i].label);
      }
    } else {
      const PointTier& tier = doc.point_tier(t);
      out.String(8, "class", "TextTier");
      out.String(8, "name", doc.TierName(t));
      out.Number(8, "xmin", doc.start_s());
      out.Number(8, "xmax", doc.end_s());
      out.Integer(8, "points: size", tier.size());
      for (size_t i = 0; i < tier.size(); ++i) {
        CheckWritable(tier[i].label, StrCat(tier_desc, ": point ", i + 1));
        out.Intro(8, StrCat("points [", i + 1, "]:"));
        out.Number(12, "number", tier[i].time_s);
        out.String(12, "mark", tier[i].label);
      }
    }
  }
  return out.Finish();
}

void WriteTextGrid(const TierDocument& doc, const std::filesystem::path& path, TextGridFormat format) {
  // Format first: a document that cannot be written leaves no file behind.
  const std::string text = FormatTextGrid(doc, format);
  WriteFileAtomically(path, text);
}

TierDocument ParseTextGrid(std::string_view bytes, const std::string& name_for_errors) {
  // Binary files would otherwise fail as "invalid UTF-8", which misleads.
  if (bytes.substr(0, 12) == "ooBinaryFile") {
    throw Error(StrCat(name_for_errors,
                       ":1: expected a TextGrid text file (File type = \"ooTextFile\"), got a "
                       "binary Praat file (save it from Praat with \"Save as text file\")"));
  }
  const std::string text = DecodeTextFile(bytes, name_for_errors);
  return TextGridParser(text, name_for_errors).Parse();
}

TierDocument ReadTextGrid(const std::filesystem::path& path) { return ParseTextGrid(ReadFile(path), path.string()); }

}  // namespace facework
