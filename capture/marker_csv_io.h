#ifndef FACEWORK_CAPTURE_MARKER_CSV_IO_H_
#define FACEWORK_CAPTURE_MARKER_CSV_IO_H_

#include <filesystem>

#include "capture/marker_set.h"
#include "core/job.h"

namespace facework {

// Marker CSV: the trajectory CSV of core/trajectory_io.h (comment line with
// rate_hz and offset_s, "time_s" column, empty cell = gap, trailing "f" =
// filled) with these columns after time_s:
//   frame                      the file frame number, first_frame + index
//   <label>.x <label>.y <label>.z   position in metres
//   <label>.res                residual in metres; empty where unknown, in
//                              a gap or for a filled sample
//   <label>.cams               camera mask as an integer (bit i = camera i);
//                              empty in a gap or for a filled sample
//   <label>.rms_px             reprojection RMS in pixels; empty where
//                              unknown, in a gap or for a filled sample
// The .res, .cams and .rms_px columns keep what triangulation knows about each sample,
// so that a CSV round trip loses nothing; they can be left out
// (MarkerCsvWriteOptions) for a file of positions only. Any tool that reads
// trajectory CSV reads the file; a spreadsheet opens it.

struct MarkerCsvWriteOptions {
  // Write the <label>.res, <label>.cams and <label>.rms_px columns.
  bool residuals_and_cameras = true;
  void Check() const {}
};

// Writes the set atomically in the layout above. Throws facework::Error if
// a label holds a comma or a line break; facework::InternalError if the set
// fails MarkerSet::Check().
// Rows formatted on `threads` threads, progress and cancellation as
// WriteTrajectoryCsv.
void WriteMarkerCsv(const MarkerSet& set, const std::filesystem::path& path, const MarkerCsvWriteOptions& options = {},
                    int threads = 1, JobControl& job = NullJob());

// Reads a marker CSV. Markers are the labels of the ".x" columns, in column
// order; ".res", ".cams" and "frame" are optional (without "frame",
// first_frame = round(offset_s x rate) + 1, the C3D convention). Descriptions
// are empty. Throws facework::Error naming the file (and the line for
// syntax errors, see ReadTrajectoryCsv) on: a column that is none of these,
// a marker without all of .x/.y/.z, x/y/z of one marker that disagree on
// being empty or filled, a negative or non-finite residual, a camera mask
// that is not an integer in [0, 2^32), frame numbers that do not count up
// by one.
MarkerSet ReadMarkerCsv(const std::filesystem::path& path);

}  // namespace facework

#endif  // FACEWORK_CAPTURE_MARKER_CSV_IO_H_
