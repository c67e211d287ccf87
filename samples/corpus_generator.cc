#include "samples/corpus_generator.h"

#include <cmath>

#include <nlohmann/json.hpp>

#include "core/atomic_file.h"
#include "core/error.h"
#include "core/parallel.h"
#include "core/random.h"
#include "core/trajectory_io.h"
#include "segmentation/htk_label_io.h"
#include "segmentation/textgrid_io.h"
#include "samples/truth_writer.h"
#include "samples/virtual_speaker.h"

namespace facework {
namespace fs = std::filesystem;
namespace {
enum SeedStream : uint64_t { kStreamPhones = 101, kStreamUtterance, kStreamHead, kStreamSmile, kStreamNoise };
}  // namespace

void CorpusOptions::Check() const {
  if (num_utterances < 1 || num_utterances > 100000) {
    throw Error(StrCat("corpus: --utterances must be in [1, 100000], got ", num_utterances));
  }
  if (num_test < 0 || num_test >= num_utterances) {
    throw Error(StrCat("corpus: --test must be in [0, utterances), got ", num_test));
  }
  if (!(fps >= 10 && fps <= 1000)) throw Error(StrCat("corpus: --fps must be in [10, 1000], got ", fps));
  if (!(measurement_noise >= 0 && measurement_noise < 1)) {
    throw Error(StrCat("corpus: measurement noise must be in [0, 1), got ", measurement_noise));
  }
  beads.Check();
  utterance.Check();
}

CorpusSummary GenerateCorpus(const fs::path& out, const CorpusOptions& options, JobControl& job) {
  options.Check();
  // Configuration first, so that a bad file creates nothing.
  const GeneratorModels generator = LoadGeneratorModels(options.utterance);
  const SpeakerModel& speaker_model = generator.speaker;
  const LagModel& lag_model = generator.lags;
  const uint64_t seed = options.seed;
  const fs::path truth = out / "ground_truth";
  for (const char* dir : {"labels", "params", "ground_truth/params", "ground_truth/head_pose", "ground_truth/gestural"}) {
    CreateFolders(out / dir);
  }
  if (options.write_beads) {
    CreateFolders(truth / "beads_world");
    CreateFolders(truth / "beads_head");
  }
  const VirtualSpeaker speaker(options.beads);
  const int n = options.num_utterances;
  std::vector<UtteranceScript> scripts(static_cast<size_t>(n));
  std::vector<int64_t> frames(static_cast<size_t>(n));
  job.Begin("generating utterances", n);
  ParallelFor(0, n, options.threads, [&](int64_t u) {
    const std::string id = StrCat("u", u + 1 < 1000 ? "0" : "", u + 1 < 100 ? "0" : "", u + 1 < 10 ? "0" : "", u + 1);
    Rng phone_rng(DeriveSeed(seed, kStreamPhones, u));
    const std::vector<std::string> phones = GeneratePhoneString(&phone_rng, options.utterance);
    scripts[u] = BuildUtterance(phones, speaker_model, lag_model, seed, DeriveSeed(seed, kStreamUtterance, u), id,
                                0.0, options.utterance);
    const UtteranceScript& script = scripts[u];
    const Performance performance({script}, HeadMotion(DeriveSeed(seed, kStreamHead, u), script.end_s),
                                  SmileTrack(DeriveSeed(seed, kStreamSmile, u), script.end_s));
    const TimeBase tb(options.fps, 0.0);
    const auto num_frames = static_cast<int64_t>(std::floor(script.end_s * options.fps));
    frames[u] = num_frames;
    std::vector<std::string> all(FaceParamNames().begin(), FaceParamNames().end());
    Trajectory truth_params(tb, all, num_frames);
    Trajectory measured(tb, SpeechParamNames(), num_frames);
    Trajectory pose(tb, PoseChannelNames(), num_frames);
    const std::vector<std::string> bead_names = BeadChannelNames(speaker.beads());
    Trajectory world(tb, options.write_beads ? bead_names : std::vector<std::string>{}, options.write_beads ? num_frames : 0);
    Trajectory head(tb, options.write_beads ? bead_names : std::vector<std::string>{}, options.write_beads ? num_frames : 0);
    Rng noise(DeriveSeed(seed, kStreamNoise, u));
    std::vector<Eigen::Vector3d> centres;
    for (int64_t f = 0; f < num_frames; ++f) {
      const double t = tb.SecondsAt(static_cast<double>(f));
      const FaceParams p = performance.ParamsAt(t);
      const Rigid3d world_from_head = performance.WorldFromHead(t);
      for (int k = 0; k < kNumFaceParams; ++k) truth_params.Set(f, k, p[k]);
      for (int k = 0; k < kNumSpeechParams; ++k) measured.Set(f, k, p[k] + options.measurement_noise * noise.Normal());
      SetPose(f, world_from_head, &pose);
      if (!options.write_beads) continue;
      speaker.Pose(p, nullptr, nullptr, &centres);
      for (size_t b = 0; b < centres.size(); ++b) {
        const Eigen::Vector3d w = world_from_head * centres[b];
        for (int a = 0; a < 3; ++a) {
          head.Set(f, static_cast<int>(3 * b + a), centres[b][a]);
          world.Set(f, static_cast<int>(3 * b + a), w[a]);
        }
      }
    }
    WriteTextGrid(AcousticTiers(script), out / "labels" / (id + ".TextGrid"));
    WriteHtkLabel(*AcousticTiers(script).FindIntervalTier("phones"), out / "labels" / (id + ".lab"));
    WriteTextGrid(TruthTiers(script), truth / "gestural" / (id + ".TextGrid"));
    WriteTrajectoryBinary(measured, out / "params" / (id + ".ftraj"));
    WriteTrajectoryBinary(truth_params, truth / "params" / (id + ".ftraj"));
    WriteTrajectoryBinary(pose, truth / "head_pose" / (id + ".ftraj"));
    if (options.write_beads) {
      WriteTrajectoryBinary(world, truth / "beads_world" / (id + ".ftraj"), ValuePrecision::kFloat32);
      WriteTrajectoryBinary(head, truth / "beads_head" / (id + ".ftraj"), ValuePrecision::kFloat32);
    }
    job.Advance();
  });
  WriteBoundaryTruthCsv(scripts, truth / "boundaries.csv");
  speaker.WriteBeadLayout(truth / "beads.json");
  nlohmann::json corpus = {{"format", "facework-corpus"},
                           {"format_version", 1},
                           {"seed", options.seed},
                           {"fps", options.fps},
                           {"parameters", SpeechParamNames()},
                           {"measurement_noise", options.measurement_noise}};
  corpus["utterances"] = nlohmann::json::array();
  CorpusSummary summary;
  for (int u = 0; u < n; ++u) {
    const UtteranceScript& s = scripts[u];
    corpus["utterances"].push_back({{"id", s.id},
                                    {"set", u >= n - options.num_test ? "test" : "train"},
                                    {"duration_s", s.end_s - s.start_s},
                                    {"frames", frames[u]},
                                    {"labels", StrCat("labels/", s.id, ".TextGrid")},
                                    {"htk_labels", StrCat("labels/", s.id, ".lab")},
                                    {"params", StrCat("params/", s.id, ".ftraj")}});
    summary.num_frames += frames[u];
    summary.num_phones += static_cast<int64_t>(s.segments.size());
    summary.duration_s += s.end_s - s.start_s;
  }
  summary.num_utterances = n;
  WriteFileAtomically(out / "corpus.json", corpus.dump(1) + "\n");
  return summary;
}

}  // namespace facework
