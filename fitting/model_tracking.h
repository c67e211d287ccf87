#ifndef FACEWORK_FITTING_MODEL_TRACKING_H_
#define FACEWORK_FITTING_MODEL_TRACKING_H_

#include <Eigen/Core>
#include <functional>
#include <optional>
#include <vector>

#include "capture/bead_detector.h"
#include "capture/detection_io.h"
#include "core/camera.h"
#include "core/job.h"
#include "core/rigid3.h"
#include "core/time_base.h"
#include "core/trajectory.h"
#include "fitting/articulatory_model.h"

namespace facework {

struct ModelTrackingOptions {
  // Association: a model bead takes the nearest detection of its colour
  // within gate_px of its projection (one detection per bead, by a sparse
  // assignment); first from the prediction, then again with refine_gate_px
  // from the solved frame, which is solved once more when that changes the
  // pairs. A bead whose second-nearest detection of its colour is within
  // ambiguity_px of the nearest is left out of the frame.
  double gate_px = 8.0;
  double refine_gate_px = 3.0;
  double ambiguity_px = 1.0;
  double huber_px = 1.0;  // robust loss scale of the reprojection residuals [px]
  // Detections less confident than this are not associated (see
  // BeadDetection::confidence): mostly beads partly hidden by the face or a
  // nearer bead, whose centroid is off the bead's centre (in the detection
  // eval, over half of those below 0.5 are off by more than 0.5 px). The
  // bead then counts as unseen in that camera. 0 keeps every detection.
  double min_confidence = 0.3;
  // Temporal prior from the previous frame's solution (standard deviations
  // per frame): head rotation [rad], translation [m], articulatory
  // parameters [model units, i.e. training standard deviations].
  double sigma_rotation_rad = 0.02;
  double sigma_translation_m = 0.005;
  double sigma_parameter = 1.0;
  int max_iterations = 20;
  // Frames with fewer associated observations than this are not fitted:
  // they keep the prediction and are flagged.
  int min_observations = 12;
  // TrackModelOverFrames(): the runs from one start to the next are
  // independent (each begins with a Reset) and are tracked on this many
  // threads (<= 0: all cores); results are identical for any count.
  int num_threads = 1;
  void Check() const;
};

// One frame's analysis-by-synthesis result.
struct ModelFrame {
  Rigid3d world_from_head;
  Eigen::VectorXd params;  // K
  int observations = 0;    // associated detections used
  double rms_px = 0.0;     // RMS reprojection residual of those [px]
  bool fitted = false;     // false: too few observations, the prediction is kept
};

// Fits the head pose and the articulatory parameters of one frame after the
// other directly to the 2-D detections of all cameras (Ceres, Levenberg-
// Marquardt, dense normal equations: the unknowns are 6 + K), minimising
//   sum_obs huber(w_bead |Project(camera, world_from_head * model(a)) - detection|^2)
//   + |temporal prior|^2,
// w_bead the model's bead weight (ArticulatoryModel::bead_weight): a noise
// variance per bead, so a bead of weight w has its Huber threshold at
// huber_px / sqrt(w) in pixels,
// the detections associated to model beads by proximity to the predicted
// projections (constant velocity on the parameters and translation) and by
// colour. Beads that are hidden or unmatched simply contribute nothing, so a
// frame with occluded beads still gets its parameters from the others.
class ModelTracker {
 public:
  // bead_colour: palette index of each model bead (the detections' colour
  // index space). cameras: in the order of Track's detection lists.
  ModelTracker(const ArticulatoryModel& model, std::vector<Camera> cameras, std::vector<int> bead_colour,
               ModelTrackingOptions options);

  // Starts (or restarts) the track from a known state, e.g. the head pose
  // and least-squares parameters of a frame's triangulated beads.
  void Reset(const Rigid3d& world_from_head, const Eigen::VectorXd& params);

  // Tracks the next frame; detections[c] lists camera c's detections, or is
  // nullptr when the camera has no image for the frame.
  ModelFrame Track(const std::vector<const std::vector<BeadDetection>*>& detections);

