#include "core/trajectory.h"

#include <cmath>
#include <limits>
#include <set>

#include "core/error.h"

namespace facework {

Trajectory::Trajectory(TimeBase time_base, std::vector<std::string> channel_names,
                       int64_t num_frames)
    : time_base_(time_base), channel_names_(std::move(channel_names)) {
  if (num_frames < 0) {
    throw Error(StrCat("trajectory: frame count must be >= 0, got ", num_frames));
  }
  std::set<std::string> seen;
  for (const std::string& name : channel_names_) {
    if (name.empty()) throw Error("trajectory: channel names must not be empty");
    if (!seen.insert(name).second) {
      throw Error(StrCat("trajectory: duplicate channel name ", Quote(name)));
    }
  }
  const auto d = static_cast<Eigen::Index>(channel_names_.size());
  values_ = Matrix::Constant(num_frames, d, std::numeric_limits<double>::quiet_NaN());
  flags_ = FlagMatrix::Zero(num_frames, d);
}

std::optional<int> Trajectory::FindChannel(const std::string& name) const {
  for (size_t i = 0; i < channel_names_.size(); ++i) {
    if (channel_names_[i] == name) return static_cast<int>(i);
  }
  return std::nullopt;
}

int Trajectory::ChannelIndex(const std::string& name) const {
  const std::optional<int> index = FindChannel(name);
  if (!index) {
    throw Error(StrCat("trajectory: no channel named ", Quote(name), " (channels: ",
                       Join(channel_names_, ", "), ")"));
  }
  return *index;
}

bool Trajectory::FrameValid(int64_t frame) const {
  for (int c = 0; c < num_channels(); ++c) {
    if (!IsValid(frame, c)) return false;
  }
  return true;
}

void Trajectory::Set(int64_t frame, int channel, double value) {
  if (!std::isfinite(value)) {
    SetInvalid(frame, channel);
    return;
  }
  values_(frame, channel) = value;
  flags_(frame, channel) = kSampleValid;
}

void Trajectory::SetFilled(int64_t frame, int channel, double value) {
  FACEWORK_CHECK_MSG(std::isfinite(value), "filled sample must be finite");
  values_(frame, channel) = value;
  flags_(frame, channel) = kSampleValid | kSampleFilled;
}

void Trajectory::SetInvalid(int64_t frame, int channel) {
  values_(frame, channel) = std::numeric_limits<double>::quiet_NaN();
  flags_(frame, channel) = 0;
}

void Trajectory::SetFrame(int64_t frame, const Eigen::Ref<const Eigen::VectorXd>& row) {
  FACEWORK_CHECK_EQ(row.size(), num_channels());
  for (int c = 0; c < num_channels(); ++c) Set(frame, c, row[c]);
}

int64_t Trajectory::CountValid() const {
  int64_t count = 0;
  for (Eigen::Index i = 0; i < flags_.size(); ++i) {
    count += (flags_.data()[i] & kSampleValid) != 0;
  }
  return count;
}

Trajectory Trajectory::Slice(int64_t begin, int64_t end) const {
  FACEWORK_CHECK_MSG(0 <= begin && begin <= end && end <= num_frames(), "slice [", begin, ", ",
                     end, ") of ", num_frames(), " frames");
  Trajectory out(TimeBase(time_base_.rate_hz(), time_base_.SecondsAt(static_cast<double>(begin))),
                 channel_names_, end - begin);
  out.values_ = values_.middleRows(begin, end - begin);
  out.flags_ = flags_.middleRows(begin, end - begin);
  return out;
}

void Trajectory::Check() const {
  FACEWORK_CHECK_EQ(values_.cols(), static_cast<Eigen::Index>(channel_names_.size()));
  FACEWORK_CHECK_EQ(values_.rows(), flags_.rows());
  FACEWORK_CHECK_EQ(values_.cols(), flags_.cols());
  for (Eigen::Index i = 0; i < values_.size(); ++i) {
    const bool valid = (flags_.data()[i] & kSampleValid) != 0;
    FACEWORK_CHECK_EQ(valid, std::isfinite(values_.data()[i]));
  }
}

bool Trajectory::operator==(const Trajectory& other) const {
  if (time_base_ != other.time_base_ || channel_names_ != other.channel_names_ ||
      flags_ != other.flags_) {
    return false;
  }
  for (Eigen::Index i = 0; i < values_.size(); ++i) {
    const double a = values_.data()[i];
    const double b = other.values_.data()[i];
    if (!(a == b || (std::isnan(a) && std::isnan(b)))) return false;
  }
  return true;
}

}  // namespace facework
