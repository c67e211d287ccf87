#include "capture/marker_io.h"

#include <cctype>
#include <string>

#include "capture/c3d_io.h"
#include "capture/marker_csv_io.h"
#include "capture/trc_io.h"
#include "core/error.h"
#include "core/strings.h"

namespace facework {
namespace fs = std::filesystem;
namespace {

enum class MarkerFormat { kC3d, kTrc, kCsv };

MarkerFormat FormatOf(const fs::path& path) {
  std::string extension = path.extension().string();
  for (char& c : extension) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  if (extension == ".c3d") return MarkerFormat::kC3d;
  if (extension == ".trc") return MarkerFormat::kTrc;
  if (extension == ".csv") return MarkerFormat::kCsv;
  throw Error(StrCat(path.string(), ": unknown marker file format ", Quote(path.extension().string()),
                     ", expected .c3d, .trc or .csv"));
}

}  // namespace

MarkerSet ReadMarkers(const fs::path& path) {
  switch (FormatOf(path)) {
    case MarkerFormat::kC3d:
      return ReadC3d(path);
    case MarkerFormat::kTrc:
      return ReadTrc(path);
    case MarkerFormat::kCsv:
      return ReadMarkerCsv(path);
  }
  throw InternalError("unreachable marker format");
}

void WriteMarkers(const MarkerSet& set, const fs::path& path, int threads, JobControl& job) {
  switch (FormatOf(path)) {
    case MarkerFormat::kC3d:
      WriteC3d(set, path, {}, threads, job);
      return;
    case MarkerFormat::kTrc:
      WriteTrc(set, path, {}, threads, job);
      return;
    case MarkerFormat::kCsv:
      WriteMarkerCsv(set, path, {}, threads, job);
      return;
  }
}

}  // namespace facework
