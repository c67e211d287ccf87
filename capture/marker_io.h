#ifndef FACEWORK_CAPTURE_MARKER_IO_H_
#define FACEWORK_CAPTURE_MARKER_IO_H_

#include <filesystem>

#include "capture/marker_set.h"
#include "core/job.h"

namespace facework {

// Reads a marker file in the format named by its extension (case ignored):
// .c3d (ReadC3d with default options), .trc (ReadTrc) or .csv
// (ReadMarkerCsv). Throws facework::Error naming the file for any other
// extension, and whatever the format's reader throws.
MarkerSet ReadMarkers(const std::filesystem::path& path);

// Writes a marker file in the format named by its extension (.c3d, .trc or
// .csv, case ignored), with that writer's default options, atomically, the
// frames formatted on `threads` threads (progress one unit a frame,
// cancellable). Throws facework::Error naming the file for any other
// extension.
void WriteMarkers(const MarkerSet& set, const std::filesystem::path& path, int threads = 1,
                  JobControl& job = NullJob());

}  // namespace facework

#endif  // FACEWORK_CAPTURE_MARKER_IO_H_
