#include "segmentation/tier_csv_io.h"

#include <charconv>
#include <cmath>
#include <optional>
#include <vector>

#include "core/atomic_file.h"
#include "core/error.h"
#include "core/strings.h"
#include "segmentation/text_decoding.h"
#include "segmentation/textgrid_io.h"
#include "segmentation/tier_builder.h"

namespace facework {
namespace {

constexpr std::string_view kHeader = "tier,start_s,end_s,label";
constexpr std::string_view kRangePrefix = "# facework tiers";

std::string CsvField(const std::string& text, const std::string& what) {
  if (!IsValidUtf8(text)) throw Error(StrCat(what, ": expected valid UTF-8 text, got ", Quote(text)));
  return FormatCsvField(text);
}

// One CSV record and the line it starts on.
struct Record {
  std::vector<std::string> fields;
  int line = 0;
};

// Splits decoded text (LF line endings) into RFC 4180 records.
class CsvReader {
 public:
  CsvReader(std::string_view text, const std::string& name) : text_(text), name_(name) {}

  bool AtEnd() const { return pos_ >= text_.size(); }
  int line() const { return line_; }

  // The rest of the current line, consumed (for the optional first line).
  std::string_view PeekLine() const {
    const size_t eol = text_.find('\n', pos_);
    return text_.substr(pos_, eol == std::string_view::npos ? std::string_view::npos : eol - pos_);
  }
  void SkipLine() {
    const size_t eol = text_.find('\n', pos_);
    pos_ = eol == std::string_view::npos ? text_.size() : eol + 1;
    ++line_;
  }

  Record Next() {
    Record record;
    record.line = line_;
    std::string field;
    while (true) {
      if (pos_ < text_.size() && text_[pos_] == '"') {
        const int quote_line = line_;
        ++pos_;
        while (true) {
          if (pos_ >= text_.size()) {
            throw Error(StrCat(name_, ":", quote_line,
                               ": expected a closing '\"' for the quoted field that starts on this line, got end of "
                               "file"));
          }
          const char c = text_[pos_++];
          if (c == '"') {
            if (pos_ < text_.size() && text_[pos_] == '"') {
              field += '"';
              ++pos_;
              continue;
            }
            break;
          }
          if (c == '\n') ++line_;
          field += c;
        }
        if (pos_ < text_.size() && text_[pos_] != ',' && text_[pos_] != '\n') {
          throw Error(StrCat(name_, ":", line_, ": expected ',' or the end of the line after a quoted field, got ",
                             Quote(text_.substr(pos_, 1)), " (a '\"' inside a quoted field is written \"\")"));
        }
      } else {
        while (pos_ < text_.size() && text_[pos_] != ',' && text_[pos_] != '\n') {
          if (text_[pos_] == '"') {
            throw Error(StrCat(name_, ":", line_,
                               ": expected a '\"' only at the start of a field (quote the field and double the '\"'), "
                               "got one inside ",
                               Quote(field + '"')));
          }
          field += text_[pos_++];
        }
      }
      record.fields.push_back(std::move(field));
      field.clear();
      if (pos_ >= text_.size()) return record;
      if (text_[pos_++] == '\n') {
        ++line_;
        return record;
      }
    }
  }

