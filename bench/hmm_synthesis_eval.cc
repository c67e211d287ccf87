// Synthesis and unconstrained alignment on the virtual speaker's corpus
// (issue #6, parts 5 and 7): trains context-independent phone HMMs on the
// acoustic boundaries (HInit -> HRest -> HERest pinned to the labels, W = 0),
// then
//   - synthesises every utterance from its acoustic segment durations (state
//     durations by ρ allocation and by the exact ML DP, then MLPG) and prints
//     the RMSE per parameter against the original trajectories, train and
//     test (and, for reference, test synthesised from the true gestural
//     durations);
//   - aligns every utterance without constraints (min 1 frame per state, 2
//     per segment) and prints the offsets of the aligned boundaries from the
//     acoustic and from the true gestural boundaries (the generator's,
//     ground_truth/gestural/<id>.TextGrid), overall and by boundary kind and
//     phone class (ground_truth/boundaries.csv).
//
//   facework synth corpus /tmp/corpus
//   bench_hmm_synthesis_eval [--corpus /tmp/corpus] [--threads 2] [--iterations 5]
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <map>
#include <optional>
#include <string>
#include <tuple>
#include <vector>

#include "bench/hmm_corpus.h"
#include "bench/timing.h"
#include "core/error.h"
#include "core/strings.h"
#include "hmm/alignment.h"
#include "hmm/delta_windows.h"
#include "hmm/forward_backward.h"
#include "hmm/global_variance.h"
#include "hmm/hmm_training.h"
#include "hmm/mlpg.h"
#include "hmm/mlpg_band.h"
#include "hmm/synthesis.h"
#include "hmm/training_data.h"

