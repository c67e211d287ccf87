// facework train|phase|align|synthesize|evaluate: trajectory HMMs and the
// phasing model (issue 6, part 11) on a corpus folder (corpus.json, as
// `facework synth corpus` writes it; docs/virtual-speaker.md).
//
// A model folder (--models DIR) holds
//   models.json          format "facework-hmm-models", format_version 2: kind
//                        (phones or tied triphones), channels, frame period,
//                        minimum segment frames, storage (text or binary;
//                        version 1 files are text);
//   cmp.mmf, dur.mmf     text storage: the HMMs and their state durations
//                        (HTK/HTS text MMFs, for exchange with HTK/HTS);
//   models.fwhmm         binary storage (`--binary`): both in one exact file
//                        (hmm/hmm_binary_io.h);
//   trees.inf            the state-tying trees (triphones; HTS layout);
//   phasing_model.json   the phasing model (after `facework phase`).
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <optional>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "cli/command.h"
#include "core/atomic_file.h"
#include "core/error.h"
#include "core/json_reader.h"
#include "core/strings.h"
#include "core/trajectory_io.h"
#include "fitting/articulatory_model.h"
#include "hmm/decision_tree_io.h"
#include "hmm/global_variance.h"
#include "hmm/hmm_binary_io.h"
#include "hmm/htk_mmf_io.h"
#include "hmm/phasing_training.h"
#include "samples/embedded_data.h"
#include "segmentation/phone_classes.h"
#include "segmentation/tier_io.h"

