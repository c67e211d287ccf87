#ifndef FACEWORK_CAPTURE_C3D_IO_H_
#define FACEWORK_CAPTURE_C3D_IO_H_

#include <filesystem>
#include <string>

#include "capture/marker_set.h"
#include "core/job.h"

namespace facework {

// C3D motion capture files (c3d.org, "The C3D File Format User Guide"): the
// 3-D points of a file as a MarkerSet. Analog channels, events and force
// plates are skipped. The layout is summarised in c3d_io.cc. Per point and
// frame a file stores X, Y, Z and a residual word: negative = invalid,
// otherwise camera mask (high byte, 7 cameras) and residual (low byte, in
// units of |POINT:SCALE|; 0 = interpolated or filtered, not measured).

// How ReadC3d maps what a file says onto a MarkerSet.
struct C3dReadOptions {
  // A valid point whose residual byte is 0 is stored as a gap-filled sample
  // (MarkerSet::SetFilled), as the C3D guide defines residual 0. Files whose
  // points were all filtered (Vicon Nexus writes residual 0 for every point
  // after filtering) then read as entirely filled; set false to read such
  // points as measured with residual 0 and their camera mask.
  bool zero_residual_is_filled = true;
  // A data section shorter than the frame count (a capture cut short, or a
  // sample file trimmed without updating POINT:FRAMES) is an error unless
  // this is true; then the complete frames present are read.
  bool allow_truncated_data = false;
  void Check() const {}
};

// How WriteC3d stores a MarkerSet.
struct C3dWriteOptions {
  // |POINT:SCALE| in mm: the resolution of the stored residuals (the data are
  // floats, so it does not limit the coordinates). 0 chooses it as the C3D
  // guide asks, so that converting the file to integers loses nothing:
  //   max(largest |coordinate| / 32000, largest residual / 255), in mm,
  // and 0.1 mm for a set without valid samples. Otherwise in [1e-6, 1e6].
  double point_scale_mm = 0.0;
  // Throws facework::Error naming the field when a value is out of range.
  void Check() const;
};

// Reads the 3-D points of a C3D file in any of the three processor formats,
// integer or float. Positions become metres (POINT:UNITS "mm", "cm", "dm" or
// "m"; "mm" when absent) in the file's frame. Labels come from POINT:LABELS
// and its continuations LABELS2, LABELS3, ... (the first POINT:USED of them,
// trimmed; an empty label becomes "point<N>" with N 1-based, a repeated one
// gets "~2", "~3", ... appended); descriptions from POINT:DESCRIPTIONS and
// its continuations, "" where missing.
//
// Per frame and point: residual word < 0 -> gap; residual byte 0 -> filled
// (see C3dReadOptions); otherwise measured, residual_m = byte x |SCALE| in
// metres and camera_mask = the high byte.
//
// Frames: POINT:FRAMES (read unsigned), or when it holds 65535, TRIAL:
// ACTUAL_END_FIELD - ACTUAL_START_FIELD + 1 or POINT:LONG_FRAMES; without
// POINT:FRAMES, header words 4-5. first_frame is header word 4 (TRIAL:
// ACTUAL_START_FIELD when the header saturates at 65535). Time base:
// rate = POINT:RATE (header words 11-12 when absent), offset_s =
// (first_frame - 1) / rate, so frame 1 of a capture is at t = 0. A rate
// stored as a float is read as the shortest decimal that rounds to it
// (59.94f reads as 59.94, not 59.939998626...).
//
// Throws facework::Error, one line naming the file, the byte offset or the
// parameter, and what was expected, on: a truncated file, a parameter block
// pointer outside the file, a check byte other than 0x50, an unknown
// processor type, a malformed parameter record, a data start outside the
// file or inside the parameter section, header and parameters that disagree
// (point count, scale sign, data start, analog samples per frame), fewer
// labels than points, unknown units, a non-positive rate. Never reads out of
// bounds, loops or allocates more than the file can hold, whatever the
// bytes. A next-parameter pointer past the parameter section ends the chain
// (old SGI writers byte-swap the last pointer).
MarkerSet ReadC3d(const std::filesystem::path& path, const C3dReadOptions& options = {});
// The same on a file's bytes already in memory; messages name `path`.
MarkerSet ParseC3d(const std::string& data, const std::filesystem::path& path, const C3dReadOptions& options = {});

// Writes a float C3D file (processor 84, Intel) that every C3D reader opens:
// header block; parameter groups POINT (USED, SCALE, RATE, DATA_START,
// FRAMES, LABELS, DESCRIPTIONS, UNITS "mm", and LABELS2.../DESCRIPTIONS2...
// for more than 255 points, LONG_FRAMES beyond 65535 frames), ANALOG (USED 0,
// RATE), TRIAL (ACTUAL_START_FIELD, ACTUAL_END_FIELD: first and last frame
// as two 16-bit words, low first) and MANUFACTURER; then the frames, with
// coordinates in mm and the residual word: gap -1 (coordinates 0), filled 0,
// measured (cameras & 0x7f) << 8 | residual byte, where the residual byte is
// round(residual / |SCALE|) clamped to [1, 255] (so a measured sample stays
// measured; an unknown residual writes 1). Cameras beyond the 7th are
// dropped. The rate is that of positions' time base; first_frame goes to the
// header (its time offset is not stored otherwise).
//
// ReadC3d(WriteC3d(set)) gives back the labels, descriptions, rate,
// first_frame, validity and filled flags and camera masks (first 7 cameras)
// exactly, positions rounded to float32 mm, residuals to |SCALE|.
//
// Written atomically (core/atomic_file.h). Throws facework::Error when the
// set cannot be stored: first_frame < 1, more than 65535 markers, a label or
// description longer than 255 bytes, a parameter section beyond 255 blocks;
// facework::InternalError when the set fails MarkerSet::Check().
// The frames are encoded on `threads` threads (the same bytes for any
// count); progress one unit a frame, cancellable (then no file is written).
void WriteC3d(const MarkerSet& set, const std::filesystem::path& path, const C3dWriteOptions& options = {},
              int threads = 1, JobControl& job = NullJob());

}  // namespace facework

#endif  // FACEWORK_CAPTURE_C3D_IO_H_
