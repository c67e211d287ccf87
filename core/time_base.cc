#include "core/time_base.h"

#include <cmath>

#include "core/error.h"

namespace facework {
namespace {
constexpr double kSnapFrames = 1e-6;
}  // namespace

TimeBase::TimeBase(double rate_hz, double offset_s) : rate_hz_(rate_hz), offset_s_(offset_s) {
  if (!std::isfinite(rate_hz) || rate_hz <= 0.0) {
    throw Error(StrCat("time base: rate must be a finite number of Hz > 0, got ", rate_hz));
  }
  if (!std::isfinite(offset_s)) {
    throw Error(StrCat("time base: offset must be a finite number of seconds, got ", offset_s));
  }
}

int64_t TimeBase::NearestFrame(double seconds) const {
  return static_cast<int64_t>(std::llround(FrameAt(seconds)));
}

int64_t TimeBase::FloorFrame(double seconds) const {
  const double f = FrameAt(seconds);
  const double r = std::round(f);
  if (std::abs(f - r) < kSnapFrames) return static_cast<int64_t>(r);
  return static_cast<int64_t>(std::floor(f));
}

int64_t TimeBase::CeilFrame(double seconds) const {
  const double f = FrameAt(seconds);
  const double r = std::round(f);
  if (std::abs(f - r) < kSnapFrames) return static_cast<int64_t>(r);
  return static_cast<int64_t>(std::ceil(f));
}

int64_t TimeBase::FramesIn(double begin_s, double end_s) const {
  if (end_s <= begin_s) return 0;
  return CeilFrame(end_s) - CeilFrame(begin_s);
}

}  // namespace facework
