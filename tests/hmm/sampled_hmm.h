// A known HMM set and utterances sampled from it, shared by the training,
// alignment and synthesis tests.
#ifndef FACEWORK_TESTS_HMM_SAMPLED_HMM_H_
#define FACEWORK_TESTS_HMM_SAMPLED_HMM_H_

#include <cmath>
#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include "core/random.h"
#include "core/strings.h"
#include "hmm/hmm_model.h"
#include "hmm/training_data.h"

namespace facework {
namespace testing_hmm {

// Phones "_", "a", "b" with 3 states each over 2 dimensions, well apart,
// left-to-right with self loops 0.8, 0.7, 0.85 (mean state durations 5, 3.3
// and 6.7 frames), durations the matching geometric moments.
inline HmmModelSet TrueModels() {
  HmmModelSet set;
  set.vector_size = 2;
  set.stream_widths = {2};
  const double means[3][3][2] = {{{0, 0}, {0, 1}, {0, 2}}, {{4, 0}, {6, 2}, {4, 4}}, {{-4, 0}, {-6, -2}, {-4, -4}}};
  const double self_loops[3] = {0.8, 0.7, 0.85};
  const char* names[3] = {"_", "a", "b"};
  for (int m = 0; m < 3; ++m) {
    HmmModelSet::Model model;
    model.name = names[m];
    for (int j = 0; j < 3; ++j) {
      DiagonalGaussian g;
      g.mean = Eigen::Vector2d(means[m][j][0], means[m][j][1]);
      g.variance = Eigen::Vector2d(0.25 + 0.1 * j, 0.5 - 0.1 * m);
      model.state_ids.push_back(static_cast<int>(set.states.size()));
      set.states.push_back(g);
      const double p = self_loops[m];
      model.durations.push_back({1.0 / (1.0 - p), p / ((1.0 - p) * (1.0 - p))});
    }
    model.transition_id = m;
    set.transitions.push_back(LeftToRightTransitions(3, self_loops[m]));
    set.models.push_back(model);
  }
  set.Check();
  return set;
}

// An utterance sampled from set together with its true state boundaries.
struct SampledUtterance {
  TrainingUtterance utterance;  // labels = the true phone boundaries
  std::vector<int64_t> state_begin;  // first frame of every visited state, in order
};

// "_", then phones_per_utterance random phones "a"/"b", then "_"; state paths
// drawn from the transitions, observations from the Gaussians.
inline std::vector<SampledUtterance> Sample(const HmmModelSet& set, int num_utterances, int phones_per_utterance,
                                            uint64_t seed) {
  Rng rng(seed);
  std::vector<SampledUtterance> out;
  for (int u = 0; u < num_utterances; ++u) {
    std::vector<int> sequence = {0};
    for (int k = 0; k < phones_per_utterance; ++k) sequence.push_back(1 + static_cast<int>(rng.UniformInt(2)));
    sequence.push_back(0);
    std::vector<Eigen::Vector2d> frames;
    SampledUtterance s;
    TrainingUtterance& utt = s.utterance;
    utt.id = StrCat("s", u);
    for (const int m : sequence) {
      const HmmModelSet::Model& model = set.models[static_cast<size_t>(m)];
      const Eigen::MatrixXd& a = set.transitions[static_cast<size_t>(model.transition_id)];
      LabelledSegment segment{model.name, static_cast<int64_t>(frames.size()), 0};
      int state = 1;
      int previous = 0;
      while (state <= model.num_states()) {
        if (state != previous) s.state_begin.push_back(static_cast<int64_t>(frames.size()));
        previous = state;
        const DiagonalGaussian& g = set.states[static_cast<size_t>(model.state_ids[static_cast<size_t>(state - 1)])];
        frames.emplace_back(rng.Normal(g.mean[0], std::sqrt(g.variance[0])),
                            rng.Normal(g.mean[1], std::sqrt(g.variance[1])));
        const double r = rng.Uniform();
        double cumulative = 0;
        int next = state;
        for (int j = 1; j < a.cols(); ++j) {
          cumulative += a(state, j);
          if (r < cumulative) {
            next = j;
            break;
          }
        }
        state = next;
      }
      segment.end_frame = static_cast<int64_t>(frames.size());
      utt.segments.push_back(segment);
    }
    utt.features.resize(static_cast<int64_t>(frames.size()), 2);
    for (size_t t = 0; t < frames.size(); ++t) utt.features.row(static_cast<int64_t>(t)) = frames[t].transpose();
    utt.valid.assign(frames.size(), 1);
    out.push_back(std::move(s));
  }
  return out;
}

}  // namespace testing_hmm
}  // namespace facework

#endif  // FACEWORK_TESTS_HMM_SAMPLED_HMM_H_
