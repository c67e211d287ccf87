#ifndef FACEWORK_SAMPLES_SESSION_GENERATOR_H_
#define FACEWORK_SAMPLES_SESSION_GENERATOR_H_

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "capture/session.h"
#include "core/job.h"
#include "core/trajectory.h"
#include "samples/bead_layout.h"
#include "samples/camera_rig.h"
#include "samples/utterance_script.h"

namespace facework {

// How a virtual session is recorded.
struct SessionSynthOptions {
  int num_utterances = 2;
  CameraRigOptions rig;           // 4 cameras, 640 x 480
  double fps = 100.0;             // every camera, hardware-synchronised
  uint64_t seed = 1;              // everything is deterministic from it
  BeadLayoutOptions beads;        // 125 + 6 beads of 3 mm
  UtteranceOptions utterance;     // phone strings and timing
  int board_poses = 60;           // calibration views
  // How frames are stored: "jpg" (a JPEG image sequence per camera, quality
  // 95, lossy as many real rigs record), "png" (lossless image sequence,
  // large), "mjpg" (OpenCV's own Motion-JPEG AVI writer, which writes a few
  // damaged frames: kept to test readers on such files) or "ffv1" (lossless
  // FFV1 AVI through FFmpeg, large and slow).
  std::string codec = "jpg";
  double exposure_s = 0.004;      // shutter time, centred on the frame time
  int blur_samples = 4;           // instants per exposure for motion blur
  // Speak the utterances with espeak-ng (its phone events then give the
  // acoustic segmentation); without it, or where its phones do not match,
  // the duration model times them and a formant synthesiser voices them.
  bool espeak = true;
  int audio_rate_hz = 16000;      // for the formant synthesiser alone
  double head_motion_scale = 1.0; // 0 for a still head
  // The gluing chart written as each bead's nominal_m: the true rest centres
  // scaled about the head origin (a generic head is not this speaker's) and
  // moved by an isotropic Gaussian placement error per bead (hands are not
  // exact), so that labelling is tested on a chart that is only roughly right.
  double nominal_scale = 1.06;
  double nominal_jitter_m = 0.0015;
  int threads = 0;                // 0: all cores; results do not depend on it
  void Check() const;
};

struct SessionSynthSummary {
  int num_frames = 0;
  int num_cameras = 0;
  int num_beads = 0;
  int num_utterances = 0;
  double duration_s = 0.0;
};

// Generates a complete session folder (docs/virtual-speaker.md):
//   session.json, frames/<cam>/%05d.jpg (or .png, or video/<cam>.avi),
//   calibration/<cam>/board_%02d.png, audio/session.wav,
//   labels/<utterance>.TextGrid, labels/hand_labels.csv (a virtual user's
//   clicks on frame 0, SimulatedHandLabelsCsv), derived/,
// and apart from it, what no processing step may read,
//   ground_truth/: calibration.json, beads.json, face_rest.obj,
//   params.ftraj, head_pose.ftraj, beads_world.ftraj, beads_head.ftraj,
//   projections/<cam>.ftraj (u, v and visible fraction per bead),
//   gestural/<utterance>.TextGrid, boundaries.csv, board_poses.json,
//   audio.json (which voice spoke each utterance).
// Frames are rendered in parallel; the output is identical for any thread
// count. Reports progress and honours cancellation through `job`; a cancelled
// or failed run leaves no partial file under its final name.
SessionSynthSummary GenerateSession(const std::filesystem::path& out, const SessionSynthOptions& options,
                                    JobControl& job);

// A virtual user's clicks on one frame, as a hand-labels CSV
// (capture/hand_labels.h): every bead at least 95 % visible in a camera
// (`projections[c]`: u, v and visible fraction per bead, as ground_truth/
// projections/ holds them) with no image border and no other bead of its
// colour within 8 px and none of another colour within 6.5 px (a bead is
// about 6 px across: one behind or touching another is not clicked), 1 px
// off its true centre in a random direction drawn from `seed`.
std::string SimulatedHandLabelsCsv(const Session& session, const std::vector<Trajectory>& projections, int64_t frame,
                                   uint64_t seed);

}  // namespace facework

#endif  // FACEWORK_SAMPLES_SESSION_GENERATOR_H_
