#include "samples/head_motion.h"

#include <cmath>

#include "core/random.h"

namespace facework {
namespace {

constexpr double kDeg = M_PI / 180.0;
// The head pivots about a point near the atlanto-occipital joint [m].
const Eigen::Vector3d kPivot(0.0, -0.03, -0.09);

template <typename Sinusoids>
double SumOf(const Sinusoids& sinusoids, double t) {
  double x = 0.0;
  for (const auto& s : sinusoids) x += s.amplitude * std::sin(2.0 * M_PI * s.frequency_hz * t + s.phase);
  return x;
}

double RaisedCosine(double x) { return 0.5 - 0.5 * std::cos(M_PI * x); }

}  // namespace

HeadMotion::HeadMotion(uint64_t seed, double duration_s, double scale) {
  Rng rng(seed);
  const double rotation_deg[3] = {1.2, 1.5, 0.6};     // pitch, yaw, roll drift
  const double translation_m[3] = {0.003, 0.002, 0.003};
  for (int axis = 0; axis < 3; ++axis) {
    for (int j = 0; j < 3; ++j) {
      const double share = scale / std::sqrt(3.0);
      rotation_[axis].push_back({share * rotation_deg[axis] * kDeg * rng.Uniform(0.5, 1.0),
                                 rng.Uniform(0.03, 0.4), rng.Uniform(0, 2 * M_PI)});
      translation_[axis].push_back({share * translation_m[axis] * rng.Uniform(0.5, 1.0),
                                    rng.Uniform(0.03, 0.3), rng.Uniform(0, 2 * M_PI)});
    }
  }
  // Nods as a Poisson process, about one every 6 s.
  double t = rng.Uniform(0.5, 4.0);
  while (t < duration_s) {
    nods_.push_back({t, scale * rng.Uniform(1.5, 3.0) * kDeg, rng.Uniform(0.12, 0.2)});
    t += -6.0 * std::log(1.0 - rng.Uniform());
  }
}

Rigid3d HeadMotion::WorldFromHead(double t) const {
  double pitch = SumOf(rotation_[0], t);
  for (const Nod& nod : nods_) {
    const double u = (t - nod.time_s) / nod.width_s;
    if (std::abs(u) < 6) pitch += nod.amplitude_rad * std::exp(-u * u);
  }
  const double yaw = SumOf(rotation_[1], t);
  const double roll = SumOf(rotation_[2], t);
  const Eigen::Quaterniond q = Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitY()) *
                               Eigen::AngleAxisd(pitch, Eigen::Vector3d::UnitX()) *
                               Eigen::AngleAxisd(roll, Eigen::Vector3d::UnitZ());
  const Eigen::Vector3d drift(SumOf(translation_[0], t), SumOf(translation_[1], t),
                              SumOf(translation_[2], t));
  // Rotation about the pivot, then drift.
  return Rigid3d(q, kPivot - q * kPivot + drift);
}

SmileTrack::SmileTrack(uint64_t seed, double duration_s, double events_per_s) {
  Rng rng(seed);
  rest_ = rng.Uniform(0.0, 0.15);
  if (events_per_s <= 0) return;
  double t = rng.Uniform(0.0, 1.0 / events_per_s);
  while (t < duration_s) {
    events_.push_back({t, rng.Uniform(0.4, 0.8), rng.Uniform(0.5, 1.5), rng.Uniform(0.6, 1.0),
                       rng.Uniform(0.4, 0.9)});
    t += -std::log(1.0 - rng.Uniform()) / events_per_s + 2.0;
  }
}

double SmileTrack::At(double t) const {
  double s = rest_;
  for (const Event& e : events_) {
    const double u = t - e.start_s;
    double level = 0.0;
    if (u <= 0) {
      level = 0.0;
    } else if (u < e.rise_s) {
      level = RaisedCosine(u / e.rise_s);
    } else if (u < e.rise_s + e.hold_s) {
      level = 1.0;
    } else if (u < e.rise_s + e.hold_s + e.fall_s) {
      level = 1.0 - RaisedCosine((u - e.rise_s - e.hold_s) / e.fall_s);
    }
    s += e.amplitude * level;
  }
  return s;
}

}  // namespace facework