  // Projections of every model bead in every camera at a state (nullopt:
  // behind the camera), as the association sees them.
  std::vector<std::vector<std::optional<Eigen::Vector2d>>> Project(const Rigid3d& world_from_head,
                                                                   const Eigen::VectorXd& params) const;

 private:
  struct Observation {
    int camera, bead;
    Eigen::Vector2d px;
  };
  std::vector<Observation> Associate(const Rigid3d& world_from_head, const Eigen::VectorXd& params,
                                     const std::vector<const std::vector<BeadDetection>*>& detections,
                                     double gate_px) const;
  // Solves the frame from (pose, params) in place; returns the RMS [px].
  double Solve(const std::vector<Observation>& observations, Rigid3d* world_from_head, Eigen::VectorXd* params) const;

  const ArticulatoryModel& model_;
  std::vector<Camera> cameras_;
  std::vector<int> bead_colour_;
  ModelTrackingOptions options_;
  bool started_ = false;
  Rigid3d previous_pose_;
  Eigen::VectorXd previous_params_, velocity_params_;
  Eigen::Vector3d velocity_translation_ = Eigen::Vector3d::Zero();
};

// Model-based tracking over a session's frames: per frame the cameras'
// detections (by frame index; a camera without the frame is skipped), a
// restart from `initial` at every frame given there (e.g. the first frame
// with a head pose), frames before the first start left unfitted.
// Progress: one unit per frame; cancellable. Within a run from one start to
// the next the frames go in order (each depends on the previous one); the
// runs are independent and go in parallel (options.num_threads), so the
// result does not depend on threads.
struct ModelStart {
  int64_t frame = 0;
  Rigid3d world_from_head;
  Eigen::VectorXd params;
};
// The starts of independent runs: for each run, beginning at one of
// run_begins (frames, any order; 0 is added) and ending where the next
// begins, a start at its first frame f with a head pose pose_at(f) and
// finite params.row(f) (e.g. the parameters fitted to the triangulated
// beads); a run without such a frame gets none (the previous run goes on
// through it). `facework analyze` and its evaluation run one per utterance.
std::vector<ModelStart> RunStarts(std::vector<int64_t> run_begins, int64_t num_frames,
                                  const std::function<std::optional<Rigid3d>(int64_t)>& pose_at,
                                  const Eigen::MatrixXd& params);

// Camera `camera`'s detections of `frame` into *out; false when it has none
// for that frame. Called from the runs' threads at once.
using FrameDetections = std::function<bool(int camera, int64_t frame, std::vector<BeadDetection>* out)>;
std::vector<ModelFrame> TrackModelOverFrames(const ArticulatoryModel& model, const std::vector<Camera>& cameras,
                                             const std::vector<int>& bead_colour, const FrameDetections& detections,
                                             int64_t num_frames, const std::vector<ModelStart>& starts,
                                             const ModelTrackingOptions& options, JobControl& job = NullJob());
// The same on every camera's detections in memory.
std::vector<ModelFrame> TrackModelOverFrames(const ArticulatoryModel& model, const std::vector<Camera>& cameras,
                                             const std::vector<int>& bead_colour,
                                             const std::vector<CameraDetections>& detections, int64_t num_frames,
                                             const std::vector<ModelStart>& starts,
                                             const ModelTrackingOptions& options, JobControl& job = NullJob());

// Trajectories of a model track: the parameters (channels named after them;
// unfitted frames invalid), and the head pose with quality (qw qx qy qz tx
// ty tz [m], observations, rms_px).
Trajectory ModelParameterTrajectory(const ArticulatoryModel& model, const std::vector<ModelFrame>& frames,
                                    const TimeBase& time_base);
Trajectory ModelPoseTrajectory(const std::vector<ModelFrame>& frames, const TimeBase& time_base);

}  // namespace facework

#endif  // FACEWORK_FITTING_MODEL_TRACKING_H_
