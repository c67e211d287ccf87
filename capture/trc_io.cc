#include "capture/trc_io.h"

#include <cctype>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <limits>
#include <map>
#include <optional>
#include <sstream>
#include <string>
#include <vector>

#include "core/atomic_file.h"
#include "core/error.h"
#include "core/parallel.h"
#include "core/strings.h"

namespace facework {
namespace fs = std::filesystem;
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

bool IsNaNText(std::string_view text) {
  text = Trim(text);
  if (text.size() != 3) return false;
  return (text[0] == 'n' || text[0] == 'N') && (text[1] == 'a' || text[1] == 'A') && (text[2] == 'n' || text[2] == 'N');
}

bool EqualsIgnoreCase(std::string_view a, std::string_view b) {
  if (a.size() != b.size()) return false;
  for (size_t i = 0; i < a.size(); ++i) {
    if (std::tolower(static_cast<unsigned char>(a[i])) != std::tolower(static_cast<unsigned char>(b[i]))) return false;
  }
  return true;
}

// Units per metre of a TRC "Units" value.
std::optional<double> UnitsPerMetre(std::string_view units) {
  units = Trim(units);
  if (EqualsIgnoreCase(units, "mm")) return 1000.0;
  if (EqualsIgnoreCase(units, "cm")) return 100.0;
  if (EqualsIgnoreCase(units, "m")) return 1.0;
  return std::nullopt;
}

// Splits the text into lines without their "\n" or "\r\n".
std::vector<std::string> Lines(std::string_view text) {
  std::vector<std::string> lines = Split(text, '\n');
  if (!lines.empty() && lines.back().empty()) lines.pop_back();
  for (std::string& line : lines) {
    if (!line.empty() && line.back() == '\r') line.pop_back();
  }
  return lines;
}

[[noreturn]] void Fail(const fs::path& path, size_t line, const std::string& message) {
  throw Error(StrCat(path.string(), ":", line, ": ", message));
}

}  // namespace

void TrcWriteOptions::Check() const {
  if (units != "mm" && units != "m") {
    throw Error(StrCat("TRC write options: units must be \"mm\" or \"m\", got ", Quote(units)));
  }
}

MarkerSet ReadTrc(const fs::path& path) { return ParseTrc(ReadFile(path), path); }

