#ifndef FACEWORK_SAMPLES_BEAD_LAYOUT_H_
#define FACEWORK_SAMPLES_BEAD_LAYOUT_H_

#include <string>
#include <vector>

#include <Eigen/Core>

#include "capture/session.h"
#include "samples/virtual_face.h"

namespace facework {

// One bead of the virtual speaker, glued to the mesh: attached to a triangle
// at barycentric coordinates, its centre one radius out along the normal.
struct VirtualBead {
  std::string id;      // "b000", ...
  std::string name;    // e.g. "upper_lip_outer_3"
  std::string region;  // one of BeadRegions()
  std::string colour;  // a palette name
  bool rigid = false;  // forehead, nose bridge, temples
  int triangle = -1;
  Eigen::Vector3d barycentric = Eigen::Vector3d::Zero();
  Eigen::Vector3d rest_normal = Eigen::Vector3d::UnitZ();  // head frame
  Eigen::Vector3d rest_centre = Eigen::Vector3d::Zero();   // head frame [m]
};

struct BeadLayoutOptions {
  int num_beads = 125;       // on the deforming lower face, lips and throat
  int num_rigid = 6;         // on forehead, nose bridge and temples (3..12)
  double radius_m = 0.0015;  // 3 mm beads
  // Bead colours; neighbours get different ones. Empty: DefaultPalette().
  std::vector<PaletteColour> palette;
  void Check() const;
};

// Blue, green, yellow and magenta: saturated colours far in hue from skin
// and lips, as used on real faces.
std::vector<PaletteColour> DefaultPalette();

// Places beads along Langer's lines of the lower face: the outer and inner
// lip contours, two perioral rings, oblique lines over the cheeks, arcs on
// the chin, the jaw line and rows on the throat; then the rigid beads. Each
// bead is cast onto the rest mesh along a ray from the front. num_beads is
// shared among the lines in proportion to the default layout of 125.
// Colours are assigned greedily, each bead taking the colour whose nearest
// bead of that colour is farthest away, so that neighbours differ.
std::vector<VirtualBead> PlaceBeads(const VirtualFace& face, const BeadLayoutOptions& options);

// A bead's centre in the head frame on a deformed mesh: the attachment point
// plus radius times the interpolated unit normal. Rigid beads keep their rest
// centre.
Eigen::Vector3d BeadCentre(const VirtualBead& bead, const TriangleMesh& rest_mesh,
                           const std::vector<Eigen::Vector3d>& vertices,
                           const std::vector<Eigen::Vector3d>& normals, double radius_m);

}  // namespace facework

#endif  // FACEWORK_SAMPLES_BEAD_LAYOUT_H_
