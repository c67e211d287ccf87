#ifndef FACEWORK_CAPTURE_SESSION_TRACKING_H_
#define FACEWORK_CAPTURE_SESSION_TRACKING_H_

#include <cstdint>
#include <filesystem>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "capture/bead_detector.h"
#include "capture/bead_tracker.h"
#include "capture/calibration_io.h"
#include "capture/hand_labels.h"
#include "capture/marker_set.h"
#include "capture/session.h"
#include "capture/subpixel_phase.h"
#include "capture/triangulation.h"
#include "core/job.h"
#include "core/trajectory.h"

namespace facework {

// The detector as tracking runs it: with the disc fit of blobs that touch
// another colour (BeadDetectorOptions::fit_touching), since tracking waits
// on decoding the frames far more than on the detector.
BeadDetectorOptions TrackingDetectorOptions();

struct TrackSessionOptions {
  BeadDetectorOptions detector = TrackingDetectorOptions();
  BeadTrackerOptions tracker;
  // Frames per camera whose chromatic pixels teach the colour model.
  int colour_learning_frames = 5;
  // Frames read and detected together (in parallel over cameras and frames).
  int batch_frames = 32;
  // Detect only in windows around the tracker's predictions (after the
  // initial labelling, and full frame every `roi_refresh_frames` frames so
  // that beads entering the view are found): faster, frames then go one by
  // one, in parallel over cameras only.
  bool roi = false;
  int roi_refresh_frames = 25;
  RoiWindowOptions roi_windows;  // the windows' sizes
  // Cameras with different frame counts are an error unless this is set:
  // then only the frames every camera has are tracked.
  bool truncate_to_shortest = false;
  // The centres' sub-pixel phase bias, estimated per camera and bead colour
  // from the labelled centres over the session and removed from the tracks
  // and detections (capture/subpixel_phase.h); enabled by default.
  SubpixelPhaseOptions subpixel_phase;
  // Frames labelled by hand (capture/hand_labels.h): the labelling starts at
  // the first (BeadTracker::TrackFromLabels, each click taken to the nearest
  // detection of its bead's colour within `hand_label_snap_px`) instead of at
  // the first frame the gluing chart registers to, and goes forwards from
  // it, each later labelled frame correcting it (BeadTracker::Track's
  // `given`); then a second tracker goes backwards from the last labelled
  // frame to frame 0, started from the forward labels there and corrected
  // the same way, over the detections of those frames, which are kept in
  // an unlinked temporary file in TMPDIR until every frame is read (about
  // 30 kB a frame with 4 cameras; their forward labels, about 2 kB a frame,
  // in memory; in ROI mode the frames up to the last labelled one are
  // detected in full). In frame f a bead takes the forward labels when f is at or after
  // the first labelled frame and either no later frame labels the bead or
  // its last label at or before f is no farther than its next one (ties go
  // forwards); the backward labels otherwise (always before the first
  // labelled frame). A detection two beads would then share is a gap in
  // both.
  std::optional<HandLabels> hand_labels;
  double hand_label_snap_px = 4.0;
  int threads = 0;  // 0: all cores; the result does not depend on it
  void Check() const;
};

// Labelled 2-D bead tracks of one camera: channels "<bead>.u", "<bead>.v"
// (pixels, OpenCV convention) and "<bead>.q" (the detection's confidence),
// at the camera's frame rate. A gap (invalid samples) is a frame where the
// bead was not seen or not trusted.
std::vector<std::string> TrackChannelNames(const std::vector<std::string>& bead_ids);

struct SessionTracks {
  std::vector<std::string> camera_ids;
  std::vector<Trajectory> tracks;  // per camera
  std::vector<TrackingEvent> events;
  int64_t first_labelled_frame = -1;  // -1: the labelling never started
  int64_t detections = 0;             // over all cameras and frames
  int64_t labelled_observations = 0;  // detections given a bead id
  // Per camera and palette colour: the sub-pixel phase correction estimated
  // from the labelled centres of that colour (source "colour") or, when that
  // one is not reliable, of every colour of the camera ("camera"), applied to
  // the colour's tracks and detections; the identity (source "") when
  // disabled, with too few centres or when the two halves of the beads
  // disagree on both.
  std::vector<std::vector<SubpixelPhaseEstimate>> phase_corrections;

  // A detection's centre with its camera's phase correction for its colour
  // applied, as in the tracks.
  Eigen::Vector2d CorrectedCentre(int camera, const BeadDetection& d) const;
};

// Detects and labels the beads of every frame of every camera (BeadDetector,
// then BeadTracker). Errors (facework::Error): a camera missing from the
// calibration, unreadable footage, different frame counts (see
// truncate_to_shortest) or frame rates or clock offsets between cameras,
// hand labels of a frame the footage lacks or that name no bead detection
// (SnapHandLabels).
// Progress: one unit per frame of every camera; cancellable. When given,
// `on_detections` sees every frame's detections (per camera, in session
// order) in frame order as each frame is tracked, e.g. to stream them to a
// file for model-based tracking. They are the raw centres: the phase
// correction is known only at the end (SessionTracks::CorrectedCentre).
using DetectionObserver = std::function<void(int64_t frame, const std::vector<std::vector<BeadDetection>>& found)>;
SessionTracks TrackSession(const Session& session, const Calibration& calibration, const TrackSessionOptions& options,
                           JobControl& job = NullJob(), const DetectionObserver& on_detections = {});

// derived/tracks/<camera>.ftraj, derived/tracks/events.csv (kind, frame,
// camera, bead, rival) and derived/tracks/subpixel_phase.json (format
// "facework-subpixel-phase", version 1: the period and, per camera and
// palette colour, the centres used, the correction's RMS and noise, whether
// it was applied and the offsets added per axis at the bins' centres; empty
// lists: none).
void WriteSessionTracks(const Session& session, const SessionTracks& tracks, const std::filesystem::path& folder);
// Reads the tracks of every session camera from a folder; errors name the
// missing file or the bead channel it lacks.
std::vector<Trajectory> ReadSessionTracks(const Session& session, const std::filesystem::path& folder);

// Triangulates every bead of every frame from labelled 2-D tracks (the
// cameras in session order, their calibration found by id). Parallel over
// frames, deterministic. Residual: the RMS ray distance [m]; camera mask:
// the inlier views.
MarkerSet TriangulateTracks(const Session& session, const Calibration& calibration,
                            const std::vector<Trajectory>& tracks, const TriangulationOptions& options, int threads = 0,
                            JobControl& job = NullJob());

// The cameras of a session in session order, from a calibration; an Error
// names the first camera the calibration lacks.
std::vector<Camera> SessionCameras(const Session& session, const Calibration& calibration,
                                   const std::string& calibration_name);

}  // namespace facework

#endif  // FACEWORK_CAPTURE_SESSION_TRACKING_H_
