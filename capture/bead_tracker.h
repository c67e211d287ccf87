#ifndef FACEWORK_CAPTURE_BEAD_TRACKER_H_
#define FACEWORK_CAPTURE_BEAD_TRACKER_H_

#include <Eigen/Core>
#include <cstdint>
#include <opencv2/core.hpp>
#include <optional>
#include <vector>

#include "capture/bead_detector.h"
#include "capture/bead_labelling.h"
#include "capture/triangulation.h"
#include "core/camera.h"

namespace facework {

// What the tracker knows of each bead before it sees any frame: its colour
// (palette index), whether it is on a rigid part of the head, and its
// position on the gluing chart (any head frame, a few mm off is fine).
struct TrackedBeadSpec {
  int colour = -1;
  bool rigid = false;
  Eigen::Vector3d chart_m = Eigen::Vector3d::Zero();
};

struct BeadTrackerOptions {
  MultiviewMatchOptions matching;          // for the initial, unlabelled points
  LayoutRegistrationOptions registration;  // chart to those points
  TriangulationOptions triangulation;      // each labelled bead, each frame
  // The initial labelling must pair at least this fraction of the chart's
  // beads; until it does, frames are left unlabelled and it is retried.
  double min_initial_fraction = 0.5;
  // Search radius around the predicted pixel [px]: for a bead seen in the
  // last two frames (constant-velocity prediction), seen in the last frame
  // only, and predicted from the head motion (seen earlier, or never).
  double gate_px = 5.0;
  double gate_one_frame_px = 7.0;
  double gate_reacquire_px = 10.0;
  // A labelled detection is reported as a likely swap when another bead of
  // its colour predicts it nearly as well: within this ratio of distances.
  // When two labelled beads would cost nearly as much swapped (total cost
  // within this ratio), neither is labelled in that camera: a gap, not a
  // guess.
  double ambiguity_ratio = 1.5;
  // Two beads of one colour whose predicted pixels are closer than this in a
  // camera look like one merged blob there: neither is labelled in it [px].
  // Two such beads both lost (not labelled in the last frame) are predicted
  // at their chart places instead, moved with the head, so that beads last
  // seen together are found again once apart; they stay unlabelled while
  // the detections of their colour around those places are this close.
  double min_separation_px = 6.0;
  // A detection much smaller than the bead's usual size in that camera (its
  // decaying maximum area) is a partly hidden bead whose centroid is biased:
  // below this fraction it is not labelled. 0 (the default) keeps them: on
  // the sample session dropping them broke 2-D continuity and cost more
  // identity errors than it saved (docs/RESULTS.md).
  double min_area_fraction = 0.0;
  void Check() const;
};

// Sizes of the windows around predicted beads in which the next frame is
// searched (ROI detection, BeadTracker::PredictRois). A window is a square of
// 2 half + 1 px centred on the rounded predicted pixel; the blob of a bead
// must lie wholly inside for the detector to find it as in the full frame.
// A bead labelled in the last three frames of a camera has a 2-D
// constant-velocity prediction whose last error e is known; its window is
//   half = ceil(extent + clamp(slack_factor e, min_slack_px, gate)),
//   extent = sqrt(A / (pi max(roundness, 0.35))) + 1,
// the major semi-axis of an ellipse of the bead's usual area A (its decaying
// maximum, so a blob that a window cut does not shrink the next window) and
// its last roundness, plus half a pixel for the rim pixels the ellipse of
// equal area leaves out and half a pixel for the rounding of the window's
// centre. Every other bead (a
// prediction of unknown error, from one frame or from 3-D) gets
// half = ceil(gate + margin_px) with that prediction's gate.
struct RoiWindowOptions {
  double margin_px = 6.0;     // beyond the gate, for predictions of unknown error [px]
  double min_slack_px = 1.0;  // least room for the error of a 2-D constant-velocity prediction [px]
  double slack_factor = 3.0;  // room per px of that prediction's last error
  void Check() const;
};

// Half size [px] of the window of a bead tracked in 2-D (see
// RoiWindowOptions): its usual area [px^2] and last roundness, the last
// error of its constant-velocity prediction [px] and the tracker's gate for
// such predictions [px]. Without an area (<= 0) or a finite error, the
// window of a prediction of unknown error: ceil(gate + margin_px).
int TrackedRoiHalfSize(double area_px, double roundness, double error_px, double gate_px,
                       const RoiWindowOptions& options);

// The square window of half size `half` [px] around a pixel (rounded).
cv::Rect RoiWindow(const Eigen::Vector2d& centre_px, int half);

// Why the tracker reports an observation.
struct TrackingEvent {
  enum class Kind {
    kAmbiguous,     // another bead of the colour was nearly as close: a likely swap
    kRejectedView,  // the view disagreed with the others' triangulation; unlabelled
  };
  Kind kind;
  int64_t frame = 0;
  int camera = 0;
  int bead = 0;
  int other_bead = -1;  // kAmbiguous: the rival
};

// The tracker's output for one frame.
struct FrameLabels {
  // labels[c][b]: index into camera c's detections of bead b, or -1 (a gap:
  // not seen, occluded, or not trusted).
  std::vector<std::vector<int>> labels;
  // points[b]: the bead's triangulation from its labelled views, if any.
  std::vector<std::optional<TriangulatedPoint>> points;
  bool labelled = false;  // false until the initial labelling succeeds
};

// Labels bead detections over time in a calibrated multi-camera session.
//
// Start: the first frame whose unlabelled multi-view points (MatchUnlabelled)
// register to the chart (RegisterLayout) labels the beads paired by that
// registration. Never ground truth.
// Then, each frame:
//   1. predict each bead in 3-D: constant velocity from its last two
//      triangulations, else its last one, else its chart position moved by
//      the head's similarity (fitted each frame, chart -> beads) and kept
//      relative to the head from where it was last seen;
//   2. per camera, predict each bead's pixel: constant velocity from its
//      own 2-D track when it was labelled there in the last two frames (so
//      that another camera's error cannot move it), else the projection of
//      the 3-D prediction; assign detections of the
//      bead's colour within the gate by a minimum-cost assignment (cost: the
//      squared distance over the squared gate), so a detection goes to one
//      bead at most; unassigned beads are gaps in that camera;
//   3. triangulate each bead from its labelled views (robustly): views that
//      disagree lose their label (TrackingEvent::kRejectedView); a bead seen
//      by one camera only keeps that label only when it was triangulated in
//      the previous frame (a tight prediction), otherwise it is a gap.
// Not thread-safe; frames must come in order. Deterministic.
class BeadTracker {
 public:
  BeadTracker(std::vector<Camera> cameras, std::vector<TrackedBeadSpec> beads, BeadTrackerOptions options);

