#include "samples/virtual_speaker.h"

#include <algorithm>
#include <cmath>

#include <nlohmann/json.hpp>

#include "core/atomic_file.h"
#include "core/error.h"

namespace facework {
namespace {
constexpr double kCrossFade_s = 0.2;  // half-width
}  // namespace

VirtualSpeaker::VirtualSpeaker(const BeadLayoutOptions& beads)
    : bead_options_(beads), face_(VirtualFace::Create()), beads_(PlaceBeads(face_, beads)) {}

void VirtualSpeaker::Pose(const FaceParams& p, std::vector<Eigen::Vector3d>* vertices,
                          std::vector<Eigen::Vector3d>* normals,
                          std::vector<Eigen::Vector3d>* beads_in_head) const {
  std::vector<Eigen::Vector3d> v_local, n_local;
  std::vector<Eigen::Vector3d>& v = vertices ? *vertices : v_local;
  std::vector<Eigen::Vector3d>& n = normals ? *normals : n_local;
  face_.DeformVertices(p, &v);
  if (normals || beads_in_head) {
    // Area-weighted normals on the deformed mesh (topology of the rest mesh).
    n.assign(v.size(), Eigen::Vector3d::Zero());
    for (const auto& t : face_.rest_mesh().triangles) {
      const Eigen::Vector3d c = (v[t[1]] - v[t[0]]).cross(v[t[2]] - v[t[0]]);
      for (const int k : t) n[k] += c;
    }
    for (Eigen::Vector3d& x : n) x.normalize();
  }
  if (beads_in_head) {
    beads_in_head->resize(beads_.size());
    for (size_t b = 0; b < beads_.size(); ++b) {
      (*beads_in_head)[b] = BeadCentre(beads_[b], face_.rest_mesh(), v, n, bead_options_.radius_m);
    }
  }
}

void VirtualSpeaker::WriteBeadLayout(const std::filesystem::path& path) const {
  nlohmann::json j = {{"format", "facework-bead-layout"}, {"format_version", 1},
                      {"frame", "head"}, {"units", "m"}, {"radius_m", bead_options_.radius_m}};
  j["beads"] = nlohmann::json::array();
  for (const VirtualBead& b : beads_) {
    j["beads"].push_back({{"id", b.id},
                          {"name", b.name},
                          {"region", b.region},
                          {"colour", b.colour},
                          {"rigid", b.rigid},
                          {"triangle", b.triangle},
                          {"barycentric", {b.barycentric.x(), b.barycentric.y(), b.barycentric.z()}},
                          {"rest_centre_m", {b.rest_centre.x(), b.rest_centre.y(), b.rest_centre.z()}},
                          {"rest_normal", {b.rest_normal.x(), b.rest_normal.y(), b.rest_normal.z()}}});
  }
  WriteFileAtomically(path, j.dump(1) + "\n");
}

Performance::Performance(std::vector<UtteranceScript> utterances, HeadMotion head, SmileTrack smile)
    : utterances_(std::move(utterances)), head_(std::move(head)), smile_(std::move(smile)) {
  FACEWORK_CHECK(!utterances_.empty());
  for (size_t i = 1; i < utterances_.size(); ++i) {
    FACEWORK_CHECK_MSG(std::abs(utterances_[i].start_s - utterances_[i - 1].end_s) < 1e-9,
                       "utterances must follow each other");
  }
}

FaceParams Performance::ParamsAt(double t) const {
  // The utterance holding t, and a cross-fade with a neighbour near a junction.
  size_t u = 0;
  while (u + 1 < utterances_.size() && t >= utterances_[u].end_s) ++u;
  auto speech = [&](size_t i) {
    const SpeechVector s = utterances_[i].SpeechAt(t);
    return Eigen::Map<const Eigen::Matrix<double, kNumSpeechParams, 1>>(s.data()).eval();
  };
  Eigen::Matrix<double, kNumSpeechParams, 1> x = speech(u);
  const double to_end = utterances_[u].end_s - t;
  const double from_start = t - utterances_[u].start_s;
  if (u + 1 < utterances_.size() && to_end < kCrossFade_s) {
    const double w = 0.5 * (1.0 - to_end / kCrossFade_s);
    x = (1 - w) * x + w * speech(u + 1);
  } else if (u > 0 && from_start < kCrossFade_s) {
    const double w = 0.5 * (1.0 - from_start / kCrossFade_s);
    x = (1 - w) * x + w * speech(u - 1);
  }
  FaceParams p;
  p.head<kNumSpeechParams>() = x;
  p[kSmile] = smile_.At(t);
  return p;
}

std::vector<std::string> BeadChannelNames(const std::vector<VirtualBead>& beads) {
  std::vector<std::string> names;
  for (const VirtualBead& b : beads) {
    for (const char* axis : {".x", ".y", ".z"}) names.push_back(b.id + axis);
  }
  return names;
}

std::vector<std::string> PoseChannelNames() { return {"qw", "qx", "qy", "qz", "tx", "ty", "tz"}; }

void SetPose(int64_t frame, const Rigid3d& pose, Trajectory* trajectory) {
  const Eigen::Quaterniond& q = pose.rotation;
  const double values[7] = {q.w(), q.x(), q.y(), q.z(), pose.translation.x(), pose.translation.y(),
                            pose.translation.z()};
  for (int i = 0; i < 7; ++i) trajectory->Set(frame, i, values[i]);
}

}  // namespace facework
