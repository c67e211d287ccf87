#ifndef FACEWORK_SAMPLES_VIRTUAL_SPEAKER_H_
#define FACEWORK_SAMPLES_VIRTUAL_SPEAKER_H_

#include <cstdint>
#include <filesystem>
#include <vector>

#include "core/rigid3.h"
#include "core/trajectory.h"
#include "samples/bead_layout.h"
#include "samples/head_motion.h"
#include "samples/lag_model.h"
#include "samples/speaker_model.h"
#include "samples/utterance_script.h"
#include "samples/virtual_face.h"

namespace facework {

// The virtual speaker's body: the face, its beads and how to pose them.
class VirtualSpeaker {
 public:
  explicit VirtualSpeaker(const BeadLayoutOptions& beads);

  const VirtualFace& face() const { return face_; }
  const std::vector<VirtualBead>& beads() const { return beads_; }
  const BeadLayoutOptions& bead_options() const { return bead_options_; }

  // The face under params p, in the head frame: deformed vertices, their
  // normals and the bead centres (any output may be null).
  void Pose(const FaceParams& p, std::vector<Eigen::Vector3d>* vertices,
            std::vector<Eigen::Vector3d>* normals, std::vector<Eigen::Vector3d>* beads_in_head) const;

  // Writes the bead layout (ids, names, regions, colours, attachments, rest
  // centres and normals in the head frame) as JSON; see docs/virtual-speaker.md.
  void WriteBeadLayout(const std::filesystem::path& path) const;

 private:
  BeadLayoutOptions bead_options_;
  VirtualFace face_;
  std::vector<VirtualBead> beads_;
};

// What the speaker does over a recording: utterances one after another on
// one clock, with head motion and the smile. Adjacent utterances meet inside
// their silences, where their rest postures are cross-faded over 0.4 s.
class Performance {
 public:
  Performance(std::vector<UtteranceScript> utterances, HeadMotion head, SmileTrack smile);

  const std::vector<UtteranceScript>& utterances() const { return utterances_; }
  double start_s() const { return utterances_.front().start_s; }
  double end_s() const { return utterances_.back().end_s; }

  FaceParams ParamsAt(double t_s) const;
  Rigid3d WorldFromHead(double t_s) const { return head_.WorldFromHead(t_s); }

 private:
  std::vector<UtteranceScript> utterances_;
  HeadMotion head_;
  SmileTrack smile_;
};

// Channel names "<id>.x", "<id>.y", "<id>.z" for bead trajectories.
std::vector<std::string> BeadChannelNames(const std::vector<VirtualBead>& beads);
// "qw", "qx", "qy", "qz", "tx", "ty", "tz" for head pose trajectories.
std::vector<std::string> PoseChannelNames();
// Writes a pose into frame `frame` of a trajectory with PoseChannelNames().
void SetPose(int64_t frame, const Rigid3d& pose, Trajectory* trajectory);

}  // namespace facework

#endif  // FACEWORK_SAMPLES_VIRTUAL_SPEAKER_H_
