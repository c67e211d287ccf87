#include "hmm/hmm_statistics.h"

#include "core/error.h"

namespace facework {

StateAccumulator& HmmStatistics::State(int id, int64_t vector_size) {
  auto [it, inserted] = states.try_emplace(id);
  if (inserted) {
    it->second.sum = Eigen::VectorXd::Zero(vector_size);
    it->second.sum_squares = Eigen::VectorXd::Zero(vector_size);
  }
  return it->second;
}

Eigen::MatrixXd& HmmStatistics::Transitions(int id, int64_t size) {
  auto [it, inserted] = transitions.try_emplace(id);
  if (inserted) it->second = Eigen::MatrixXd::Zero(size, size);
  return it->second;
}

DurationAccumulator& HmmStatistics::Durations(int model_index, int64_t num_states) {
  auto [it, inserted] = durations.try_emplace(model_index);
  if (inserted) {
    it->second.sum = Eigen::VectorXd::Zero(num_states);
    it->second.sum_squares = Eigen::VectorXd::Zero(num_states);
  }
  return it->second;
}

void HmmStatistics::Add(const HmmStatistics& other) {
  for (const auto& [id, s] : other.states) {
    StateAccumulator& a = State(id, s.sum.size());
    FACEWORK_CHECK_EQ(a.sum.size(), s.sum.size());
    a.occupancy += s.occupancy;
    a.sum += s.sum;
    a.sum_squares += s.sum_squares;
  }
  for (const auto& [id, counts] : other.transitions) {
    Eigen::MatrixXd& a = Transitions(id, counts.rows());
    FACEWORK_CHECK_EQ(a.rows(), counts.rows());
    a += counts;
  }
  for (const auto& [id, d] : other.durations) {
    DurationAccumulator& a = Durations(id, d.sum.size());
    FACEWORK_CHECK_EQ(a.sum.size(), d.sum.size());
    a.count += d.count;
    a.sum += d.sum;
    a.sum_squares += d.sum_squares;
  }
  log_likelihood += other.log_likelihood;
  num_valid_frames += other.num_valid_frames;
  num_utterances += other.num_utterances;
}

}  // namespace facework
