// The phasing model on the virtual speaker's corpus (issue #6, parts 6, 8
// and 10's timing): runs the training loop of the paper's Figure 1
// (hmm/phasing_training.h) on the 230 training utterances and evaluates it
// on train and the 10 test utterances:
//   - RMSE of generated vs original trajectories per iteration, train and
//     test, CI and CD models, acoustic (iteration 0) vs phased (Figure 3);
//     both kinds of gestural boundaries for retraining (the alignment itself,
//     or acoustic + predicted lag);
//   - the paired test over test utterances, phased CD vs acoustic CD
//     (paired t-test and exact Wilcoxon signed-rank);
//   - the estimated lags against the generator's true lags
//     (ground_truth/boundaries.csv), over models seen >= 10 times;
//   - the mean gestural - acoustic duration change by position and phone
//     class (Figure 4) against the generator's (ground_truth/gestural);
//   - the time of the full CD loop (3 iterations);
//   - the oracle (CD models trained on and synthesised from the true
//     gestural boundaries) and the loop's ceiling (lags estimated from the
//     true boundaries, models retrained on them).
// Writes CSV files and PNG plots (OpenCV) to --out.
//
//   facework synth corpus /tmp/corpus
//   bench_phasing_eval [--corpus /tmp/corpus] [--threads 2] [--out /tmp/phasing_eval]
//                      [--iterations 3] [--keep-smile] [--mdl-factor 1] [--shrinkage 3]
//                      [--window 0] [--align-with static-phones|phones|triphones] [--static-states 3]
//                      [--only-default] [--measured]
//                      [--hsmm (step 1 aligns with the state durations)] [--bead-model model.json]
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <functional>
#include <limits>
#include <map>
#include <optional>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <string>
#include <tuple>
#include <vector>

#include "bench/hmm_corpus.h"
#include "bench/timing.h"
#include "core/atomic_file.h"
#include "core/error.h"
#include "core/strings.h"
#include "core/trajectory_io.h"
#include "fitting/articulatory_model.h"
#include "hmm/phasing_training.h"
#include "segmentation/phone_classes.h"

