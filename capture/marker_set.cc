#include "capture/marker_set.h"

#include <cmath>
#include <limits>

#include "core/error.h"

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
                            uint32_t cameras) {
  if (!position_m.allFinite()) {
    SetGap(frame, marker);
    return;
  }
  for (int a = 0; a < 3; ++a) positions.Set(frame, 3 * marker + a, position_m[a]);
  residual_m(frame, marker) = residual;
  camera_mask(frame, marker) = cameras;
}

void MarkerSet::SetFilled(int64_t frame, int marker, const Eigen::Vector3d& position_m) {
  FACEWORK_CHECK(position_m.allFinite());
  for (int a = 0; a < 3; ++a) positions.SetFilled(frame, 3 * marker + a, position_m[a]);
  residual_m(frame, marker) = 0.0;
  camera_mask(frame, marker) = 0;
}

void MarkerSet::SetGap(int64_t frame, int marker) {
  for (int a = 0; a < 3; ++a) positions.SetInvalid(frame, 3 * marker + a);
  residual_m(frame, marker) = std::numeric_limits<double>::quiet_NaN();
  camera_mask(frame, marker) = 0;
}

void MarkerSet::Check() const {
  positions.Check();
  FACEWORK_CHECK_EQ(positions.num_channels(), 3 * num_markers());
  FACEWORK_CHECK_EQ(static_cast<int64_t>(descriptions.size()), static_cast<int64_t>(labels.size()));
  FACEWORK_CHECK_EQ(residual_m.rows(), num_frames());
  FACEWORK_CHECK_EQ(camera_mask.rows(), num_frames());
  FACEWORK_CHECK_EQ(residual_m.cols(), num_markers());
  FACEWORK_CHECK_EQ(camera_mask.cols(), num_markers());
  for (int64_t f = 0; f < num_frames(); ++f) {
    for (int m = 0; m < num_markers(); ++m) {
      const uint8_t flags = positions.flags(f, 3 * m);
      FACEWORK_CHECK_MSG(positions.flags(f, 3 * m + 1) == flags && positions.flags(f, 3 * m + 2) == flags,
                         "marker ", labels[m], " frame ", f, ": x, y, z disagree on validity");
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
  return set;
}

}  // namespace facework
