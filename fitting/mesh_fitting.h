#ifndef FACEWORK_FITTING_MESH_FITTING_H_
#define FACEWORK_FITTING_MESH_FITTING_H_

#include <Eigen/Core>
#include <array>
#include <memory>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "core/rigid3.h"
#include "fitting/articulatory_model.h"
#include "fitting/face_mesh.h"

namespace facework {

// The nearest point of a mesh's surface to a point (exhaustive over the
// triangles; Ericson, Real-Time Collision Detection, 5.1.5).
struct SurfacePoint {
  int triangle = -1;
  Eigen::Vector3d barycentric = Eigen::Vector3d::Zero();
  Eigen::Vector3d point = Eigen::Vector3d::Zero();
  double distance = 0.0;
};
SurfacePoint ClosestSurfacePoint(const TriangleMesh& mesh, const Eigen::Vector3d& x);

struct MeshFitOptions {
  // Bead centres sit this far out of the skin along the surface normal [m].
  double bead_radius_m = 0.0015;
  // Beads farther than this from the similarity-aligned surface are not
  // attached, nor those whose nearest point of it is on the mesh's outer
  // border (e.g. throat beads below a face-only mesh) [m].
  double max_attachment_m = 0.008;
  // Robust loss scale of the bead residuals [m].
  double huber_m = 0.003;
  int icp_iterations = 15;  // closest-point rounds of the similarity fit
  // The deformation: per-vertex offsets d minimising
  //   sum_beads |attached point - bead|^2 / sigma_bead^2
  //   + smoothness sum_v |d_v - mean of d over v's neighbours|^2 / sigma_bead^2
  //   + stiffness sum_v |d_v|^2 / sigma_bead^2,
  // i.e. a smooth (membrane on the offsets, so the generic mesh's detail is
  // kept) deformation that dies away from the beads.
  double smoothness = 0.5;
  double stiffness = 0.001;
  int attachment_rounds = 5;  // re-attach the beads to the deformed surface
  // Midpoint subdivisions of the generic mesh before the deformation (each
  // multiplies the triangles by 4): more freedom near each bead at the same
  // smoothness. The fitted mesh is the subdivided one.
  int subdivisions = 1;
  void Check() const;
};

// A bead's place on the mesh: a point of a triangle, and the bead one
// radius out along the triangle's normal.
struct BeadAttachment {
  int triangle = -1;  // -1: not attached
  Eigen::Vector3d barycentric = Eigen::Vector3d::Zero();
};

struct MeshFit {
  TriangleMesh mesh;  // the fitted mesh in the beads' frame [m]
  // The similarity from the generic mesh: x = scale * rotation * x_mesh + translation.
  double scale = 1.0;
  Eigen::Matrix3d rotation = Eigen::Matrix3d::Identity();
  Eigen::Vector3d translation = Eigen::Vector3d::Zero();
  std::vector<BeadAttachment> attachments;  // per bead
  std::vector<double> residual_m;           // per bead after deformation (NaN: unattached or not given)
  std::vector<double> similarity_residual_m;  // per bead, similarity only (the baseline)
  // Smoothness of the deformation: max over vertices of
  // |d_v - mean of neighbours' d| [m], and the largest offset [m].
  double max_laplacian_m = 0.0;
  double max_offset_m = 0.0;
};

// Fits a generic face mesh to beads (one frame, in a head frame whose axes
// are those of the generic mesh: x to the speaker's left, y up, z out of the
// face, as in MediaPipe's and CANDIDE-3's models), with Ceres:
//   1. an initial similarity from the bounding boxes (x and y centres and
//      widths, the front-most points in z), refined by closest-point
//      iterations: scale, rotation, translation under a Huber loss, the
//      beads matched to the surface one radius out along its normal;
//   2. beads within max_attachment_m are attached to their nearest triangle,
//      unless that nearest point is on the mesh's outer border (the bead is
//      beyond the mesh);
//   3. the regularised deformation above (Huber on the beads), then the
//      beads re-attached to the deformed surface, attachment_rounds times.
// `beads` may hold NaN for beads not seen. Errors: a mesh that fails
// TriangleMesh::Check, fewer than 4 beads given or attached.
MeshFit FitMeshToBeads(const TriangleMesh& generic, const std::vector<Eigen::Vector3d>& beads,
                       const MeshFitOptions& options);

// The fitted mesh of another frame with the same attachments: the offsets
// from fit.mesh minimising the same objective without the robust loss (a
// linear least-squares problem, solved by sparse Cholesky), for bead
// displacements `displacement` (per bead; NaN or unattached beads ignored).
// Returns the vertex offsets (V x 3). Also serves to carry the articulatory
// model's loadings onto the mesh.
class MeshDeformer {
 public:
  MeshDeformer(const MeshFit& fit, const MeshFitOptions& options);
  Eigen::MatrixXd Offsets(const std::vector<Eigen::Vector3d>& displacement) const;
  // Per-bead residual |attached point of (mesh + offsets) - target| [m] for
  // targets (NaN for unattached beads or NaN targets).
  std::vector<double> Residuals(const Eigen::MatrixXd& offsets, const std::vector<Eigen::Vector3d>& target) const;

 private:
  struct Impl;
  std::shared_ptr<const Impl> impl_;
};

// The rigid transform from a frame of beads to the axes of the session's
// gluing chart (BeadSpec::nominal_m, x left, y up, z out of the face): the
// similarity fit of the beads onto the chart, without its scale, so that
// distances stay the beads'. nullopt if fewer than 3 beads have both.
std::optional<Rigid3d> ChartFromBeads(const std::vector<Eigen::Vector3d>& beads,
                                      const std::vector<std::optional<std::array<double, 3>>>& nominal_m);

// A mesh fit moved by a rigid transform (e.g. from the chart's axes back to
// the head frame): vertices and similarity; attachments are unchanged.
MeshFit TransformMeshFit(const MeshFit& fit, const Rigid3d& to_from_fit);

// JSON: {"format": "facework-mesh-fit", "format_version": 1, "scale",
// "rotation": [9, row-major], "translation": [3], "vertices": [3V],
// "triangles": [[a, b, c]...], "beads": [{"id", "triangle" (-1: unattached),
// "barycentric": [3], "residual_mm", "similarity_residual_mm"}...],
// "max_laplacian_mm", "max_offset_mm"}; the bead ids in the fit's order.
// Written atomically; reader errors name the file and the JSON pointer.
void WriteMeshFit(const MeshFit& fit, const std::vector<std::string>& bead_ids, const std::filesystem::path& path);
MeshFit ReadMeshFit(const std::filesystem::path& path, std::vector<std::string>* bead_ids);

// The mesh driven by an articulatory model: mean = the fitted mesh deformed
// to the model's mean beads, loading k = the offsets for bead loading k.
MeshModel MakeMeshModel(const MeshFit& fit, const MeshFitOptions& options, const ArticulatoryModel& model);

}  // namespace facework

#endif  // FACEWORK_FITTING_MESH_FITTING_H_