namespace facework {
namespace {

namespace fs = std::filesystem;

struct Args : CorpusBenchArgs {
  fs::path out = "/tmp/phasing_eval";
  fs::path phone_set = "samples/data/french_speaker.json";
  int iterations = 3;
  bool keep_smile = false;
  bool measured = false;
  double mdl_factor = 1.0;
  double shrinkage = 3.0;
  int window = 0;
  AlignmentModels align_with = AlignmentModels::kStaticPhones;
  int static_states = 3;
  bool only_default = false;
  fs::path bead_model;  // an articulatory model (model.json) for RMSE in mm
  bool hsmm = false;     // step 1 aligns with the state durations (HSMM)
};

Args ParseArgs(int argc, char** argv) {
  Args args;
  ParseCorpusBenchArgs(argc, argv, &args, [&](const std::string& a, const NextArgValue& next) {
    if (a == "--out") {
      args.out = next();
    } else if (a == "--phone-set") {
      args.phone_set = next();
    } else if (a == "--iterations") {
      args.iterations = std::stoi(next());
    } else if (a == "--measured") {
      args.measured = true;
    } else if (a == "--keep-smile") {
      args.keep_smile = true;
    } else if (a == "--mdl-factor") {
      args.mdl_factor = std::stod(next());
    } else if (a == "--window") {
      args.window = std::stoi(next());
    } else if (a == "--align-with") {
      const std::optional<AlignmentModels> with = ParseAlignmentModels(next());
      if (!with) return false;
      args.align_with = *with;
    } else if (a == "--static-states") {
      args.static_states = std::stoi(next());
    } else if (a == "--only-default") {
      args.only_default = true;
    } else if (a == "--bead-model") {
      args.bead_model = next();
    } else if (a == "--hsmm") {
      args.hsmm = true;
    } else if (a == "--shrinkage") {
      args.shrinkage = std::stod(next());
    } else {
      return false;
    }
    return true;
  });
  return args;
}

struct TrueBoundary {
  std::string context;  // the incoming triphone
  std::string kind;     // initial, internal, final
  double lag_ms = 0;    // realised gestural - acoustic
};

struct Corpus : HmmCorpus {
  std::map<std::pair<std::string, int>, TrueBoundary> truth;  // (utterance, segment)
  // What maps the channels to beads [m], if anything does: --bead-model, or
  // a linear model regressed on the training utterances' true beads.
  std::optional<ArticulatoryModel> beads;
  std::vector<int> bead_columns;  // per model parameter, its channel
  std::string beads_source;
};

Corpus LoadCorpus(const Args& args, const DeltaWindows& windows) {
  HmmCorpusOptions options;
  options.measured = args.measured;
  if (!args.keep_smile) options.drop_channel = "smile";
  Corpus corpus;
  LoadHmmCorpus(args.corpus, windows, options, &corpus);
  const std::optional<BoundaryTable> csv = ReadBoundaryTable(args.corpus);
  if (!csv) throw Error("boundaries.csv: empty or missing");
  const size_t c_utt = csv->Column("utterance"), c_seg = csv->Column("segment"), c_ctx = csv->Column("context"),
               c_kind = csv->Column("kind"), c_lag = csv->Column("realised_lag_ms");
  for (const std::vector<std::string>& f : csv->rows) {
    corpus.truth[{f[c_utt], std::stoi(f[c_seg])}] = {f[c_ctx], f[c_kind], std::stod(f[c_lag])};
  }
  return corpus;
}

// The corpus's bead model: --bead-model, else the training utterances' true
// head-frame beads (ground_truth/beads_head/<id>.ftraj) regressed on their
// parameters (the channels trained on), else none.
void LoadBeadModel(const Args& args, Corpus* corpus) {
  if (!args.bead_model.empty()) {
    corpus->beads = ReadArticulatoryModel(args.bead_model);
    corpus->beads_source = args.bead_model.string();
  } else {
    const fs::path dir = args.corpus / "ground_truth" / "beads_head";
    if (!fs::exists(dir)) return;
    std::vector<Eigen::RowVectorXd> a_rows, x_rows;
    std::vector<std::string> bead_ids;
    const int k = static_cast<int>(corpus->channels.size());
    for (const CorpusUtterance& u : corpus->train) {
      const Trajectory beads = ReadTrajectory(dir / (u.data.id + ".ftraj"));
      if (beads.num_frames() != u.data.num_frames() || beads.num_channels() % 3 != 0) {
        throw Error(StrCat((dir / (u.data.id + ".ftraj")).string(), ": expected ", u.data.num_frames(),
                           " frames of x, y, z channels, got ", beads.num_frames(), " x ", beads.num_channels()));
      }
      if (bead_ids.empty()) {
        for (int c = 0; c < beads.num_channels(); c += 3) {
          const std::string& name = beads.channel_names()[static_cast<size_t>(c)];
          bead_ids.push_back(name.substr(0, name.rfind('.')));
        }
      }
      for (int64_t t = 0; t < u.data.num_frames(); ++t) {
        bool valid = u.data.valid[static_cast<size_t>(t)] != 0;
        for (int c = 0; valid && c < beads.num_channels(); ++c) valid = beads.IsValid(t, c);
        if (!valid) continue;
        a_rows.push_back(u.data.features.row(t).head(k));
        Eigen::RowVectorXd x(beads.num_channels());
        for (int c = 0; c < beads.num_channels(); ++c) x[c] = beads.value(t, c);
        x_rows.push_back(x);
      }
    }
    if (a_rows.empty()) return;
    Eigen::MatrixXd a(static_cast<int64_t>(a_rows.size()), k), x(a.rows(), x_rows.front().size());
    for (size_t i = 0; i < a_rows.size(); ++i) {
      a.row(static_cast<int64_t>(i)) = a_rows[i];
      x.row(static_cast<int64_t>(i)) = x_rows[i];
    }
    corpus->beads = RegressArticulatoryModel(a, corpus->channels, x, bead_ids);
    corpus->beads_source = StrCat("regressed on the training utterances' true beads (", a.rows(), " frames)");
  }
  corpus->bead_columns = ParameterColumns(*corpus->beads, corpus->channels);
}

// Per-utterance RMSE (all channels pooled) of synthesis with `models`, the
// pooled RMSE over the set, and, with a bead model, the RMS distance between
// the beads of the generated and of the original parameters [mm].
struct SetErrors {
  std::vector<double> per_utterance;
  std::vector<double> per_utterance_mm;  // with a bead model
  double rmse = 0;
  double bead_rms_mm = std::numeric_limits<double>::quiet_NaN();
};

SetErrors Evaluate(const std::vector<CorpusUtterance>& utterances, PhasedModels models, bool use_lags,
                   const Corpus& corpus, int min_segment_frames) {
  std::vector<std::vector<LabelledSegment>> labels;
  for (const CorpusUtterance& u : utterances) labels.push_back(u.data.segments);
  AddModelsForLabels(labels, &models);
  SetErrors e;
  double total = 0, bead_total = 0;
  int64_t count = 0, bead_frames = 0;
  for (const CorpusUtterance& u : utterances) {
    const SynthesisResult r = SynthesizePhased(u.data.id, u.data.segments, models, use_lags, u.time_base.period_s(),
                                               min_segment_frames, DeltaWindows(), u.time_base, corpus.channels);
    std::vector<double> sse;
    const int64_t frames = AddSquaredErrors(u.data, r.parameters, &sse);
    if (corpus.beads) {
      Eigen::MatrixXd generated, original;
      ValidFrameValues(u.data, r.parameters, corpus.bead_columns, &generated, &original);
      const double mm = 1000 * BeadDistanceRms(*corpus.beads, generated, original);
      e.per_utterance_mm.push_back(mm);
      bead_total += mm * mm * static_cast<double>(frames);
      bead_frames += frames;
    }
    double s = 0;
    for (double v : sse) s += v;
    const int64_t n = frames * static_cast<int64_t>(sse.size());
    e.per_utterance.push_back(std::sqrt(s / static_cast<double>(n)));
    total += s;
    count += n;
  }
  e.rmse = std::sqrt(total / static_cast<double>(count));
  if (bead_frames > 0) e.bead_rms_mm = std::sqrt(bead_total / static_cast<double>(bead_frames));
  return e;
}

// Regularised incomplete beta I_x(a, b) (Numerical Recipes' continued
// fraction, Lentz's method).
double IncompleteBeta(double a, double b, double x) {
  if (x <= 0) return 0;
  if (x >= 1) return 1;
  const double front = std::exp(std::lgamma(a + b) - std::lgamma(a) - std::lgamma(b) + a * std::log(x) +
                                b * std::log1p(-x));
  if (x > (a + 1) / (a + b + 2)) return 1 - IncompleteBeta(b, a, 1 - x);
  const double tiny = 1e-300;
  double c = 1, d = 1 - (a + b) * x / (a + 1);
  d = 1 / (std::abs(d) < tiny ? tiny : d);
  double f = d;
  for (int m = 1; m <= 300; ++m) {
    for (int step = 0; step < 2; ++step) {
      const double num = step == 0 ? m * (b - m) * x / ((a + 2 * m - 1) * (a + 2 * m))
                                   : -(a + m) * (a + b + m) * x / ((a + 2 * m) * (a + 2 * m + 1));
      d = 1 + num * d;
      d = 1 / (std::abs(d) < tiny ? tiny : d);
      c = 1 + num / c;
      if (std::abs(c) < tiny) c = tiny;
      f *= c * d;
    }
    if (std::abs(c * d - 1) < 1e-15) break;
  }
  return front * f / a;
}

// Two-sided p of the paired t-test of x - y.
double PairedTTest(const std::vector<double>& x, const std::vector<double>& y, double* t_out) {
  const size_t n = x.size();
  double mean = 0;
  for (size_t i = 0; i < n; ++i) mean += x[i] - y[i];
  mean /= static_cast<double>(n);
  double var = 0;
  for (size_t i = 0; i < n; ++i) var += (x[i] - y[i] - mean) * (x[i] - y[i] - mean);
  var /= static_cast<double>(n - 1);
  const double t = mean / std::sqrt(var / static_cast<double>(n));
  *t_out = t;
  const double df = static_cast<double>(n - 1);
  return IncompleteBeta(df / 2, 0.5, df / (df + t * t));
}

// Exact two-sided p of the Wilcoxon signed-rank test (enumeration, n <= 20).
double WilcoxonSignedRank(const std::vector<double>& x, const std::vector<double>& y) {
  std::vector<std::pair<double, double>> d;  // |diff|, sign
  for (size_t i = 0; i < x.size(); ++i) {
    if (x[i] != y[i]) d.push_back({std::abs(x[i] - y[i]), x[i] > y[i] ? 1.0 : -1.0});
  }
  std::sort(d.begin(), d.end());
  const size_t n = d.size();
  std::vector<double> ranks(n);
  for (size_t i = 0; i < n;) {
    size_t j = i;
    while (j < n && d[j].first == d[i].first) ++j;
    for (size_t k = i; k < j; ++k) ranks[k] = 0.5 * static_cast<double>(i + j + 1);
    i = j;
  }
  double w_plus = 0, total = 0;
  for (size_t i = 0; i < n; ++i) {
    total += ranks[i];
    if (d[i].second > 0) w_plus += ranks[i];
  }
  const double observed = std::abs(w_plus - total / 2);
  int64_t extreme = 0;
  const int64_t cases = int64_t{1} << n;
  for (int64_t mask = 0; mask < cases; ++mask) {
    double w = 0;
    for (size_t i = 0; i < n; ++i) {
      if ((mask >> i) & 1) w += ranks[i];
    }
    if (std::abs(w - total / 2) >= observed - 1e-9) ++extreme;
  }
  return static_cast<double>(extreme) / static_cast<double>(cases);
}

double Correlation(const std::vector<double>& x, const std::vector<double>& y) {
  const double n = static_cast<double>(x.size());
  double sx = 0, sy = 0, sxx = 0, syy = 0, sxy = 0;
  for (size_t i = 0; i < x.size(); ++i) {
    sx += x[i], sy += y[i], sxx += x[i] * x[i], syy += y[i] * y[i], sxy += x[i] * y[i];
  }
  return (sxy - sx * sy / n) / std::sqrt((sxx - sx * sx / n) * (syy - sy * sy / n));
}

// ---- Plots (OpenCV) ---------------------------------------------------------

struct Plot {
  cv::Mat image;
  cv::Rect area;
  double x0, x1, y0, y1;