namespace facework {
namespace {

namespace fs = std::filesystem;

struct Args : CorpusBenchArgs {
  int iterations = 5;
};

Args ParseArgs(int argc, char** argv) {
  Args args;
  ParseCorpusBenchArgs(argc, argv, &args, [&](const std::string& a, const NextArgValue& next) {
    if (a != "--iterations") return false;
    args.iterations = std::stoi(next());
    return true;
  });
  return args;
}

struct Corpus : HmmCorpus {
  // (utterance, boundary index) -> "kind/class" of the phone starting there.
  std::map<std::pair<std::string, int>, std::pair<std::string, std::string>> boundary_class;
};

Corpus LoadCorpus(const fs::path& root_path, const DeltaWindows& windows) {
  Corpus corpus;
  LoadHmmCorpus(root_path, windows, HmmCorpusOptions(), &corpus);
  const std::optional<BoundaryTable> csv = ReadBoundaryTable(root_path);
  if (csv && !csv->header.empty()) {
    const size_t c_utt = csv->Column("utterance"), c_seg = csv->Column("segment"), c_kind = csv->Column("kind"),
                 c_class = csv->Column("class");
    for (const std::vector<std::string>& f : csv->rows) {
      corpus.boundary_class[{f[c_utt], std::stoi(f[c_seg])}] = {f[c_kind], f[c_class]};
    }
  }
  return corpus;
}

// Sum of squared errors per channel over valid frames, and the frame count.
struct Errors {
  std::vector<double> sum_squares;
  int64_t frames = 0;
  int skipped = 0;
  std::string first_skip;
};

void AddErrors(const TrainingUtterance& u, const Trajectory& generated, Errors* e) {
  const int channels = generated.num_channels();
  if (e->sum_squares.empty()) e->sum_squares.assign(static_cast<size_t>(channels), 0.0);
  for (int64_t t = 0; t < u.num_frames(); ++t) {
    if (u.valid[static_cast<size_t>(t)] == 0) continue;
    for (int c = 0; c < channels; ++c) {
      const double r = generated.value(t, c) - u.features(t, c);  // static columns come first
      e->sum_squares[static_cast<size_t>(c)] += r * r;
    }
    ++e->frames;
  }
}

Errors SynthesisErrors(const std::vector<CorpusUtterance>& utterances, const HmmModelSet& set,
                       const std::vector<std::string>& channels, DurationAllocation allocation, bool gestural) {
  Errors e;
  SynthesisOptions options;
  options.allocation = allocation;
  const ModelLookup lookup = CentralPhoneLookup(set);
  for (const CorpusUtterance& u : utterances) {
    try {
      std::vector<LabelledSegment> segments = u.data.segments;
      if (gestural) {
        if (u.gestural_s.empty()) continue;
        // Some true gestural segments are shorter than a frame: repair them
        // to >= 3 frames (one per state) with the least squared change.
        BoundaryRepairOptions repair;
        repair.min_segment_s = 3.0 * u.time_base.period_s();
        const std::vector<double> repaired =
            RepairBoundaries(u.gestural_s, std::vector<double>(u.gestural_s.size(), 0.0), repair);
        segments = SegmentsFromBoundaries(repaired, u.phones, u.time_base);
        // Crop/extend to the utterance's frames (the outer gestural
        // boundaries equal the acoustic ones in this corpus).
        segments.front().begin_frame = 0;
        segments.back().end_frame = u.data.num_frames();
      }
      const SynthesisResult r =
          Synthesize(segments, set, lookup, DeltaWindows(), u.time_base, channels, options);
      AddErrors(u.data, r.parameters, &e);
    } catch (const Error& error) {
      if (e.skipped++ == 0) e.first_skip = error.what();
    }
  }
  return e;
}

void PrintRmseRow(const char* name, const Errors& e, const std::vector<std::string>& channels) {
  std::printf("%-34s", name);
  double total = 0;
  for (size_t c = 0; c < channels.size(); ++c) {
    const double rmse = std::sqrt(e.sum_squares[c] / static_cast<double>(e.frames));
    total += e.sum_squares[c];
    std::printf(" %11.4f", rmse);
  }
  std::printf(" %11.4f  (%lld frames",
              std::sqrt(total / static_cast<double>(e.frames * static_cast<int64_t>(channels.size()))),
              static_cast<long long>(e.frames));
  if (e.skipped > 0) std::printf(", %d utterances skipped: %s", e.skipped, e.first_skip.c_str());
  std::printf(")\n");
}

// The baseline: HTS_engine's generation with GV (HTS_PStream_gv_parmgen):
// the MLPG trajectory scaled about its mean to the GV's mean variance, then
// `steps` diagonal-Newton steps c_t -= s g_t / h_t (g the objective's
// gradient, h its Hessian's diagonal) with HTS's step schedule (s = 0.1,
// halved when the objective falls, times 1.2 when it rises), the objective
// weighted as ours (ω = 1 / (W T)), its HMM part from the normal equations
// R = W'U^-1 W, r = W'U^-1 μ that MLPG builds. steps = 0: the scaling alone.
FrameMatrix HtsStyleGv(const FrameMatrix& mlpg, const FrameMatrix& means, const FrameMatrix& variances,
                       const DeltaWindows& windows, const GlobalVariance& gv, int steps) {
  FrameMatrix out = mlpg;
  const int64_t T = mlpg.rows();
  const double n = static_cast<double>(T), omega = 1.0 / (windows.num_windows() * n);
  for (int d = 0; d < static_cast<int>(mlpg.cols()); ++d) {
    std::vector<double> c(static_cast<size_t>(T));
    for (int64_t t = 0; t < T; ++t) c[static_cast<size_t>(t)] = mlpg(t, d);
    const auto mean_variance = [&](double* m, double* v) {
      *m = 0, *v = 0;
      for (const double x : c) *m += x / n;
      for (const double x : c) *v += (x - *m) * (x - *m) / n;
    };
    double m = 0, v = 0;
    mean_variance(&m, &v);
    if (v <= 0 || T < 2) continue;
    const double ratio = std::sqrt(gv.mean(d) / v);
    for (double& x : c) x = ratio * (x - m) + m;
    if (steps == 0) {
      for (int64_t t = 0; t < T; ++t) out(t, d) = c[static_cast<size_t>(t)];
      continue;
    }
    mlpg_internal::NormalEquations terms;
    mlpg_internal::Accumulate(means, variances, windows, MlpgOptions(), mlpg.cols(), d, &terms);
    const size_t stride = static_cast<size_t>(2 * windows.max_half_width() + 1);
    std::vector<double> rc;
    const double precision = 1.0 / gv.variance(d), mu = gv.mean(d);
    double step = 0.1, previous = 0.0;
    for (int i = 0; i < steps; ++i) {
      mean_variance(&m, &v);
      mlpg_internal::MultiplyBand(terms.band, 2 * windows.max_half_width(), c, &rc);
      double objective = -0.5 * precision * (v - mu) * (v - mu);
      for (size_t t = 0; t < c.size(); ++t) objective += omega * c[t] * (terms.rhs[t] - 0.5 * rc[t]);
      if (i > 0) step *= objective < previous ? 0.5 : 1.2;
      previous = objective;
      std::vector<double> move(c.size());
      for (size_t t = 0; t < c.size(); ++t) {
        const double e = c[t] - m;
        const double g = omega * (terms.rhs[t] - rc[t]) - precision * (v - mu) * 2.0 * e / n;
        const double h =
            -omega * terms.band[t * stride] - precision * 2.0 / (n * n) * ((n - 1) * (v - mu) + 2.0 * e * e);
        move[t] = -step * g / h;
      }
      for (size_t t = 0; t < c.size(); ++t) c[t] += move[t];
    }
    for (int64_t t = 0; t < T; ++t) out(t, d) = c[static_cast<size_t>(t)];
  }
  return out;
}

// Test synthesis (ML DP durations, acoustic segments) generated four ways
// with the GV learnt on the training utterances: RMSE, the ratio of the
// generated to the original variance per channel (each summed over the
// utterances),
// the GV objective summed over utterances and channels, and the time of the
// generation step alone.
void GlobalVarianceComparison(const std::vector<CorpusUtterance>& train, const std::vector<CorpusUtterance>& test,
                              const HmmModelSet& set, const std::vector<std::string>& channels) {
  const DeltaWindows windows;
  const GlobalVariance gv = EstimateGlobalVariance(DataOf(train), channels);
  const char* names[4] = {"MLPG (no GV)", "HTS-style: scaled to the GV mean", "HTS-style: scaled + 5 steps",
                          "ours: scaled + Newton to the maximum"};
  Errors errors[4];
  std::vector<double> generated_variance[4];  // summed over the utterances
  std::vector<double> original_variance;
  double objective[4] = {}, seconds[4] = {};
  int utterances = 0;
  int64_t newton_iterations = 0, dimensions = 0;
  const ModelLookup lookup = CentralPhoneLookup(set);
  for (const CorpusUtterance& u : test) {
    SynthesisResult r;
    try {
      r = Synthesize(u.data.segments, set, lookup, windows, u.time_base, channels);
    } catch (const Error&) {
      continue;
    }
    ++utterances;
    FrameMatrix generated[4];
    seconds[0] += SecondsOf([&] { generated[0] = GenerateParameters(r.means, r.variances, windows); });
    seconds[1] += SecondsOf([&] { generated[1] = HtsStyleGv(generated[0], r.means, r.variances, windows, gv, 0); });
    seconds[2] += SecondsOf([&] { generated[2] = HtsStyleGv(generated[0], r.means, r.variances, windows, gv, 5); });
    GvGenerationReport report;
    seconds[3] += SecondsOf(
        [&] { generated[3] = GenerateParametersWithGv(r.means, r.variances, windows, gv, {}, {}, &report); });
    for (const int i : report.iterations) newton_iterations += i;
    dimensions += static_cast<int64_t>(report.iterations.size());
    // The original's variance over the valid frames.
    if (original_variance.empty()) original_variance.assign(channels.size(), 0.0);
    std::vector<double>& original = original_variance;
    {
      std::vector<double> column;
      for (size_t c = 0; c < channels.size(); ++c) {
        column.clear();
        for (int64_t t = 0; t < u.data.num_frames(); ++t) {
          if (u.data.valid[static_cast<size_t>(t)]) column.push_back(u.data.features(t, static_cast<Eigen::Index>(c)));
        }
        double m = 0;
        for (const double x : column) m += x / static_cast<double>(column.size());
        for (const double x : column) original[c] += (x - m) * (x - m) / static_cast<double>(column.size());
      }
    }
    for (int k = 0; k < 4; ++k) {
      Trajectory trajectory(u.time_base, channels, generated[k].rows());
      for (int64_t t = 0; t < generated[k].rows(); ++t) trajectory.SetFrame(t, generated[k].row(t).transpose());
      AddErrors(u.data, trajectory, &errors[k]);
      const Eigen::VectorXd v = TrajectoryVariance(generated[k]);
      if (generated_variance[k].empty()) generated_variance[k].assign(channels.size(), 0.0);
      for (size_t c = 0; c < channels.size(); ++c) {
        generated_variance[k][c] += v(static_cast<Eigen::Index>(c));
        objective[k] += GvObjective(generated[k], static_cast<int>(c), r.means, r.variances, windows, gv);
      }
    }
  }
  std::printf("\ngeneration with global variance (Toda & Tokuda 2007; GV of %lld training utterances), %d test "
              "utterances, acoustic segments, ML DP state durations\n",
              static_cast<long long>(gv.num_utterances), utterances);
  std::printf("%-38s %9s  %-*s %14s %9s\n", "generation", "RMSE", static_cast<int>(8 * channels.size()),
              "variance generated / original, per channel", "GV objective", "ms");
  for (int k = 0; k < 4; ++k) {
    double total = 0;
    for (const double x : errors[k].sum_squares) total += x;
    std::printf("%-38s %9.5f ", names[k],
                std::sqrt(total / static_cast<double>(errors[k].frames * static_cast<int64_t>(channels.size()))));
    std::string ratios;
    for (size_t c = 0; c < channels.size(); ++c) {
      char text[32];
      std::snprintf(text, sizeof text, " %7.3f", generated_variance[k][c] / original_variance[c]);
      ratios += text;
    }
    std::printf(" %-*s %14.4f %9.2f\n", static_cast<int>(8 * channels.size()), ratios.c_str(), objective[k],
                1e3 * seconds[k]);
  }
  std::printf("ours: %.1f Newton iterations per dimension on average\n",
              static_cast<double>(newton_iterations) / static_cast<double>(std::max<int64_t>(dimensions, 1)));
}

struct OffsetStats {
  int64_t n = 0;
  double sum_vs_acoustic = 0, abs_vs_acoustic = 0;
  double sum_vs_gestural = 0, abs_vs_gestural = 0;
  double sum_true_lag = 0, abs_true_lag = 0;
  int64_t n_gestural = 0;
  // For the correlation of (aligned - acoustic) with (gestural - acoustic).
  double sx = 0, sy = 0, sxx = 0, syy = 0, sxy = 0;

