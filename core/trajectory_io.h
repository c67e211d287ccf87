#ifndef FACEWORK_CORE_TRAJECTORY_IO_H_
#define FACEWORK_CORE_TRAJECTORY_IO_H_

#include <filesystem>
#include <string>

#include "core/job.h"
#include "core/trajectory.h"

namespace facework {

// CSV: a header "time_s,<channel>,..." then one row per frame. An invalid
// sample is an empty cell; a filled sample is written with a trailing "f"
// ("12.5f") so that gap-filled values survive a round trip. Values are written
// with the shortest representation that reads back exactly. The rate and
// offset are stored in a first comment line "# facework trajectory rate_hz=..
// offset_s=..", so a spreadsheet still opens the file.
// The rows are formatted on `threads` threads (the same bytes for any
// count); progress one unit a frame, cancellable (then no file is written).
void WriteTrajectoryCsv(const Trajectory& trajectory, const std::filesystem::path& path, int threads = 1,
                        JobControl& job = NullJob());
Trajectory ReadTrajectoryCsv(const std::filesystem::path& path);
// The same on a file's text already in memory; messages name `path`.
Trajectory ParseTrajectoryCsv(const std::string& text, const std::filesystem::path& path);

// Binary (.ftraj), little-endian:
//   "FWTRAJ\0\0" (8 bytes) | u32 version=1 | u32 value_bytes (4 or 8)
//   | f64 rate_hz | f64 offset_s | u64 num_frames | u32 num_channels
//   | per channel: u32 length, UTF-8 name
//   | num_frames x num_channels values (float32 or float64, frame-major)
//   | num_frames x num_channels u8 flags (see SampleFlag).
// float32 halves the size for bead positions; values are rounded to it.
enum class ValuePrecision { kFloat32, kFloat64 };
void WriteTrajectoryBinary(const Trajectory& trajectory, const std::filesystem::path& path,
                           ValuePrecision precision = ValuePrecision::kFloat64);
Trajectory ReadTrajectoryBinary(const std::filesystem::path& path);
// The same on a file's bytes already in memory; messages name `path`.
Trajectory ParseTrajectoryBinary(const std::string& data, const std::filesystem::path& path);

// Reads either format, chosen by the extension (.csv or .ftraj).
Trajectory ReadTrajectory(const std::filesystem::path& path);

}  // namespace facework

#endif  // FACEWORK_CORE_TRAJECTORY_IO_H_
