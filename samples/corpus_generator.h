#ifndef FACEWORK_SAMPLES_CORPUS_GENERATOR_H_
#define FACEWORK_SAMPLES_CORPUS_GENERATOR_H_

#include <cstdint>
#include <filesystem>

#include "core/job.h"
#include "samples/bead_layout.h"
#include "samples/utterance_script.h"

namespace facework {

// A corpus of utterances without video, at the paper's scale: what the HMM
// stage trains and tests on.
struct CorpusOptions {
  int num_utterances = 240;  // the paper: 230 for training, 10 for testing
  int num_test = 10;         // the last ones are the test set
  uint64_t seed = 1;
  double fps = 100.0;
  // The articulatory parameters in params/ are what a real corpus holds:
  // the true ones plus measurement noise of this standard deviation.
  double measurement_noise = 0.01;
  bool write_beads = true;  // ground_truth/beads_world|beads_head (float32)
  BeadLayoutOptions beads;
  UtteranceOptions utterance;
  int threads = 0;
  void Check() const;
};

struct CorpusSummary {
  int num_utterances = 0;
  int64_t num_frames = 0;
  int64_t num_phones = 0;
  double duration_s = 0.0;
};

// Writes a corpus folder (docs/virtual-speaker.md):
//   corpus.json (utterances, train/test split, rate, parameter names),
//   labels/<id>.TextGrid and labels/<id>.lab (acoustic segmentation),
//   params/<id>.ftraj (six measured speech parameters at fps),
// and apart from them
//   ground_truth/params/<id>.ftraj (true parameters, with the smile),
//   ground_truth/head_pose/<id>.ftraj, ground_truth/gestural/<id>.TextGrid,
//   ground_truth/beads_world/<id>.ftraj, ground_truth/beads_head/<id>.ftraj,
//   ground_truth/beads.json, ground_truth/boundaries.csv.
// Each utterance has its own clock starting at 0 and its own seed, so any
// subset regenerates identically; utterances are generated in parallel.
CorpusSummary GenerateCorpus(const std::filesystem::path& out, const CorpusOptions& options, JobControl& job);

}  // namespace facework

#endif  // FACEWORK_SAMPLES_CORPUS_GENERATOR_H_