  void Add(double aligned, double acoustic, double gestural) {  // gestural NaN: unknown
    ++n;
    sum_vs_acoustic += aligned - acoustic;
    abs_vs_acoustic += std::abs(aligned - acoustic);
    if (std::isnan(gestural)) return;
    ++n_gestural;
    const double x = aligned - acoustic, y = gestural - acoustic;
    sum_vs_gestural += aligned - gestural;
    abs_vs_gestural += std::abs(aligned - gestural);
    sum_true_lag += y;
    abs_true_lag += std::abs(y);
    sx += x, sy += y, sxx += x * x, syy += y * y, sxy += x * y;
  }
  double Correlation() const {
    const double m = static_cast<double>(n_gestural);
    const double cov = sxy - sx * sy / m, vx = sxx - sx * sx / m, vy = syy - sy * sy / m;
    return cov / std::sqrt(vx * vy);
  }
};

void PrintOffsetRow(const std::string& name, const OffsetStats& s) {
  const double n = static_cast<double>(s.n), g = static_cast<double>(std::max<int64_t>(s.n_gestural, 1));
  std::printf("%-22s %6lld %9.1f %9.1f %9.1f %9.1f %9.1f %9.1f %7.3f\n", name.c_str(), static_cast<long long>(s.n),
              1e3 * s.sum_vs_acoustic / n, 1e3 * s.abs_vs_acoustic / n, 1e3 * s.sum_vs_gestural / g,
              1e3 * s.abs_vs_gestural / g, 1e3 * s.sum_true_lag / g, 1e3 * s.abs_true_lag / g, s.Correlation());
}

void AlignmentOffsets(const char* set_name, const std::vector<CorpusUtterance>& utterances,
                      const HmmEvaluator& evaluator, const Corpus& corpus, int threads, AlignmentMode mode) {
  AlignmentOptions options;
  options.num_threads = threads;
  AlignmentBatch batch;
  const double seconds = SecondsOf([&] { batch = AlignUtterances(evaluator, DataOf(utterances), mode, options); });
  OffsetStats all;
  std::map<std::string, OffsetStats> by_class;
  for (size_t i = 0; i < utterances.size(); ++i) {
    if (!batch.alignments[i]) continue;
    const CorpusUtterance& u = utterances[i];
    const Alignment& a = *batch.alignments[i];
    for (size_t k = 1; k + 1 < u.acoustic_s.size(); ++k) {
      const double aligned = u.time_base.SecondsAt(static_cast<double>(a.segments[k].begin_frame));
      const double gestural = u.gestural_s.empty() ? std::nan("") : u.gestural_s[k];
      all.Add(aligned, u.acoustic_s[k], gestural);
      const auto it = corpus.boundary_class.find({u.data.id, static_cast<int>(k)});
      if (it == corpus.boundary_class.end()) continue;
      const std::string key = it->second.first == "internal" ? it->second.second : it->second.first;
      by_class[key].Add(aligned, u.acoustic_s[k], gestural);
    }
  }
  std::printf("\nunconstrained alignment%s, %s: %zu utterances in %.2f s (%zu skipped), min 1 frame/state, 2/segment\n",
              mode == AlignmentMode::kFreeWithDurations ? " with state durations (HSMM)" : "", set_name,
              utterances.size(), seconds, batch.warnings.size());
  std::printf(
      "offsets [ms] of aligned boundaries; 'true lag' = gestural - acoustic of the generator; r = corr(aligned - "
      "acoustic, true lag)\n");
  std::printf("%-22s %6s %9s %9s %9s %9s %9s %9s %7s\n", "boundaries", "n", "vs ac", "|vs ac|", "vs gest", "|vs gest|",
              "true lag", "|lag|", "r");
  PrintOffsetRow("all internal", all);
  for (const auto& [name, stats] : by_class) PrintOffsetRow(StrCat("  ", name), stats);
}

int Run(int argc, char** argv) {
  const Args args = ParseArgs(argc, argv);
  const DeltaWindows windows;
  Corpus corpus;
  const double load_s = SecondsOf([&] { corpus = LoadCorpus(args.corpus, windows); });
  std::printf("corpus %s: %zu train / %zu test utterances, %zu channels, loaded in %.2f s\n",
              args.corpus.string().c_str(), corpus.train.size(), corpus.test.size(), corpus.channels.size(), load_s);

  HmmTrainingOptions options;
  options.num_threads = args.threads;
  options.max_iterations = args.iterations;
  const std::vector<TrainingUtterance> train = DataOf(corpus.train);
  HmmModelSet ci;
  TrainingSummary s[3];
  const double train_s = SecondsOf([&] {
    s[0] = InitializeModels(train, {}, options, &ci);
    s[1] = ReestimateInSegments(train, options, &ci);
    options.window_frames = 0;  // embedded, pinned to the acoustic labels
    s[2] = ReestimateEmbedded(train, options, &ci);
  });
  std::printf(
      "CI models on acoustic boundaries: %zu models; LL/frame init %.4f, segmental %.4f, embedded (W=0) %.4f; %.2f s\n",
      ci.models.size(), s[0].iterations.back().log_likelihood_per_frame,
      s[1].iterations.back().log_likelihood_per_frame, s[2].iterations.back().log_likelihood_per_frame, train_s);

  std::printf("\nRMSE [parameter units] of synthesis from the acoustic durations (MLPG, HTK edge convention)\n");
  std::printf("%-34s", "set, state durations");
  for (const std::string& c : corpus.channels) std::printf(" %11s", c.c_str());
  std::printf(" %11s\n", "all");
  double synth_s = 0;
  for (const auto& [name, data, allocation, gestural] :
       std::vector<std::tuple<const char*, const std::vector<CorpusUtterance>*, DurationAllocation, bool>>{
           {"train, rho", &corpus.train, DurationAllocation::kRho, false},
           {"train, ML DP", &corpus.train, DurationAllocation::kMaximumLikelihood, false},
           {"test, rho", &corpus.test, DurationAllocation::kRho, false},
           {"test, ML DP", &corpus.test, DurationAllocation::kMaximumLikelihood, false},
           {"test, ML DP, true gestural (rep.)", &corpus.test, DurationAllocation::kMaximumLikelihood, true}}) {
    Errors e;
    const std::vector<CorpusUtterance>& rows = *data;  // named: a C++17 lambda cannot capture bindings
    const DurationAllocation how = allocation;
    const bool true_gestural = gestural;
    synth_s += SecondsOf([&] { e = SynthesisErrors(rows, ci, corpus.channels, how, true_gestural); });
    PrintRmseRow(name, e, corpus.channels);
  }
  std::printf("synthesis of the %zu rows above: %.2f s\n", size_t{5}, synth_s);

  GlobalVarianceComparison(corpus.train, corpus.test, ci, corpus.channels);

  const HmmEvaluator evaluator(ci);
  for (const AlignmentMode mode : {AlignmentMode::kFree, AlignmentMode::kFreeWithDurations}) {
    AlignmentOffsets("train", corpus.train, evaluator, corpus, args.threads, mode);
    AlignmentOffsets("test", corpus.test, evaluator, corpus, args.threads, mode);
  }
  return 0;
}

}  // namespace
}  // namespace facework

int main(int argc, char** argv) {
  return facework::RunBenchMain("bench_hmm_synthesis_eval", facework::Run, argc, argv);
}
