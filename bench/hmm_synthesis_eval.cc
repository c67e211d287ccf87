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
#include "hmm/hmm_training.h"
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