  Plot(const std::string& title, double xa, double xb, double ya, double yb, const std::string& x_label,
       const std::string& y_label)
      : image(480, 720, CV_8UC3, cv::Scalar(255, 255, 255)), area(80, 40, 600, 360), x0(xa), x1(xb), y0(ya), y1(yb) {
    cv::rectangle(image, area, cv::Scalar(0, 0, 0), 1);
    cv::putText(image, title, {80, 25}, cv::FONT_HERSHEY_SIMPLEX, 0.55, cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
    cv::putText(image, x_label, {330, 460}, cv::FONT_HERSHEY_SIMPLEX, 0.45, cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
    cv::putText(image, y_label, {5, 470}, cv::FONT_HERSHEY_SIMPLEX, 0.45, cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
    for (int i = 0; i <= 4; ++i) {
      const double v = y0 + (y1 - y0) * i / 4.0;
      const cv::Point p = At(x0, v);
      cv::line(image, p, {p.x - 5, p.y}, cv::Scalar(0, 0, 0), 1);
      char text[32];
      std::snprintf(text, sizeof text, "%.3g", v);
      cv::putText(image, text, {8, p.y + 4}, cv::FONT_HERSHEY_SIMPLEX, 0.4, cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
    }
  }
  cv::Point At(double x, double y) const {
    return {area.x + static_cast<int>(std::lround((x - x0) / (x1 - x0) * area.width)),
            area.y + area.height - static_cast<int>(std::lround((y - y0) / (y1 - y0) * area.height))};
  }
  void XTick(double x, const std::string& text) {
    const cv::Point p = At(x, y0);
    cv::line(image, p, {p.x, p.y + 5}, cv::Scalar(0, 0, 0), 1);
    cv::putText(image, text, {p.x - 4 * static_cast<int>(text.size()), p.y + 20}, cv::FONT_HERSHEY_SIMPLEX, 0.38,
                cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
  }
  void Legend(int row, const std::string& text, const cv::Scalar& colour, int thickness) {
    const int y = area.y + 15 + 18 * row;
    cv::line(image, {area.x + area.width - 200, y}, {area.x + area.width - 170, y}, colour, thickness, cv::LINE_AA);
    cv::putText(image, text, {area.x + area.width - 165, y + 4}, cv::FONT_HERSHEY_SIMPLEX, 0.4, cv::Scalar(0, 0, 0),
                1, cv::LINE_AA);
  }
  void Save(const fs::path& path) const {
    AtomicFile file(path);
    if (!cv::imwrite(file.temp_path().string(), image)) throw Error(StrCat(path.string(), ": cannot write PNG"));
    file.Commit();
  }
};

struct Curve {
  std::string name;
  std::vector<double> train, test;  // per iteration
};

void WriteCsv(const fs::path& path, const std::string& text) { WriteFileAtomically(path, text); }

int Run(int argc, char** argv) {
  const Args args = ParseArgs(argc, argv);
  const DeltaWindows windows;
  Corpus corpus;
  const double load_s = SecondsOf([&] {
    corpus = LoadCorpus(args, windows);
    LoadBeadModel(args, &corpus);
  });
  std::printf("corpus %s: %zu train / %zu test utterances, %zu channels (%s), loaded in %.2f s\n",
              args.corpus.string().c_str(), corpus.train.size(), corpus.test.size(), corpus.channels.size(),
              args.measured ? "measured: params/, with noise"
              : args.keep_smile ? "ground truth with the smile"
                                : "ground truth without the smile",
              load_s);
  std::printf("RMSE in mm on the beads: %s\n",
              corpus.beads ? StrCat(corpus.beads->num_beads(), " beads, model ", corpus.beads_source).c_str()
                           : "no bead model (--bead-model FILE, or ground_truth/beads_head/ in the corpus)");
  CreateFolders(args.out);
  const PhoneClassMap classes = ReadPhoneClasses(args.phone_set);
  const std::vector<TrainingUtterance> train = DataOf(corpus.train);
  const double period_s = corpus.train.front().time_base.period_s();

  PhasingTrainingOptions base;
  base.training.num_threads = args.threads;
  base.questions = MakePhoneQuestions(classes);
  base.tying.mdl_factor = args.mdl_factor;
  base.phone_classes = classes;
  base.phasing.shrinkage = args.shrinkage;
  base.max_iterations = args.iterations;
  base.convergence_threshold = 0;  // run every iteration, report the changes
  base.frame_period_s = period_s;
  base.boundary_window_frames = args.window;
  base.align_with = args.align_with;
  base.static_alignment_states = args.static_states;
  base.alignment_mode = args.hsmm ? AlignmentMode::kFreeWithDurations : AlignmentMode::kFree;
  std::printf("options: 3 states, min 1 frame/state and %d frames/segment (alignment, training, synthesis), "
              "tying MDL factor %.2f, shrinkage k = %.1f, %d phasing iterations, %d threads\n",
              base.min_segment_frames, args.mdl_factor, args.shrinkage, args.iterations, args.threads);

  struct Run {
    std::string name;
    bool cd;
    GesturalBoundaryMode mode;
    bool tie_durations = true;
  };
  // The last run is the default one without the duration tree: its
  // baseline.
  std::vector<Run> runs = {{"CD, predicted lags", true, GesturalBoundaryMode::kPredictedLags},
                           {"CD, alignment", true, GesturalBoundaryMode::kAlignment},
                           {"CI, predicted lags", false, GesturalBoundaryMode::kPredictedLags},
                           {"CI, alignment", false, GesturalBoundaryMode::kAlignment},
                           {"CD, lags, untied dur.", true, GesturalBoundaryMode::kPredictedLags, false}};
  if (args.only_default) runs.resize(1);
  std::vector<Curve> curves;
  std::vector<PhasingTrainingResult> results;
  std::vector<SetErrors> test_acoustic, test_phased;
  std::string figure3 =
      "run,iteration,train_rmse,test_rmse,relative_change,mean_delay_ms,mean_abs_delay_ms,seconds,test_bead_rms_mm\n";
  for (const Run& run : runs) {
    PhasingTrainingOptions options = base;
    options.context_dependent = run.cd;
    options.boundaries = run.mode;
    options.tie_durations = run.tie_durations;
    Curve curve{run.name, {}, {}};
    SetErrors first, last;
    std::printf("\n%s\n  %-4s %11s %11s %9s %11s %11s %8s %9s\n", run.name.c_str(), "it", "train RMSE", "test RMSE",
                "change", "mean delay", "|delay|", "time [s]", "test mm");
    options.on_iteration = [&](const PhasingIteration& it, const PhasedModels& models) {
      const SetErrors test = Evaluate(corpus.test, models, it.iteration > 0, corpus, options.min_segment_frames);
      (it.iteration == 0 ? first : last) = test;
      curve.train.push_back(it.train_rmse);
      curve.test.push_back(test.rmse);
      std::printf("  %-4d %11.5f %11.5f %8.2f%% %11.1f %11.1f %8.2f %9.3f\n", it.iteration, it.train_rmse, test.rmse,
                  100 * it.relative_change, it.mean_delay_ms, it.mean_abs_delay_ms, it.seconds, test.bead_rms_mm);
      std::fflush(stdout);
      figure3 += StrCat(Quote(run.name), ",", it.iteration, ",", it.train_rmse, ",", test.rmse, ",",
                        it.relative_change, ",", it.mean_delay_ms, ",", it.mean_abs_delay_ms, ",", it.seconds, ",",
                        test.bead_rms_mm, "\n");
    };
    PhasingTrainingResult result = TrainPhasingModel(train, options);
    std::printf("  loop: %.2f s for %zu iterations (+ acoustic training), %zu warnings%s%s\n", result.seconds,
                result.iterations.size() - 1, result.warnings.size(), result.warnings.empty() ? "" : ": ",
                result.warnings.empty() ? "" : result.warnings.front().c_str());
    curves.push_back(curve);
    results.push_back(std::move(result));
    test_acoustic.push_back(first);
    test_phased.push_back(last);
  }
  WriteCsv(args.out / "figure3_rmse.csv", figure3);

  // The generator's true gestural segments of an utterance, regularised.
  auto true_segments = [&](const CorpusUtterance& u) {
    std::vector<double> b = u.gestural_s;
    for (double& x : b) x = std::clamp(x, u.acoustic_s.front(), u.acoustic_s.back());
    std::vector<std::string> labels;
    for (const LabelledSegment& s : u.data.segments) labels.push_back(s.label);
    std::vector<LabelledSegment> segments = SegmentsFromBoundaries(b, labels, u.time_base);
    segments.front().begin_frame = 0;
    segments.back().end_frame = u.data.num_frames();
    for (size_t k = 1; k < segments.size(); ++k) {
      segments[k].begin_frame = std::clamp<int64_t>(segments[k].begin_frame, 0, u.data.num_frames());
      segments[k - 1].end_frame = segments[k].begin_frame;
    }
    return PredictGesturalSegments(u.data.id, segments, {}, period_s, base.min_segment_frames);
  };

  // The training utterances on their true gestural boundaries.
  std::vector<TrainingUtterance> on_truth = train;
  for (size_t i = 0; i < on_truth.size(); ++i) on_truth[i].segments = true_segments(corpus.train[i]);

  // Oracle: CD models trained on the generator's true gestural boundaries
  // (repaired to >= min_segment_frames) and synthesised from them: what these
  // HMMs do with every occurrence's own boundaries, which a phasing model
  // can only predict from the labels.
  {
    // Test RMSE of a model set synthesising from segments(i) (phone labels).
    auto test_rmse = [&](const PhasedModels& models,
                         const std::function<std::vector<LabelledSegment>(size_t)>& segments_of) {
      double total = 0;
      int64_t count = 0;
      for (size_t i = 0; i < corpus.test.size(); ++i) {
        std::vector<LabelledSegment> segments = segments_of(i);
        if (models.context_dependent) segments = WithTriphoneContext(segments);
        const SynthesisResult r = Synthesize(segments, models.set, CentralPhoneLookup(models.set), DeltaWindows(),
                                             corpus.test[i].time_base, corpus.channels);
        std::vector<double> sse;
        count += AddSquaredErrors(corpus.test[i].data, r.parameters, &sse) * static_cast<int64_t>(sse.size());
        for (double v : sse) total += v;
      }
      return std::sqrt(total / static_cast<double>(count));
    };
    std::vector<std::vector<LabelledSegment>> test_segments;
    for (const CorpusUtterance& u : corpus.test) test_segments.push_back(true_segments(u));
    const auto truth = [&](size_t i) { return test_segments[i]; };
    // Mean |predicted - true| of the test utterances' internal boundaries [ms].
    auto boundary_mae = [&](const std::function<std::vector<LabelledSegment>(size_t)>& segments_of) {
      double sum = 0;
      int64_t count = 0;
      for (size_t i = 0; i < corpus.test.size(); ++i) {
        const std::vector<LabelledSegment> p = segments_of(i);
        for (size_t k = 1; k < p.size(); ++k, ++count) {
          sum += 1e3 * period_s * std::abs(static_cast<double>(p[k].begin_frame - test_segments[i][k].begin_frame));
        }
      }
      return sum / static_cast<double>(std::max<int64_t>(count, 1));
    };
    // The test segments a phasing model predicts from the acoustic labels.
    const auto predicted_by = [&](const PhasingModel& phasing) {
      return [&, model = &phasing](size_t i) {
        return PhasedSegments(corpus.test[i].data.id, corpus.test[i].data.segments, *model, true, period_s,
                              base.min_segment_frames);
      };
    };
    for (const bool cd : {false, true}) {
      PhasingTrainingOptions options = base;
      options.context_dependent = cd;
      PhasedModels oracle = TrainOnBoundaries(on_truth, options);
      AddModelsForLabels(test_segments, &oracle);
      std::printf("\noracle %s: trained on and synthesised from the true gestural boundaries: test RMSE %.5f\n",
                  cd ? "CD" : "CI", test_rmse(oracle, truth));
      // Where the default run loses against the oracle: its models with the
      // true boundaries, and the oracle's models with its predicted ones.
      if (!cd) continue;
      PhasedModels phased = results.front().models;
      AddModelsForLabels(test_segments, &phased);
      const auto predicted = predicted_by(phased.phasing);
      std::printf("  %s models, true boundaries: %.5f; oracle models, %s's predicted boundaries: %.5f\n",
                  runs.front().name.c_str(), test_rmse(phased, truth), runs.front().name.c_str(),
                  test_rmse(oracle, predicted));
      // The loop's ceiling: a phasing model estimated (same estimator,
      // back-off and shrinkage) from the true gestural boundaries instead of
      // an alignment, the CD models retrained on acoustic + its lags, and
      // synthesised from its predictions: what a perfect aligner would give.
      std::vector<PhasingObservation> observations;
      for (size_t i = 0; i < train.size(); ++i) {
        const std::vector<PhasingObservation> o =
            OnsetDelays(train[i].id, train[i].segments, on_truth[i].segments, period_s);
        observations.insert(observations.end(), o.begin(), o.end());
      }
      const PhasingModel from_truth = PhasingModel::Estimate(observations, classes, base.phasing);
      std::vector<TrainingUtterance> ceiling_train = train;
      for (size_t i = 0; i < ceiling_train.size(); ++i) {
        ceiling_train[i].segments =
            PhasedSegments(train[i].id, train[i].segments, from_truth, true, period_s, base.min_segment_frames);
      }
      PhasedModels ceiling = TrainOnBoundaries(ceiling_train, options);
      ceiling.phasing = from_truth;
      AddModelsForLabels(test_segments, &ceiling);
      const auto ceiling_predicted = predicted_by(from_truth);
      std::printf("  lags estimated from the true boundaries (a perfect aligner): test boundaries MAE %.1f ms "
                  "(%s: %.1f ms); models retrained on them, test RMSE %.5f (true boundaries %.5f); oracle models "
                  "%.5f\n",
                  boundary_mae(ceiling_predicted), runs.front().name.c_str(), boundary_mae(predicted),
                  test_rmse(ceiling, ceiling_predicted), test_rmse(ceiling, truth), test_rmse(oracle, ceiling_predicted));
    }
  }

  // The aligner alone: static-feature phone models (as step 1 uses) trained
  // on the true gestural boundaries, then a free alignment of the training
  // utterances: where its boundaries fall against the true ones, per class
  // of the incoming phone (what the loop would find at its fixed point if it
  // started from the truth).
  {
    PhasingTrainingOptions options = base;
    options.training.num_threads = args.threads;
    const AlignmentBatch batch = AlignWithStaticPhones(on_truth, train, options);
    std::map<std::string, std::pair<double, double>> sums;  // class: (sum of errors, sum of |errors|)
    std::map<std::string, int> counts;
    for (size_t i = 0; i < train.size(); ++i) {
      if (!batch.alignments[i]) continue;
      const std::vector<LabelledSegment>& aligned = batch.alignments[i]->segments;
      const std::vector<LabelledSegment>& truth = on_truth[i].segments;
      for (size_t k = 2; k + 1 < aligned.size(); ++k) {  // internal boundaries
        const auto c = base.phone_classes.find(aligned[k].label);
        const std::string cls = c == base.phone_classes.end() ? "?" : c->second;
        const double e = 1e3 * period_s * static_cast<double>(aligned[k].begin_frame - truth[k].begin_frame);
        sums[cls].first += e;
        sums[cls].second += std::abs(e);
        ++counts[cls];
      }
    }
    std::printf("\naligner from the truth (static phone models trained on the true boundaries, free alignment), "
                "internal onsets by incoming class: bias / MAE [ms]\n ");
    for (const auto& [cls, n] : counts) {
      std::printf(" %s %+.1f / %.1f;", cls.c_str(), sums[cls].first / n, sums[cls].second / n);
    }
    std::printf("\n");
  }

  // Determinism across thread counts: the CD loop, 1 iteration, 1 vs 2 threads.
  {
    PhasingTrainingOptions one = base;
    one.max_iterations = 1;
    one.training.num_threads = 1;
    PhasingTrainingOptions two = one;
    two.training.num_threads = 2;
    const PhasingTrainingResult a = TrainPhasingModel(train, one);
    const PhasingTrainingResult b = TrainPhasingModel(train, two);
    std::printf("\nCD loop (1 iteration) on 1 and 2 threads: %.2f s / %.2f s, models and lags bit-identical: %s\n",
                a.seconds, b.seconds,
                a.models.set == b.models.set && a.models.phasing == b.models.phasing ? "yes" : "NO");
  }

  // Figure 3 plot.
  {
    double lo = 1e9, hi = 0;
    for (const Curve& c : curves) {
      for (double v : c.train) lo = std::min(lo, v), hi = std::max(hi, v);
      for (double v : c.test) lo = std::min(lo, v), hi = std::max(hi, v);
    }
    const double pad = 0.05 * (hi - lo);
    Plot plot("Figure 3: RMSE per phasing iteration; thick: train, thin: test", -0.2, args.iterations + 0.2, lo - pad,
              hi + pad, "iteration (0 = acoustic boundaries)", "RMSE");
    const cv::Scalar colours[] = {{40, 40, 200}, {40, 160, 40}, {0, 0, 0}, {150, 150, 150}, {200, 120, 40}};
    for (int i = 0; i <= args.iterations; ++i) plot.XTick(i, std::to_string(i));
    for (size_t c = 0; c < curves.size(); ++c) {
      for (const auto& [values, thickness] : {std::pair<const std::vector<double>*, int>{&curves[c].train, 3},
                                              {&curves[c].test, 1}}) {
        for (size_t i = 0; i + 1 < values->size(); ++i) {
          cv::line(plot.image, plot.At(static_cast<double>(i), (*values)[i]),
                   plot.At(static_cast<double>(i + 1), (*values)[i + 1]), colours[c], thickness, cv::LINE_AA);
        }
        for (size_t i = 0; i < values->size(); ++i) {
          cv::circle(plot.image, plot.At(static_cast<double>(i), (*values)[i]), 3, colours[c], cv::FILLED);
        }
      }
      plot.Legend(static_cast<int>(c), curves[c].name, colours[c], 3);
    }
    plot.Save(args.out / "figure3_rmse.png");
  }

  // Summary against the targets, for the default run (CD, predicted lags).
  const PhasingTrainingResult& main = results[0];
  std::printf("\n== targets (default: CD models, gestural boundaries = acoustic + predicted lags) ==\n");
  // One verdict line: the pooled figures and the paired tests over the test
  // utterances' own figures.
  auto verdict = [](const std::string& what, double acoustic, double phased, const std::vector<double>& per_acoustic,
                    const std::vector<double>& per_phased, int decimals) {
    const double gain = 1 - phased / acoustic;
    double t = 0;
    const double p_t = PairedTTest(per_acoustic, per_phased, &t);
    const double p_w = WilcoxonSignedRank(per_acoustic, per_phased);
    int better = 0;
    for (size_t i = 0; i < per_acoustic.size(); ++i) better += per_phased[i] < per_acoustic[i];
    std::printf("%-30s acoustic %.*f -> phased %.*f: %5.1f %% lower (target >= 15 %%: %s); %d/%zu utterances "
                "better; paired t = %.2f, p = %.2g; Wilcoxon exact p = %.3g (target p < 0.01: %s)\n",
                what.c_str(), decimals, acoustic, decimals, phased, 100 * gain, gain >= 0.15 ? "met" : "NOT met",
                better, per_acoustic.size(), t, p_t, p_w, p_t < 0.01 ? "met" : "NOT met");
  };
  for (size_t r = 0; r < runs.size(); ++r) {
    verdict(runs[r].name + " test RMSE", curves[r].test.front(), curves[r].test.back(),
            test_acoustic[r].per_utterance, test_phased[r].per_utterance, 5);
    if (corpus.beads) {
      verdict("  on the beads [mm]", test_acoustic[r].bead_rms_mm, test_phased[r].bead_rms_mm,
              test_acoustic[r].per_utterance_mm, test_phased[r].per_utterance_mm, 3);
    }
  }
  {
    std::string csv = "utterance,rmse_acoustic_cd,rmse_phased_cd\n";
    for (size_t i = 0; i < corpus.test.size(); ++i) {
      csv += StrCat(corpus.test[i].data.id, ",", test_acoustic[0].per_utterance[i], ",",
                    test_phased[0].per_utterance[i], "\n");
    }
    WriteCsv(args.out / "test_utterances.csv", csv);
  }
  for (size_t r = 0; r < runs.size(); ++r) {
    const std::vector<PhasingIteration>& its = results[r].iterations;
    std::string changes;
    for (size_t i = 1; i < its.size(); ++i) changes += StrCat(i == 1 ? "" : ", ", FormatDouble(100 * its[i].relative_change).substr(0, 5), " %");
    const bool met = its.size() >= 4 && its[3].relative_change < 0.01;
    std::printf("%-20s train RMSE change per iteration 1..%zu: %s (target < 1 %% after the 2nd: %s)\n",
                runs[r].name.c_str(), its.size() - 1, changes.c_str(), met ? "met" : "NOT met");
  }

  // Lags vs the generator's true lags: per model (triphone at a position)
  // seen >= 10 times, per phone at a position seen >= 10 times (the back-off
  // level), and per boundary (the lag synthesis uses vs the realised one).
  {
    using Key = std::pair<UtterancePosition, std::string>;
    std::map<Key, std::pair<double, int>> truth_tri, truth_phone;  // sum, count
    for (const CorpusUtterance& u : corpus.train) {
      const int64_t n = static_cast<int64_t>(u.data.segments.size());
      for (int64_t k = 1; k < n; ++k) {
        const auto it = corpus.truth.find({u.data.id, static_cast<int>(k)});
        if (it == corpus.truth.end()) continue;
        for (const auto& [table, name] : {std::pair<std::map<Key, std::pair<double, int>>*, std::string>{
                                        &truth_tri, it->second.context},
                                    {&truth_phone, CentralPhone(it->second.context)}}) {
          auto& t = (*table)[{OnsetPosition(k, n), name}];
          t.first += it->second.lag_ms;
          ++t.second;
        }
      }
    }
    std::printf("\nlags vs the generator's true lags (training utterances; targets r >= 0.9, MAE <= 20 ms)\n");
    std::printf("  %-20s %-26s %6s %7s %9s %9s\n", "run", "over", "n", "r", "MAE [ms]", "bias [ms]");
    for (size_t r = 0; r < runs.size(); ++r) {
      const PhasingModel& phasing = results[r].models.phasing;
      auto report = [&](const char* over, const std::vector<double>& est, const std::vector<double>& tru,
                        bool target) {
        double mae = 0, bias = 0;
        for (size_t i = 0; i < est.size(); ++i) mae += std::abs(est[i] - tru[i]), bias += est[i] - tru[i];
        mae /= static_cast<double>(std::max<size_t>(est.size(), 1));
        bias /= static_cast<double>(std::max<size_t>(est.size(), 1));
        const double rho = est.size() > 2 ? Correlation(est, tru) : std::nan("");
        std::printf("  %-20s %-26s %6zu %7.3f %9.1f %+9.1f%s\n", runs[r].name.c_str(), over, est.size(), rho, mae,
                    bias,
                    target ? StrCat("   r ", rho >= 0.9 ? "met" : "NOT met", ", MAE ", mae <= 20 ? "met" : "NOT met")
                                 .c_str()
                           : "");
      };
      std::string csv = "level,position,model,count,estimated_lag_ms,true_lag_ms\n";
      for (const auto& [level, table, truth] :
           {std::tuple<const char*, const PhasingModel::Table*, const std::map<Key, std::pair<double, int>>*>{
                "triphone", &phasing.triphones(), &truth_tri},
            {"phone", &phasing.phones(), &truth_phone}}) {
        std::vector<double> est, tru;
        for (const auto& [key, s] : *table) {
          const auto it = truth->find(key);
          if (s.count < 10 || it == truth->end()) continue;
          est.push_back(phasing.LagMs(key.second, key.first));
          tru.push_back(it->second.first / it->second.second);
          csv += StrCat(level, ",", PositionName(key.first), ",", key.second, ",", s.count, ",", est.back(), ",",
                        tru.back(), "\n");
        }
        report(StrCat(level, "s seen >= 10 times").c_str(), est, tru, std::string(level) == "triphone");
        if (r == 0 && std::string(level) == "phone") {
          double lo = -320, hi = 320;
          Plot plot("lag [ms] per phone and position seen >= 10 times", lo, hi, lo, hi,
                    "true lag [ms]", "estimated [ms]");
          for (int v = -300; v <= 300; v += 100) plot.XTick(v, std::to_string(v));
          cv::line(plot.image, plot.At(lo, lo), plot.At(hi, hi), cv::Scalar(180, 180, 180), 1, cv::LINE_AA);
          for (size_t i = 0; i < est.size(); ++i) {
            cv::circle(plot.image, plot.At(tru[i], est[i]), 3, cv::Scalar(200, 60, 30), cv::FILLED, cv::LINE_AA);
          }
          plot.Save(args.out / "lags.png");
        }
      }
      std::vector<double> est, tru;
      for (const CorpusUtterance& u : corpus.train) {
        std::vector<std::string> labels;
        for (const LabelledSegment& s : WithTriphoneContext(u.data.segments)) labels.push_back(s.label);
        const std::vector<double> lags = phasing.OnsetLagsMs(labels);
        for (size_t k = 1; k < labels.size(); ++k) {
          const auto it = corpus.truth.find({u.data.id, static_cast<int>(k)});
          if (it == corpus.truth.end()) continue;
          est.push_back(lags[k - 1]);
          tru.push_back(it->second.lag_ms);
        }
      }
      report("every boundary", est, tru, false);
      if (r == 0) WriteCsv(args.out / "lags.csv", csv);
    }
  }

  // Figure 4: duration change gestural - acoustic by position and class, on
  // the training utterances: the phasing model's (predicted gestural
  // segments) vs the generator's (true gestural boundaries).
  {
    const std::vector<std::string> order = {"initial",  "final",    "unrounded_vowel", "rounded_vowel", "semivowel",
                                            "bilabial", "alveolar", "labiodental",     "other_consonant"};
    std::printf("\nFigure 4: mean duration change gestural - acoustic [ms], training utterances\n  %-20s",
                "run \\ segment");
    for (const std::string& key : order) std::printf(" %9.9s", key.c_str());
    std::printf(" %7s\n", "signs");
    std::string csv = "run,segment,count,estimated_ms,true_ms\n";
    for (size_t r = 0; r <= runs.size(); ++r) {
      std::map<std::string, std::pair<double, int>> estimated, actual;
      const PhasingModel& phasing = results[std::min(r, runs.size() - 1)].models.phasing;
      for (const CorpusUtterance& u : corpus.train) {
        if (u.gestural_s.empty()) continue;
        const std::vector<LabelledSegment> g =
            PhasedSegments(u.data.id, u.data.segments, phasing, true, period_s, base.min_segment_frames);
        const size_t n = g.size();
        for (size_t k = 1; k + 1 < n; ++k) {
          const auto cls = classes.find(u.data.segments[k].label);
          std::string key = cls == classes.end() ? "?" : cls->second;
          if (k == 1) key = "initial";
          if (k + 2 == n) key = "final";
          const double est_ms =
              1e3 * period_s * static_cast<double>(g[k].num_frames() - u.data.segments[k].num_frames());
          const double true_ms =
              1e3 * ((u.gestural_s[k + 1] - u.gestural_s[k]) - (u.acoustic_s[k + 1] - u.acoustic_s[k]));
          estimated[key].first += est_ms, ++estimated[key].second;
          actual[key].first += true_ms, ++actual[key].second;
        }
      }
      const bool is_truth = r == runs.size();
      std::printf("  %-20s", is_truth ? "generator (true)" : runs[r].name.c_str());
      int matches = 0, total = 0;
      for (const std::string& key : order) {
        const double e = estimated[key].first / std::max(estimated[key].second, 1);
        const double t = actual[key].first / std::max(actual[key].second, 1);
        matches += (e > 0) == (t > 0);
        ++total;
        std::printf(" %9.1f", is_truth ? t : e);
        if (!is_truth) csv += StrCat(Quote(runs[r].name), ",", key, ",", estimated[key].second, ",", e, ",", t, "\n");
      }
      if (is_truth) {
        std::printf("\n");
      } else {
        std::printf(" %3d / %d%s\n", matches, total, matches == total ? "" : "  (target: all)");
      }
      if (r != 0) continue;
      Plot plot("Figure 4: gestural - acoustic duration [ms]; dark: estimated, light: true", 0,
                static_cast<double>(order.size()), -80, 260, "", "ms");
      cv::line(plot.image, plot.At(0, 0), plot.At(static_cast<double>(order.size()), 0), cv::Scalar(0, 0, 0), 1);
      for (size_t i = 0; i < order.size(); ++i) {
        const std::string& key = order[i];
        const double e = estimated[key].first / std::max(estimated[key].second, 1);
        const double t = actual[key].first / std::max(actual[key].second, 1);
        const double x = static_cast<double>(i);
        cv::rectangle(plot.image, plot.At(x + 0.15, std::clamp(e, -80.0, 260.0)), plot.At(x + 0.5, 0),
                      cv::Scalar(120, 60, 20), cv::FILLED);
        cv::rectangle(plot.image, plot.At(x + 0.5, std::clamp(t, -80.0, 260.0)), plot.At(x + 0.85, 0),
                      cv::Scalar(230, 190, 150), cv::FILLED);
        plot.XTick(x + 0.5, key.substr(0, 8));
      }
      plot.Save(args.out / "figure4_durations.png");
    }
    WriteCsv(args.out / "figure4_durations.csv", csv);
  }

  std::printf("\ntiming: full CD loop (230 utterances, tied CD models, %d phasing iterations, %d threads): %.2f s "
              "(target < 60 s on 2 cores: %s)\n",
              args.iterations, args.threads, main.seconds, main.seconds < 60 ? "met" : "NOT met");
  main.models.phasing.Save(args.out / "phasing_model.json");
  const bool round_trip = PhasingModel::Load(args.out / "phasing_model.json") == main.models.phasing;
  std::printf("phasing model saved to %s, exact round trip: %s\n", (args.out / "phasing_model.json").string().c_str(),
              round_trip ? "yes" : "NO");
  std::printf("CSV and PNG files in %s\n", args.out.string().c_str());
  return round_trip ? 0 : 1;
}

}  // namespace
}  // namespace facework

int main(int argc, char** argv) { return facework::RunBenchMain("bench_phasing_eval", facework::Run, argc, argv); }
