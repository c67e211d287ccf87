#ifndef FACEWORK_CORE_TRAJECTORY_H_
#define FACEWORK_CORE_TRAJECTORY_H_

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "core/time_base.h"

namespace facework {

// Per-sample flags of a trajectory, combined bitwise.
enum SampleFlag : uint8_t {
  kSampleValid = 1,   // the sample holds a value
  kSampleFilled = 2,  // the value was interpolated by gap filling, not measured
};

// A multichannel signal: num_frames() x num_channels() samples at a time base,
// with named channels and a per-sample validity mask. Frames are rows and a row
// is contiguous in memory. An invalid sample's value is NaN, so that using it
// by mistake poisons a result instead of silently reading zero.
//
// Examples: 6 articulatory parameters at 100 Hz (channels "jaw_open", ...), or
// 3-D bead positions with channels "b012.x", "b012.y", "b012.z".
class Trajectory {
 public:
  using Matrix = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
  using FlagMatrix = Eigen::Matrix<uint8_t, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

  Trajectory() = default;
  // All samples start invalid. Throws facework::Error on duplicate or empty
  // channel names or a negative frame count.
  Trajectory(TimeBase time_base, std::vector<std::string> channel_names, int64_t num_frames);

  int64_t num_frames() const { return values_.rows(); }
  int num_channels() const { return static_cast<int>(channel_names_.size()); }
  const TimeBase& time_base() const { return time_base_; }
  void set_time_base(const TimeBase& time_base) { time_base_ = time_base; }
  const std::vector<std::string>& channel_names() const { return channel_names_; }

  // Index of a named channel, or nullopt / a facework::Error naming it.
  std::optional<int> FindChannel(const std::string& name) const;
  int ChannelIndex(const std::string& name) const;

  // Reads a sample (NaN when invalid).
  double value(int64_t frame, int channel) const { return values_(frame, channel); }
  uint8_t flags(int64_t frame, int channel) const { return flags_(frame, channel); }
  bool IsValid(int64_t frame, int channel) const {
    return (flags_(frame, channel) & kSampleValid) != 0;
  }
  bool IsFilled(int64_t frame, int channel) const {
    return (flags_(frame, channel) & kSampleFilled) != 0;
  }
  // True when every channel of the frame is valid.
  bool FrameValid(int64_t frame) const;

  // Sets a measured sample; a non-finite value makes the sample invalid.
  void Set(int64_t frame, int channel, double value);
  // Sets a sample produced by gap filling (valid and flagged filled).
  void SetFilled(int64_t frame, int channel, double value);
  void SetInvalid(int64_t frame, int channel);
  // Sets every channel of a frame from a row of values (non-finite -> invalid).
  void SetFrame(int64_t frame, const Eigen::Ref<const Eigen::VectorXd>& row);

  const Matrix& values() const { return values_; }
  const FlagMatrix& flag_matrix() const { return flags_; }

  // Number of valid samples over all frames and channels.
  int64_t CountValid() const;
  // Frames [begin, end) as a new trajectory whose time base is shifted so that
  // every frame keeps its time on the session clock.
  Trajectory Slice(int64_t begin, int64_t end) const;

  // Throws facework::InternalError if the mask and the values disagree.
  void Check() const;

  bool operator==(const Trajectory& other) const;

 private:
  TimeBase time_base_;
  std::vector<std::string> channel_names_;
  Matrix values_;
  FlagMatrix flags_;
};

}  // namespace facework

#endif  // FACEWORK_CORE_TRAJECTORY_H_
