#include "segmentation/htk_label_io.h"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <optional>
#include <utility>
#include <vector>

#include "core/atomic_file.h"
#include "core/error.h"
#include "core/strings.h"
#include "segmentation/text_decoding.h"

namespace facework {
namespace {

bool IsHtkSpace(char c) {
  return c == ' ' || c == '\t' || c == '\n' || c == '\r' || c == '\v' || c == '\f';
}

bool IsControl(char c) {
  const auto u = static_cast<unsigned char>(c);
  return u < 0x20 || u == 0x7f;
}

bool NeedsQuotes(std::string_view label) {
  if (label.empty() || label[0] == '"' || label[0] == '\'') return true;
  for (const char c : label) {
    if (IsHtkSpace(c) || IsControl(c) || c == '\\') return true;
  }
  return false;
}

std::string FormatHtkString(std::string_view label) {
  if (!NeedsQuotes(label)) return std::string(label);
  std::string out = "\"";
  for (const char c : label) {
    if (c == '"' || c == '\\') {
      out += '\\';
      out += c;
    } else if (IsControl(c)) {
      const auto u = static_cast<unsigned char>(c);
      out += '\\';
      out += static_cast<char>('0' + ((u >> 6) & 7));
      out += static_cast<char>('0' + ((u >> 3) & 7));
      out += static_cast<char>('0' + (u & 7));
    } else {
      out += c;
    }
  }
  out += '"';
  return out;
}

// Reads one line of an HTK label file, as HTK's ReadString reads strings: a
// field is a run of non-space characters, or a quoted run ('...' or "...");
// in both, '\' escapes the next character and "\ddd" is an octal byte.
class LineReader {
 public:
  LineReader(std::string_view line, const std::string& name, int line_number)
      : line_(line), name_(name), line_number_(line_number) {}

  [[noreturn]] void Fail(const std::string& expected, const std::string& got) const {
    throw Error(StrCat(name_, ":", line_number_, ": expected ", expected, ", got ", got));
  }

  // The next field, or nullopt at the end of the line.
  std::optional<std::string> NextField() {
    while (pos_ < line_.size() && IsHtkSpace(line_[pos_])) ++pos_;
    if (pos_ >= line_.size()) return std::nullopt;
    char quote = 0;
    if (line_[pos_] == '"' || line_[pos_] == '\'') quote = line_[pos_++];
    std::string field;
    while (true) {
      if (pos_ >= line_.size()) {
        if (quote) Fail(StrCat("a closing ", quote, " for the label"), "end of line");
        return field;
      }
      char c = line_[pos_];
      if (quote ? c == quote : IsHtkSpace(c)) {
        if (quote) ++pos_;
        return field;
      }
      ++pos_;
      if (c == '\\' && pos_ < line_.size()) {
        c = line_[pos_++];
        if (c >= '0' && c <= '7' && pos_ + 1 < line_.size() && IsOctal(line_[pos_]) &&
            IsOctal(line_[pos_ + 1])) {
          const int value = (c - '0') * 64 + (line_[pos_] - '0') * 8 + (line_[pos_ + 1] - '0');
          pos_ += 2;
          if (value > 255) Fail("an octal escape \\000 to \\377", StrCat("value ", value));
          c = static_cast<char>(value);
        }
      }
      field += c;
    }
  }

 private:
  static bool IsOctal(char c) { return c >= '0' && c <= '7'; }

