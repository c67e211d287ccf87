#include "capture/marker_set.h"

#include <cmath>
#include <limits>

#include "core/error.h"
#include "core/strings.h"
#include "core/trajectory_io.h"

namespace facework {

int MarkerSet::FindMarker(const std::string& label) const {
  for (int m = 0; m < num_markers(); ++m) {
    if (labels[m] == label) return m;
  }
  return -1;
}

Eigen::Vector3d MarkerSet::Position(int64_t frame, int marker) const {
  return {positions.value(frame, 3 * marker), positions.value(frame, 3 * marker + 1),
          positions.value(frame, 3 * marker + 2)};
}

void MarkerSet::SetMeasured(int64_t frame, int marker, const Eigen::Vector3d& position_m, double residual,
                            uint32_t cameras, double reprojection) {
  if (!position_m.allFinite()) {
    SetGap(frame, marker);
    return;
  }
  for (int a = 0; a < 3; ++a) positions.Set(frame, 3 * marker + a, position_m[a]);
  residual_m(frame, marker) = residual;
  camera_mask(frame, marker) = cameras;
  reprojection_px(frame, marker) = reprojection;
}

void MarkerSet::SetFilled(int64_t frame, int marker, const Eigen::Vector3d& position_m) {
  FACEWORK_CHECK(position_m.allFinite());
  for (int a = 0; a < 3; ++a) positions.SetFilled(frame, 3 * marker + a, position_m[a]);
  residual_m(frame, marker) = 0.0;
  camera_mask(frame, marker) = 0;
  reprojection_px(frame, marker) = std::numeric_limits<double>::quiet_NaN();
}

void MarkerSet::SetGap(int64_t frame, int marker) {
  for (int a = 0; a < 3; ++a) positions.SetInvalid(frame, 3 * marker + a);
  residual_m(frame, marker) = std::numeric_limits<double>::quiet_NaN();
  camera_mask(frame, marker) = 0;
  reprojection_px(frame, marker) = std::numeric_limits<double>::quiet_NaN();
}

void MarkerSet::Check() const {
  positions.Check();
  FACEWORK_CHECK_EQ(positions.num_channels(), 3 * num_markers());
  FACEWORK_CHECK_EQ(static_cast<int64_t>(descriptions.size()), static_cast<int64_t>(labels.size()));
  FACEWORK_CHECK_EQ(residual_m.rows(), num_frames());
  FACEWORK_CHECK_EQ(camera_mask.rows(), num_frames());
  FACEWORK_CHECK_EQ(residual_m.cols(), num_markers());
  FACEWORK_CHECK_EQ(camera_mask.cols(), num_markers());
  FACEWORK_CHECK_EQ(reprojection_px.rows(), num_frames());
  FACEWORK_CHECK_EQ(reprojection_px.cols(), num_markers());
  for (int64_t f = 0; f < num_frames(); ++f) {
    for (int m = 0; m < num_markers(); ++m) {
      const uint8_t flags = positions.flags(f, 3 * m);
      FACEWORK_CHECK_MSG(positions.flags(f, 3 * m + 1) == flags && positions.flags(f, 3 * m + 2) == flags, "marker ",
                         labels[m], " frame ", f, ": x, y, z disagree on validity");
    }
  }
}

std::vector<std::string> MarkerChannelNames(const std::vector<std::string>& labels) {
  std::vector<std::string> names;
  names.reserve(3 * labels.size());
  for (const std::string& label : labels) {
    for (const char* axis : {".x", ".y", ".z"}) names.push_back(label + axis);
  }
  return names;
}

MarkerSet MakeMarkerSet(const std::vector<std::string>& labels, const TimeBase& time_base, int64_t num_frames) {
  MarkerSet set;
  set.labels = labels;
  set.descriptions.assign(labels.size(), "");
  set.positions = Trajectory(time_base, MarkerChannelNames(labels), num_frames);
  const int n = static_cast<int>(labels.size());
  set.residual_m = Eigen::MatrixXd::Constant(num_frames, n, std::numeric_limits<double>::quiet_NaN());
  set.camera_mask = Eigen::Matrix<uint32_t, Eigen::Dynamic, Eigen::Dynamic>::Zero(num_frames, n);
  set.reprojection_px = Eigen::MatrixXd::Constant(num_frames, n, std::numeric_limits<double>::quiet_NaN());
  return set;
}

namespace {

std::filesystem::path QualityPath(const std::filesystem::path& stem) {
  return stem.parent_path() / (stem.filename().string() + "_quality.ftraj");
}

}  // namespace

void WriteMarkerSetBinary(const MarkerSet& set, const std::filesystem::path& stem) {
  set.Check();
  std::vector<std::string> names;
  for (const std::string& label : set.labels) {
    names.push_back(label + ".residual_m");
    names.push_back(label + ".cameras");
    names.push_back(label + ".reprojection_px");
  }
  Trajectory quality(set.positions.time_base(), names, set.num_frames());
  for (int64_t f = 0; f < set.num_frames(); ++f) {
    for (int m = 0; m < set.num_markers(); ++m) {
      quality.Set(f, 3 * m, set.residual_m(f, m));
      quality.Set(f, 3 * m + 1, set.IsValid(f, m) ? static_cast<double>(set.camera_mask(f, m)) : NAN);
      quality.Set(f, 3 * m + 2, set.reprojection_px(f, m));
    }
  }
  WriteTrajectoryBinary(set.positions, stem.parent_path() / (stem.filename().string() + ".ftraj"));
  WriteTrajectoryBinary(quality, QualityPath(stem));
}

MarkerSet ReadMarkerSetBinary(const std::filesystem::path& stem) {
  const std::filesystem::path path = stem.parent_path() / (stem.filename().string() + ".ftraj");
  Trajectory positions = ReadTrajectoryBinary(path);
  std::vector<std::string> labels;
  for (int c = 0; c < positions.num_channels(); c += 3) {
    const std::string& name = positions.channel_names()[c];
    const std::string label = name.size() > 2 ? name.substr(0, name.size() - 2) : "";
    if (c + 2 >= positions.num_channels() || name != label + ".x" || positions.channel_names()[c + 1] != label + ".y" ||
        positions.channel_names()[c + 2] != label + ".z") {
      throw Error(StrCat(path.string(), ": channel ", c, " (", name, "): expected <label>.x, .y, .z triples"));
    }
    labels.push_back(label);
  }
  MarkerSet set = MakeMarkerSet(labels, positions.time_base(), positions.num_frames());
  set.positions = std::move(positions);
  const std::filesystem::path quality_path = QualityPath(stem);
  const Trajectory quality = ReadTrajectoryBinary(quality_path);
  // Three channels a marker, or the two of earlier versions.
  const int per_marker = quality.num_channels() == 2 * set.num_markers() && set.num_markers() > 0 ? 2 : 3;
  if (quality.num_frames() != set.num_frames() || quality.num_channels() != per_marker * set.num_markers()) {
    throw Error(StrCat(quality_path.string(), ": expected ", set.num_frames(), " frames of ", 3 * set.num_markers(),
                       " channels to match ", path.string(), ", got ", quality.num_frames(), " of ",
                       quality.num_channels()));
  }
  for (int64_t f = 0; f < set.num_frames(); ++f) {
    for (int m = 0; m < set.num_markers(); ++m) {
      set.residual_m(f, m) = quality.value(f, per_marker * m);
      const double cameras = quality.value(f, per_marker * m + 1);
      set.camera_mask(f, m) = std::isfinite(cameras) ? static_cast<uint32_t>(cameras) : 0u;
      if (per_marker == 3) set.reprojection_px(f, m) = quality.value(f, 3 * m + 2);
    }
  }
  set.Check();
  return set;
}

}  // namespace facework