MarkerSet ParseTrc(std::string_view text, const fs::path& path) {
  const std::vector<std::string> lines = Lines(text);
  if (lines.empty() || Trim(lines[0]).rfind("PathFileType", 0) != 0) {
    Fail(path, 1, "expected the TRC header \"PathFileType\t4\t(X/Y/Z)\t<file>\"");
  }
  if (lines.size() < 5) Fail(path, lines.size() + 1, "expected the 5 header lines of a TRC file, the file ends");

  // Lines 2 and 3: keys and values.
  std::map<std::string, std::string> header;
  {
    const std::vector<std::string> keys = Split(lines[1], '\t');
    const std::vector<std::string> values = Split(lines[2], '\t');
    for (size_t i = 0; i < keys.size(); ++i) {
      const std::string key(Trim(keys[i]));
      if (key.empty()) continue;
      if (i >= values.size() || Trim(values[i]).empty()) Fail(path, 3, StrCat("expected a value for ", Quote(key)));
      header[key] = std::string(Trim(values[i]));
    }
  }
  const auto value_of = [&](const char* key) -> const std::string& {
    const auto it = header.find(key);
    if (it == header.end()) Fail(path, 2, StrCat("expected the header key ", Quote(key)));
    return it->second;
  };
  double rate = 0;
  if (!ParseNumber(value_of("DataRate"), &rate) || !std::isfinite(rate) || rate <= 0) {
    Fail(path, 3, StrCat("DataRate: expected a rate > 0 Hz, got ", Quote(value_of("DataRate"))));
  }
  int64_t num_frames = 0;
  if (!ParseNumber(value_of("NumFrames"), &num_frames) || num_frames < 0) {
    Fail(path, 3, StrCat("NumFrames: expected an integer >= 0, got ", Quote(value_of("NumFrames"))));
  }
  int64_t num_markers = 0;
  if (!ParseNumber(value_of("NumMarkers"), &num_markers) || num_markers < 0) {
    Fail(path, 3, StrCat("NumMarkers: expected an integer >= 0, got ", Quote(value_of("NumMarkers"))));
  }
  const std::optional<double> units_per_metre = UnitsPerMetre(value_of("Units"));
  if (!units_per_metre) Fail(path, 3, StrCat("Units: expected mm, cm or m, got ", Quote(value_of("Units"))));
  int64_t orig_start_frame = 1;
  if (const auto it = header.find("OrigDataStartFrame"); it != header.end()) {
    if (!ParseNumber(it->second, &orig_start_frame)) {
      Fail(path, 3, StrCat("OrigDataStartFrame: expected an integer, got ", Quote(it->second)));
    }
  }

  // Line 4: labels in columns 3, 6, 9, ... (1-based).
  const std::vector<std::string> name_fields = Split(lines[3], '\t');
  if (name_fields.size() < 2 || !EqualsIgnoreCase(Trim(name_fields[0]), "Frame#") ||
      !EqualsIgnoreCase(Trim(name_fields[1]), "Time")) {
    Fail(path, 4, "expected \"Frame#\t Time\" and the marker labels");
  }
  std::vector<std::string> labels;
  for (size_t i = 2; i < name_fields.size(); ++i) {
    const std::string label(Trim(name_fields[i]));
    if (label.empty()) continue;
    if ((i - 2) % 3 != 0) {
      Fail(path, 4, StrCat("label ", Quote(label), " in column ", i + 1, ", expected labels in columns 3, 6, 9, ..."));
    }
    if ((i - 2) / 3 != labels.size()) Fail(path, 4, StrCat("no label in column ", 3 + 3 * labels.size()));
    labels.push_back(label);
  }
  if (static_cast<int64_t>(labels.size()) != num_markers) {
    Fail(path, 4, StrCat(labels.size(), " marker labels, NumMarkers (line 3) says ", num_markers));
  }

  // Data rows from line 6 on (line 5 names the X1 Y1 Z1 columns).
  const size_t num_columns = 2 + 3 * labels.size();
  std::vector<double> values;
  std::vector<int64_t> frame_numbers;
  std::vector<double> times;
  for (size_t l = 5; l < lines.size(); ++l) {
    const size_t line = l + 1;
    if (Trim(lines[l]).empty()) continue;
    const std::vector<std::string> fields = Split(lines[l], '\t');
    bool extra = fields.size() < num_columns;
    for (size_t i = num_columns; i < fields.size(); ++i) extra = extra || !Trim(fields[i]).empty();
    if (extra) {
      Fail(path, line,
           StrCat("expected ", num_columns, " columns (Frame#, Time and X Y Z for ", labels.size(), " markers), got ",
                  fields.size()));
    }
    int64_t frame_number = 0;
    if (!ParseNumber(fields[0], &frame_number)) {
      Fail(path, line, StrCat("Frame#: expected an integer, got ", Quote(fields[0])));
    }
    if (!frame_numbers.empty() && frame_number != frame_numbers.back() + 1) {
      Fail(path, line, StrCat("Frame# ", frame_number, ", expected ", frame_numbers.back() + 1));
    }
    double time = 0;
    if (!ParseNumber(fields[1], &time) || !std::isfinite(time)) {
      Fail(path, line, StrCat("Time: expected a number, got ", Quote(fields[1])));
    }
    frame_numbers.push_back(frame_number);
    times.push_back(time);
    for (size_t i = 2; i < num_columns; ++i) {
      double value = kNaN;
      if (!Trim(fields[i]).empty() && !IsNaNText(fields[i])) {
        if (!ParseNumber(fields[i], &value) || !std::isfinite(value)) {
          const size_t marker = (i - 2) / 3;
          Fail(path, line,
               StrCat("column ", i + 1, " (", "XYZ"[(i - 2) % 3], " of ", Quote(labels[marker]),
                      "): expected a number or an empty cell, got ", Quote(fields[i])));
        }
        value /= *units_per_metre;
      }
      values.push_back(value);
    }
  }
  if (static_cast<int64_t>(times.size()) != num_frames) {
    Fail(path, 3, StrCat("NumFrames says ", num_frames, ", the file has ", times.size(), " rows of data"));
  }

  const double offset_s = times.empty() ? static_cast<double>(orig_start_frame - 1) / rate : times[0];
  MarkerSet set;
  try {
    set = MakeMarkerSet(labels, TimeBase(rate, offset_s), num_frames);
  } catch (const Error& e) {
    Fail(path, 4, e.what());
  }
  set.first_frame = frame_numbers.empty() ? orig_start_frame : frame_numbers[0];
  for (int64_t f = 0; f < num_frames; ++f) {
    for (int m = 0; m < set.num_markers(); ++m) {
      const double* xyz = values.data() + (static_cast<size_t>(f) * labels.size() + static_cast<size_t>(m)) * 3;
      const Eigen::Vector3d position(xyz[0], xyz[1], xyz[2]);
      if (position.allFinite()) set.SetMeasured(f, m, position, kNaN, 0);
    }
  }
  return set;
}