  std::string_view line_;
  const std::string& name_;
  int line_number_;
  size_t pos_ = 0;
};

int64_t ParseUnits(const LineReader& reader, const std::string& field, const char* what) {
  int64_t value = 0;
  const char* first = field.data();
  const char* last = first + field.size();
  if (first != last && *first == '+') ++first;
  const auto [end, ec] = std::from_chars(first, last, value);
  if (ec != std::errc() || end != last || first == last) {
    reader.Fail(StrCat(what, " in 100 ns units (a whole number)"), Quote(field));
  }
  return value;
}

}  // namespace

int64_t SecondsToHtkUnits(double seconds) {
  const double units = seconds * kHtkUnitsPerSecond;
  // 9.2e18 < INT64_MAX (9.22e18); the comparison is false for NaN and inf.
  if (!(std::fabs(units) < 9.2e18)) {
    throw Error(StrCat("cannot convert ", FormatDouble(seconds),
                       " s to HTK 100 ns units: expected a finite time within +-9.2e11 s"));
  }
  return static_cast<int64_t>(std::llround(units));
}

double HtkUnitsToSeconds(int64_t units) {
  return static_cast<double>(units) / kHtkUnitsPerSecond;
}

std::string FormatHtkLabel(const IntervalTier& tier) {
  tier.Check();
  std::string out;
  for (size_t i = 0; i < tier.size(); ++i) {
    const Interval& interval = tier[i];
    const int64_t start = SecondsToHtkUnits(interval.start_s);
    const int64_t end = SecondsToHtkUnits(interval.end_s);
    if (end <= start) {
      throw Error(StrCat("tier ", Quote(tier.name()), ": interval ", i + 1,
                         ": expected a duration of at least one HTK unit (100 ns), got ",
                         FormatDouble(interval.duration_s()), " s"));
    }
    out += StrCat(start, " ", end, " ", FormatHtkString(interval.label), "\n");
  }
  return out;
}

void WriteHtkLabel(const IntervalTier& tier, const std::filesystem::path& path) {
  const std::string text = FormatHtkLabel(tier);
  WriteFileAtomically(path, text);
}

IntervalTier ParseHtkLabel(std::string_view text, const std::string& tier_name,
                           const std::string& name_for_errors) {
  const std::string decoded = DecodeTextFile(text, name_for_errors);
  std::vector<Interval> intervals;
  int64_t previous_end = 0;
  int line_number = 0;
  size_t pos = 0;
  while (pos < decoded.size()) {
    const size_t eol = std::min(decoded.find('\n', pos), decoded.size());
    const std::string_view line = std::string_view(decoded).substr(pos, eol - pos);
    pos = eol + 1;
    ++line_number;
    const std::string_view trimmed = Trim(line);
    if (trimmed.empty()) continue;
    if (trimmed == "///") break;  // the next alternative transcription
    LineReader reader(line, name_for_errors, line_number);
    if (trimmed.substr(0, 7) == "#!MLF!#") {
      reader.Fail("an HTK label file", "a master label file (#!MLF!#), which is not supported");
    }
    const std::optional<std::string> start_field = reader.NextField();
    const std::optional<std::string> end_field = reader.NextField();
    std::optional<std::string> label = reader.NextField();
    if (!label) {
      reader.Fail("\"<start> <end> <label>\" with times in 100 ns units", Quote(trimmed));
    }
    const int64_t start = ParseUnits(reader, *start_field, "a start time");
    const int64_t end = ParseUnits(reader, *end_field, "an end time");
    if (!intervals.empty() && start != previous_end) {
      reader.Fail(StrCat("a start time = the previous line's end time ", previous_end),
                  StrCat(start, start < previous_end ? " (overlapping labels)"
                                                     : " (a gap between labels)"));
    }
    if (end <= start) {
      reader.Fail(StrCat("an end time > the start time ", start),
                  StrCat(end, end < start ? " (a negative duration)" : " (a zero duration)"));
    }
    if (!IsValidUtf8(*label) || label->find('\0') != std::string::npos) {
      reader.Fail("a UTF-8 label without NUL characters", Quote(*label));
    }
    intervals.push_back(
        Interval{HtkUnitsToSeconds(start), HtkUnitsToSeconds(end), std::move(*label)});
    previous_end = end;
  }
  return IntervalTier(tier_name, std::move(intervals));
}

IntervalTier ReadHtkLabel(const std::filesystem::path& path, const std::string& tier_name) {
  return ParseHtkLabel(ReadFile(path), tier_name, path.string());
}

}  // namespace facework
