#include "capture/marker_csv_io.h"

#include <cmath>
#include <cstdint>
#include <limits>
#include <map>
#include <string>
#include <vector>

#include "core/error.h"
#include "core/strings.h"
#include "core/trajectory_io.h"

namespace facework {
namespace fs = std::filesystem;
namespace {

constexpr char kFrameColumn[] = "frame";
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// The columns of one marker in the trajectory; -1 where absent.
struct MarkerColumns {
  std::string label;
  int xyz[3] = {-1, -1, -1};
  int res = -1;
  int cams = -1;
  int rms = -1;
};

}  // namespace

void WriteMarkerCsv(const MarkerSet& set, const fs::path& path, const MarkerCsvWriteOptions& options, int threads,
                    JobControl& job) {
  options.Check();
  set.Check();
  for (const std::string& label : set.labels) {
    if (label.find_first_of(",\r\n") != std::string::npos) {
      throw Error(StrCat(path.string(), ": label ", Quote(label), " holds a comma or line break, CSV cannot store it"));
    }
  }
  const bool extras = options.residuals_and_cameras;
  const int per_marker = extras ? 6 : 3;
  std::vector<std::string> names = {kFrameColumn};
  for (const std::string& label : set.labels) {
    for (const char* suffix : {".x", ".y", ".z"}) names.push_back(label + suffix);
    if (extras) {
      names.push_back(label + ".res");
      names.push_back(label + ".cams");
      names.push_back(label + ".rms_px");
    }
  }
  Trajectory trajectory(set.positions.time_base(), names, set.num_frames());
  for (int64_t f = 0; f < set.num_frames(); ++f) {
    trajectory.Set(f, 0, static_cast<double>(set.first_frame + f));
    for (int m = 0; m < set.num_markers(); ++m) {
      const int column = 1 + per_marker * m;
      if (!set.IsValid(f, m)) continue;
      const Eigen::Vector3d position = set.Position(f, m);
      const bool filled = set.IsFilled(f, m);
      for (int a = 0; a < 3; ++a) {
        if (filled) {
          trajectory.SetFilled(f, column + a, position[a]);
        } else {
          trajectory.Set(f, column + a, position[a]);
        }
      }
      if (!extras || filled) continue;
      trajectory.Set(f, column + 3, set.residual_m(f, m));  // NaN stays empty
      trajectory.Set(f, column + 4, static_cast<double>(set.camera_mask(f, m)));
      trajectory.Set(f, column + 5, set.reprojection_px(f, m));  // NaN stays empty
    }
  }
  WriteTrajectoryCsv(trajectory, path, threads, job);
}

MarkerSet ReadMarkerCsv(const fs::path& path) {
  const Trajectory trajectory = ReadTrajectoryCsv(path);
  const auto fail = [&](const std::string& message) { throw Error(StrCat(path.string(), ": ", message)); };

  // Sort the columns into markers.
  int frame_column = -1;
  std::vector<MarkerColumns> markers;
  std::map<std::string, size_t> marker_index;
  const std::vector<std::string>& names = trajectory.channel_names();
  for (int c = 0; c < trajectory.num_channels(); ++c) {
    const std::string& name = names[c];
    if (name == kFrameColumn) {
      frame_column = c;
      continue;
    }
    const size_t dot = name.rfind('.');
    const std::string suffix = dot == std::string::npos ? std::string() : name.substr(dot + 1);
    if (dot == std::string::npos || dot == 0 ||
        (suffix != "x" && suffix != "y" && suffix != "z" && suffix != "res" && suffix != "cams" &&
         suffix != "rms_px")) {
      throw Error(StrCat(path.string(), ":2: column ", Quote(name),
                         ": expected <label>.x, .y, .z, .res, .cams, .rms_px or \"frame\""));
    }
    const std::string label = name.substr(0, dot);
    auto it = marker_index.find(label);
    if (it == marker_index.end()) {
      it = marker_index.emplace(label, markers.size()).first;
      markers.push_back(MarkerColumns{label});
    }
    MarkerColumns& marker = markers[it->second];
    if (suffix == "res") {
      marker.res = c;
    } else if (suffix == "cams") {
      marker.cams = c;
    } else if (suffix == "rms_px") {
      marker.rms = c;
    } else {
      marker.xyz[suffix[0] - 'x'] = c;
    }
  }
  std::vector<std::string> labels;
  for (const MarkerColumns& marker : markers) {
    for (int a = 0; a < 3; ++a) {
      if (marker.xyz[a] < 0) {
        throw Error(StrCat(path.string(), ":2: marker ", Quote(marker.label), ": missing the column ",
                           Quote(marker.label + "." + "xyz"[a])));
      }
    }
    labels.push_back(marker.label);
  }

  const TimeBase& tb = trajectory.time_base();
  MarkerSet set = MakeMarkerSet(labels, tb, trajectory.num_frames());
  set.first_frame = std::llround(tb.offset_s() * tb.rate_hz()) + 1;
  if (frame_column >= 0 && trajectory.num_frames() > 0) {
    for (int64_t f = 0; f < trajectory.num_frames(); ++f) {
      const double value = trajectory.value(f, frame_column);
      const double expected = static_cast<double>(set.first_frame + f);
      if (f == 0 && std::isfinite(value) && value == std::round(value) && std::fabs(value) < 1e15) {
        set.first_frame = static_cast<int64_t>(value);
      } else if (value != expected) {
        fail(StrCat("frame ", f, " (line ", f + 3, "): column \"frame\" holds ", value, ", expected ",
                    f == 0 ? std::string("an integer") : FormatDouble(expected)));
      }
    }
  }
  for (int64_t f = 0; f < trajectory.num_frames(); ++f) {
    for (int m = 0; m < set.num_markers(); ++m) {
      const MarkerColumns& marker = markers[m];
      const uint8_t flags = trajectory.flags(f, marker.xyz[0]);
      if (trajectory.flags(f, marker.xyz[1]) != flags || trajectory.flags(f, marker.xyz[2]) != flags) {
        fail(StrCat("frame ", f, " (line ", f + 3, "): marker ", Quote(marker.label),
                    ": x, y, z must be all empty, all measured or all filled (\"f\")"));
      }
      if ((flags & kSampleValid) == 0) continue;
      const Eigen::Vector3d position(trajectory.value(f, marker.xyz[0]), trajectory.value(f, marker.xyz[1]),
                                     trajectory.value(f, marker.xyz[2]));
      if (flags & kSampleFilled) {
        set.SetFilled(f, m, position);
        continue;
      }
      double residual = kNaN;
      if (marker.res >= 0 && trajectory.IsValid(f, marker.res)) {
        residual = trajectory.value(f, marker.res);
        if (residual < 0) {
          fail(StrCat("frame ", f, " (line ", f + 3, "): ", Quote(marker.label + ".res"),
                      ": expected a residual >= 0, got ", residual));
        }
      }
      uint32_t cameras = 0;
      if (marker.cams >= 0 && trajectory.IsValid(f, marker.cams)) {
        const double value = trajectory.value(f, marker.cams);
        if (value < 0 || value > 4294967295.0 || value != std::round(value)) {
          fail(StrCat("frame ", f, " (line ", f + 3, "): ", Quote(marker.label + ".cams"),
                      ": expected a camera mask, an integer in [0, 2^32), got ", value));
        }
        cameras = static_cast<uint32_t>(value);
      }
      double rms = kNaN;
      if (marker.rms >= 0 && trajectory.IsValid(f, marker.rms)) {
        rms = trajectory.value(f, marker.rms);
        if (!(rms >= 0)) {
          fail(StrCat("frame ", f, " (line ", f + 3, "): ", Quote(marker.label + ".rms_px"),
                      ": expected a reprojection RMS >= 0, got ", rms));
        }
      }
      set.SetMeasured(f, m, position, residual, cameras, rms);
    }
  }
  return set;
}

}  // namespace facework
