#include "hmm/hmm_model.h"

#include <cmath>
#include <numeric>
#include <set>

#include "core/error.h"
#include "core/strings.h"

namespace facework {
namespace {

constexpr double kTwoPi = 6.283185307179586476925286766559;
constexpr double kRowSumTolerance = 1e-6;

void CheckTransitionMatrix(const Eigen::MatrixXd& a, const std::string& what) {
  if (a.rows() != a.cols() || a.rows() < 3) {
    throw Error(StrCat(what, ": expected a square matrix of size N+2 >= 3, got ", a.rows(), " x ", a.cols()));
  }
  const int64_t n = a.rows();
  for (int64_t i = 0; i < n; ++i) {
    for (int64_t j = 0; j < n; ++j) {
      const double p = a(i, j);
      if (!(p >= 0.0 && p <= 1.0)) {
        throw Error(StrCat(what, ": entry (", i, ", ", j, ") must be a probability in [0, 1], got ", p));
      }
    }
  }
  for (int64_t i = 0; i + 1 < n; ++i) {
    const double sum = a.row(i).sum();
    if (std::abs(sum - 1.0) > kRowSumTolerance) {
      throw Error(StrCat(what, ": row ", i, " must sum to 1, got ", FormatDouble(sum)));
    }
    if (a(i, 0) != 0.0) {
      throw Error(StrCat(what, ": entry (", i, ", 0) must be 0 (nothing goes back to the entry state), got ", a(i, 0)));
    }
  }
  if (a.row(n - 1).any()) throw Error(StrCat(what, ": the exit row ", n - 1, " must be zero"));
}

// Names of a pool of `size` entries, a missing list being all empty.
bool SameNames(const std::vector<std::string>& a, const std::vector<std::string>& b, size_t size) {
  for (size_t i = 0; i < size; ++i) {
    const std::string& x = i < a.size() ? a[i] : std::string();
    const std::string& y = i < b.size() ? b[i] : std::string();
    if (x != y) return false;
  }
  return true;
}

void CheckUniqueNames(const std::vector<std::string>& names, const std::string& what) {
  std::set<std::string> seen;
  for (const std::string& name : names) {
    if (!name.empty() && !seen.insert(name).second) {
      throw Error(StrCat("HMM set: two ", what, " are named ", Quote(name)));
    }
  }
}

}  // namespace

double DiagonalGaussian::GConst() const {
  double g = 0.0;
  for (int64_t d = 0; d < variance.size(); ++d) g += std::log(kTwoPi * variance[d]);
  return g;
}

double DiagonalGaussian::LogDensity(const Eigen::Ref<const Eigen::VectorXd>& observation) const {
  double q = 0.0;
  for (int64_t d = 0; d < mean.size(); ++d) {
    const double e = observation[d] - mean[d];
    q += e * e / variance[d];
  }
  return -0.5 * (GConst() + q);
}

const HmmModelSet::Model* HmmModelSet::Find(const std::string& name) const {
  const int i = FindIndex(name);
  return i < 0 ? nullptr : &models[static_cast<size_t>(i)];
}

HmmModelSet::Model* HmmModelSet::Find(const std::string& name) {
  const int i = FindIndex(name);
  return i < 0 ? nullptr : &models[static_cast<size_t>(i)];
}

int HmmModelSet::FindIndex(const std::string& name) const {
  for (size_t i = 0; i < models.size(); ++i) {
    if (models[i].name == name) return static_cast<int>(i);
  }
  return -1;
}

void HmmModelSet::Check() const {
  if (vector_size <= 0) throw Error(StrCat("HMM set: vector size must be > 0, got ", vector_size));
  if (stream_widths.empty()) throw Error("HMM set: expected at least one stream width");
  for (size_t s = 0; s < stream_widths.size(); ++s) {
    if (stream_widths[s] <= 0) {
      throw Error(StrCat("HMM set: stream ", s + 1, " width must be > 0, got ", stream_widths[s]));
    }
  }
  const int total = std::accumulate(stream_widths.begin(), stream_widths.end(), 0);
  if (total != vector_size) {
    throw Error(StrCat("HMM set: stream widths sum to ", total, ", expected the vector size ", vector_size));
  }
  if (!state_names.empty() && state_names.size() != states.size()) {
    throw Error(StrCat("HMM set: expected no state names or ", states.size(), ", got ", state_names.size()));
  }
  if (!transition_names.empty() && transition_names.size() != transitions.size()) {
    throw Error(
        StrCat("HMM set: expected no transition names or ", transitions.size(), ", got ", transition_names.size()));
  }
  CheckUniqueNames(state_names, "states");
  CheckUniqueNames(transition_names, "transition matrices");
  for (size_t s = 0; s < states.size(); ++s) {
    const DiagonalGaussian& g = states[s];
    const std::string what =
        StrCat("HMM set: state ", s, state_names.empty() || state_names[s].empty() ? "" : " " + Quote(state_names[s]));
    if (g.mean.size() != vector_size || g.variance.size() != vector_size) {
      throw Error(StrCat(what, ": expected mean and variance of size ", vector_size, ", got ", g.mean.size(), " and ",
                         g.variance.size()));
    }
    for (int d = 0; d < vector_size; ++d) {
      if (!std::isfinite(g.mean[d])) throw Error(StrCat(what, ": mean ", d, " must be finite, got ", g.mean[d]));
      if (!(std::isfinite(g.variance[d]) && g.variance[d] > 0.0)) {
        throw Error(StrCat(what, ": variance ", d, " must be finite and > 0, got ", g.variance[d]));
      }
    }
  }
  for (size_t t = 0; t < transitions.size(); ++t) {
    CheckTransitionMatrix(transitions[t], StrCat("HMM set: transition matrix ", t));
  }
  std::set<std::string> names;
  for (const Model& m : models) {
    if (m.name.empty()) throw Error("HMM set: a model has an empty name");
    const std::string what = StrCat("HMM set: model ", Quote(m.name));
    if (!names.insert(m.name).second) throw Error(StrCat(what, ": defined twice"));
    if (m.state_ids.empty()) throw Error(StrCat(what, ": expected at least one emitting state"));
    for (size_t j = 0; j < m.state_ids.size(); ++j) {
      if (m.state_ids[j] < 0 || static_cast<size_t>(m.state_ids[j]) >= states.size()) {
        throw Error(
            StrCat(what, ": state ", j + 2, " refers to state ", m.state_ids[j], " of a pool of ", states.size()));
      }
    }
    if (m.transition_id < 0 || static_cast<size_t>(m.transition_id) >= transitions.size()) {
      throw Error(
          StrCat(what, ": refers to transition matrix ", m.transition_id, " of a pool of ", transitions.size()));
    }
    const int64_t size = transitions[static_cast<size_t>(m.transition_id)].rows();
    if (size != m.num_states() + 2) {
      throw Error(StrCat(what, ": has ", m.num_states(), " emitting states but its transition matrix is ", size, " x ",
                         size, ", expected ", m.num_states() + 2));
    }
    if (!m.durations.empty()) {
      if (m.durations.size() != m.state_ids.size()) {
        throw Error(StrCat(what, ": expected no durations or ", m.num_states(), ", got ", m.durations.size()));
      }
      for (size_t j = 0; j < m.durations.size(); ++j) {
        const DurationGaussian& d = m.durations[j];
        if (!std::isfinite(d.mean_frames) || !(std::isfinite(d.variance_frames) && d.variance_frames > 0.0)) {
          throw Error(StrCat(what, ": duration of state ", j + 2,
                             " must have a finite mean and a finite variance > 0, got ", d.mean_frames, " and ",
                             d.variance_frames));
        }
      }
    }
  }
}

bool HmmModelSet::operator==(const HmmModelSet& other) const {
  if (vector_size != other.vector_size || stream_widths != other.stream_widths ||
      parameter_kind != other.parameter_kind || states.size() != other.states.size() ||
      transitions.size() != other.transitions.size() || models.size() != other.models.size() ||
      !SameNames(state_names, other.state_names, states.size()) ||
      !SameNames(transition_names, other.transition_names, transitions.size())) {
    return false;
  }
  for (size_t s = 0; s < states.size(); ++s) {
    if (states[s].mean != other.states[s].mean || states[s].variance != other.states[s].variance) return false;
  }
  for (size_t t = 0; t < transitions.size(); ++t) {
    if (transitions[t].rows() != other.transitions[t].rows() || transitions[t] != other.transitions[t]) return false;
  }
  for (size_t m = 0; m < models.size(); ++m) {
    const Model& a = models[m];
    const Model& b = other.models[m];
    if (a.name != b.name || a.state_ids != b.state_ids || a.transition_id != b.transition_id ||
        a.durations != b.durations) {
      return false;
    }
  }
  return true;
}

Eigen::MatrixXd LeftToRightTransitions(int num_states, double self_loop) {
  FACEWORK_CHECK_GE(num_states, 1);
  FACEWORK_CHECK(self_loop >= 0.0 && self_loop < 1.0);
  Eigen::MatrixXd a = Eigen::MatrixXd::Zero(num_states + 2, num_states + 2);
  a(0, 1) = 1.0;
  for (int i = 1; i <= num_states; ++i) {
    a(i, i) = self_loop;
    a(i, i + 1) = 1.0 - self_loop;
  }
  return a;
}

}  // namespace facework
