#ifndef FACEWORK_SAMPLES_HEAD_MOTION_H_
#define FACEWORK_SAMPLES_HEAD_MOTION_H_

#include <cstdint>
#include <vector>

#include "core/rigid3.h"

namespace facework {

// Small, realistic rigid head motion of a seated speaker: slow drift (sums of
// sinusoids of 0.03-0.4 Hz), occasional nods (Gaussian pitch pulses about
// 0.3 s long, about one every 6 s) and a little sway, rotating about a pivot
// near the top of the neck. Amplitudes: about 1.5 degrees and 3 mm of drift,
// nods of 1.5-3 degrees. A continuous function of time, so that motion blur
// and any frame rate can sample it.
class HeadMotion {
 public:
  // `duration_s` bounds where nods are placed; `scale` multiplies all
  // amplitudes (0 gives a still head).
  HeadMotion(uint64_t seed, double duration_s, double scale = 1.0);

  // world_from_head at time t [s]: the rest pose (head frame = world frame)
  // times the motion.
  Rigid3d WorldFromHead(double t_s) const;

 private:
  struct Sinusoid {
    double amplitude, frequency_hz, phase;
  };
  struct Nod {
    double time_s, amplitude_rad, width_s;
  };
  std::vector<Sinusoid> rotation_[3];
  std::vector<Sinusoid> translation_[3];
  std::vector<Nod> nods_;
};

// The slow non-speech component: a resting level with occasional smiles
// (raised-cosine onsets and offsets over about a second).
class SmileTrack {
 public:
  SmileTrack(uint64_t seed, double duration_s, double events_per_s = 0.08);
  double At(double t_s) const;

 private:
  struct Event {
    double start_s, rise_s, hold_s, fall_s, amplitude;
  };
  double rest_ = 0.0;
  std::vector<Event> events_;
};

}  // namespace facework

#endif  // FACEWORK_SAMPLES_HEAD_MOTION_H_
