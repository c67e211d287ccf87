#ifndef FACEWORK_CAPTURE_TRC_IO_H_
#define FACEWORK_CAPTURE_TRC_IO_H_

#include <filesystem>
#include <string>
#include <string_view>

#include "capture/marker_set.h"
#include "core/job.h"

namespace facework {

// TRC marker files (Motion Analysis "Track Row Column", as OpenSim reads and
// writes them): tab-separated text,
//   line 1: PathFileType  4  (X/Y/Z)  <file name>
//   line 2: DataRate CameraRate NumFrames NumMarkers Units OrigDataRate
//           OrigDataStartFrame OrigNumFrames
//   line 3: the values of line 2
//   line 4: Frame#  Time  <label 1>  <empty>  <empty>  <label 2> ...
//   line 5: <empty> <empty> X1 Y1 Z1 X2 Y2 Z2 ...
//   then (after an optional blank line) one row per frame: the frame
//   number, the time in seconds, and X Y Z per marker; an empty cell (or
//   NaN) is a missing coordinate.
// TRC has no notion of filled samples, residuals, cameras or descriptions.

// How WriteTrc stores coordinates.
struct TrcWriteOptions {
  // "mm" (OpenSim's usual choice) or "m".
  std::string units = "mm";
  // TRC cannot mark a sample as gap-filled: a filled sample written as a
  // value reads back as measured. By default filled samples are left out
  // (empty cells, gaps), so a TRC never passes interpolation off as
  // measurement; true writes them as values (what a tool that cannot take
  // gaps needs), and then only the source set knows which they were.
  bool write_filled = false;
  // Throws facework::Error unless units is "mm" or "m".
  void Check() const;
};

// Reads a TRC file. Coordinates become metres (Units "mm", "cm", "m"); a
// marker with any of X, Y, Z empty or NaN in a row is a gap in that frame;
// every other sample is measured with an unknown residual (NaN) and no
// cameras. The time base has rate DataRate and offset the Time of the first
// row (0 frames: (OrigDataStartFrame - 1) / DataRate); first_frame is the
// first row's Frame# (OrigDataStartFrame without rows, else 1).
//
// Throws facework::Error "<file>:<line>: ..." on: a missing or malformed
// header, a NumMarkers that disagrees with the labels of line 4, a
// NumFrames that disagrees with the rows, a row whose column count is not
// 2 + 3 x NumMarkers (trailing empty cells are allowed), a cell that is not
// a number, frame numbers that do not count up by one, a non-positive rate,
// unknown units, duplicate labels.
MarkerSet ReadTrc(const std::filesystem::path& path);
// The same on a file's text already in memory; messages name `path`.
MarkerSet ParseTrc(std::string_view text, const std::filesystem::path& path);

// Writes a TRC file in the layout above, atomically: Frame# = first_frame +
// frame index, Time = the time base's seconds of the frame, gaps as empty
// cells, filled samples as gaps too unless options.write_filled (then as
// plain values, which read back as measured); residuals, cameras and
// descriptions are not stored. Values are written with the shortest text that reads back to
// the same double (in mm that is the metre value x 1000, so a round trip is
// exact to about 1e-16 relative). Throws facework::Error if a label holds a
// tab or a line break; facework::InternalError if the set fails Check().
// The frames are formatted on `threads` threads (the same bytes for any
// count); progress one unit a frame, cancellable (then no file is written).
void WriteTrc(const MarkerSet& set, const std::filesystem::path& path, const TrcWriteOptions& options = {},
              int threads = 1, JobControl& job = NullJob());

}  // namespace facework

#endif  // FACEWORK_CAPTURE_TRC_IO_H_