 private:
  std::string_view text_;
  const std::string& name_;
  size_t pos_ = 0;
  int line_ = 1;
};

[[noreturn]] void Fail(const std::string& name, int line, const std::string& expected, const std::string& got) {
  throw Error(StrCat(name, ":", line, ": expected ", expected, ", got ", got));
}

double ParseSeconds(const std::string& field, const std::string& name, int line, const char* what) {
  std::string_view digits = field;
  if (digits.size() > 1 && digits[0] == '+' && digits[1] != '-') digits.remove_prefix(1);
  double value = 0;
  const auto [end, ec] = std::from_chars(digits.data(), digits.data() + digits.size(), value);
  if (digits.empty() || ec != std::errc() || end != digits.data() + digits.size() || !std::isfinite(value)) {
    Fail(name, line, StrCat(what, " in seconds (a finite number)"), Quote(field, 40));
  }
  return value;
}

// Parses "start_s=<x> end_s=<y>" after the prefix of the first line.
std::pair<double, double> ParseRange(std::string_view rest, const std::string& name) {
  std::optional<double> start;
  std::optional<double> end;
  for (const std::string& word : Split(Trim(rest), ' ')) {
    if (word.empty()) continue;
    const size_t eq = word.find('=');
    const std::string key = word.substr(0, eq);
    if (eq == std::string::npos || (key != "start_s" && key != "end_s")) {
      Fail(name, 1, "\"start_s=<seconds> end_s=<seconds>\" after \"# facework tiers\"", Quote(word));
    }
    const double value = ParseSeconds(word.substr(eq + 1), name, 1, key.c_str());
    (key == "start_s" ? start : end) = value;
  }
  if (!start || !end) Fail(name, 1, "both start_s=... and end_s=... on the first line", Quote(rest));
  return {*start, *end};
}

}  // namespace

std::string FormatCsvField(std::string_view text) {
  if (text.find_first_of(",\"\r\n") == std::string_view::npos) return std::string(text);
  return FormatPraatString(text);
}

std::string FormatTiersCsv(const TierDocument& doc) {
  doc.Check();
  std::string out = StrCat(kRangePrefix, " start_s=", FormatPraatNumber(doc.start_s()),
                           " end_s=", FormatPraatNumber(doc.end_s()), "\n", kHeader, "\n");
  for (size_t t = 0; t < doc.num_tiers(); ++t) {
    const std::string where = StrCat("tier ", Quote(doc.TierName(t)));
    const std::string name = CsvField(doc.TierName(t), where);
    if (doc.IsIntervalTier(t)) {
      const IntervalTier& tier = doc.interval_tier(t);
      for (size_t i = 0; i < tier.size(); ++i) {
        out += StrCat(name, ",", FormatPraatNumber(tier[i].start_s), ",", FormatPraatNumber(tier[i].end_s), ",",
                      CsvField(tier[i].label, StrCat(where, ": interval ", i + 1)), "\n");
      }
    } else {
      const PointTier& tier = doc.point_tier(t);
      for (size_t i = 0; i < tier.size(); ++i) {
        out += StrCat(name, ",", FormatPraatNumber(tier[i].time_s), ",,",
                      CsvField(tier[i].label, StrCat(where, ": point ", i + 1)), "\n");
      }
    }
  }
  return out;
}

void WriteTiersCsv(const TierDocument& doc, const std::filesystem::path& path) {
  const std::string text = FormatTiersCsv(doc);
  WriteFileAtomically(path, text);
}

TierDocument ParseTiersCsv(std::string_view bytes, const std::string& name_for_errors) {
  const std::string text = DecodeTextFile(bytes, name_for_errors);
  CsvReader reader(text, name_for_errors);
  std::optional<std::pair<double, double>> range;
  if (reader.PeekLine().substr(0, kRangePrefix.size()) == kRangePrefix) {
    range = ParseRange(reader.PeekLine().substr(kRangePrefix.size()), name_for_errors);
    reader.SkipLine();
  }
  if (reader.AtEnd()) Fail(name_for_errors, reader.line(), StrCat("the header ", Quote(kHeader)), "end of file");
  const int header_line = reader.line();
  const std::string_view header = reader.PeekLine();
  if (header != kHeader) Fail(name_for_errors, header_line, StrCat("the header ", Quote(kHeader)), Quote(header));
  reader.SkipLine();
  TierBuilder builder(name_for_errors);
  while (!reader.AtEnd()) {
    Record record = reader.Next();
    if (record.fields.size() == 1 && record.fields[0].empty()) continue;  // a blank line
    if (record.fields.size() != 4) {
      Fail(name_for_errors, record.line, "4 fields tier,start_s,end_s,label",
           StrCat(record.fields.size(), record.fields.size() == 1 ? " field" : " fields"));
    }
    const std::string& tier = record.fields[0];
    if (!IsValidUtf8(tier) || !IsValidUtf8(record.fields[3])) {
      Fail(name_for_errors, record.line, "valid UTF-8", "invalid bytes");
    }
    const double start = ParseSeconds(record.fields[1], name_for_errors, record.line, "start_s");
    if (record.fields[2].empty()) {
      builder.AddPoint(tier, start, std::move(record.fields[3]), record.line);
    } else {
      const double end = ParseSeconds(record.fields[2], name_for_errors, record.line, "end_s");
      builder.AddInterval(tier, start, end, std::move(record.fields[3]), record.line);
    }
  }
  return builder.Build(range, 1);
}

TierDocument ReadTiersCsv(const std::filesystem::path& path) { return ParseTiersCsv(ReadFile(path), path.string()); }

}  // namespace facework