  // Labels frame `frame` from detections[c], camera c's detections. With
  // `given` (as TrackFromLabels', labels given by hand for this frame), the
  // given labels win: each given detection goes to its bead, which takes no
  // other in that camera, and neither the swap check nor the triangulation's
  // view selection removes it; where the bead's other views disagree with a
  // given one, they are dropped and the bead is placed from its given views
  // (two or more) or not at all. A given bead so placed becomes its own
  // reference from there (its chart place replaced by where it was
  // labelled). A bead given another detection than the one nearest its
  // prediction (a correction), and the other beads of its colour that
  // predicted the given detection within their gate, start their motion
  // afresh. Error (facework::Error) when a given label names a detection out
  // of range, of another colour, or given to another bead too.
  FrameLabels Track(int64_t frame, const std::vector<std::vector<BeadDetection>>& detections,
                    const std::vector<std::vector<int>>* given = nullptr);
  // Starts the labelling at a frame labelled by hand instead of the chart's
  // registration: given[c][b] is the index into detections[c] of bead b, or
  // -1. Each bead given in two or more cameras is triangulated and becomes
  // its own reference: the chart is fitted to those beads (a similarity) and
  // their places in it are replaced by where they were labelled, so a chart
  // that does not fit this face matters only for the beads left out, which
  // keep their chart places moved by that fit. (Pairing those with the
  // frame's unlabelled multi-view points, as Initialise does, was tried: on
  // the sample session it paired none, the beads left out being the ones
  // that touch others.) The frame is then tracked as any other, from there
  // on. Error (facework::Error) when fewer than three beads triangulate from
  // the given views, or a given detection is out of range or of another
  // colour than its bead. Only before the labelling has started. The given
  // labels win in this frame (Track's `given`).
  FrameLabels TrackFromLabels(int64_t frame, const std::vector<std::vector<BeadDetection>>& detections,
                              const std::vector<std::vector<int>>& given);

  // Windows around each bead's predicted pixel for the next frame, per camera
  // (ROI detection), sized as RoiWindowOptions describes: at the 2-D
  // constant-velocity prediction Track uses where the bead was labelled in
  // that camera in the last two frames, else at the projection of its 3-D
  // prediction. Empty lists until the tracker is labelled.
  std::vector<std::vector<cv::Rect>> PredictRois(const RoiWindowOptions& options) const;

  bool labelled() const { return labelled_; }
  const std::vector<TrackingEvent>& events() const { return events_; }
  // The chart registration that started the labelling (the chart fitted to
  // the triangulated beads when it started from labels given by hand).
  const std::optional<LayoutRegistration>& initial_registration() const { return initial_; }

 private:
  struct BeadState {
    std::optional<Eigen::Vector3d> last;      // frame t-1
    std::optional<Eigen::Vector3d> previous;  // frame t-2
    std::optional<Eigen::Vector3d> in_chart;  // last seen, in the chart frame
    // Per camera: the labelled pixel at t-1 and t-2 (NaN when not labelled).
    std::vector<Eigen::Vector2d> last_px, previous_px;
    std::vector<double> usual_area_px;  // per camera, 0 until seen
    // Per camera: how far the labelled pixel at t-1 was from its 2-D
    // constant-velocity prediction (NaN: not labelled or not so predicted),
    // and the roundness of that detection.
    std::vector<double> last_error_px, last_roundness;
  };
  // The prediction of one bead and its gate, or nullopt.
  std::optional<std::pair<Eigen::Vector3d, double>> Predict(int bead) const;
  // A bead's 2-D constant-velocity prediction in camera c, where it was
  // labelled there in the last two frames; else nullopt.
  static std::optional<Eigen::Vector2d> TrackedPixel(const BeadState& s, size_t c);
  bool Initialise(int64_t frame, const std::vector<std::vector<BeadDetection>>& detections);
  // Error unless every given label names a detection of its bead's colour.
  void CheckGiven(int64_t frame, const std::vector<std::vector<BeadDetection>>& detections,
                  const std::vector<std::vector<int>>& given) const;
  void UpdateHead(const std::vector<std::optional<TriangulatedPoint>>& points);

  std::vector<Camera> cameras_;
  std::vector<TrackedBeadSpec> beads_;
  BeadTrackerOptions options_;
  std::vector<BeadState> state_;
  bool labelled_ = false;
  // The head: chart -> world similarity of the last frame.
  LayoutRegistration head_;
  std::optional<LayoutRegistration> initial_;
  std::vector<TrackingEvent> events_;
};

}  // namespace facework

#endif  // FACEWORK_CAPTURE_BEAD_TRACKER_H_