namespace facework {
namespace {

namespace fs = std::filesystem;

constexpr const char* kModelsFormat = "facework-hmm-models";
constexpr int kModelsFormatVersion = 3;  // 3: "windows"

struct HmmFlags {
  CommonOptions common;
  std::string corpus;
  std::string models;
  std::string out;
  std::string params = "measured";  // measured (params/) or ground_truth
  std::string set = "test";         // train, test or all
  std::string phone_set;
  std::string boundaries = "lags";  // lags or alignment
  std::string align_with = "static-phones";  // phase: static-phones, phones or triphones
  bool phones = false;              // --ci
  bool keep_smile = false;
  bool no_phasing = false;
  bool binary = false;              // models.fwhmm instead of the text MMFs
  std::string bead_model;           // evaluate: an articulatory model, for RMSE in mm
  bool hsmm = false;                // align: with the state durations
  bool gv = false;                  // synthesize, evaluate: generation with global variance
  std::string mlpg_edges = "replicate";  // synthesize, evaluate: replicate (HTK) or hts
  int states = 3;                   // train, phase: emitting states per model
  int delta_width = 0;              // train, phase: HTK regression widths (0: HTS's windows)
  int acceleration_width = 0;
  int iterations = 3;
  double mdl_factor = 1.0;
};

struct CorpusUtterance {
  TrainingUtterance data;  // phone labels at the acoustic boundaries
  TimeBase time_base;
  std::string set;
};

struct LoadedCorpus {
  DeltaWindows windows;  // the features' dynamic windows
  std::vector<CorpusUtterance> utterances;
  std::vector<std::string> channels;
  double frame_period_s = 0.01;
};

LoadedCorpus LoadCorpus(const HmmFlags& f, const DeltaWindows& windows) {
  if (f.params != "measured" && f.params != "ground_truth") {
    throw Error(StrCat("--params: expected measured or ground_truth, got ", Quote(f.params)));
  }
  const fs::path root_path = f.corpus;
  const fs::path index = root_path / "corpus.json";
  const nlohmann::json json = JsonValue::ParseFile(index);
  const JsonValue root(json, index.string(), "");
  if (root.Member("format").String() != "facework-corpus") {
    throw Error(StrCat(index.string(), ": expected \"format\": \"facework-corpus\""));
  }
  const JsonValue list = root.Member("utterances");
  LoadedCorpus corpus;
  corpus.windows = windows;
  for (size_t i = 0; i < list.ArraySize(); ++i) {
    const JsonValue u = list.Element(i);
    const std::string id = u.Member("id").Identifier();
    const fs::path params = f.params == "ground_truth" ? root_path / "ground_truth" / "params" / (id + ".ftraj")
                                                       : root_path / u.Member("params").String();
    Trajectory trajectory = ReadTrajectory(params);
    if (!f.keep_smile) {
      if (const std::optional<int> smile = trajectory.FindChannel("smile")) {
        std::vector<std::string> names;
        for (int c = 0; c < trajectory.num_channels(); ++c) {
          if (c != *smile) names.push_back(trajectory.channel_names()[static_cast<size_t>(c)]);
        }
        Trajectory kept(trajectory.time_base(), names, trajectory.num_frames());
        for (int64_t t = 0; t < trajectory.num_frames(); ++t) {
          for (int c = 0, k = 0; c < trajectory.num_channels(); ++c) {
            if (c == *smile) continue;
            if (trajectory.IsValid(t, c)) {
              kept.Set(t, k, trajectory.value(t, c));
            } else {
              kept.SetInvalid(t, k);
            }
            ++k;
          }
        }
        trajectory = std::move(kept);
      }
    }
    if (!corpus.channels.empty() && trajectory.channel_names() != corpus.channels) {
      throw Error(StrCat(params.string(), ": channels differ from the corpus's first utterance"));
    }
    corpus.channels = trajectory.channel_names();
    corpus.frame_period_s = trajectory.time_base().period_s();
    const std::string labels = u.Member("labels").String();
    const TierDocument doc = ReadTiers(root_path / labels);
    const IntervalTier* phones = doc.FindIntervalTier("phones");
    if (phones == nullptr) throw Error(StrCat(labels, ": expected a tier \"phones\""));
    CorpusUtterance utt;
    utt.data = MakeTrainingUtterance(id, trajectory, *phones, windows);
    utt.time_base = UtteranceTimeBase(trajectory, *phones);
    utt.set = u.Member("set").String();
    corpus.utterances.push_back(std::move(utt));
  }
  if (corpus.utterances.empty()) throw Error(StrCat(index.string(), ": no utterances"));
  return corpus;
}

std::vector<const CorpusUtterance*> Select(const LoadedCorpus& corpus, const std::string& set) {
  if (set != "train" && set != "test" && set != "all") {
    throw Error(StrCat("--set: expected train, test or all, got ", Quote(set)));
  }
  std::vector<const CorpusUtterance*> out;
  for (const CorpusUtterance& u : corpus.utterances) {
    if (set == "all" || u.set == set) out.push_back(&u);
  }
  if (out.empty()) throw Error(StrCat("the corpus has no ", set, " utterances"));
  return out;
}

// The windows of --delta-width / --acceleration-width (HTK regression
// widths), or HTS's {-0.5, 0, 0.5} and {1, -2, 1}.
DeltaWindows TrainingWindows(const HmmFlags& f) {
  if (f.delta_width == 0 && f.acceleration_width == 0) return DeltaWindows();
  if (f.delta_width < 1) throw Error("--acceleration-width needs --delta-width >= 1");
  return DeltaWindows::FromRegressionWidths(f.delta_width, f.acceleration_width);
}

PhasingTrainingOptions LoopOptions(const HmmFlags& f, const LoadedCorpus& corpus, const DeltaWindows& windows) {
  PhasingTrainingOptions options;
  options.windows = windows;
  options.training.num_states = f.states;
  // Every segment holds a frame per state at least.
  options.min_segment_frames = std::max(options.min_segment_frames, f.states);
  options.training.num_threads = f.common.threads;
  // Every training iteration, as HTK's tools print them: the log-likelihood
  // per frame before the update (its convergence) and the variances left at
  // their floor (a collapse the floor stopped).
  const CommonOptions* common = &f.common;
  options.training.on_iteration = [common](const TrainingIteration& it) {
    const char* tool = it.stage == "init" ? "HInit" : it.stage == "segmental" ? "HRest" : "HERest";
    std::string line = StrCat("  ", tool, " iteration ", it.iteration, ": log-likelihood/frame ",
                              Fixed(it.log_likelihood_per_frame, 4), " over ", it.num_frames, " frames");
    if (it.num_floored > 0) line += StrCat(", ", it.num_floored, " variance element(s) floored");
    if (it.num_low_occupancy > 0) line += StrCat(", ", it.num_low_occupancy, " state(s) of low occupancy kept");
    Say(*common, line);
  };
  options.context_dependent = !f.phones;
  options.phone_classes = f.phone_set.empty()
                              ? ParsePhoneClasses(EmbeddedFile("french_speaker.json"), "french_speaker.json")
                              : ReadPhoneClasses(f.phone_set);
  options.questions = MakePhoneQuestions(options.phone_classes);
  options.tying.mdl_factor = f.mdl_factor;
  options.max_iterations = f.iterations;
  options.frame_period_s = corpus.frame_period_s;
  if (f.boundaries == "lags") {
    options.boundaries = GesturalBoundaryMode::kPredictedLags;
  } else if (f.boundaries == "alignment") {
    options.boundaries = GesturalBoundaryMode::kAlignment;
  } else {
    throw Error(StrCat("--boundaries: expected lags or alignment, got ", Quote(f.boundaries)));
  }
  const std::optional<AlignmentModels> align_with = ParseAlignmentModels(f.align_with);
  if (!align_with) {
    throw Error(StrCat("--align-with: expected static-phones, phones or triphones, got ", Quote(f.align_with)));
  }
  options.align_with = *align_with;
  return options;
}

void SaveModels(const PhasedModels& models, const LoadedCorpus& corpus, const std::vector<TrainingUtterance>& train,
                int min_segment_frames, bool with_phasing, bool binary, const fs::path& folder,
                const CommonOptions& common) {
  CreateFolders(folder);
  // The GV of the training utterances, for generation with global variance
  // (synthesize --gv); HTS keeps it beside the models likewise. Optional: a
  // corpus it cannot be learnt from (a channel constant throughout) still
  // gets its models.
  fs::remove(folder / "gv.json");
  try {
    EstimateGlobalVariance(train, corpus.channels).Save(folder / "gv.json");
  } catch (const Error& e) {
    Say(common, StrCat("warning: no global variance saved (gv.json; synthesize --gv will not work): ", e.what()));
  }
  // A folder switched between storages keeps no stale model files.
  for (const char* name : {"cmp.mmf", "dur.mmf", "models.fwhmm"}) fs::remove(folder / name);
  if (binary) {
    WriteHmmModelSetBinary(models.set, folder / "models.fwhmm");
  } else {
    WriteHtkMmf(models.set, folder / "cmp.mmf");
    WriteHtkDurationMmf(models.set, folder / "dur.mmf");
  }
  fs::remove(folder / "dur.inf");
  if (models.context_dependent) WriteStateTyingTrees(models.trees, folder / "trees.inf");
  if (models.context_dependent && models.trees.has_duration_tree()) WriteDurationTree(models.trees, folder / "dur.inf");
  if (with_phasing) models.phasing.Save(folder / "phasing_model.json");
  nlohmann::json json;
  json["format"] = kModelsFormat;
  json["format_version"] = kModelsFormatVersion;
  json["kind"] = models.context_dependent ? "tied_triphones" : "phones";
  json["channels"] = corpus.channels;
  json["frame_period_s"] = corpus.frame_period_s;
  json["min_segment_frames"] = min_segment_frames;
  nlohmann::json windows = nlohmann::json::array();
  for (int w = 1; w < corpus.windows.num_windows(); ++w) windows.push_back(corpus.windows.coefficients(w));
  json["windows"] = windows;
  json["storage"] = binary ? "binary" : "text";
  WriteFileAtomically(folder / "models.json", json.dump(1) + "\n");
}

struct LoadedModels {
  PhasedModels models;
  std::vector<std::string> channels;
  double frame_period_s = 0.01;
  int min_segment_frames = 3;
  bool has_phasing = false;
  std::optional<GlobalVariance> global_variance;  // gv.json, when the folder has one
  DeltaWindows windows;                           // the features' windows (HTS's before format 3)
};

LoadedModels LoadModels(const fs::path& folder) {
  const fs::path index = folder / "models.json";
  const nlohmann::json json = JsonValue::ParseFile(index);
  const JsonValue root(json, index.string(), "");
  if (root.Member("format").String() != kModelsFormat) {
    throw Error(StrCat(index.string(), ": expected \"format\": \"", kModelsFormat, "\""));
  }
  const int64_t version = root.Member("format_version").IntegerInRange(1, kModelsFormatVersion);
  std::string storage = "text";
  if (version >= 2) {
    storage = root.Member("storage").String();
    if (storage != "text" && storage != "binary") {
      throw Error(StrCat(index.string(), ": \"storage\": expected \"text\" or \"binary\", got ", Quote(storage)));
    }
  }
  LoadedModels loaded;
  const std::string kind = root.Member("kind").String();
  if (kind != "phones" && kind != "tied_triphones") {
    throw Error(StrCat(index.string(), ": \"kind\": expected \"phones\" or \"tied_triphones\", got ", Quote(kind)));
  }
  loaded.models.context_dependent = kind == "tied_triphones";
  const JsonValue channels = root.Member("channels");
  for (size_t i = 0; i < channels.ArraySize(); ++i) loaded.channels.push_back(channels.Element(i).String());
  loaded.frame_period_s = root.Member("frame_period_s").PositiveNumber();
  loaded.min_segment_frames = static_cast<int>(root.Member("min_segment_frames").IntegerInRange(1, 1000));
  if (version >= 3) {
    const JsonValue windows = root.Member("windows");
    std::vector<std::vector<double>> dynamic;
    for (size_t w = 0; w < windows.ArraySize(); ++w) {
      const JsonValue window = windows.Element(w);
      std::vector<double> coefficients;
      for (size_t k = 0; k < window.ArraySize(); ++k) coefficients.push_back(window.Element(k).Number());
      dynamic.push_back(std::move(coefficients));
    }
    try {
      loaded.windows = DeltaWindows::FromCoefficients(dynamic);
    } catch (const Error& e) {
      throw Error(StrCat(index.string(), ": \"windows\": ", e.what()));
    }
  }
  if (storage == "binary") {
    loaded.models.set = ReadHmmModelSetBinary(folder / "models.fwhmm");
  } else {
    loaded.models.set = ReadHtkMmf(folder / "cmp.mmf");
    ReadHtkDurationMmf(folder / "dur.mmf", &loaded.models.set);
  }
  if (loaded.models.context_dependent) {
    loaded.models.trees = ReadStateTyingTrees(folder / "trees.inf");
    if (fs::exists(folder / "dur.inf")) ReadDurationTree(folder / "dur.inf", loaded.models.set, &loaded.models.trees);
  }
  loaded.has_phasing = fs::exists(folder / "phasing_model.json");
  if (loaded.has_phasing) loaded.models.phasing = PhasingModel::Load(folder / "phasing_model.json");
  if (fs::exists(folder / "gv.json")) loaded.global_variance = GlobalVariance::Load(folder / "gv.json");
  return loaded;
}

void CheckChannels(const LoadedModels& m, const LoadedCorpus& corpus) {
  if (m.channels != corpus.channels) {
    throw Error(StrCat("the models were trained on channels ", Join(m.channels, ", "), " but the corpus gives ",
                       Join(corpus.channels, ", "), " (see --params and --keep-smile)"));
  }
}

std::vector<TrainingUtterance> TrainingSet(const LoadedCorpus& corpus) {
  std::vector<TrainingUtterance> train;
  for (const CorpusUtterance* u : Select(corpus, "train")) train.push_back(u->data);
  return train;
}

void RunTrain(const HmmFlags& f) {
  const DeltaWindows windows = TrainingWindows(f);
  const LoadedCorpus corpus = LoadCorpus(f, windows);
  PhasingTrainingOptions options = LoopOptions(f, corpus, windows);
  const std::vector<TrainingUtterance> train = TrainingSet(corpus);
  std::vector<std::string> warnings;
  const PhasedModels models = TrainOnBoundaries(train, options, &warnings);
  for (const std::string& w : warnings) Say(f.common, "warning: " + w);
  SaveModels(models, corpus, train, options.min_segment_frames, false, f.binary, f.models, f.common);
  Say(f.common, StrCat("train: ", train.size(), " utterances, ", models.set.models.size(), " models, ",
                       models.set.states.size(), " states (", models.context_dependent ? "tied triphones" : "phones",
                       ") on the acoustic boundaries -> ", f.models));
}

void RunPhase(const HmmFlags& f) {
  const DeltaWindows windows = TrainingWindows(f);
  const LoadedCorpus corpus = LoadCorpus(f, windows);
  PhasingTrainingOptions options = LoopOptions(f, corpus, windows);
  options.on_iteration = [&](const PhasingIteration& it, const PhasedModels&) {
    char line[200];
    std::snprintf(line, sizeof line,
                  "phase: iteration %d: train RMSE %.5f (change %.2f %%), mean delay %+.1f ms, mean |delay| %.1f ms, "
                  "%.2f s",
                  it.iteration, it.train_rmse, 100 * it.relative_change, it.mean_delay_ms, it.mean_abs_delay_ms,
                  it.seconds);
    Say(f.common, line);
  };
  const std::vector<TrainingUtterance> train = TrainingSet(corpus);
  const PhasingTrainingResult result = TrainPhasingModel(train, options);
  for (const std::string& w : result.warnings) Say(f.common, "warning: " + w);
  SaveModels(result.models, corpus, train, options.min_segment_frames, true, f.binary, f.models, f.common);
  std::string csv = "iteration,train_rmse,relative_change,mean_delay_ms,mean_abs_delay_ms,seconds\n";
  for (const PhasingIteration& it : result.iterations) {
    csv += StrCat(it.iteration, ",", it.train_rmse, ",", it.relative_change, ",", it.mean_delay_ms, ",",
                  it.mean_abs_delay_ms, ",", it.seconds, "\n");
  }
  WriteFileAtomically(fs::path(f.models) / "phasing_iterations.csv", csv);
  Say(f.common, StrCat("phase: ", train.size(), " utterances, ", result.iterations.size() - 1,
                       result.iterations.size() == 2 ? " iteration" : " iterations",
                       result.converged ? " (converged)" : "", " in ", FormatDouble(std::round(result.seconds * 100) / 100),
                       " s -> ", f.models));
}

void RunAlign(const HmmFlags& f) {
  if (f.out.empty()) throw Error("align: --out is required");
  const LoadedModels m = LoadModels(f.models);
  const LoadedCorpus corpus = LoadCorpus(f, m.windows);
  CheckChannels(m, corpus);
  std::vector<TrainingUtterance> data;
  const std::vector<const CorpusUtterance*> selected = Select(corpus, f.set);
  PhasedModels models = m.models;
  std::vector<std::vector<LabelledSegment>> labels;
  for (const CorpusUtterance* u : selected) labels.push_back(u->data.segments);
  AddModelsForLabels(labels, &models);
  for (const CorpusUtterance* u : selected) {
    TrainingUtterance d = u->data;
    if (models.context_dependent) d.segments = WithTriphoneContext(d.segments);
    data.push_back(std::move(d));
  }
  const HmmEvaluator evaluator(models.set);
  AlignmentOptions options;
  options.num_threads = f.common.threads;
  const AlignmentBatch batch =
      AlignUtterances(evaluator, data, f.hsmm ? AlignmentMode::kFreeWithDurations : AlignmentMode::kFree, options);
  for (const std::string& w : batch.warnings) Say(f.common, "warning: " + w);
  CreateFolders(f.out);
  int written = 0;
  for (size_t i = 0; i < selected.size(); ++i) {
    if (!batch.alignments[i]) continue;
    WriteTiers(AlignmentTiers(*batch.alignments[i], selected[i]->time_base), fs::path(f.out) / (data[i].id + ".TextGrid"));
    ++written;
  }
  Say(f.common, StrCat("align: ", written, " of ", selected.size(), " ", f.set,
                       " utterances aligned without constraints -> ", f.out, "/<id>.TextGrid (tiers phones, states)"));
}

// Parameter generation as asked: MLPG or, with --gv, generation with the
// models' global variance; the edge convention of --mlpg-edges.
SynthesisOptions GenerationOptions(const HmmFlags& f, const LoadedModels& m) {
  SynthesisOptions options;
  if (f.mlpg_edges != "replicate" && f.mlpg_edges != "hts") {
    throw Error(StrCat("--mlpg-edges: expected replicate or hts, got ", Quote(f.mlpg_edges)));
  }
  // HTS_engine and SPTK drop the dynamic windows that reach past the
  // utterance; by default they see the edge frames replicated, as the
  // features were computed (delta_windows.h).
  options.mlpg.ignore_truncated_windows = f.mlpg_edges == "hts";
  if (!f.gv) return options;
  if (!m.global_variance) {
    throw Error(StrCat((fs::path(f.models) / "gv.json").string(),
                       ": not found; --gv needs the global variance that facework train and phase write (train again)"));
  }
  if (m.global_variance->channels != m.channels) {
    throw Error(StrCat((fs::path(f.models) / "gv.json").string(), ": channels ", Join(m.global_variance->channels, ", "),
                       ", expected the models' ", Join(m.channels, ", ")));
  }
  options.global_variance = m.global_variance;
  return options;
}

void RunSynthesize(const HmmFlags& f) {
  if (f.out.empty()) throw Error("synthesize: --out is required");
  LoadedModels m = LoadModels(f.models);
  const LoadedCorpus corpus = LoadCorpus(f, m.windows);
  CheckChannels(m, corpus);
  const bool phased = m.has_phasing && !f.no_phasing;
  const SynthesisOptions generation = GenerationOptions(f, m);
  const std::vector<const CorpusUtterance*> selected = Select(corpus, f.set);
  std::vector<std::vector<LabelledSegment>> labels;
  for (const CorpusUtterance* u : selected) labels.push_back(u->data.segments);
  AddModelsForLabels(labels, &m.models);
  CreateFolders(f.out);
  for (const CorpusUtterance* u : selected) {
    const SynthesisResult r = SynthesizePhased(u->data.id, u->data.segments, m.models, phased, m.frame_period_s,
                                               m.min_segment_frames, m.windows, u->time_base, m.channels,
                                               generation);
    WriteTrajectoryBinary(r.parameters, fs::path(f.out) / (u->data.id + ".ftraj"));
  }
  Say(f.common, StrCat("synthesize: ", selected.size(), " ", f.set, " utterances from ",
                       phased ? "acoustic labels + the phasing model's lags" : "the acoustic labels",
                       f.gv ? " with global variance" : "", " -> ", f.out, "/<id>.ftraj"));
}

void RunEvaluate(const HmmFlags& f) {
  LoadedModels m = LoadModels(f.models);
  const LoadedCorpus corpus = LoadCorpus(f, m.windows);
  CheckChannels(m, corpus);
  const std::vector<const CorpusUtterance*> selected = Select(corpus, f.set);
  std::vector<std::vector<LabelledSegment>> labels;
  for (const CorpusUtterance* u : selected) labels.push_back(u->data.segments);
  AddModelsForLabels(labels, &m.models);
  std::optional<ArticulatoryModel> beads;
  std::vector<int> bead_columns;
  if (!f.bead_model.empty()) {
    beads = ReadArticulatoryModel(f.bead_model);
    try {
      bead_columns = ParameterColumns(*beads, m.channels);
    } catch (const Error& e) {
      throw Error(StrCat(f.bead_model, ": ", e.what()));
    }
  }
  const SynthesisOptions generation = GenerationOptions(f, m);
  std::vector<bool> modes = {false};
  if (m.has_phasing && !f.no_phasing) modes.push_back(true);
  for (const bool phased : modes) {
    std::vector<double> sse;
    int64_t frames = 0;
    double bead_sse = 0;  // [m^2] x frames
    for (const CorpusUtterance* u : selected) {
      const SynthesisResult r = SynthesizePhased(u->data.id, u->data.segments, m.models, phased, m.frame_period_s,
                                                 m.min_segment_frames, m.windows, u->time_base, m.channels,
                                                 generation);
      const int64_t used = AddSquaredErrors(u->data, r.parameters, &sse);
      frames += used;
      if (beads) {
        Eigen::MatrixXd generated, original;
        ValidFrameValues(u->data, r.parameters, bead_columns, &generated, &original);
        bead_sse += std::pow(BeadDistanceRms(*beads, generated, original), 2) * static_cast<double>(used);
      }
    }
    double total = 0;
    std::string per_channel;
    for (size_t c = 0; c < sse.size(); ++c) {
      total += sse[c];
      char text[64];
      std::snprintf(text, sizeof text, "%s %.5f", m.channels[c].c_str(), std::sqrt(sse[c] / static_cast<double>(frames)));
      per_channel += (c == 0 ? "" : ", ") + std::string(text);
    }
    char line[128];
    std::snprintf(line, sizeof line, "evaluate: %s%s, %zu %s utterances, RMSE %.5f", phased ? "phased" : "acoustic",
                  f.gv ? " with global variance" : "",
                  selected.size(), f.set.c_str(), std::sqrt(total / static_cast<double>(frames * sse.size())));
    std::string mm;
    if (beads) {
      char text[64];
      std::snprintf(text, sizeof text, ", on the beads %.4f mm", 1000 * std::sqrt(bead_sse / static_cast<double>(frames)));
      mm = text;
    }
    Say(f.common, std::string(line) + mm + (f.common.verbose ? " (" + per_channel + ")" : ""));
  }
}

void AddCorpusOptions(CLI::App* c, HmmFlags* f, bool training) {
  c->add_option("CORPUS", f->corpus, "Corpus folder (corpus.json, labels/, params/)")->required();
  c->add_option("--models", f->models, training ? "Model folder to write" : "Model folder to read")->required();
  c->add_option("--params", f->params,
                "Parameters: measured (params/<id>.ftraj, default) or ground_truth (ground_truth/params/)");
  c->add_flag("--keep-smile", f->keep_smile, "Keep a 'smile' channel (non-speech; dropped by default)");
  AddCommonOptions(c, &f->common, false);
}

void AddTrainingOptions(CLI::App* c, HmmFlags* f) {
  c->add_flag("--ci", f->phones, "Context-independent phone models (default: tied triphones)");
  c->add_option("--phone-set", f->phone_set,
                "Phone classes for the tying questions and the lag back-off (default: the virtual speaker's)");
  c->add_option("--mdl-factor", f->mdl_factor, "MDL threshold factor of state tying (default 1)");
  c->add_flag("--binary", f->binary,
              "Store the HMMs in one exact binary file (models.fwhmm) instead of HTK text MMFs (cmp.mmf, dur.mmf)");
  c->add_option("--states", f->states, "Emitting states per model (default 3)")->check(CLI::Range(1, 20));
  c->add_option("--delta-width", f->delta_width,
                "Delta window as HTK's regression over +-N frames (default: HTS's {-0.5, 0, 0.5}); saved with the "
                "models, so that generation uses the same windows")
      ->check(CLI::Range(0, 20));
  c->add_option("--acceleration-width", f->acceleration_width,
                "Acceleration as HTK's regression over +-N frames of the deltas (0: none, with --delta-width)")
      ->check(CLI::Range(0, 20));
}

void AddGenerationOptions(CLI::App* c, HmmFlags* f) {
  c->add_flag("--gv", f->gv,
              "Generation with global variance (the models' gv.json): trajectories as varied as the training "
              "data, at some cost in RMSE");
  c->add_option("--mlpg-edges", f->mlpg_edges,
                "Dynamic windows at the utterance's edges: replicate (the first and last frame, as the features "
                "were computed; default) or hts (left out, as HTS_engine and SPTK mlpg do)");
}

}  // namespace

void AddHmmCommands(CLI::App* app) {
  {
    auto f = std::make_shared<HmmFlags>();
    CLI::App* c = app->add_subcommand("train", "Train HMMs on a corpus's acoustic boundaries (HInit, HRest, tying, HERest)");
    AddCorpusOptions(c, f.get(), true);
    AddTrainingOptions(c, f.get());
    c->callback([f]() { RunTrain(*f); });
  }
  {
    auto f = std::make_shared<HmmFlags>();
    CLI::App* c = app->add_subcommand(
        "phase", "The phasing-model loop: train, align freely, estimate lags, retrain on gestural boundaries");
    AddCorpusOptions(c, f.get(), true);
    AddTrainingOptions(c, f.get());
    c->add_option("--iterations", f->iterations, "Phasing iterations (default 3)")->check(CLI::Range(0, 100));
    c->add_option("--boundaries", f->boundaries,
                  "Gestural boundaries to retrain on: lags (acoustic + predicted lag, default) or alignment");
    c->add_option("--align-with", f->align_with,
                  "Models of the free alignment: static-phones (phone models on the static features, default), "
                  "phones (the loop's phone models) or triphones");
    c->callback([f]() { RunPhase(*f); });
  }
  {
    auto f = std::make_shared<HmmFlags>();
    CLI::App* c = app->add_subcommand("align", "Align a corpus's phone sequences without boundary constraints");
    AddCorpusOptions(c, f.get(), false);
    c->add_option("--out", f->out, "Folder for <id>.TextGrid (tiers phones and states)")->required();
    c->add_option("--set", f->set, "Utterances: train, test (default) or all");
    c->add_flag("--hsmm", f->hsmm,
                "Duration-weighted (HSMM) alignment: every state once, timed by its duration Gaussian");
    c->callback([f]() { RunAlign(*f); });
  }
  {
    auto f = std::make_shared<HmmFlags>();
    CLI::App* c = app->add_subcommand(
        "synthesize", "Generate trajectories from acoustic labels (+ the phasing model's lags when present)");
    AddCorpusOptions(c, f.get(), false);
    c->add_option("--out", f->out, "Folder for <id>.ftraj")->required();
    c->add_option("--set", f->set, "Utterances: train, test (default) or all");
    c->add_flag("--no-phasing", f->no_phasing, "Ignore the phasing model: synthesise on the acoustic boundaries");
    AddGenerationOptions(c, f.get());
    c->callback([f]() { RunSynthesize(*f); });
  }
  {
    auto f = std::make_shared<HmmFlags>();
    CLI::App* c = app->add_subcommand("evaluate", "RMSE of synthesis against a corpus's trajectories, acoustic and phased");
    AddCorpusOptions(c, f.get(), false);
    c->add_option("--set", f->set, "Utterances: train, test (default) or all");
    c->add_flag("--no-phasing", f->no_phasing, "Only the acoustic boundaries");
    AddGenerationOptions(c, f.get());
    c->add_option("--bead-model", f->bead_model,
                  "An articulatory model (model.json of `facework pca`, parameters named as the channels): also "
                  "the RMS distance on its beads [mm]");
    c->callback([f]() { RunEvaluate(*f); });
  }
}

}  // namespace facework
