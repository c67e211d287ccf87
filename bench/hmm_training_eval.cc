// Trains context-independent (phone) and context-dependent (triphone) HMMs
// on the virtual speaker's corpus with hmm/hmm_training.h, the HTK recipe
// HInit -> HRest -> HERest, then clones triphones from the phones and
// re-estimates them embedded (issue #6, parts 2, 3 and 9). Prints the
// log-likelihood per frame of every iteration, the time of every stage, and
// the test-set average log-likelihood per frame of CI vs CD models (unseen
// triphones backed off to their phone), with free boundaries and with the
// models pinned to the labels. It also checks on the real sets that one and
// two threads train bit-identical models and that the MMFs read back exactly.
//
//   facework synth corpus /tmp/corpus
//   bench_hmm_training_eval [--corpus /tmp/corpus] [--threads 2]
//                           [--params ground_truth|measured] [--window W]
//                           [--init-iterations 5] [--iterations 5]
//                           [--cd-iterations 3] [--min-triphone-count 5]
//                           [--out DIR]
//
// --params ground_truth reads ground_truth/params/<id>.ftraj (the generator's
// articulatory parameters), measured reads params/<id>.ftraj (with
// measurement noise). --window W restricts embedded re-estimation to ±W
// frames around the acoustic boundaries (default: free). Besides the full
// triphone set, a second CD set keeps only the triphones seen at least
// --min-triphone-count times in training and labels the rarer ones with their
// phone (a crude stand-in for the state tying of part 4). --out writes the
// final cmp/dur MMFs there.
//
// Tied CD models (part 4): the statistics of one embedded pass of the
// untied triphones grow a decision tree per state position
// (hmm/decision_tree.h) with questions from the phone set's classes
// (--phone-set, default samples/data/french_speaker.json, relative to the
// working directory), MDL stopping with --mdl-factor (default 1) and
// --min-leaf-occupancy frames per leaf (default 10); the tied set is then
// re-estimated embedded --cd-iterations times, and the test set's unseen
// triphones get their models from the trees. The trees are written to
// <out>/trees.inf and read back.
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <map>
#include <string>
#include <vector>

#include "bench/hmm_corpus.h"
#include "bench/timing.h"
#include "core/atomic_file.h"
#include "core/error.h"
#include "core/strings.h"
#include "hmm/decision_tree.h"
#include "hmm/decision_tree_io.h"
#include "hmm/delta_windows.h"
#include "hmm/hmm_training.h"
#include "hmm/htk_mmf_io.h"
#include "hmm/phone_questions.h"
#include "hmm/training_data.h"
#include "segmentation/phone_classes.h"

