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

bool IsHtkSpace(char c) { return c == ' ' || c == '\t' || c == '\n' || c == '\r' || c == '\v' || c == '\f'; }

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
    last_quoted_ = quote != 0;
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
        if (c >= '0' && c <= '7' && pos_ + 1 < line_.size() && IsOctal(line_[pos_]) && IsOctal(line_[pos_ + 1])) {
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
  bool last_quoted_ = false;

 public:
  // True if the field NextField() returned last was in quotes.
  bool last_quoted() const { return last_quoted_; }
};

// True if an unquoted field reads entirely as a decimal number (a score).
bool IsNumber(std::string_view field) {
  // from_chars also reads "inf" and "nan", which are labels here.
  if (field.find_first_of("0123456789") == std::string_view::npos ||
      field.find_first_not_of("0123456789+-.eE") != std::string_view::npos) {
    return false;
  }
  if (field[0] == '+') field.remove_prefix(1);
  double value = 0;
  const auto [end, ec] = std::from_chars(field.data(), field.data() + field.size(), value);
  return end == field.data() + field.size() && (ec == std::errc() || ec == std::errc::result_out_of_range);
}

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

// Reads the label lines of one transcription in decoded text as HTK does:
// blank lines are skipped and "///" ends it (an alternative follows). Each
// line must be "<start> <end> <label> ..." in 100 ns units, start at the
// previous line's end, and last at least one unit; on_line(start, end, label,
// &reader) then reads the rest of the line from reader. Lines are numbered
// from first_line for errors; mlf_header_got is what a "#!MLF!#" line gets
// called; quoted_times_ok says whether times may be quoted.
template <typename OnLine>
void ForEachHtkLine(std::string_view decoded, const std::string& name_for_errors, int first_line,
                    const char* mlf_header_got, bool quoted_times_ok, OnLine on_line) {
  int64_t previous_end = 0;
  bool any = false;
  int line_number = first_line - 1;
  size_t pos = 0;
  while (pos < decoded.size()) {
    const size_t eol = std::min(decoded.find('\n', pos), decoded.size());
    const std::string_view line = decoded.substr(pos, eol - pos);
    pos = eol + 1;
    ++line_number;
    const std::string_view trimmed = Trim(line);
    if (trimmed.empty()) continue;
    if (trimmed == "///") break;  // the next alternative transcription
    LineReader reader(line, name_for_errors, line_number);
    if (trimmed.substr(0, 7) == "#!MLF!#") reader.Fail("an HTK label file", mlf_header_got);
    const std::optional<std::string> start_field = reader.NextField();
    const bool start_quoted = reader.last_quoted();
    const std::optional<std::string> end_field = reader.NextField();
    const bool end_quoted = reader.last_quoted();
    std::optional<std::string> label = reader.NextField();
    if (!label || (!quoted_times_ok && (start_quoted || end_quoted))) {
      reader.Fail("\"<start> <end> <label>\" with times in 100 ns units", Quote(trimmed));
    }
    const int64_t start = ParseUnits(reader, *start_field, "a start time");
    const int64_t end = ParseUnits(reader, *end_field, "an end time");
    if (any && start != previous_end) {
      reader.Fail(StrCat("a start time = the previous line's end time ", previous_end),
                  StrCat(start, start < previous_end ? " (overlapping labels)" : " (a gap between labels)"));
    }
    if (end <= start) {
      reader.Fail(StrCat("an end time > the start time ", start),
                  StrCat(end, end < start ? " (a negative duration)" : " (a zero duration)"));
    }
    on_line(start, end, std::move(*label), &reader);
    previous_end = end;
    any = true;
  }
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

double HtkUnitsToSeconds(int64_t units) { return static_cast<double>(units) / kHtkUnitsPerSecond; }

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

IntervalTier ParseHtkLabel(std::string_view text, const std::string& tier_name, const std::string& name_for_errors) {
  const std::string decoded = DecodeTextFile(text, name_for_errors);
  std::vector<Interval> intervals;
  // Fields after the label (a score, auxiliary labels) are ignored.
  const auto on_line = [&](int64_t start, int64_t end, std::string label, LineReader* reader) {
    if (!IsValidUtf8(label) || label.find('\0') != std::string::npos) {
      reader->Fail("a UTF-8 label without NUL characters", Quote(label));
    }
    intervals.push_back(Interval{HtkUnitsToSeconds(start), HtkUnitsToSeconds(end), std::move(label)});
  };
  ForEachHtkLine(decoded, name_for_errors, /*first_line=*/1, "a master label file (#!MLF!#), which is not supported",
                 /*quoted_times_ok=*/true, on_line);
  return IntervalTier(tier_name, std::move(intervals));
}

IntervalTier ReadHtkLabel(const std::filesystem::path& path, const std::string& tier_name) {
  return ParseHtkLabel(ReadFile(path), tier_name, path.string());
}

// ------------------------------------------------------------ multiple levels

std::string HtkLevelName(const std::vector<std::string>& level_names, size_t level) {
  if (level < level_names.size()) return level_names[level];
  return StrCat("level", level + 1);
}

std::string FormatHtkTranscription(const TierDocument& doc, const std::vector<std::string>& tier_names) {
  doc.Check();
  std::vector<const IntervalTier*> levels;
  if (tier_names.empty()) {
    for (size_t t = 0; t < doc.num_tiers(); ++t) {
      if (!doc.IsIntervalTier(t)) {
        throw Error(StrCat("tier ", Quote(doc.TierName(t)),
                           ": expected interval tiers only for HTK labels (they cannot hold points), got a point tier; "
                           "name the tiers to write as levels to leave it out"));
      }
      levels.push_back(&doc.interval_tier(t));
    }
  } else {
    for (const std::string& name : tier_names) {
      const std::optional<size_t> t = doc.FindTier(name);
      if (!t) throw Error(StrCat("expected a tier of the document to write as an HTK level, got ", Quote(name)));
      if (!doc.IsIntervalTier(*t)) {
        throw Error(StrCat("tier ", Quote(name), ": expected an interval tier for an HTK level, got a point tier"));
      }
      levels.push_back(&doc.interval_tier(*t));
    }
  }
  if (levels.empty()) return "";
  // Level 1 checks durations and ranges as FormatHtkLabel does.
  const IntervalTier& base = *levels[0];
  const std::string base_text = FormatHtkLabel(base);
  std::vector<int64_t> base_starts;
  for (const Interval& x : base.intervals()) base_starts.push_back(SecondsToHtkUnits(x.start_s));
  const int64_t base_end = base.empty() ? 0 : SecondsToHtkUnits(base.end_s());
  // aux[line][k-1]: the label level k+1 starts on that line, if any.
  std::vector<std::vector<std::optional<std::string>>> aux(base.size(),
                                                           std::vector<std::optional<std::string>>(levels.size() - 1));
  for (size_t k = 1; k < levels.size(); ++k) {
    const IntervalTier& tier = *levels[k];
    const std::string where = StrCat("tier ", Quote(tier.name()), " (HTK level ", k + 1, "): ");
    if (tier.empty()) throw Error(StrCat(where, "expected at least one interval, got none"));
    if (SecondsToHtkUnits(tier.end_s()) != base_end) {
      throw Error(StrCat(where, "expected it to end with level 1 (tier ", Quote(base.name()), ", ",
                         FormatDouble(base.end_s()), " s), got ", FormatDouble(tier.end_s()), " s"));
    }
    for (size_t i = 0; i < tier.size(); ++i) {
      const int64_t start = SecondsToHtkUnits(tier[i].start_s);
      const auto it = std::lower_bound(base_starts.begin(), base_starts.end(), start);
      if (it == base_starts.end() || *it != start) {
        throw Error(StrCat(where, "interval ", i + 1, ": expected a start at a boundary of level 1 (tier ",
                           Quote(base.name()), "), got ", FormatDouble(tier[i].start_s),
                           " s; HTK levels must nest, write such tiers to separate files"));
      }
      const size_t line = static_cast<size_t>(it - base_starts.begin());
      if (k > 1 && !aux[line][k - 2]) {
        throw Error(StrCat(where, "interval ", i + 1, ": expected level ", k, " (tier ", Quote(levels[k - 1]->name()),
                           ") to start a segment at ", FormatDouble(tier[i].start_s),
                           " s too (HTK's auxiliary labels are positional), got none"));
      }
      aux[line][k - 1] = tier[i].label;
    }
  }
  std::string out;
  size_t line = 0;
  size_t pos = 0;
  while (pos < base_text.size()) {
    const size_t eol = base_text.find('\n', pos);
    out.append(base_text, pos, eol - pos);
    for (const std::optional<std::string>& label : aux[line]) {
      if (!label) break;
      std::string field = FormatHtkString(*label);
      if (IsNumber(field)) field = "\"" + field + "\"";  // would read as a score
      out += " " + field;
    }
    out += '\n';
    pos = eol + 1;
    ++line;
  }
  return out;
}

TierDocument ParseHtkTranscription(std::string_view decoded, const std::vector<std::string>& level_names,
                                   const std::string& name_for_errors, int first_line) {
  struct Level {
    std::vector<Interval> intervals;
  };
  std::vector<Level> levels(1);
  const auto on_line = [&](int64_t start, int64_t end, std::string label, LineReader* reader) {
    std::vector<std::string> labels = {std::move(label)};
    // Then [score] { auxname [auxscore] }.
    bool expect_score = true;
    while (std::optional<std::string> field = reader->NextField()) {
      if (!reader->last_quoted() && IsNumber(*field)) {
        if (!expect_score) reader->Fail("a label after a score", StrCat("a second score ", Quote(*field)));
        expect_score = false;
        continue;
      }
      labels.push_back(std::move(*field));
      expect_score = true;
    }
    for (const std::string& l : labels) {
      if (!IsValidUtf8(l) || l.find('\0') != std::string::npos) {
        reader->Fail("a UTF-8 label without NUL characters", Quote(l));
      }
    }
    const double start_s = HtkUnitsToSeconds(start);
    const double end_s = HtkUnitsToSeconds(end);
    if (labels.size() > levels.size()) levels.resize(labels.size());
    for (size_t k = 0; k < levels.size(); ++k) {
      std::vector<Interval>& intervals = levels[k].intervals;
      if (k < labels.size()) {
        if (!intervals.empty()) intervals.back().end_s = start_s;
        intervals.push_back(Interval{start_s, end_s, std::move(labels[k])});
      } else if (!intervals.empty()) {
        intervals.back().end_s = end_s;  // the level's segment goes on
      }
    }
  };
  ForEachHtkLine(decoded, name_for_errors, first_line, "a master label file header (#!MLF!#); read it as an MLF",
                 /*quoted_times_ok=*/false, on_line);
  const std::vector<Interval>& base = levels[0].intervals;
  TierDocument doc(base.empty() ? 0.0 : base.front().start_s, base.empty() ? 0.0 : base.back().end_s);
  for (size_t k = 0; k < levels.size(); ++k) {
    const std::string name = HtkLevelName(level_names, k);
    if (doc.FindTier(name)) {
      throw Error(StrCat(name_for_errors, ": expected distinct names for the HTK levels, got ", Quote(name), " twice"));
    }
    doc.AddTier(IntervalTier(name, std::move(levels[k].intervals)));
  }
  return doc;
}

TierDocument ParseHtkLabelLevels(std::string_view bytes, const std::vector<std::string>& level_names,
                                 const std::string& name_for_errors) {
  return ParseHtkTranscription(DecodeTextFile(bytes, name_for_errors), level_names, name_for_errors);
}

TierDocument ReadHtkLabelLevels(const std::filesystem::path& path, const std::vector<std::string>& level_names) {
  return ParseHtkLabelLevels(ReadFile(path), level_names, path.string());
}

void WriteHtkLabelLevels(const TierDocument& doc, const std::filesystem::path& path,
                         const std::vector<std::string>& tier_names) {
  const std::string text = FormatHtkTranscription(doc, tier_names);
  WriteFileAtomically(path, text);
}

}  // namespace facework
