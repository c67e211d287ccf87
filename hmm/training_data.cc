#include "hmm/training_data.h"

#include <algorithm>
#include <cmath>
#include <set>
#include <utility>

#include "core/error.h"
#include "core/strings.h"

namespace facework {

int64_t TrainingUtterance::NumValidFrames() const {
  int64_t n = 0;
  for (const uint8_t v : valid) n += v != 0 ? 1 : 0;
  return n;
}

void TrainingUtterance::Check() const {
  const std::string what = StrCat("utterance ", Quote(id));
  if (static_cast<int64_t>(valid.size()) != num_frames()) {
    throw Error(StrCat(what, ": ", valid.size(), " validity flags for ", num_frames(), " frames"));
  }
  int64_t expected_begin = 0;
  for (size_t k = 0; k < segments.size(); ++k) {
    const LabelledSegment& s = segments[k];
    if (s.begin_frame != expected_begin || s.end_frame < s.begin_frame) {
      throw Error(StrCat(what, ": segment ", k + 1, " ", Quote(s.label), " spans frames [", s.begin_frame, ", ",
                         s.end_frame, "), expected it to begin at ", expected_begin, " and not end before it"));
    }
    expected_begin = s.end_frame;
  }
  if (expected_begin != num_frames()) {
    throw Error(StrCat(what, ": the segments end at frame ", expected_begin, ", expected ", num_frames()));
  }
  for (int64_t t = 0; t < num_frames(); ++t) {
    if (valid[static_cast<size_t>(t)] == 0) continue;
    for (int64_t d = 0; d < features.cols(); ++d) {
      if (!std::isfinite(features(t, d))) {
        throw Error(StrCat(what, ": frame ", t, " is valid but feature ", d, " is ", features(t, d)));
      }
    }
  }
}

TrainingUtterance MakeTrainingUtterance(const std::string& id, const Trajectory& parameters, const IntervalTier& phones,
                                        const DeltaWindows& windows) {
  windows.Check();
  const std::string what = StrCat("utterance ", Quote(id));
  if (phones.empty()) throw Error(StrCat(what, ": tier ", Quote(phones.name()), " has no intervals"));
  const TimeBase& time_base = parameters.time_base();
  const int64_t total = parameters.num_frames();
  const double period = time_base.period_s();
  const double first_s = time_base.SecondsAt(0);
  const double last_s = time_base.SecondsAt(static_cast<double>(total - 1));
  if (total == 0 || phones.start_s() < first_s - period || phones.end_s() > last_s + 2 * period) {
    throw Error(StrCat(what, ": tier ", Quote(phones.name()), " spans [", phones.start_s(), ", ", phones.end_s(),
                       "] s but the parameters have ", total, " frames from ", first_s, " s to ", last_s,
                       " s; expected the labels within the frames (one frame period of slack)"));
  }
  auto frame_of = [&](double seconds) { return std::clamp<int64_t>(time_base.CeilFrame(seconds), 0, total); };
  const int64_t begin = frame_of(phones.start_s());
  const int64_t end = frame_of(phones.end_s());

  TrainingUtterance utterance;
  utterance.id = id;
  for (const Interval& interval : phones.intervals()) {
    LabelledSegment s;
    s.label = interval.label;
    s.begin_frame = frame_of(interval.start_s) - begin;
    s.end_frame = frame_of(interval.end_s) - begin;
    utterance.segments.push_back(std::move(s));
  }

  // Statics with invalid frames zeroed (they are masked below, so the value
  // never reaches a kept frame), then the dynamic features.
  const int64_t num_frames = end - begin;
  const int channels = parameters.num_channels();
  FrameMatrix statics = FrameMatrix::Zero(num_frames, channels);
  std::vector<uint8_t> frame_valid(static_cast<size_t>(num_frames), 1);
  for (int64_t t = 0; t < num_frames; ++t) {
    if (!parameters.FrameValid(begin + t)) {
      frame_valid[static_cast<size_t>(t)] = 0;
      continue;
    }
    for (int c = 0; c < channels; ++c) statics(t, c) = parameters.value(begin + t, c);
  }
  utterance.features = ComputeDynamicFeatures(statics, windows);
  utterance.valid.assign(static_cast<size_t>(num_frames), 1);
  for (int64_t t = 0; t < num_frames; ++t) {
    bool keep = true;
    for (int w = 0; w < windows.num_windows() && keep; ++w) {
      ForEachWindowTap(windows, w, t, num_frames, [&](int64_t frame, double) {
        if (frame_valid[static_cast<size_t>(frame)] == 0) keep = false;
      });
    }
    utterance.valid[static_cast<size_t>(t)] = keep ? 1 : 0;
  }
  utterance.Check();
  return utterance;
}

std::string TriphoneName(const std::string& left, const std::string& centre, const std::string& right) {
  return StrCat(left.empty() ? "x" : left, "-", centre, "+", right.empty() ? "x" : right);
}

std::string CentralPhone(const std::string& model_name) {
  const size_t minus = model_name.find('-');
  const size_t begin = minus == std::string::npos ? 0 : minus + 1;
  const size_t plus = model_name.rfind('+');
  const size_t end = plus == std::string::npos || plus < begin ? model_name.size() : plus;
  return model_name.substr(begin, end - begin);
}

std::vector<TrainingUtterance> WithTriphoneLabels(std::vector<TrainingUtterance> utterances) {
  for (TrainingUtterance& u : utterances) {
    std::vector<std::string> phones;
    for (const LabelledSegment& s : u.segments) phones.push_back(s.label);
    for (size_t k = 0; k < phones.size(); ++k) {
      u.segments[k].label =
          TriphoneName(k == 0 ? "" : phones[k - 1], phones[k], k + 1 == phones.size() ? "" : phones[k + 1]);
    }
  }
  return utterances;
}

int64_t BackOffUnknownLabels(const HmmModelSet& set, std::vector<TrainingUtterance>* utterances) {
  FACEWORK_CHECK(utterances != nullptr);
  int64_t changed = 0;
  for (TrainingUtterance& u : *utterances) {
    for (LabelledSegment& s : u.segments) {
      if (set.Find(s.label) != nullptr) continue;
      std::string phone = CentralPhone(s.label);
      if (phone != s.label && set.Find(phone) != nullptr) {
        s.label = std::move(phone);
        ++changed;
      }
    }
  }
  return changed;
}

std::vector<std::string> DistinctLabels(const std::vector<TrainingUtterance>& utterances) {
  std::vector<std::string> labels;
  std::set<std::string> seen;
  for (const TrainingUtterance& u : utterances) {
    for (const LabelledSegment& s : u.segments) {
      if (seen.insert(s.label).second) labels.push_back(s.label);
    }
  }
  return labels;
}

DiagonalGaussian GlobalStatistics(const std::vector<TrainingUtterance>& utterances) {
  int64_t dims = -1;
  double count = 0;
  Eigen::VectorXd sum;
  Eigen::VectorXd sum_squares;
  for (const TrainingUtterance& u : utterances) {
    if (dims < 0) {
      dims = u.features.cols();
      sum = Eigen::VectorXd::Zero(dims);
      sum_squares = Eigen::VectorXd::Zero(dims);
    } else if (u.features.cols() != dims) {
      throw Error(StrCat("utterance ", Quote(u.id), ": ", u.features.cols(), " features per frame, expected ", dims,
                         " as in the first utterance"));
    }
    for (int64_t t = 0; t < u.num_frames(); ++t) {
      if (u.valid[static_cast<size_t>(t)] == 0) continue;
      const Eigen::VectorXd x = u.features.row(t).transpose();
      sum += x;
      sum_squares += x.cwiseProduct(x);
      count += 1.0;
    }
  }
  if (count == 0) throw Error("global statistics: no valid frame in the training utterances");
  DiagonalGaussian g;
  g.mean = sum / count;
  g.variance = (sum_squares / count - g.mean.cwiseProduct(g.mean)).cwiseMax(0.0);
  return g;
}

}  // namespace facework