namespace facework {
namespace {

namespace fs = std::filesystem;

struct Args : CorpusBenchArgs {
  std::string params = "ground_truth";
  int window = -1;
  int init_iterations = 5;
  int iterations = 5;
  int cd_iterations = 3;
  int min_triphone_count = 5;
  fs::path phone_set = "samples/data/french_speaker.json";
  double mdl_factor = 1.0;
  double min_leaf_occupancy = 10.0;
  fs::path out;
};

Args ParseArgs(int argc, char** argv) {
  Args args;
  ParseCorpusBenchArgs(argc, argv, &args, [&](const std::string& a, const NextArgValue& next) {
    if (a == "--params") {
      args.params = next();
      if (args.params != "ground_truth" && args.params != "measured") {
        throw Error("--params: expected ground_truth or measured, got " + args.params);
      }
    } else if (a == "--window") {
      args.window = std::stoi(next());
    } else if (a == "--init-iterations") {
      args.init_iterations = std::stoi(next());
    } else if (a == "--iterations") {
      args.iterations = std::stoi(next());
    } else if (a == "--cd-iterations") {
      args.cd_iterations = std::stoi(next());
    } else if (a == "--min-triphone-count") {
      args.min_triphone_count = std::stoi(next());
    } else if (a == "--phone-set") {
      args.phone_set = next();
    } else if (a == "--mdl-factor") {
      args.mdl_factor = std::stod(next());
    } else if (a == "--min-leaf-occupancy") {
      args.min_leaf_occupancy = std::stod(next());
    } else if (a == "--out") {
      args.out = next();
    } else {
      return false;
    }
    return true;
  });
  return args;
}

// The corpus as training data, by set, and its number of channels.
struct Corpus {
  std::vector<TrainingUtterance> train, test;
  int num_channels = 0;
};

Corpus LoadCorpus(const Args& args, const DeltaWindows& windows) {
  HmmCorpusOptions options;
  options.measured = args.params == "measured";
  options.read_gestural = false;
  HmmCorpus loaded;
  LoadHmmCorpus(args.corpus, windows, options, &loaded);
  return {DataOf(loaded.train), DataOf(loaded.test), static_cast<int>(loaded.channels.size())};
}

// Replaces every triphone seen fewer than min_count times in `train` by its
// central phone, in both sets.
void MapRareTriphones(int min_count, std::vector<TrainingUtterance>* train, std::vector<TrainingUtterance>* test) {
  std::map<std::string, int> counts;
  for (const TrainingUtterance& u : *train) {
    for (const LabelledSegment& s : u.segments) ++counts[s.label];
  }
  for (std::vector<TrainingUtterance>* set : {train, test}) {
    for (TrainingUtterance& u : *set) {
      for (LabelledSegment& s : u.segments) {
        const auto it = counts.find(s.label);
        if (it == counts.end() || it->second < min_count) s.label = CentralPhone(s.label);
      }
    }
  }
}

void PrintIteration(const TrainingIteration& it) {
  std::printf("  %-10s it %2d  LL/frame %10.4f  frames %6lld  units %5lld  floored %4d  low-occ %4d  %6.2f s\n",
              it.stage.c_str(), it.iteration, it.log_likelihood_per_frame, static_cast<long long>(it.num_frames),
              static_cast<long long>(it.num_units), it.num_floored, it.num_low_occupancy, it.seconds);
  std::fflush(stdout);
}

void PrintWarnings(const TrainingSummary& summary) {
  const size_t shown = std::min<size_t>(summary.warnings.size(), 4);
  for (size_t i = 0; i < shown; ++i) std::printf("    warning: %s\n", summary.warnings[i].c_str());
  if (summary.warnings.size() > shown) std::printf("    ... %zu more warnings\n", summary.warnings.size() - shown);
}

int Run(int argc, char** argv) {
  const Args args = ParseArgs(argc, argv);
  const DeltaWindows windows;  // static, Δ {-0.5, 0, 0.5}, ΔΔ {1, -2, 1}
  Corpus corpus;
  const double load_s = SecondsOf([&] { corpus = LoadCorpus(args, windows); });
  int64_t train_frames = 0;
  for (const TrainingUtterance& u : corpus.train) train_frames += u.num_frames();
  std::printf(
      "corpus %s: %zu train / %zu test utterances, %lld train frames, %d channels (%s) x %d windows = %lld "
      "features; loaded in %.2f s\n",
      args.corpus.string().c_str(), corpus.train.size(), corpus.test.size(), static_cast<long long>(train_frames),
      corpus.num_channels, args.params.c_str(), windows.num_windows(),
      static_cast<long long>(corpus.train.front().features.cols()), load_s);

  HmmTrainingOptions options;
  options.num_threads = args.threads;
  options.convergence_threshold = 1e-4;
  options.on_iteration = PrintIteration;
  std::vector<std::pair<std::string, double>> timings;

  // Context-independent models: HInit, HRest, HERest.
  HmmModelSet ci;
  std::printf("\nCI models (phones), %d states, variance floor %.2f x global, %d threads\n", options.num_states,
              options.variance_floor_fraction, options.num_threads);
  options.max_iterations = args.init_iterations;
  TrainingSummary s = InitializeModels(corpus.train, {}, options, &ci);
  ci.parameter_kind = kHtkUser | kHtkQualD | kHtkQualA;
  PrintWarnings(s);
  timings.emplace_back("CI init (HInit: uniform + Viterbi)", s.seconds);
  options.max_iterations = args.iterations;
  s = ReestimateInSegments(corpus.train, options, &ci);
  PrintWarnings(s);
  timings.emplace_back("CI segmental (HRest)", s.seconds);
  options.window_frames = args.window;
  s = ReestimateEmbedded(corpus.train, options, &ci);
  PrintWarnings(s);
  timings.emplace_back(
      StrCat("CI embedded (HERest, window ", args.window < 0 ? std::string("free") : StrCat("+-", args.window), ")"),
      s.seconds);
  std::printf("  %zu models, %zu states\n", ci.models.size(), ci.states.size());

  // Context-dependent models: clone the triphones of the train set, HERest.
  const std::vector<TrainingUtterance> train_cd = WithTriphoneLabels(corpus.train);
  HmmModelSet cd;
  const double clone_s = SecondsOf([&] { cd = CloneTriphones(ci, DistinctLabels(train_cd)); });
  timings.emplace_back("CD clone (HHEd CL)", clone_s);
  std::printf("\nCD models (triphones): %zu models (%zu triphones + %zu phones for back-off), %zu states\n",
              cd.models.size(), cd.models.size() - ci.models.size(), ci.models.size(), cd.states.size());
  options.max_iterations = args.cd_iterations;
  const HmmModelSet cd_start = cd;
  s = ReestimateEmbedded(train_cd, options, &cd);
  PrintWarnings(s);
  timings.emplace_back("CD embedded (HERest)", s.seconds);

  std::vector<TrainingUtterance> train_frequent = train_cd;
  std::vector<TrainingUtterance> test_frequent = WithTriphoneLabels(corpus.test);
  MapRareTriphones(args.min_triphone_count, &train_frequent, &test_frequent);
  HmmModelSet frequent = CloneTriphones(ci, DistinctLabels(train_frequent));
  std::printf(
      "\nCD models, triphones seen >= %d times: %zu triphones (the rest labelled with their phone), "
      "%zu states\n",
      args.min_triphone_count, frequent.models.size() - ci.models.size(), frequent.states.size());
  s = ReestimateEmbedded(train_frequent, options, &frequent);
  PrintWarnings(s);
  timings.emplace_back(StrCat("CD >= ", args.min_triphone_count, " embedded (HERest)"), s.seconds);

  // Tied CD models: statistics of the untied triphones, one tree per state
  // position, HERest of the tied set.
  const std::vector<PhoneQuestion> questions = MakePhoneQuestions(ReadPhoneClasses(args.phone_set));
  HmmStatistics cd_stats;
  const double stats_s = SecondsOf([&] { cd_stats = AccumulateEmbedded(train_cd, options, cd); });
  timings.emplace_back("CD tied: statistics (1 embedded E-step)", stats_s);
  StateTyingOptions tying;
  tying.mdl_factor = args.mdl_factor;
  tying.min_leaf_occupancy = args.min_leaf_occupancy;
  tying.variance_floor_fraction = options.variance_floor_fraction;
  tying.num_threads = args.threads;
  HmmModelSet tied = cd;
  StateTyingSummary tying_summary;
  const StateTyingTrees trees = TieTriphoneStates(cd_stats, questions, tying, &tied, &tying_summary);
  timings.emplace_back("CD tied: tree clustering (HHEd TB, MDL)", tying_summary.seconds);
  std::printf(
      "\nCD tied models: %zu questions (%s), MDL factor %.2f, min leaf occupancy %.0f frames: %d tied states in "
      "%.2f s\n",
      questions.size(), args.phone_set.string().c_str(), tying.mdl_factor, tying.min_leaf_occupancy,
      tying_summary.num_tied_states, tying_summary.seconds);
  std::printf("  %-6s %9s %7s %10s %10s %14s %14s %14s\n", "state", "contexts", "leaves", "occupancy", "MDL T",
              "LL untied", "LL tied", "LL root");
  for (size_t j = 0; j < tying_summary.trees.size(); ++j) {
    const StateTyingSummary::Tree& t = tying_summary.trees[j];
    std::printf("  %-6zu %9d %7d %10.0f %10.1f %14.0f %14.0f %14.0f\n", j + 2, t.num_contexts, t.num_leaves,
                t.occupancy, t.mdl_threshold, t.log_likelihood_untied, t.log_likelihood_tied, t.log_likelihood_root);
  }
  {
    HmmModelSet tied_two = cd;
    StateTyingOptions two_threads = tying;
    two_threads.num_threads = 2;
    tying.num_threads = 1;
    HmmModelSet tied_one = cd;
    const bool same = TieTriphoneStates(cd_stats, questions, tying, &tied_one) ==
                          TieTriphoneStates(cd_stats, questions, two_threads, &tied_two) &&
                      tied_one == tied_two;
    std::printf("  trees and tied set on 1 and 2 threads identical: %s\n", same ? "yes" : "NO");
    if (!same) return 1;
  }
  s = ReestimateEmbedded(train_cd, options, &tied);
  PrintWarnings(s);
  timings.emplace_back("CD tied: embedded (HERest)", s.seconds);

  // Determinism on the real data: one CD iteration on 1 and on 2 threads.
  HmmTrainingOptions one = options;
  one.on_iteration = nullptr;
  one.max_iterations = 1;
  one.num_threads = 1;
  HmmTrainingOptions two = one;
  two.num_threads = 2;
  HmmModelSet a = cd_start;
  HmmModelSet b = cd_start;
  const double one_s = SecondsOf([&] { ReestimateEmbedded(train_cd, one, &a); });
  const double two_s = SecondsOf([&] { ReestimateEmbedded(train_cd, two, &b); });
  std::printf("\none CD embedded iteration: 1 thread %.2f s, 2 threads %.2f s, models bit-identical: %s\n", one_s,
              two_s, a == b ? "yes" : "NO");

  // MMF round trip of the trained sets.
  bool round_trip = true;
  const fs::path out = args.out.empty() ? fs::temp_directory_path() / "facework_hmm_training_eval" : args.out;
  CreateFolders(out);
  const double io_s = SecondsOf([&] {
    for (const auto& [name, set] : {std::pair<std::string, const HmmModelSet*>{"ci", &ci}, {"cd", &cd}}) {
      WriteHtkMmf(*set, out / (name + "_cmp.mmf"));
      WriteHtkDurationMmf(*set, out / (name + "_dur.mmf"));
      HmmModelSet read = ReadHtkMmf(out / (name + "_cmp.mmf"));
      ReadHtkDurationMmf(out / (name + "_dur.mmf"), &read);
      round_trip = round_trip && read == *set;
    }
  });
  std::printf("MMF write + read of CI and CD sets (%s): %.2f s, exact round trip: %s\n", out.string().c_str(), io_s,
              round_trip ? "yes" : "NO");
  WriteHtkMmf(tied, out / "cd_tied_cmp.mmf");
  WriteHtkDurationMmf(tied, out / "cd_tied_dur.mmf");
  HmmModelSet tied_read = ReadHtkMmf(out / "cd_tied_cmp.mmf");
  ReadHtkDurationMmf(out / "cd_tied_dur.mmf", &tied_read);
  const bool tied_round_trip = tied_read == tied;
  WriteStateTyingTrees(trees, out / "trees.inf");
  const bool trees_round_trip = ReadStateTyingTrees(out / "trees.inf") == trees;
  std::printf("tied CD MMFs (%zu ~s macros) and trees.inf read back exactly: %s, %s\n",
              tied.states.size() - ci.states.size(), tied_round_trip ? "yes" : "NO", trees_round_trip ? "yes" : "NO");
  round_trip = round_trip && tied_round_trip && trees_round_trip;

  // Scores.
  std::vector<TrainingUtterance> test_cd = WithTriphoneLabels(corpus.test);
  int64_t test_segments = 0;
  for (const TrainingUtterance& u : test_cd) test_segments += static_cast<int64_t>(u.segments.size());
  const std::vector<TrainingUtterance> test_tied = test_cd;
  HmmModelSet tied_test = tied;
  const int tree_added = AddTriphoneModels(trees, DistinctLabels(test_tied), &tied_test);
  const int64_t backed_off = BackOffUnknownLabels(cd, &test_cd);
  std::printf(
      "\ntest set: %lld segments, %lld triphones unseen in training backed off to their phone (untied CD); %d unseen "
      "distinct triphones given models by the trees (tied CD)\n",
      static_cast<long long>(test_segments), static_cast<long long>(backed_off), tree_added);
  std::printf("\n%-34s %14s %14s\n", "average log-likelihood per frame", "free bounds", "labels (W=0)");
  HmmTrainingOptions free_options = options;
  free_options.window_frames = -1;
  HmmTrainingOptions pinned = options;
  pinned.window_frames = 0;
  const std::vector<TrainingUtterance>& train_ci = corpus.train;
  struct Row {
    const char* name;
    const HmmModelSet* set;
    const std::vector<TrainingUtterance>* data;
  };
  double score_s = 0;
  BackOffUnknownLabels(frequent, &test_frequent);
  const std::string frequent_train = StrCat("CD >= ", args.min_triphone_count, ", train");
  const std::string frequent_test = StrCat("CD >= ", args.min_triphone_count, ", test");
  for (const Row& row : {Row{"CI, train", &ci, &train_ci}, Row{"CD, train", &cd, &train_cd},
                         Row{frequent_train.c_str(), &frequent, &train_frequent}, Row{"CD tied, train", &tied, &train_cd},
                         Row{"CI, test", &ci, &corpus.test}, Row{"CD, test", &cd, &test_cd},
                         Row{frequent_test.c_str(), &frequent, &test_frequent},
                         Row{"CD tied, test", &tied_test, &test_tied}}) {
    ScoreSummary f, p;
    score_s += SecondsOf([&] {
      f = ScoreUtterances(*row.set, *row.data, free_options);
      p = ScoreUtterances(*row.set, *row.data, pinned);
    });
    std::printf("%-34s %14.4f %14.4f   (%lld frames, %lld utterances)\n", row.name, f.log_likelihood_per_frame,
                p.log_likelihood_per_frame, static_cast<long long>(f.num_frames),
                static_cast<long long>(f.num_utterances));
  }
  timings.emplace_back("scoring (16 forward passes)", score_s);

  std::printf("\n%-44s %8s\n", "stage", "time [s]");
  double total = load_s;
  std::printf("%-44s %8.2f\n", "load corpus + features", load_s);
  for (const auto& [stage, seconds] : timings) {
    std::printf("%-44s %8.2f\n", stage.c_str(), seconds);
    total += seconds;
  }
  std::printf("%-44s %8.2f\n", "total (without the 1-vs-2-thread check)", total);
  return a == b && round_trip ? 0 : 1;
}

}  // namespace
}  // namespace facework

int main(int argc, char** argv) { return facework::RunBenchMain("bench_hmm_training_eval", facework::Run, argc, argv); }
