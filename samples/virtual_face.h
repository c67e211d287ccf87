#ifndef FACEWORK_SAMPLES_VIRTUAL_FACE_H_
#define FACEWORK_SAMPLES_VIRTUAL_FACE_H_

#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include <Eigen/Core>

#include "fitting/face_mesh.h"
#include "samples/face_params.h"

namespace facework {

// How much a mesh vertex follows each deformation field, fixed at rest.
struct SkinWeights {
  double jaw = 0.0;        // follows the mandible (0..1)
  double rounding = 0.0;   // lip rounding/protrusion field
  double upper_lip = 0.0;  // upper-lip raise field
  double lower_lip = 0.0;  // lower-lip field
  double throat = 0.0;     // larynx/hyoid field
  double smile = 0.0;      // smile field
};

// What a triangle is made of, for rendering and for bead placement.
enum class SurfaceMaterial : uint8_t {
  kSkin,    // face and neck skin
  kMouth,   // the triangles that bridge the lips: the mouth opening
  kCollar,  // a coloured collar at the bottom of the neck (a distractor)
};

// The virtual speaker's face: MediaPipe's canonical face mesh scaled to a
// 14 cm wide head, extended with a neck (for the throat beads), in the head
// frame (metres; x to the speaker's left, y up, z out of the face; origin on
// the mid-sagittal plane near the nose base).
//
// Each speech component is a smooth deformation field over the rest mesh,
// with skin weights that fall off smoothly away from where it acts:
//   jaw_open     rotation of the jaw-weighted skin about the condyle axis
//                (x axis through y = 0, z = -5 cm): 5 degrees per unit,
//                about 9 mm of chin travel;
//   jaw_advance  forward translation of the jaw-weighted skin, 2 mm per unit;
//   lip_rounding corners drawn 5 mm towards the midline and lips pushed
//                5 mm forward per unit (negative: spreading);
//   upper_lip    upper-lip raise, 3 mm per unit;
//   lower_lip    lower-lip raise and retraction relative to the jaw, 4 mm;
//   throat       larynx/hyoid skin raised 7 mm per unit;
//   smile        corners out, up and back, 4/3/1.5 mm per unit.
// The soft-tissue fields are applied at rest, then the jaw moves the result,
// so the lower lip rides on the jaw as it does in a real face. The jaw weight
// is sharp across the lips (the upper lip does not follow the jaw) and blends
// over a band that widens towards the cheeks.
class VirtualFace {
 public:
  // From the canonical mesh vendored in samples/data/ (embedded in the binary).
  static VirtualFace Create();
  // From an OBJ laid out like MediaPipe's canonical face model (frontal, y up,
  // about 15 units wide). Throws facework::Error on a malformed mesh.
  static VirtualFace FromObj(std::string_view obj_text, const std::string& name);

  // The rest mesh in the head frame [m]; vertices after the face's own are
  // the neck's.
  const TriangleMesh& rest_mesh() const { return mesh_; }
  const std::vector<SkinWeights>& vertex_weights() const { return weights_; }
  const std::vector<SurfaceMaterial>& triangle_materials() const { return materials_; }
  // 0 for skin, 1 for the lip vermilion, per vertex (for the renderer).
  const std::vector<double>& vertex_lip_redness() const { return lip_redness_; }
  int num_face_vertices() const { return num_face_vertices_; }

  // The deformed position of rest vertex v under params p, in the head frame.
  Eigen::Vector3d DeformVertex(int v, const FaceParams& p) const;
  // All vertices, deformed (out is resized).
  void DeformVertices(const FaceParams& p, std::vector<Eigen::Vector3d>* out) const;

  // The first skin triangle hit by a ray in the rest pose (mouth and collar
  // triangles are skipped), or nullopt.
  struct RayHit {
    int triangle = -1;
    Eigen::Vector3d barycentric;
    Eigen::Vector3d point;
    double distance = 0.0;
  };
  std::optional<RayHit> CastRay(const Eigen::Vector3d& origin, const Eigen::Vector3d& direction) const;

  // Height [m] of the line where the lips meet, at lateral position x [m];
  // beyond the corners it continues down towards the jaw angle.
  static double MouthLineY(double x);
  static constexpr double kMouthHalfWidth = 0.021;  // corner x [m]
  static constexpr double kMouthCentreY = -0.0386;  // [m]
  // Height of the upper and lower lip vermilion at the midline [m].
  static constexpr double kUpperLipHeight = 0.0072;
  static constexpr double kLowerLipHeight = 0.0080;
  // Half-height of a lip's vermilion at lateral position x [m], given its
  // midline height; zero beyond the corners.
  static double LipHeightAt(double x, double midline_height);

 private:
  SkinWeights ComputeWeights(const Eigen::Vector3d& rest, bool neck, double neck_depth) const;
  void AddNeck();
  void ClassifyTriangles();

  TriangleMesh mesh_;
  int num_face_vertices_ = 0;
  std::vector<SkinWeights> weights_;
  std::vector<SurfaceMaterial> materials_;
  std::vector<double> lip_redness_;
};

}  // namespace facework

#endif  // FACEWORK_SAMPLES_VIRTUAL_FACE_H_
