#include "segmentation/mlf_io.h"

#include <set>

#include "core/atomic_file.h"
#include "core/error.h"
#include "core/strings.h"
#include "segmentation/htk_label_io.h"
#include "segmentation/text_decoding.h"

namespace facework {
namespace {

constexpr std::string_view kMlfHeader = "#!MLF!#";

std::string QuotePattern(const std::string& pattern) {
  std::string out = "\"";
  for (const char c : pattern) {
    if (c == '"' || c == '\\') out += '\\';
    out += c;
  }
  out += '"';
  return out;
}

[[noreturn]] void Fail(const std::string& name, int line, const std::string& expected, const std::string& got) {
  throw Error(StrCat(name, ":", line, ": expected ", expected, ", got ", got));
}

// Reads an HTK string at the start of text: "..." or '...' with '\' escapes,
// or a bare word. Returns the string and sets *rest to what follows.
std::string ReadHtkString(std::string_view text, std::string_view* rest, bool* quoted) {
  size_t pos = 0;
  std::string out;
  *quoted = !text.empty() && (text[0] == '"' || text[0] == '\'');
  if (*quoted) {
    const char quote = text[0];
    pos = 1;
    while (pos < text.size() && text[pos] != quote) {
      if (text[pos] == '\\' && pos + 1 < text.size()) ++pos;
      out += text[pos++];
    }
    if (pos >= text.size()) {
      *quoted = false;  // unterminated
      *rest = std::string_view();
      return std::string();
    }
    ++pos;
  } else {
    while (pos < text.size() && text[pos] != ' ' && text[pos] != '\t') out += text[pos++];
  }
  *rest = Trim(text.substr(pos));
  return out;
}

}  // namespace

std::string MlfPattern(const std::string& utterance_id) { return "*/" + utterance_id + ".lab"; }

std::string MlfUtteranceId(const std::string& pattern) {
  std::string name = pattern;
  const size_t slash = name.find_last_of('/');
  if (slash != std::string::npos) name = name.substr(slash + 1);
  const size_t dot = name.find_last_of('.');
  if (dot != std::string::npos && dot > 0) name = name.substr(0, dot);
  return name;
}

std::string FormatMlf(const std::vector<MlfEntry>& entries, const std::vector<std::string>& tier_names) {
  std::string out = std::string(kMlfHeader) + "\n";
  std::set<std::string> seen;
  for (const MlfEntry& entry : entries) {
    if (entry.pattern.empty() || !IsValidUtf8(entry.pattern) ||
        entry.pattern.find_first_of("\n\r") != std::string::npos) {
      throw Error(StrCat("MLF pattern ", Quote(entry.pattern),
                         ": expected a non-empty single-line UTF-8 pattern such as \"*/utt01.lab\""));
    }
    if (!seen.insert(entry.pattern).second) {
      throw Error(StrCat("MLF pattern ", Quote(entry.pattern), ": expected each pattern once, got it twice"));
    }
    try {
      out += QuotePattern(entry.pattern) + "\n" + FormatHtkTranscription(entry.tiers, tier_names) + ".\n";
    } catch (const Error& e) {
      throw Error(StrCat("MLF pattern ", Quote(entry.pattern), ": ", e.what()));
    }
  }
  return out;
}

void WriteMlf(const std::vector<MlfEntry>& entries, const std::filesystem::path& path,
              const std::vector<std::string>& tier_names) {
  const std::string text = FormatMlf(entries, tier_names);
  WriteFileAtomically(path, text);
}

std::vector<MlfEntry> ParseMlf(std::string_view bytes, const std::string& name_for_errors,
                               const std::vector<std::string>& level_names) {
  const std::string text = DecodeTextFile(bytes, name_for_errors);
  const std::string_view all = text;
  std::vector<MlfEntry> entries;
  std::set<std::string> seen;
  int line_number = 0;
  size_t pos = 0;
  const auto next_line = [&](std::string_view* line) {
    if (pos >= all.size()) return false;
    const size_t eol = std::min(all.find('\n', pos), all.size());
    *line = all.substr(pos, eol - pos);
    pos = eol + 1;
    ++line_number;
    return true;
  };
  std::string_view line;
  bool header = false;
  while (next_line(&line)) {
    if (!Trim(line).empty()) {
      header = Trim(line) == kMlfHeader;
      break;
    }
  }
  if (!header) {
    Fail(name_for_errors, std::max(line_number, 1), "\"#!MLF!#\" on the first line of a master label file",
         line_number == 0 || Trim(line).empty() ? std::string("end of file") : Quote(Trim(line)));
  }
  while (next_line(&line)) {
    const std::string_view trimmed = Trim(line);
    if (trimmed.empty()) continue;
    const int pattern_line = line_number;
    std::string_view rest;
    bool quoted = false;
    const std::string pattern = ReadHtkString(trimmed, &rest, &quoted);
    if (!quoted) {
      Fail(name_for_errors, pattern_line, "a pattern in double quotes, e.g. \"*/utt01.lab\"", Quote(trimmed));
    }
    if (rest.substr(0, 2) == "->" || rest.substr(0, 2) == "=>") {
      Fail(name_for_errors, pattern_line, "an immediate transcription after the pattern",
           StrCat("a sub-directory definition ", Quote(trimmed), ", which is not supported"));
    }
    if (!rest.empty()) Fail(name_for_errors, pattern_line, "the pattern alone on its line", Quote(trimmed));
    if (pattern.empty() || !IsValidUtf8(pattern)) {
      Fail(name_for_errors, pattern_line, "a non-empty UTF-8 pattern", Quote(pattern));
    }
    if (!seen.insert(pattern).second) {
      Fail(name_for_errors, pattern_line, "each pattern once", StrCat(Quote(pattern), " again"));
    }
    // The transcription runs to a line holding only ".".
    const size_t body_begin = pos;
    const int body_line = line_number + 1;
    size_t body_end = std::string::npos;
    while (next_line(&line)) {
      if (Trim(line) == ".") {
        body_end = static_cast<size_t>(line.data() - all.data());
        break;
      }
    }
    if (body_end == std::string::npos) {
      Fail(name_for_errors, line_number + 1,
           StrCat("a line \".\" ending the transcription of ", Quote(pattern), " (from line ", pattern_line, ")"),
           "end of file");
    }
    const std::string_view body = all.substr(body_begin, body_end - body_begin);
    entries.push_back(MlfEntry{pattern, ParseHtkTranscription(body, level_names, name_for_errors, body_line)});
  }
  return entries;
}

std::vector<MlfEntry> ReadMlf(const std::filesystem::path& path, const std::vector<std::string>& level_names) {
  return ParseMlf(ReadFile(path), path.string(), level_names);
}

}  // namespace facework
