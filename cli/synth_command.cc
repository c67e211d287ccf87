// facework synth session|corpus: the virtual speaker.
#include <chrono>
#include <memory>

#include "cli/command.h"
#include "core/error.h"
#include "core/strings.h"
#include "samples/corpus_generator.h"
#include "samples/session_generator.h"

namespace facework {
namespace {

struct SynthSessionArgs {
  std::string out;
  std::string size = "640x480";
  bool no_espeak = false;
  SessionSynthOptions synth;
  CommonOptions common;
};

struct SynthCorpusArgs {
  std::string out;
  bool no_beads = false;
  CorpusOptions corpus;
  CommonOptions common;
};

void ParseSize(const std::string& text, int* width, int* height) {
  const size_t x = text.find('x');
  try {
    if (x == std::string::npos) throw std::invalid_argument("no x");
    size_t used = 0;
    *width = std::stoi(text.substr(0, x), &used);
    if (used != x) throw std::invalid_argument("width");
    *height = std::stoi(text.substr(x + 1), &used);
    if (used != text.size() - x - 1) throw std::invalid_argument("height");
  } catch (const std::exception&) {
    throw Error(StrCat("--size: expected WIDTHxHEIGHT such as 640x480, got ", Quote(text)));
  }
}

double SecondsSince(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

}  // namespace

void AddSynthCommands(CLI::App* app) {
  CLI::App* synth = app->add_subcommand("synth", "Generate virtual-speaker data with full ground truth");
  synth->require_subcommand(1);

  auto s = std::make_shared<SynthSessionArgs>();
  CLI::App* session = synth->add_subcommand(
      "session", "Render a multi-camera session (videos, board footage, audio, labels) and its ground truth");
  session->add_option("OUT", s->out, "Folder to create the session in")->required();
  session->add_option("--utterances", s->synth.num_utterances, "Utterances in the session")->capture_default_str();
  session->add_option("--cameras", s->synth.rig.num_cameras, "Cameras")->capture_default_str();
  session->add_option("--fps", s->synth.fps, "Frame rate of every camera [Hz]")->capture_default_str();
  session->add_option("--size", s->size, "Frame size WIDTHxHEIGHT")->capture_default_str();
  session->add_option("--seed", s->synth.seed, "Random seed; the same seed gives the same session")->capture_default_str();
  session->add_option("--beads", s->synth.beads.num_beads, "Beads on the deforming face")->capture_default_str();
  session->add_option("--rigid-beads", s->synth.beads.num_rigid,
                      "Beads on the rigid part of the head (forehead, nose bridge, temples, then more of the "
                      "forehead and the nose's sides)")
      ->capture_default_str();
  session->add_option("--codec", s->synth.codec, "jpg (JPEG image sequence, lossy), png (lossless images), mjpg or ffv1 (AVI video)")
      ->capture_default_str();
  session->add_option("--board-poses", s->synth.board_poses, "Calibration board views")->capture_default_str();
  session->add_option("--head-motion", s->synth.head_motion_scale, "Scale of the head motion (0: still)")
      ->capture_default_str();
  session->add_flag("--no-espeak", s->no_espeak,
                    "Voice the utterances with the formant synthesiser and time them with the duration model");
  session->add_option("--speaker", s->synth.utterance.speaker_file,
                      "Phone set and articulatory targets (JSON like samples/data/french_speaker.json)");
  session->add_option("--phasing", s->synth.utterance.phasing_file,
                      "Gestural lag distributions (JSON like samples/data/phasing.json)");
  AddCommonOptions(session, &s->common, false);
  session->callback([s]() {
    ParseSize(s->size, &s->synth.rig.width, &s->synth.rig.height);
    s->synth.threads = s->common.threads;
    s->synth.espeak = !s->no_espeak;
    StepJob step(s->common);
    const auto start = std::chrono::steady_clock::now();
    const SessionSynthSummary summary = GenerateSession(s->out, s->synth, step.job());
    step.Finish();
    Say(s->common, StrCat("synth session: ", summary.num_utterances, " utterances, ", summary.duration_s, " s, ",
                          summary.num_frames, " frames x ", summary.num_cameras, " cameras, ", summary.num_beads,
                          " beads in ", SecondsSince(start), " s -> ", s->out));
  });

  auto c = std::make_shared<SynthCorpusArgs>();
  CLI::App* corpus = synth->add_subcommand(
      "corpus", "Generate an articulatory corpus (labels, parameters, beads; no video) and its ground truth");
  corpus->add_option("OUT", c->out, "Folder to create the corpus in")->required();
  corpus->add_option("--utterances", c->corpus.num_utterances, "Utterances")->capture_default_str();
  corpus->add_option("--test", c->corpus.num_test, "How many of the last utterances form the test set")
      ->capture_default_str();
  corpus->add_option("--seed", c->corpus.seed, "Random seed")->capture_default_str();
  corpus->add_option("--fps", c->corpus.fps, "Parameter frame rate [Hz]")->capture_default_str();
  corpus->add_flag("--no-beads", c->no_beads, "Do not write 3-D bead trajectories");
  corpus->add_option("--speaker", c->corpus.utterance.speaker_file,
                     "Phone set and articulatory targets (JSON like samples/data/french_speaker.json)");
  corpus->add_option("--phasing", c->corpus.utterance.phasing_file,
                     "Gestural lag distributions (JSON like samples/data/phasing.json)");
  AddCommonOptions(corpus, &c->common, false);
  corpus->callback([c]() {
    c->corpus.write_beads = !c->no_beads;
    c->corpus.threads = c->common.threads;
    StepJob step(c->common);
    const auto start = std::chrono::steady_clock::now();
    const CorpusSummary summary = GenerateCorpus(c->out, c->corpus, step.job());
    step.Finish();
    Say(c->common, StrCat("synth corpus: ", summary.num_utterances, " utterances, ", summary.num_phones, " phones, ",
                          summary.duration_s, " s, ", summary.num_frames, " frames in ", SecondsSince(start),
                          " s -> ", c->out));
  });
}

}  // namespace facework
