#include "capture/subpixel_phase.h"

#include <algorithm>
#include <cmath>
#include <utility>

#include "core/error.h"
#include "core/strings.h"

namespace facework {
namespace {

// The phase of x in [0, period).
double PhaseOf(double x, double period) {
  const double phase = x - period * std::floor(x / period);
  return phase < period ? phase : 0.0;  // x just below a multiple of the period
}

}  // namespace

void SubpixelPhaseOptions::Check() const {
  if (!(period_px > 0 && std::isfinite(period_px))) {
    throw Error(StrCat("subpixel phase options: period_px must be > 0, got ", period_px));
  }
  if (bins < 4) throw Error(StrCat("subpixel phase options: bins must be >= 4, got ", bins));
  if (min_samples < 0) throw Error(StrCat("subpixel phase options: min_samples must be >= 0, got ", min_samples));
  if (!(min_signal_to_noise >= 0)) {
    throw Error(StrCat("subpixel phase options: min_signal_to_noise must be >= 0, got ", min_signal_to_noise));
  }
}

SubpixelPhaseCorrection::SubpixelPhaseCorrection(double period_px, std::array<std::vector<double>, 2> offsets_px)
    : period_px_(period_px), offsets_px_(std::move(offsets_px)) {
  if (!(period_px > 0 && std::isfinite(period_px))) {
    throw Error(StrCat("subpixel phase correction: the period must be > 0 px, got ", period_px));
  }
  const size_t n = offsets_px_[0].size();
  if (offsets_px_[1].size() != n || (n != 0 && n < 4)) {
    throw Error(StrCat("subpixel phase correction: expected the same number (>= 4) of offsets on both axes, got ", n,
                       " and ", offsets_px_[1].size()));
  }
  for (const std::vector<double>& axis : offsets_px_) {
    for (double v : axis) {
      if (!std::isfinite(v)) throw Error("subpixel phase correction: an offset is not finite");
    }
  }
}

double SubpixelPhaseCorrection::MaxAbsOffsetPx() const {
  double m = 0;
  for (const std::vector<double>& axis : offsets_px_) {
    for (double v : axis) m = std::max(m, std::abs(v));
  }
  return m;
}

Eigen::Vector2d SubpixelPhaseCorrection::Apply(const Eigen::Vector2d& centre_px) const {
  if (identity()) return centre_px;
  Eigen::Vector2d out = centre_px;
  const int bins = static_cast<int>(offsets_px_[0].size());
  for (int axis = 0; axis < 2; ++axis) {
    if (!std::isfinite(centre_px[axis])) continue;
    // Offsets sit at the bins' centres (i + 1/2) P / bins.
    const double u = PhaseOf(centre_px[axis], period_px_) / period_px_ * bins - 0.5;
    const double below = std::floor(u);
    const double t = u - below;
    const int i0 = (static_cast<int>(below) + bins) % bins, i1 = (i0 + 1) % bins;
    out[axis] += (1 - t) * offsets_px_[axis][i0] + t * offsets_px_[axis][i1];
  }
  return out;
}

SubpixelPhaseHistogram::SubpixelPhaseHistogram(const SubpixelPhaseOptions& options) : options_(options) {
  options_.Check();
  for (std::vector<int64_t>& axis : counts_) axis.assign(options_.bins, 0);
}

void SubpixelPhaseHistogram::Add(const Eigen::Vector2d& centre_px) {
  if (!centre_px.allFinite()) return;
  for (int axis = 0; axis < 2; ++axis) {
    const double phase = PhaseOf(centre_px[axis], options_.period_px);
    const int bin = std::min(options_.bins - 1, static_cast<int>(phase / options_.period_px * options_.bins));
    ++counts_[axis][bin];
  }
  ++count_;
}

void SubpixelPhaseHistogram::Merge(const SubpixelPhaseHistogram& other) {
  FACEWORK_CHECK(other.options_.bins == options_.bins && other.options_.period_px == options_.period_px);
  for (int axis = 0; axis < 2; ++axis) {
    for (int i = 0; i < options_.bins; ++i) counts_[axis][i] += other.counts_[axis][i];
  }
  count_ += other.count_;
}

SubpixelPhaseCorrection SubpixelPhaseHistogram::Equalise() const {
  if (!options_.enabled || count_ == 0 || count_ < options_.min_samples) {
    return SubpixelPhaseCorrection(options_.period_px, {});  // the identity, of this period
  }
  const int bins = options_.bins;
  const double period = options_.period_px;
  std::array<std::vector<double>, 2> offsets;
  for (int axis = 0; axis < 2; ++axis) {
    // At a bin's centre the cumulative distribution has all the bins before
    // it and half its own; the true phase there is P F, the detected one the
    // centre itself.
    std::vector<double>& o = offsets[axis];
    o.resize(bins);
    int64_t before = 0;
    for (int i = 0; i < bins; ++i) {
      const double cdf = (static_cast<double>(before) + 0.5 * static_cast<double>(counts_[axis][i])) /
                         static_cast<double>(count_);
      o[i] = period * cdf - (i + 0.5) * period / bins;
      before += counts_[axis][i];
    }
    double mean = 0;
    for (double v : o) mean += v;
    mean /= bins;
    for (double& v : o) v -= mean;
  }
  return SubpixelPhaseCorrection(period, std::move(offsets));
}

SubpixelPhaseEstimate EstimateSubpixelPhase(const SubpixelPhaseHistogram& half_a, const SubpixelPhaseHistogram& half_b) {
  const SubpixelPhaseOptions& options = half_a.options();
  FACEWORK_CHECK(options.bins == half_b.options().bins && options.period_px == half_b.options().period_px);
  SubpixelPhaseEstimate estimate;
  estimate.correction = SubpixelPhaseCorrection(options.period_px, {});  // the identity, of this period
  SubpixelPhaseHistogram both = half_a;
  both.Merge(half_b);
  estimate.samples = both.count();
  if (!options.enabled || half_a.count() < options.min_samples / 2 || half_b.count() < options.min_samples / 2 ||
      both.count() == 0) {
    return estimate;
  }
  SubpixelPhaseOptions any = options;
  any.min_samples = 0;  // the halves' own counts were checked above
  const auto correction_of = [&](const SubpixelPhaseHistogram& h) {
    SubpixelPhaseHistogram copy(any);
    copy.Merge(h);
    return copy.Equalise();
  };
  const SubpixelPhaseCorrection whole = correction_of(both), a = correction_of(half_a), b = correction_of(half_b);
  double signal2 = 0, difference2 = 0;
  int n = 0;
  for (int axis = 0; axis < 2; ++axis) {
    for (int i = 0; i < options.bins; ++i, ++n) {
      signal2 += whole.offsets_px()[axis][i] * whole.offsets_px()[axis][i];
      const double d = a.offsets_px()[axis][i] - b.offsets_px()[axis][i];
      difference2 += d * d;
    }
  }
  estimate.signal_px = std::sqrt(signal2 / n);
  estimate.noise_px = 0.5 * std::sqrt(difference2 / n);
  if (estimate.signal_px >= options.min_signal_to_noise * estimate.noise_px) {
    estimate.correction = whole;
    estimate.applied = true;
  }
  return estimate;
}

std::vector<SubpixelPhaseEstimate> EstimateSubpixelPhasePerColour(const std::vector<SubpixelPhaseHistogram>& halves) {
  FACEWORK_CHECK(!halves.empty() && halves.size() % 2 == 0);
  SubpixelPhaseHistogram even(halves[0].options()), odd(halves[0].options());
  for (size_t h = 0; h < halves.size(); h += 2) {
    even.Merge(halves[h]);
    odd.Merge(halves[h + 1]);
  }
  const SubpixelPhaseEstimate pooled = EstimateSubpixelPhase(even, odd);
  std::vector<SubpixelPhaseEstimate> estimates;
  for (size_t h = 0; h < halves.size(); h += 2) {
    estimates.push_back(EstimateSubpixelPhase(halves[h], halves[h + 1]));
    if (estimates.back().applied) {
      estimates.back().source = "colour";
    } else if (pooled.applied) {
      estimates.back() = pooled;
      estimates.back().source = "camera";
    }
  }
  return estimates;
}

}  // namespace facework
