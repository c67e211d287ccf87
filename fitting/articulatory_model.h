#ifndef FACEWORK_FITTING_ARTICULATORY_MODEL_H_
#define FACEWORK_FITTING_ARTICULATORY_MODEL_H_

#include <Eigen/Core>
#include <array>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "capture/marker_set.h"
#include "fitting/face_mesh.h"
#include "fitting/guided_pca.h"

namespace facework {

// The face mesh driven by the articulatory parameters: vertices =
// mean + sum_k a_k loading_k (head frame, metres), the same parameters as
// the beads' model. Built by fitting/mesh_fitting.h.
struct MeshModel {
  Eigen::MatrixXd mean;                  // V x 3
  std::vector<Eigen::MatrixXd> loadings;  // per parameter, V x 3 [m per unit]
  std::vector<std::array<int, 3>> triangles;

  // The mesh at the given parameters.
  TriangleMesh At(const Eigen::VectorXd& params) const;
};

// A speaker's articulatory model: the guided-PCA model of the beads (in the
// head frame of fitting/head_pose.h), the beads it describes, and the range
// of each parameter over the frames it was learnt from. Optional: the fitted
// mesh driven by the same parameters.
struct ArticulatoryModel {
  std::vector<std::string> bead_ids;  // M, in the order of the model's coordinates
  GuidedPcaModel pca;                 // mean 3M, loadings K x 3M
  Eigen::VectorXd parameter_min;      // K, over the training frames
  Eigen::VectorXd parameter_max;
  int64_t training_frames = 0;
  // Each bead's weight in the fits of parameters to beads
  // (FitParametersToBeads, model-based tracking), in (0, 1]; M values, or
  // empty for all 1. LearnArticulatoryModel sets w_m = min(1, s / s_m)^2,
  // s_m the RMS per axis of what the model leaves unexplained of bead m over
  // its training frames and s the median of s_m over the beads: a noise
  // variance per bead as in factor analysis, floored at the typical bead's.
  // A bead that is measured or modelled badly (one that every camera sees
  // partly hidden, at the mouth opening) then pulls the parameters less.
  Eigen::VectorXd bead_weight;
  std::optional<MeshModel> mesh;

  int num_beads() const { return static_cast<int>(bead_ids.size()); }
  double BeadWeight(int m) const { return bead_weight.size() == 0 ? 1.0 : bead_weight[m]; }
  int num_parameters() const { return static_cast<int>(pca.names.size()); }
  // Bead m's position in the head frame [m] at the given parameters.
  Eigen::Vector3d BeadAt(int m, const Eigen::VectorXd& params) const;
  // Index of a parameter by name, -1 if absent.
  int ParameterIndex(const std::string& name) const;
  // Throws InternalError if the sizes disagree.
  void Check() const;
};

// The frames of a head-frame marker set where every marker is measured or
// filled, as the rows of a data matrix (3M columns, marker m's x, y, z at
// 3m..3m+2) for FitGuidedPca; `frames` receives their indices.
Eigen::MatrixXd CompleteFrames(const MarkerSet& beads_in_head, std::vector<int64_t>* frames);

// Learns the model from the beads in the head frame: FitGuidedPca on the
// complete frames, the bead weights from the residuals of its unweighted
// least-squares parameters there, the parameters' range from the weighted
// ones (FitParametersToBeads).
// frame_class (one per frame of the set, may be empty) serves recipes that
// select frames by phone class. An Error if fewer complete frames than
// 2 (K + 1) remain, or from FitGuidedPca (naming the step).
ArticulatoryModel LearnArticulatoryModel(const MarkerSet& beads_in_head, const std::vector<GuidedPcaStep>& recipe,
                                         const std::vector<std::string>& frame_class = {});

// A linear model of the beads on given parameters rather than a guided PCA:
// mean and loadings of x = mean + L^T a by least squares over the rows of
// `params` (frames x K, e.g. a corpus's parameters) and `beads` (frames x 3M,
// the same frames' beads in the head frame), parameter ranges from `params`;
// what expresses such parameters in millimetres. variance_explained holds
// each parameter's share of the bead variance when it alone is regressed out.
// An Error when the frames number fewer than 2 (K + 1), when a value is not
// finite, or when the parameters are collinear (naming them).
ArticulatoryModel RegressArticulatoryModel(const Eigen::MatrixXd& params, const std::vector<std::string>& names,
                                           const Eigen::MatrixXd& beads, const std::vector<std::string>& bead_ids);

// For each of the model's parameters, the index of the channel of that name;
// an Error lists the parameters no channel carries.
std::vector<int> ParameterColumns(const ArticulatoryModel& model, const std::vector<std::string>& channels);

// The RMS, over frames and beads, of the 3-D distance between the model's
// beads at the parameters of a and of b (frames x K each, the model's
// parameter order) [m]: the model is linear, so |L^T (a_t - b_t)|^2 / M.
double BeadDistanceRms(const ArticulatoryModel& model, const Eigen::MatrixXd& a, const Eigen::MatrixXd& b);

// Per-frame parameters by least squares on the measured and filled beads of
// each frame, each bead weighted by model.BeadWeight (frames with fewer than
// K + 1 beads get NaN): the baseline of model-based tracking, from
// triangulated beads.
Eigen::MatrixXd FitParametersToBeads(const ArticulatoryModel& model, const MarkerSet& beads_in_head);

// JSON: {"format": "facework-articulatory-model", "format_version": 2,
// "beads": [...], "parameters": [{"name", "variance_explained", "min", "max"}],
// "mean": [3M], "loadings": [[3M] per parameter], "training_frames",
// optionally "bead_weights": [M] (version 2; version 1 files have none),
// optionally "mesh": {"triangles": [[a, b, c]...], "mean": [3V],
// "loadings": [[3V] per parameter]}}. Written atomically; the reader's
// errors name the file and the JSON pointer.
void WriteArticulatoryModel(const ArticulatoryModel& model, const std::filesystem::path& path);
ArticulatoryModel ReadArticulatoryModel(const std::filesystem::path& path);

}  // namespace facework

#endif  // FACEWORK_FITTING_ARTICULATORY_MODEL_H_
