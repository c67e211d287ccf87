// A random HMM set for the file-format tests of facework::hmm.
#ifndef FACEWORK_TESTS_HMM_RANDOM_SET_H_
#define FACEWORK_TESTS_HMM_RANDOM_SET_H_

#include <cmath>
#include <string>
#include <vector>

#include "core/random.h"
#include "hmm/hmm_model.h"

namespace facework {

// A random set: streams 3 + 2, tied states (named) and tied matrices
// (named), unshared ones inline, values that need all 17 digits.
inline HmmModelSet RandomSet(uint64_t seed) {
  Rng rng(seed);
  HmmModelSet set;
  set.vector_size = 5;
  set.stream_widths = {3, 2};
  set.parameter_kind = kHtkUser | kHtkQualD;
  auto gaussian = [&]() {
    DiagonalGaussian g;
    g.mean.resize(5);
    g.variance.resize(5);
    for (int d = 0; d < 5; ++d) {
      g.mean[d] = rng.Normal(0.0, 3.0);
      g.variance[d] = std::exp(rng.Normal(-2.0, 1.0));
    }
    return g;
  };
  const std::vector<std::string> names = {"_", "a", "e~", "x-a+b", "a-b+x"};
  set.state_names.clear();
  set.transition_names.clear();
  for (size_t m = 0; m < names.size(); ++m) {
    HmmModelSet::Model model;
    model.name = names[m];
    const int n = m == 0 ? 5 : 3;
    for (int j = 0; j < n; ++j) {
      if (m == 4 && j == 1) {  // tied with x-a+b's middle state
        model.state_ids.push_back(set.models[3].state_ids[1]);
        continue;
      }
      model.state_ids.push_back(static_cast<int>(set.states.size()));
      set.states.push_back(gaussian());
      set.state_names.push_back(m == 3 && j == 1 ? "b_s3_1" : "");
    }
    if (m == 4) {
      model.transition_id = set.models[3].transition_id;  // tied
    } else {
      Eigen::MatrixXd a = LeftToRightTransitions(n, rng.Uniform(0.1, 0.9));
      a(1, 2) = rng.Uniform(0.0, a(1, 2));  // a skip from state 1 to 3
      a(1, 3) = 1.0 - a(1, 1) - a(1, 2);
      model.transition_id = static_cast<int>(set.transitions.size());
      set.transitions.push_back(a);
      set.transition_names.push_back(m == 3 ? "T_b" : "");
    }
    for (int j = 0; j < n; ++j) model.durations.push_back({rng.Uniform(1.0, 20.0), rng.Uniform(0.5, 30.0)});
    set.models.push_back(std::move(model));
  }
  set.Check();
  return set;
}

}  // namespace facework

#endif  // FACEWORK_TESTS_HMM_RANDOM_SET_H_
