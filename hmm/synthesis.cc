#include "hmm/synthesis.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>
#include <utility>

#include "core/error.h"
#include "core/strings.h"

namespace facework {
namespace {

constexpr double kLogZero = -std::numeric_limits<double>::infinity();
constexpr double kPi = 3.14159265358979323846;

double LogGaussian(double x, const DurationGaussian& g) {
  const double r = x - g.mean_frames;
  return -0.5 * (std::log(2 * kPi * g.variance_frames) + r * r / g.variance_frames);
}

void CheckDurationInput(const std::vector<DurationGaussian>& durations, int64_t num_frames, const char* what) {
  if (durations.empty()) throw Error(StrCat(what, ": no states"));
  for (size_t i = 0; i < durations.size(); ++i) {
    const DurationGaussian& g = durations[i];
    if (!std::isfinite(g.mean_frames) || !std::isfinite(g.variance_frames) || !(g.variance_frames > 0)) {
      throw Error(StrCat(what, ": state ", i + 1, ": expected a finite mean and a variance > 0, got mean ",
                         g.mean_frames, " variance ", g.variance_frames));
    }
  }
  if (num_frames < static_cast<int64_t>(durations.size())) {
    throw Error(StrCat(what, ": ", num_frames, " frames for ", durations.size(),
                       " states, expected at least one frame per state"));
  }
}

}  // namespace

ModelLookup CentralPhoneLookup(const HmmModelSet& set) {
  return [&set](const std::string& label) -> const HmmModelSet::Model* {
    if (const HmmModelSet::Model* m = set.Find(label)) return m;
    return set.Find(CentralPhone(label));
  };
}

std::vector<DurationGaussian> StateDurationModels(const HmmModelSet& set, const HmmModelSet::Model& model) {
  if (!model.durations.empty()) return model.durations;
  const Eigen::MatrixXd& a = set.transitions.at(static_cast<size_t>(model.transition_id));
  std::vector<DurationGaussian> durations;
  for (int j = 1; j <= model.num_states(); ++j) {
    const double p = std::min(a(j, j), 1.0 - 1e-9);
    DurationGaussian g;
    g.mean_frames = 1.0 / (1.0 - p);
    g.variance_frames = std::max(p / ((1.0 - p) * (1.0 - p)), 1e-2);
    durations.push_back(g);
  }
  return durations;
}

double DurationLogLikelihood(const std::vector<DurationGaussian>& durations, const std::vector<int64_t>& frames) {
  FACEWORK_CHECK_EQ(durations.size(), frames.size());
  double sum = 0;
  for (size_t i = 0; i < durations.size(); ++i) sum += LogGaussian(static_cast<double>(frames[i]), durations[i]);
  return sum;
}

std::vector<int64_t> AllocateDurationsRho(const std::vector<DurationGaussian>& durations, int64_t num_frames) {
  CheckDurationInput(durations, num_frames, "rho duration allocation");
  const size_t n = durations.size();
  const double total = static_cast<double>(num_frames);
  // d_i(ρ) = max(1, μ_i + ρ σ_i²) is clamped for ρ <= r_i = (1 - μ_i) / σ_i².
  // Walk the breakpoints upwards: with the m states of smallest r_i free,
  // Σ d = (n - m) + Σ_free μ_i + ρ Σ_free σ_i².
  std::vector<size_t> order(n);
  std::iota(order.begin(), order.end(), 0);
  auto breakpoint = [&](size_t i) { return (1.0 - durations[i].mean_frames) / durations[i].variance_frames; };
  std::stable_sort(order.begin(), order.end(), [&](size_t a, size_t b) { return breakpoint(a) < breakpoint(b); });
  std::vector<double> real(n, 1.0);
  if (num_frames > static_cast<int64_t>(n)) {
    double sum_mean = 0;
    double sum_variance = 0;
    double rho = 0;
    for (size_t m = 1; m <= n; ++m) {
      sum_mean += durations[order[m - 1]].mean_frames;
      sum_variance += durations[order[m - 1]].variance_frames;
      rho = (total - static_cast<double>(n - m) - sum_mean) / sum_variance;
      if (m == n || rho <= breakpoint(order[m])) break;
    }
    for (size_t i = 0; i < n; ++i) real[i] = std::max(1.0, durations[i].mean_frames + rho * durations[i].variance_frames);
  }
  // Largest remainders.
  std::vector<int64_t> frames(n);
  int64_t assigned = 0;
  for (size_t i = 0; i < n; ++i) {
    frames[i] = std::max<int64_t>(1, static_cast<int64_t>(std::floor(real[i])));
    assigned += frames[i];
  }
  std::vector<size_t> by_remainder(n);
  std::iota(by_remainder.begin(), by_remainder.end(), 0);
  auto remainder = [&](size_t i) { return real[i] - static_cast<double>(frames[i]); };
  std::stable_sort(by_remainder.begin(), by_remainder.end(),
                   [&](size_t a, size_t b) { return remainder(a) > remainder(b); });
  for (size_t r = 0; assigned < num_frames; r = (r + 1) % n) {
    ++frames[by_remainder[r]];
    ++assigned;
  }
  // Rounding of ρ can leave Σ floor one above the total; take frames back
  // from the smallest remainders, never below 1.
  while (assigned > num_frames) {
    for (size_t r = n; r-- > 0 && assigned > num_frames;) {
      if (frames[by_remainder[r]] > 1) {
        --frames[by_remainder[r]];
        --assigned;
      }
    }
  }
  return frames;
}

std::vector<int64_t> AllocateDurationsMl(const std::vector<DurationGaussian>& durations, int64_t num_frames) {
  CheckDurationInput(durations, num_frames, "ML duration allocation");
  const size_t n = durations.size();
  const int64_t total = num_frames;
  // value[i][s]: best Σ_{i' <= i} log N(d_i') with Σ d = s; state i uses
  // s in [i + 1, total - (n - 1 - i)].
  std::vector<std::vector<double>> value(n, std::vector<double>(static_cast<size_t>(total) + 1, kLogZero));
  std::vector<std::vector<int64_t>> choice(n, std::vector<int64_t>(static_cast<size_t>(total) + 1, 0));
  for (int64_t s = 1; s <= total - static_cast<int64_t>(n - 1); ++s) {
    value[0][static_cast<size_t>(s)] = LogGaussian(static_cast<double>(s), durations[0]);
    choice[0][static_cast<size_t>(s)] = s;
  }
  for (size_t i = 1; i < n; ++i) {
    const int64_t lo = static_cast<int64_t>(i) + 1;
    const int64_t hi = total - static_cast<int64_t>(n - 1 - i);
    for (int64_t s = lo; s <= hi; ++s) {
      double best = kLogZero;
      int64_t best_d = 0;
      for (int64_t d = 1; d <= s - static_cast<int64_t>(i); ++d) {
        const double v = value[i - 1][static_cast<size_t>(s - d)];
        if (v == kLogZero) continue;
        const double candidate = v + LogGaussian(static_cast<double>(d), durations[i]);
        if (candidate > best) {
          best = candidate;
          best_d = d;
        }
      }
      value[i][static_cast<size_t>(s)] = best;
      choice[i][static_cast<size_t>(s)] = best_d;
    }
  }
  std::vector<int64_t> frames(n);
  int64_t s = total;
  for (size_t i = n; i-- > 0;) {
    frames[i] = choice[i][static_cast<size_t>(s)];
    s -= frames[i];
  }
  FACEWORK_CHECK_EQ(s, 0);
  return frames;
}

void SynthesisOptions::Check() const {
  mlpg.Check();
  gv.Check();
  if (global_variance) global_variance->Check();
}

SynthesisResult Synthesize(const std::vector<LabelledSegment>& segments, const HmmModelSet& set,
                           const ModelLookup& lookup, const DeltaWindows& windows, const TimeBase& time_base,
                           const std::vector<std::string>& channel_names, const SynthesisOptions& options) {
  options.Check();
  windows.Check();
  FACEWORK_CHECK(static_cast<bool>(lookup));
  if (segments.empty()) throw Error("synthesis: no segments");
  int64_t expected_begin = 0;
  std::vector<const HmmModelSet::Model*> models;
  std::vector<std::string> unknown;
  for (size_t k = 0; k < segments.size(); ++k) {
    const LabelledSegment& s = segments[k];
    if (s.begin_frame != expected_begin || s.end_frame <= s.begin_frame) {
      throw Error(StrCat("synthesis: segment ", k + 1, " ", Quote(s.label), " spans frames [", s.begin_frame, ", ",
                         s.end_frame, "), expected a non-empty segment beginning at ", expected_begin));
    }
    expected_begin = s.end_frame;
    const HmmModelSet::Model* model = lookup(s.label);
    if (model == nullptr && std::find(unknown.begin(), unknown.end(), s.label) == unknown.end()) {
      unknown.push_back(s.label);
    }
    models.push_back(model);
  }
  if (!unknown.empty()) {
    std::string list;
    for (const std::string& u : unknown) list += (list.empty() ? "" : ", ") + Quote(u);
    throw Error(StrCat("synthesis: no model for the labels ", list));
  }
  const int num_windows = windows.num_windows();
  if (set.vector_size <= 0 || set.vector_size % num_windows != 0) {
    throw Error(StrCat("synthesis: the models' vector size ", set.vector_size, " is not a multiple of the ",
                       num_windows, " windows (", windows.ToString(), ")"));
  }
  const int num_channels = set.vector_size / num_windows;
  if (static_cast<int>(channel_names.size()) != num_channels) {
    throw Error(StrCat("synthesis: ", channel_names.size(), " channel names, expected ", num_channels,
                       " (vector size ", set.vector_size, " / ", num_windows, " windows)"));
  }

  const int64_t num_frames = expected_begin;
  SynthesisResult result;
  result.means.resize(num_frames, set.vector_size);
  result.variances.resize(num_frames, set.vector_size);
  for (size_t k = 0; k < segments.size(); ++k) {
    const LabelledSegment& s = segments[k];
    const HmmModelSet::Model& model = *models[k];
    if (s.num_frames() < model.num_states()) {
      throw Error(StrCat("synthesis: segment ", k + 1, " ", Quote(s.label), " has ", s.num_frames(),
                         " frame(s), expected at least one per state of model ", Quote(model.name), " (",
                         model.num_states(), ")"));
    }
    const std::vector<DurationGaussian> durations = StateDurationModels(set, model);
    const std::vector<int64_t> frames = options.allocation == DurationAllocation::kRho
                                            ? AllocateDurationsRho(durations, s.num_frames())
                                            : AllocateDurationsMl(durations, s.num_frames());
    int64_t t = s.begin_frame;
    for (int j = 0; j < model.num_states(); ++j) {
      const DiagonalGaussian& g = set.states.at(static_cast<size_t>(model.state_ids[static_cast<size_t>(j)]));
      const int64_t end = t + frames[static_cast<size_t>(j)];
      result.states.push_back({static_cast<int>(k), j, t, end});
      for (; t < end; ++t) {
        result.means.row(t) = g.mean.transpose();
        result.variances.row(t) = g.variance.transpose();
      }
    }
  }
  if (options.global_variance && options.global_variance->channels != channel_names) {
    throw Error(StrCat("synthesis: the global variance is of channels ", Join(options.global_variance->channels, ", "),
                       ", expected ", Join(channel_names, ", ")));
  }
  const FrameMatrix statics =
      options.global_variance ? GenerateParametersWithGv(result.means, result.variances, windows,
                                                         *options.global_variance, options.gv, options.mlpg)
                              : GenerateParameters(result.means, result.variances, windows, options.mlpg);
  result.parameters = Trajectory(time_base, channel_names, num_frames);
  for (int64_t t = 0; t < num_frames; ++t) result.parameters.SetFrame(t, statics.row(t).transpose());
  return result;
}

std::vector<LabelledSegment> SegmentsFromBoundaries(const std::vector<double>& boundaries_s,
                                                    const std::vector<std::string>& labels,
                                                    const TimeBase& time_base) {
  if (boundaries_s.size() != labels.size() + 1) {
    throw Error(StrCat("segments from boundaries: ", boundaries_s.size(), " boundaries for ", labels.size(),
                       " labels, expected ", labels.size() + 1));
  }
  for (size_t k = 0; k < boundaries_s.size(); ++k) {
    if (!std::isfinite(boundaries_s[k]) || (k > 0 && boundaries_s[k] < boundaries_s[k - 1])) {
      throw Error(StrCat("segments from boundaries: boundary ", k, " is ", boundaries_s[k],
                         ", expected a finite time not before the previous one"));
    }
  }
  const int64_t origin = time_base.CeilFrame(boundaries_s.front());
  std::vector<LabelledSegment> segments;
  for (size_t k = 0; k < labels.size(); ++k) {
    segments.push_back({labels[k], time_base.CeilFrame(boundaries_s[k]) - origin,
                        time_base.CeilFrame(boundaries_s[k + 1]) - origin});
  }
  return segments;
}

std::vector<LabelledSegment> WithTriphoneContext(std::vector<LabelledSegment> segments) {
  std::vector<std::string> phones;
  for (const LabelledSegment& s : segments) phones.push_back(s.label);
  for (size_t k = 0; k < segments.size(); ++k) {
    segments[k].label =
        TriphoneName(k == 0 ? "" : phones[k - 1], phones[k], k + 1 == phones.size() ? "" : phones[k + 1]);
  }
  return segments;
}

void BoundaryRepairOptions::Check() const {
  if (!std::isfinite(min_segment_s) || min_segment_s < 0) {
    throw Error(StrCat("boundary repair options: min_segment_s must be finite and >= 0, got ", min_segment_s));
  }
}

std::vector<double> RepairBoundaries(const std::vector<double>& acoustic_s, const std::vector<double>& lags_s,
                                     const BoundaryRepairOptions& options) {
  options.Check();
  if (acoustic_s.size() < 2 || lags_s.size() != acoustic_s.size()) {
    throw Error(StrCat("boundary repair: ", acoustic_s.size(), " boundaries and ", lags_s.size(),
                       " lags, expected at least 2 boundaries and one lag per boundary"));
  }
  for (size_t k = 0; k < acoustic_s.size(); ++k) {
    if (!std::isfinite(acoustic_s[k]) || !std::isfinite(lags_s[k])) {
      throw Error(StrCat("boundary repair: boundary ", k, " at ", acoustic_s[k], " s with lag ", lags_s[k],
                         " s, expected finite values"));
    }
  }
  const size_t n = acoustic_s.size() - 1;  // segments
  const double m = options.min_segment_s;
  if (options.keep_ends && acoustic_s[n] - acoustic_s[0] < static_cast<double>(n) * m) {
    throw Error(StrCat("boundary repair: ", n, " segments in ", acoustic_s[n] - acoustic_s[0],
                       " s cannot each last the minimum ", m, " s (expected at least ", static_cast<double>(n) * m,
                       " s)"));
  }
  // Isotonic regression of z_k = g_k - k m over the free boundaries by pool
  // adjacent violators: blocks of (mean, weight), merged while decreasing.
  const size_t first = options.keep_ends ? 1 : 0;
  const size_t last = options.keep_ends ? n - 1 : n;  // inclusive
  std::vector<double> y(n + 1);
  if (first <= last) {
    std::vector<double> block_mean;
    std::vector<size_t> block_size;
    for (size_t k = first; k <= last; ++k) {
      block_mean.push_back(acoustic_s[k] + lags_s[k] - static_cast<double>(k) * m);
      block_size.push_back(1);
      while (block_mean.size() > 1 && block_mean[block_mean.size() - 2] > block_mean.back()) {
        const size_t b = block_mean.size() - 1;
        const double w = static_cast<double>(block_size[b - 1] + block_size[b]);
        block_mean[b - 1] = (block_mean[b - 1] * static_cast<double>(block_size[b - 1]) +
                             block_mean[b] * static_cast<double>(block_size[b])) /
                            w;
        block_size[b - 1] += block_size[b];
        block_mean.pop_back();
        block_size.pop_back();
      }
    }
    size_t k = first;
    for (size_t b = 0; b < block_mean.size(); ++b) {
      for (size_t i = 0; i < block_size[b]; ++i) y[k++] = block_mean[b];
    }
  }
  if (options.keep_ends) {
    const double lo = acoustic_s[0];
    const double hi = acoustic_s[n] - static_cast<double>(n) * m;
    y[0] = lo;
    y[n] = hi;
    for (size_t k = 1; k < n; ++k) y[k] = std::clamp(y[k], lo, hi);
  }
  std::vector<double> x(n + 1);
  for (size_t k = 0; k <= n; ++k) x[k] = y[k] + static_cast<double>(k) * m;
  if (options.keep_ends) {
    x[0] = acoustic_s[0];
    x[n] = acoustic_s[n];
  }
  return x;
}

}  // namespace facework
