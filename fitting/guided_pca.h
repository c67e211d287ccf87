#ifndef FACEWORK_FITTING_GUIDED_PCA_H_
#define FACEWORK_FITTING_GUIDED_PCA_H_

#include <Eigen/Core>
#include <filesystem>
#include <string>
#include <utility>
#include <vector>

#include "capture/session.h"

namespace facework {

// Which frames a guided-PCA step learns its predictor from.
struct FrameSelector {
  enum class Kind { kAll, kClasses, kList };
  Kind kind = Kind::kAll;
  std::vector<std::string> classes;  // kClasses: frames whose phone class is one of these
  std::vector<int64_t> frames;       // kList: frame indices into the data
};

// One step of a guided PCA recipe (Badin et al. 2002): a predictor computed
// from a subset of bead coordinates on a subset of frames, then regressed out
// of every coordinate of every frame before the next step.
struct GuidedPcaStep {
  std::string name;          // the parameter it defines, e.g. "jaw_open"
  std::vector<int> markers;  // beads whose x, y, z define the predictor
  FrameSelector frames;
  enum class Predictor { kFirstComponent, kCombination };
  Predictor predictor = Predictor::kFirstComponent;
  // kCombination: weights of data columns (3 marker + axis).
  std::vector<std::pair<int, double>> combination;
};

// The articulatory model: x = mean + sum_k a_k loading_k, x the 3M bead
// coordinates of a frame in the head frame [m], a_k in units of the
// predictor's standard deviation over the frames it was learnt on.
struct GuidedPcaModel {
  std::vector<std::string> names;
  Eigen::VectorXd mean;                    // 3M
  Eigen::MatrixXd loadings;                // K x 3M, row k: d x / d a_k [m]
  std::vector<double> variance_explained;  // per step, fraction of the total variance
};

// Fits the model on complete frames (rows of `data`, 3M columns: marker m's
// x, y, z at 3m..3m+2), given each frame's phone class (for kClasses
// selectors; may be empty if no step uses them). For each step in order:
// the predictor is the first principal component of the current residual
// restricted to the step's markers and frames (scores for every frame, by
// projection, scaled to unit variance over the step's frames, signed so that
// the largest loading coordinate is positive) or the given combination of
// residual columns; its least-squares loading over all frames is removed from
// the residual. Errors (facework::Error naming the step): an empty frame
// subset, no markers, a subset with no variance (rank deficient).
GuidedPcaModel FitGuidedPca(const Eigen::MatrixXd& data, const std::vector<GuidedPcaStep>& steps,
                            const std::vector<std::string>& frame_class = {});

// Per-frame parameters by least squares: argmin_a |x - mean - L^T a|^2.
Eigen::MatrixXd GuidedPcaParameters(const GuidedPcaModel& model, const Eigen::MatrixXd& data);

// The default recipe on a session's beads (by region): jaw opening from the
// chin and jaw beads, lip rounding from the lips and their corners, jaw
// advance from the chin and jaw beads (after the rounding, which moves the
// chin's skin forward too: taken first, jaw advance would keep that share),
// then the smile from the cheek beads (an expression component, as the
// paper's model has; without it the small lip and throat components take the
// smile's share of the lips), upper lip, lower lip, throat, each on all
// frames. Without cheek beads the smile step is left out. An Error names
// another region with no bead.
std::vector<GuidedPcaStep> DefaultGuidedPcaRecipe(const std::vector<BeadSpec>& beads);

// A recipe file (JSON): {"steps": [{"name": "...",
//   "beads": ["b001", ...] or {"regions": ["chin", "jaw"]},
//   "frames": "all" | {"classes": ["rounded_vowel"]} | {"list": [0, 5, ...]},
//   "predictor": "first_component" | {"combination": {"b012.y": 1.0, ...}}}]}
// Errors name the file, the JSON pointer and what was expected (unknown
// beads, regions or axes, an empty step).
std::vector<GuidedPcaStep> ReadGuidedPcaRecipe(const std::filesystem::path& path, const std::vector<BeadSpec>& beads);

}  // namespace facework

#endif  // FACEWORK_FITTING_GUIDED_PCA_H_
