#include "core/trajectory_io.h"

#include <charconv>
#include <cmath>
#include <cstring>
#include <limits>
#include <sstream>

#include "core/atomic_file.h"
#include "core/byte_io.h"
#include "core/error.h"
#include "core/parallel.h"
#include "core/strings.h"

namespace facework {
namespace fs = std::filesystem;
namespace {

constexpr char kMagic[8] = {'F', 'W', 'T', 'R', 'A', 'J', '\0', '\0'};
constexpr uint32_t kBinaryVersion = 1;
constexpr char kCsvComment[] = "# facework trajectory";

bool ParseDouble(std::string_view text, double* value) {
  text = Trim(text);
  if (text.empty()) return false;
  const char* end = text.data() + text.size();
  const auto result = std::from_chars(text.data(), end, *value);
  return result.ec == std::errc() && result.ptr == end;
}

// Reads "key=value" from the comment line.
double ParseHeaderField(const std::string& line, const std::string& key, const fs::path& path) {
  const size_t pos = line.find(key + "=");
  double value = 0;
  if (pos == std::string::npos) {
    throw Error(StrCat(path.string(), ":1: expected ", key, "=<number> in the header comment"));
  }
  const size_t start = pos + key.size() + 1;
  const size_t end = line.find(' ', start);
  if (!ParseDouble(line.substr(start, end == std::string::npos ? end : end - start), &value)) {
    throw Error(StrCat(path.string(), ":1: ", key, " is not a number"));
  }
  return value;
}


}  // namespace

void WriteTrajectoryCsv(const Trajectory& trajectory, const fs::path& path, int threads, JobControl& job) {
  const TimeBase& tb = trajectory.time_base();
  std::string out = StrCat(kCsvComment, " rate_hz=", FormatDouble(tb.rate_hz()),
                           " offset_s=", FormatDouble(tb.offset_s()), "\ntime_s");
  for (const std::string& name : trajectory.channel_names()) out += "," + name;
  out += "\n";
  job.Begin(StrCat("writing ", path.filename().string()), trajectory.num_frames());
  AppendInParallel(
      trajectory.num_frames(), threads, job,
      [&](int64_t t, std::string* row) {
        *row += FormatDouble(tb.SecondsAt(static_cast<double>(t)));
        for (int c = 0; c < trajectory.num_channels(); ++c) {
          *row += ',';
          if (trajectory.IsValid(t, c)) {
            *row += FormatDouble(trajectory.value(t, c));
            if (trajectory.IsFilled(t, c)) *row += 'f';
          }
        }
        *row += '\n';
      },
      &out);
  WriteFileAtomically(path, out);
}

Trajectory ReadTrajectoryCsv(const fs::path& path) { return ParseTrajectoryCsv(ReadFile(path), path); }

Trajectory ParseTrajectoryCsv(const std::string& text, const fs::path& path) {
  std::istringstream in(text);
  std::string line;
  if (!std::getline(in, line) || line.rfind(kCsvComment, 0) != 0) {
    throw Error(StrCat(path.string(), ":1: expected the header comment \"", kCsvComment,
                       " rate_hz=.. offset_s=..\""));
  }
  TimeBase tb;
  try {
    tb = TimeBase(ParseHeaderField(line, "rate_hz", path), ParseHeaderField(line, "offset_s", path));
  } catch (const Error& e) {
    if (std::string(e.what()).rfind(path.string(), 0) == 0) throw;
    throw Error(StrCat(path.string(), ":1: ", e.what()));
  }
  if (!std::getline(in, line)) throw Error(StrCat(path.string(), ":2: expected the column names"));
  if (!line.empty() && line.back() == '\r') line.pop_back();
  std::vector<std::string> columns = Split(line, ',');
  if (columns.empty() || columns[0] != "time_s") {
    throw Error(StrCat(path.string(), ":2: expected the first column to be \"time_s\""));
  }
  columns.erase(columns.begin());
  std::vector<std::vector<std::string>> rows;
  std::vector<int> row_lines;
  int line_number = 2;
  while (std::getline(in, line)) {
    ++line_number;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (line.empty()) continue;
    std::vector<std::string> fields = Split(line, ',');
    if (fields.size() != columns.size() + 1) {
      throw Error(StrCat(path.string(), ":", line_number, ": expected ", columns.size() + 1,
                         " fields, got ", fields.size()));
    }
    rows.push_back(std::move(fields));
    row_lines.push_back(line_number);
  }
  Trajectory trajectory;
  try {
    trajectory = Trajectory(tb, columns, static_cast<int64_t>(rows.size()));
  } catch (const Error& e) {
    throw Error(StrCat(path.string(), ":2: ", e.what()));
  }
  for (size_t t = 0; t < rows.size(); ++t) {
    const int row_line = row_lines[t];
    for (size_t c = 0; c < columns.size(); ++c) {
      std::string_view cell = Trim(rows[t][c + 1]);
      if (cell.empty()) continue;
      const bool filled = cell.back() == 'f';
      if (filled) cell.remove_suffix(1);
      double value = 0;
      if (!ParseDouble(cell, &value) || !std::isfinite(value)) {
        throw Error(StrCat(path.string(), ":", row_line, ": column ", Quote(columns[c]),
                           ": expected a finite number or an empty cell, got ", Quote(cell)));
      }
      if (filled) {
        trajectory.SetFilled(static_cast<int64_t>(t), static_cast<int>(c), value);
      } else {
        trajectory.Set(static_cast<int64_t>(t), static_cast<int>(c), value);
      }
    }
  }
  return trajectory;
}

void WriteTrajectoryBinary(const Trajectory& trajectory, const fs::path& path,
                           ValuePrecision precision) {
  std::string out;
  const int64_t n = trajectory.num_frames() * trajectory.num_channels();
  const uint32_t value_bytes = precision == ValuePrecision::kFloat32 ? 4 : 8;
  out.reserve(64 + static_cast<size_t>(n) * (value_bytes + 1));
  out.append(kMagic, sizeof(kMagic));
  AppendBytes<uint32_t>(&out, kBinaryVersion);
  AppendBytes<uint32_t>(&out, value_bytes);
  AppendBytes<double>(&out, trajectory.time_base().rate_hz());
  AppendBytes<double>(&out, trajectory.time_base().offset_s());
  AppendBytes<uint64_t>(&out, static_cast<uint64_t>(trajectory.num_frames()));
  AppendBytes<uint32_t>(&out, static_cast<uint32_t>(trajectory.num_channels()));
  for (const std::string& name : trajectory.channel_names()) {
    AppendString(&out, name);
  }
  const double* values = trajectory.values().data();
  for (int64_t i = 0; i < n; ++i) {
    if (value_bytes == 4) {
      AppendBytes<float>(&out, static_cast<float>(values[i]));
    } else {
      AppendBytes<double>(&out, values[i]);
    }
  }
  const uint8_t* flags = trajectory.flag_matrix().data();
  out.append(reinterpret_cast<const char*>(flags), static_cast<size_t>(n));
  WriteFileAtomically(path, out);
}

Trajectory ReadTrajectoryBinary(const fs::path& path) { return ParseTrajectoryBinary(ReadFile(path), path); }

Trajectory ParseTrajectoryBinary(const std::string& data, const fs::path& path) {
  ByteReader reader(data, path);
  if (std::memcmp(reader.Take(sizeof(kMagic), "the FWTRAJ magic"), kMagic, sizeof(kMagic)) != 0) {
    throw Error(StrCat(path.string(), ": not a facework trajectory (bad magic at byte 0)"));
  }
  const auto version = reader.Read<uint32_t>("the version");
  if (version != kBinaryVersion) {
    throw Error(StrCat(path.string(), ": byte 8: unsupported version ", version, ", expected ",
                       kBinaryVersion));
  }
  const auto value_bytes = reader.Read<uint32_t>("the value size");
  if (value_bytes != 4 && value_bytes != 8) {
    throw Error(StrCat(path.string(), ": byte 12: value size must be 4 or 8, got ", value_bytes));
  }
  const auto rate = reader.Read<double>("the rate");
  const auto offset = reader.Read<double>("the offset");
  const auto frames = reader.Read<uint64_t>("the frame count");
  const auto channels = reader.Read<uint32_t>("the channel count");
  std::vector<std::string> names;
  for (uint32_t c = 0; c < channels; ++c) {
    names.push_back(reader.ReadString("a channel name"));
  }
  const uint64_t n = frames * channels;
  if (channels != 0 && (frames > reader.remaining() || n * (value_bytes + 1) != reader.remaining())) {
    throw Error(StrCat(path.string(), ": expected ", frames, " frames x ", channels,
                       " channels of data after byte ", reader.pos(), ", file has ",
                       reader.remaining(), " bytes left"));
  }
  TimeBase tb;
  try {
    tb = TimeBase(rate, offset);
  } catch (const Error& e) {
    throw Error(StrCat(path.string(), ": ", e.what()));
  }
  Trajectory trajectory;
  try {
    trajectory = Trajectory(tb, names, static_cast<int64_t>(frames));
  } catch (const Error& e) {
    throw Error(StrCat(path.string(), ": ", e.what()));
  }
  const char* values = reader.Take(n * value_bytes, "the values");
  const auto* flags = reinterpret_cast<const uint8_t*>(reader.Take(n, "the flags"));
  for (uint64_t i = 0; i < n; ++i) {
    double value;
    if (value_bytes == 4) {
      float f;
      std::memcpy(&f, values + i * 4, 4);
      value = f;
    } else {
      std::memcpy(&value, values + i * 8, 8);
    }
    const auto t = static_cast<int64_t>(i / channels);
    const auto c = static_cast<int>(i % channels);
    const bool valid = (flags[i] & kSampleValid) != 0;
    if (valid != std::isfinite(value)) {
      throw Error(StrCat(path.string(), ": frame ", t, " channel ", Quote(names[c]),
                         ": flags say ", valid ? "valid" : "invalid", " but the value is ",
                         value));
    }
    if (!valid) continue;
    if (flags[i] & kSampleFilled) {
      trajectory.SetFilled(t, c, value);
    } else {
      trajectory.Set(t, c, value);
    }
  }
  return trajectory;
}

Trajectory ReadTrajectory(const fs::path& path) {
  const std::string ext = path.extension().string();
  if (ext == ".csv") return ReadTrajectoryCsv(path);
  if (ext == ".ftraj") return ReadTrajectoryBinary(path);
  throw Error(StrCat(path.string(), ": unknown trajectory format, expected .csv or .ftraj"));
}

}  // namespace facework
