#ifndef FACEWORK_FITTING_CANDIDE_MODEL_H_
#define FACEWORK_FITTING_CANDIDE_MODEL_H_

#include <Eigen/Core>
#include <filesystem>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "fitting/face_mesh.h"

namespace facework {

// One vertex moved by a CANDIDE unit: the vertex index and its displacement
// per unit of the unit's weight, in model units (see CandideModel).
struct CandideDisplacement {
  int vertex = 0;
  Eigen::Vector3d displacement = Eigen::Vector3d::Zero();
};

// An Animation Unit or Shape Unit of CANDIDE: one column of A or S in
// Ahlberg's g = g0 + S s + A a, stored sparsely (vertices it does not list do
// not move).
struct CandideUnit {
  // The first comment line before the unit, without "#", trimmed, with runs
  // of white space collapsed to one space: "AUV11 Jaw drop (AU26/27)",
  // "FAP 3 open_jaw", "Head height". Empty if the file gives none.
  std::string name;
  // The second comment line, if any: for an AU that implements an MPEG-4 FAP,
  // the FAP unit it is expressed in ("MNS", "MW", "IRISD", "ENS", "ES").
  std::string fapu;
  // Distinct vertices, in file order.
  std::vector<CandideDisplacement> displacements;

  int num_vertices() const { return static_cast<int>(displacements.size()); }
  // The displacement of a vertex, zero if the unit does not move it.
  Eigen::Vector3d DisplacementOf(int vertex) const;
};

// Global motion as stored in a .wfm file. The report (Ahlberg 2001, eq. (2)
// and (4)) writes g = R(r) S3(scale) (g0 + S s + A a) + t but gives neither
// the unit nor the order of the three rotation angles, so facework keeps the
// values and does not apply them. A file without the section reads as
// rotation 0, scale 1, translation 0.
struct CandideGlobalMotion {
  Eigen::Vector3d rotation = Eigen::Vector3d::Zero();     // Rx Ry Rz as stored
  Eigen::Vector3d scale = Eigen::Vector3d::Ones();        // Sx Sy Sz
  Eigen::Vector3d translation = Eigen::Vector3d::Zero();  // Tx Ty Tz, model units
};

// The CANDIDE-3 parameterised face (J. Ahlberg, "CANDIDE-3 - an updated
// parameterised face", LiTH-ISY-R-2326, 2001): a base mesh g0 deformed by
// Shape Units (the person: head height, eye separation, ...) and Animation
// Units (the expression: jaw drop, lip stretcher, MPEG-4 FAPs, ...):
//   g = g0 + sum_i s_i S_i + sum_j a_j A_j                      (eq. (1))
//
// Coordinates are CANDIDE's normalised model units, not millimetres: in
// CANDIDE-3.1.6 the face spans y from -0.852 (chin) to 1.061 (top of head),
// x from -0.61 to 0.61, z from -0.371 to 0.21 (nose tip). The frame is
// MPEG-4's face frame: x towards the face's own left (the left eyeball is at
// x = +0.348), y up, z out of the face towards the viewer. Fitting finds the
// scale to millimetres.
//
// Triangles are kept as the file lists them. CANDIDE-3.1.6 does not orient
// them consistently (148 of its 184 triangles face -z, the others +z), so the
// TriangleMesh winding convention does not hold for it, and 9 of its 113
// vertices belong to no triangle.
struct CandideModel {
  // The base shape g0, and per-vertex texture coordinates if the file's
  // TEXTURE section gives any (vertices it does not list get (0, 0)).
  TriangleMesh mesh;
  // The Animation Units (columns of A) and Shape Units (columns of S), in
  // file order: parameter j weights unit j.
  std::vector<CandideUnit> animation_units;
  std::vector<CandideUnit> shape_units;
  // Parameter values stored in the file, one per unit (zero where the file
  // gives none; CANDIDE-3.1.6 stores none).
  Eigen::VectorXd animation_parameters;
  Eigen::VectorXd shape_parameters;
  // The TEXTURE section's image file name, as written; empty if none.
  std::string texture_file;
  CandideGlobalMotion global_motion;

  int num_animation_units() const { return static_cast<int>(animation_units.size()); }
  int num_shape_units() const { return static_cast<int>(shape_units.size()); }

  // The index of the first unit whose name equals query, or begins with query
  // followed by a space: "AUV11" and "AUV11 Jaw drop (AU26/27)" both find the
  // jaw drop, "FAP 3" finds "FAP 3 open_jaw", "AUV1" finds nothing in
  // CANDIDE-3. std::nullopt if there is none.
  std::optional<int> FindAnimationUnit(std::string_view query) const;
  std::optional<int> FindShapeUnit(std::string_view query) const;

  // The deformed vertices g = g0 + sum_i s_i S_i + sum_j a_j A_j (eq. (1)),
  // in model units, one per mesh vertex. Each parameter vector has one weight
  // per unit, or is empty for all zeros; any other size is a caller's bug and
  // throws facework::InternalError.
  std::vector<Eigen::Vector3d> Deform(const Eigen::VectorXd& shape_weights,
                                      const Eigen::VectorXd& animation_weights) const;
  // As Deform, returned as a copy of the mesh with the deformed vertices.
  TriangleMesh DeformedMesh(const Eigen::VectorXd& shape_weights, const Eigen::VectorXd& animation_weights) const;

  // Throws facework::Error naming name_for_errors when the mesh fails its
  // Check, a unit names a vertex out of range or twice, a displacement is
  // not finite, or a parameter vector's size differs from its unit count.
  void Check(const std::string& name_for_errors) const;
};

// Reads a CANDIDE .wfm file (Ahlberg 2001, Appendix D), as written for
// CANDIDE-1, -2 and -3. Sections start with a comment line naming them and
// come in this order, each at most once:
//   # VERTEX LIST:           n, then n lines "x y z"                 (required)
//   # FACE LIST:             n, then n lines "v0 v1 v2" (0-based)    (required)
//   # ANIMATION UNITS LIST:  n, then n units
//   # SHAPE UNITS LIST:      n, then n units
//   # ANIMATION PARAMETERS:  n, then n lines "unit value"
//   # SHAPE PARAMETERS:      n, then n lines "unit value"
//   # TEXTURE:               n, then n lines "vertex u v", then the image
//                            file name if n > 0
//   # GLOBAL MOTION:         3 lines "x y z": rotation, scale, translation
//   # END OF FILE            (the rest of the file is ignored)
// A unit is one or two comment lines (its name, then for a FAP its FAP unit),
// a count k, and k lines "vertex dx dy dz". Other comment lines and blank
// lines may appear between the counted blocks, not inside them. Header
// names are matched without regard to case or surrounding blanks. Comment
// bytes that are not UTF-8 are taken as Latin-1 (CANDIDE's native encoding)
// and converted; CR LF line ends are accepted.
//
// Errors throw facework::Error "path:line: ..." naming what was expected: a
// count that is not an integer >= 0, a block that ends (at a comment, a
// section header or the end of the file) before its count, a line with the
// wrong number of fields or a field that is not a finite number or an
// integer, a vertex index out of range, a vertex listed twice in one unit, a
// section out of order or repeated, and a file without a vertex list, face
// list or any vertex.
CandideModel ReadCandideWfm(const std::filesystem::path& path);
// As ReadCandideWfm, from text in memory; name_for_errors stands for the path.
CandideModel ParseCandideWfm(std::string_view text, const std::string& name_for_errors);

}  // namespace facework

#endif  // FACEWORK_FITTING_CANDIDE_MODEL_H_