void WriteTrc(const MarkerSet& set, const fs::path& path, const TrcWriteOptions& options, int threads,
              JobControl& job) {
  options.Check();
  set.Check();
  for (const std::string& label : set.labels) {
    if (label.find_first_of("\t\r\n") != std::string::npos) {
      throw Error(StrCat(path.string(), ": label ", Quote(label), " holds a tab or line break, TRC cannot store it"));
    }
  }
  const double units_per_metre = options.units == "mm" ? 1000.0 : 1.0;
  const TimeBase& tb = set.positions.time_base();
  const std::string rate = FormatDouble(tb.rate_hz());
  std::ostringstream out;
  out << "PathFileType\t4\t(X/Y/Z)\t" << path.filename().string() << "\n";
  out << "DataRate\tCameraRate\tNumFrames\tNumMarkers\tUnits\tOrigDataRate\tOrigDataStartFrame\tOrigNumFrames\n";
  out << rate << "\t" << rate << "\t" << set.num_frames() << "\t" << set.num_markers() << "\t" << options.units << "\t"
      << rate << "\t" << set.first_frame << "\t" << set.num_frames() << "\n";
  out << "Frame#\tTime";
  for (const std::string& label : set.labels) out << "\t" << label << "\t\t";
  out << "\n\t";
  for (int m = 1; m <= set.num_markers(); ++m) out << "\tX" << m << "\tY" << m << "\tZ" << m;
  out << "\n\n";
  std::string text = out.str();
  job.Begin(StrCat("writing ", path.filename().string()), set.num_frames());
  AppendInParallel(
      set.num_frames(), threads, job,
      [&](int64_t f, std::string* row) {
        *row += StrCat(set.first_frame + f, "\t", FormatDouble(tb.SecondsAt(static_cast<double>(f))));
        for (int m = 0; m < set.num_markers(); ++m) {
          if (!set.IsValid(f, m) || (set.IsFilled(f, m) && !options.write_filled)) {
            *row += "\t\t\t";
            continue;
          }
          const Eigen::Vector3d position = set.Position(f, m);
          for (int a = 0; a < 3; ++a) *row += "\t" + FormatDouble(position[a] * units_per_metre);
        }
        *row += '\n';
      },
      &text);
  WriteFileAtomically(path, text);
}

}  // namespace facework
