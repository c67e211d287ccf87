#ifndef FACEWORK_FITTING_FACE_MESH_H_
#define FACEWORK_FITTING_FACE_MESH_H_

#include <array>
#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

#include <Eigen/Core>

namespace facework {

// A triangle mesh with optional per-vertex texture coordinates. Triangles
// index vertices counter-clockwise as seen from outside the surface.
struct TriangleMesh {
  std::vector<Eigen::Vector3d> vertices;
  std::vector<std::array<int, 3>> triangles;
  std::vector<Eigen::Vector2d> uvs;  // empty, or one per vertex

  int num_vertices() const { return static_cast<int>(vertices.size()); }
  int num_triangles() const { return static_cast<int>(triangles.size()); }

  // Area-weighted unit vertex normals (zero for isolated vertices).
  std::vector<Eigen::Vector3d> VertexNormals() const;
  // Unit normal of a triangle (zero if degenerate).
  Eigen::Vector3d TriangleNormal(int triangle) const;
  // The point at barycentric coordinates (b0, b1, b2) of a triangle.
  Eigen::Vector3d PointAt(int triangle, const Eigen::Vector3d& barycentric) const;
  // Vertex loops of the mesh boundary (edges used by one triangle only).
  std::vector<std::vector<int>> BoundaryLoops() const;
  // Axis-aligned bounds.
  Eigen::Vector3d MinCorner() const;
  Eigen::Vector3d MaxCorner() const;

  // Throws facework::Error when an index is out of range, a coordinate is
  // not finite, or the UV count does not match.
  void Check(const std::string& name_for_errors) const;
};

// Midpoint subdivision: each triangle split into four at its edge midpoints
// (shared edges share their new vertex), UVs interpolated. The surface is
// unchanged (a refinement, not a smoothing); vertex i of the input stays
// vertex i.
TriangleMesh SubdivideMidpoint(const TriangleMesh& mesh);

// Reads a Wavefront OBJ: "v x y z", "vt u v", "f a b c" with a/b, a/b/c and
// a//c forms and negative (relative) indices. Polygons are fan-triangulated.
// When a vertex is used with texture coordinates, its first one is kept.
// Other statements (g, o, s, usemtl, mtllib, vn) are ignored. Errors throw
// facework::Error naming path:line and what was expected.
TriangleMesh ReadObj(const std::filesystem::path& path);
// As ReadObj, from text in memory; name_for_errors stands for the path.
TriangleMesh ParseObj(std::string_view text, const std::string& name_for_errors);

// Writes vertices, UVs if present, and triangles as OBJ (atomically).
void WriteObj(const TriangleMesh& mesh, const std::filesystem::path& path);

}  // namespace facework

#endif  // FACEWORK_FITTING_FACE_MESH_H_
