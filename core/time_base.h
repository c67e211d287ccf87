#ifndef FACEWORK_CORE_TIME_BASE_H_
#define FACEWORK_CORE_TIME_BASE_H_

#include <cstdint>

namespace facework {

// Maps frame indices to seconds and back for a regularly sampled signal:
//   t(frame) = offset_s + frame / rate_hz.
// Frame 0 is the sample taken at offset_s (seconds on the session clock).
// Frame indices may be negative (before the first sample) and fractional when
// asked for with FrameAt().
class TimeBase {
 public:
  // 100 Hz from t = 0, the virtual speaker's default rate.
  TimeBase() = default;
  // Throws facework::Error unless rate_hz is finite and > 0 and offset_s finite.
  explicit TimeBase(double rate_hz, double offset_s = 0.0);

  double rate_hz() const { return rate_hz_; }
  double offset_s() const { return offset_s_; }
  double period_s() const { return 1.0 / rate_hz_; }

  // Seconds at which a frame was sampled.
  double SecondsAt(double frame) const { return offset_s_ + frame / rate_hz_; }
  // Fractional frame index at a time; SecondsAt(FrameAt(t)) == t up to rounding.
  double FrameAt(double seconds) const { return (seconds - offset_s_) * rate_hz_; }
  // The frame sampled closest to a time (halves round away from zero).
  int64_t NearestFrame(double seconds) const;
  // The last frame sampled at or before a time, and the first at or after it.
  // A time within 1e-6 frames of a sample counts as that sample, so that
  // FloorFrame(SecondsAt(i)) == CeilFrame(SecondsAt(i)) == i despite rounding.
  int64_t FloorFrame(double seconds) const;
  int64_t CeilFrame(double seconds) const;
  // Number of frames sampled in [begin_s, end_s).
  int64_t FramesIn(double begin_s, double end_s) const;

  bool operator==(const TimeBase& other) const {
    return rate_hz_ == other.rate_hz_ && offset_s_ == other.offset_s_;
  }
  bool operator!=(const TimeBase& other) const { return !(*this == other); }

 private:
  double rate_hz_ = 100.0;
  double offset_s_ = 0.0;
};

}  // namespace facework

#endif  // FACEWORK_CORE_TIME_BASE_H_
