#ifndef FACEWORK_CAPTURE_SUBPIXEL_PHASE_H_
#define FACEWORK_CAPTURE_SUBPIXEL_PHASE_H_

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include <Eigen/Core>

namespace facework {

// The sub-pixel phase bias of bead centres ("pixel locking") and its
// correction by histogram equalisation.
//
// A centre read from sampled pixels is off by a periodic function of where
// the true centre falls on the pixel grid: the detector's thresholds and
// saturation weights are not linear in the pixels, so its centroid is
// pulled towards pixel centres (period 1 px) and, where the colour was
// subsampled, by the 2 × 2 chroma blocks on even coordinates (JPEG 4:2:0:
// ±0.05 px on the sample session, docs/RESULTS.md). As the head moves a
// bead's phase drifts slowly, so this bias does not average out over frames:
// it reaches the head pose and, through the chin, jaw advance.
//
// Over a session the true phases of many beads are spread uniformly over
// the period P, so the bias is seen in the detected phases alone: if the
// detected phase is g(φ) = φ + b(φ) for a true phase φ uniform on [0, P),
// the detected phases' cumulative distribution F satisfies F(g(φ)) = φ / P,
// and the true phase is P · F(detected) up to a constant. The constant (a
// shift of every centre of a camera) is a gauge the calibration and the
// head frame absorb; it is chosen so that the correction has zero mean over
// a period. Particle image velocimetry corrects its peak locking in the same
// way, from the histogram of sub-pixel displacements. Each image axis is
// corrected by its own phase.
struct SubpixelPhaseOptions {
  bool enabled = true;
  // The period of the bias [px]: 2 covers both the 1-px pixel grid and 4:2:0
  // chroma blocks.
  double period_px = 2.0;
  // Histogram bins over one period (>= 4); the correction is linear between
  // the bins' centres.
  int bins = 16;
  // Fewer centres than this give no correction (identity): the histogram's
  // noise would exceed the bias.
  int64_t min_samples = 2000;
  // The phases must be spread by many beads moving over pixels; a few beads
  // that hardly move make spikes that equalisation would turn into offsets.
  // EstimateSubpixelPhase() therefore compares the corrections of two
  // halves of the beads and applies the whole one only when its RMS over
  // the bins is at least this many times its noise.
  double min_signal_to_noise = 2.0;

  // Throws facework::Error naming the bad field.
  void Check() const;
};

// A correction per image axis: offsets [px] added to a centre, given at the
// centres of `bins` equal bins over one period, linear (and periodic) in
// between. Default-constructed: the identity.
class SubpixelPhaseCorrection {
 public:
  SubpixelPhaseCorrection() = default;
  // offsets[axis] has one value per bin (both axes the same count >= 4, or
  // both empty for the identity); period_px > 0. Throws facework::Error
  // otherwise or on a non-finite offset.
  SubpixelPhaseCorrection(double period_px, std::array<std::vector<double>, 2> offsets_px);

  bool identity() const { return offsets_px_[0].empty(); }
  double period_px() const { return period_px_; }
  const std::array<std::vector<double>, 2>& offsets_px() const { return offsets_px_; }
  // The largest |offset| over both axes [px] (0 for the identity).
  double MaxAbsOffsetPx() const;

  // The corrected centre (OpenCV convention, pixel centres at integers).
  Eigen::Vector2d Apply(const Eigen::Vector2d& centre_px) const;

 private:
  double period_px_ = 2.0;
  std::array<std::vector<double>, 2> offsets_px_;
};

// Counts of detected phases per axis; deterministic (integer counts, any
// order of Add gives the same result).
class SubpixelPhaseHistogram {
 public:
  explicit SubpixelPhaseHistogram(const SubpixelPhaseOptions& options = {});

  // A detected centre [px]; non-finite centres are ignored.
  void Add(const Eigen::Vector2d& centre_px);
  // Adds another histogram's counts (the same options).
  void Merge(const SubpixelPhaseHistogram& other);
  int64_t count() const { return count_; }
  const SubpixelPhaseOptions& options() const { return options_; }

  // The equalising correction; the identity when options.enabled is false
  // or fewer than options.min_samples centres were added.
  SubpixelPhaseCorrection Equalise() const;

 private:
  SubpixelPhaseOptions options_;
  std::array<std::vector<int64_t>, 2> counts_;  // per axis and bin
  int64_t count_ = 0;
};

// A correction with its reliability.
struct SubpixelPhaseEstimate {
  SubpixelPhaseCorrection correction;  // the identity when not applied
  double signal_px = 0;  // RMS over bins and axes of the correction from both halves
  double noise_px = 0;   // its noise: half the RMS difference of the halves' corrections
  int64_t samples = 0;
  bool applied = false;
  // What it was estimated from (EstimateSubpixelPhasePerColour): "colour"
  // (that colour's beads), "camera" (every colour's) or "" (not applied).
  std::string source;
};

// The correction of the centres of two disjoint halves of the beads (e.g.
// even and odd bead ids) together, applied when each half has
// options.min_samples / 2 centres and signal_px >= options.min_signal_to_noise
// * noise_px (two independent halves' corrections differ by twice the noise
// of one from all centres). The histograms must have the same options.
SubpixelPhaseEstimate EstimateSubpixelPhase(const SubpixelPhaseHistogram& half_a, const SubpixelPhaseHistogram& half_b);

// One camera's corrections per palette colour k, from halves[2 k] and
// halves[2 k + 1] (two disjoint halves of that colour's beads; an even
// count). A colour whose own estimate is not applied takes the one from every
// colour's halves merged (four times the centres with four colours), if that
// one is applied.
std::vector<SubpixelPhaseEstimate> EstimateSubpixelPhasePerColour(const std::vector<SubpixelPhaseHistogram>& halves);

}  // namespace facework

#endif  // FACEWORK_CAPTURE_SUBPIXEL_PHASE_H_
