#include "fitting/mesh_fitting.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <filesystem>

#include "core/error.h"
#include "core/random.h"
#include "tests/temp_path.h"

namespace fs = std::filesystem;

namespace facework {
namespace {

// A face-like patch: a grid on part of an ellipsoid facing +z (units of the
// generic mesh: decimetres).
TriangleMesh Patch(int n) {
  TriangleMesh m;
  for (int i = 0; i <= n; ++i) {
    for (int j = 0; j <= n; ++j) {
      const double x = -0.7 + 1.4 * j / n, y = -0.9 + 1.8 * i / n;
      m.vertices.emplace_back(x, y, std::sqrt(std::max(0.05, 1.2 - x * x - 0.5 * y * y)));
    }
  }
  for (int i = 0; i < n; ++i) {
    for (int j = 0; j < n; ++j) {
      const int a = i * (n + 1) + j;
      m.triangles.push_back({a, a + 1, a + n + 2});
      m.triangles.push_back({a, a + n + 2, a + n + 1});
    }
  }
  return m;
}

// n beads at the centres of random triangles of a mesh, one radius out.
std::vector<Eigen::Vector3d> BeadsOn(const TriangleMesh& mesh, int n, uint64_t seed, const MeshFitOptions& options) {
  std::vector<Eigen::Vector3d> beads;
  Rng rng(seed);
  for (int b = 0; b < n; ++b) {
    const int tri = static_cast<int>(rng.Uniform() * mesh.num_triangles());
    beads.push_back(mesh.PointAt(tri, Eigen::Vector3d::Constant(1.0 / 3)) +
                    options.bead_radius_m * mesh.TriangleNormal(tri));
  }
  return beads;
}

TEST(MeshFittingTest, ClosestSurfacePoint) {
  TriangleMesh m;
  m.vertices = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}};
  m.triangles = {{0, 1, 2}};
  SurfacePoint p = ClosestSurfacePoint(m, {0.2, 0.3, 0.5});
  EXPECT_NEAR(p.distance, 0.5, 1e-12);
  EXPECT_TRUE(p.point.isApprox(Eigen::Vector3d(0.2, 0.3, 0)));
  EXPECT_TRUE(p.barycentric.isApprox(Eigen::Vector3d(0.5, 0.2, 0.3)));
  p = ClosestSurfacePoint(m, {2, -1, 0});  // nearest to vertex 1
  EXPECT_TRUE(p.point.isApprox(Eigen::Vector3d(1, 0, 0)));
  p = ClosestSurfacePoint(m, {1, 1, 0});  // nearest to the hypotenuse
  EXPECT_TRUE(p.point.isApprox(Eigen::Vector3d(0.5, 0.5, 0)));
}

TEST(MeshFittingTest, MidpointSubdivisionKeepsTheSurface) {
  const TriangleMesh m = Patch(3);
  const TriangleMesh s = SubdivideMidpoint(m);
  EXPECT_EQ(s.num_triangles(), 4 * m.num_triangles());
  // V + E new vertices: a 3 x 3 grid has 16 vertices and 33 edges.
  EXPECT_EQ(s.num_vertices(), 16 + 33);
  for (int i = 0; i < m.num_vertices(); ++i) EXPECT_EQ(s.vertices[i], m.vertices[i]);
  // Same area, same boundary length.
  const auto area = [](const TriangleMesh& x) {
    double a = 0;
    for (const auto& t : x.triangles) {
      a += 0.5 * (x.vertices[t[1]] - x.vertices[t[0]]).cross(x.vertices[t[2]] - x.vertices[t[0]]).norm();
    }
    return a;
  };
  EXPECT_NEAR(area(s), area(m), 1e-12);
  EXPECT_EQ(s.BoundaryLoops().size(), 1u);
  // Every new vertex lies on the surface it came from.
  for (int i = m.num_vertices(); i < s.num_vertices(); ++i) EXPECT_LT(ClosestSurfacePoint(m, s.vertices[i]).distance, 1e-12);
}

TEST(MeshFittingTest, SimilarityAndDeformationReachTheBeads) {
  const TriangleMesh generic = Patch(16);
  // The speaker: the generic patch scaled to metres, moved, with a smooth
  // bump; beads one radius out of its surface.
  const double s = 0.1;
  const Eigen::Vector3d t(0.003, -0.01, 0.02);
  const auto speaker = [&](const Eigen::Vector3d& v) {
    Eigen::Vector3d x = s * v + t;
    x.z() += 0.002 * std::exp(-((v.x() - 0.2) * (v.x() - 0.2) + v.y() * v.y()) / 0.1);
    return x;
  };
  TriangleMesh truth = generic;
  for (Eigen::Vector3d& v : truth.vertices) v = speaker(v);
  const MeshFitOptions options;
  std::vector<Eigen::Vector3d> beads = BeadsOn(truth, 60, 3, options);
  beads.push_back(Eigen::Vector3d::Constant(NAN));  // a bead not seen
  const MeshFit fit = FitMeshToBeads(generic, beads, options);
  EXPECT_NEAR(fit.scale, s, 0.04 * s);  // the bump takes a little of the scale
  double sim = 0, def = 0;
  int n = 0;
  for (size_t b = 0; b + 1 < beads.size(); ++b) {
    ASSERT_GE(fit.attachments[b].triangle, 0) << b;
    sim += fit.similarity_residual_m[b] * fit.similarity_residual_m[b];
    def += fit.residual_m[b] * fit.residual_m[b];
    ++n;
  }
  EXPECT_EQ(fit.attachments.back().triangle, -1);
  EXPECT_TRUE(std::isnan(fit.residual_m.back()));
  // The deformation takes the bump the similarity cannot.
  EXPECT_LT(std::sqrt(def / n), 0.5 * std::sqrt(sim / n));
  EXPECT_LT(std::sqrt(def / n), 0.0005);
  // Smooth: no vertex pulled away from its neighbours by more than a fraction of the edge (~9 mm).
  EXPECT_LT(fit.max_laplacian_m, 0.001);

  // The deformer reproduces the bead displacement of a frame with the same attachments.
  const MeshDeformer deformer(fit, options);
  std::vector<Eigen::Vector3d> moved = beads, displacement(beads.size(), Eigen::Vector3d::Zero());
  for (size_t b = 0; b + 1 < beads.size(); ++b) {
    displacement[b] = Eigen::Vector3d(0, -0.001, 0.0005);
    moved[b] = beads[b] + displacement[b];
  }
  displacement.back() = Eigen::Vector3d::Constant(NAN);
  const Eigen::MatrixXd offsets = deformer.Offsets(displacement);
  // Uniform motion of every bead moves the mesh (nearly) uniformly.
  EXPECT_NEAR(offsets.col(1).mean(), -0.001, 0.0002);
  const std::vector<double> before = deformer.Residuals(Eigen::MatrixXd::Zero(offsets.rows(), 3), moved);
  const std::vector<double> after = deformer.Residuals(offsets, moved);
  double rb = 0, ra = 0;
  for (size_t b = 0; b + 1 < beads.size(); ++b) rb += before[b], ra += after[b];
  EXPECT_LT(ra, 0.5 * rb);

  // Round trip through the file, in another frame.
  const Rigid3d motion(Eigen::Quaterniond(Eigen::AngleAxisd(0.3, Eigen::Vector3d::UnitY())), Eigen::Vector3d(1, 2, 3));
  const MeshFit moved_fit = TransformMeshFit(fit, motion);
  EXPECT_TRUE(moved_fit.mesh.vertices[5].isApprox(motion * fit.mesh.vertices[5]));
  std::vector<std::string> ids;
  for (size_t b = 0; b < beads.size(); ++b) ids.push_back("b" + std::to_string(b));
  const fs::path path = TempPath("mesh_fit_roundtrip.json");
  WriteMeshFit(moved_fit, ids, path);
  std::vector<std::string> back_ids;
  const MeshFit back = ReadMeshFit(path, &back_ids);
  EXPECT_EQ(back_ids, ids);
  EXPECT_EQ(back.mesh.vertices, moved_fit.mesh.vertices);
  EXPECT_EQ(back.attachments[7].triangle, fit.attachments[7].triangle);
  EXPECT_TRUE(back.rotation.isApprox(moved_fit.rotation));
  EXPECT_TRUE(std::isnan(back.residual_m.back()));
}

// Beads beyond the mesh's outer border (throat beads below a face-only mesh)
// within max_attachment_m of it are not attached, whether their nearest point
// is a border vertex or the middle of a border edge: attached there they
// would drag the edge out into a fold. A bead just inside the border, and one
// over a hole in the mesh (the mouth opening: an inner border), are attached.
TEST(MeshFittingTest, BeadsBeyondTheOuterBorderAreNotAttached) {
  TriangleMesh generic = Patch(12);
  // A hole: the two triangles of cell (row 6, column 6).
  generic.triangles.erase(generic.triangles.begin() + 2 * (6 * 12 + 6), generic.triangles.begin() + 2 * (6 * 12 + 7));
  TriangleMesh truth = generic;
  for (Eigen::Vector3d& v : truth.vertices) v *= 0.1;
  const MeshFitOptions options;
  std::vector<Eigen::Vector3d> beads = BeadsOn(truth, 40, 5, options);
  const size_t beyond = beads.size();
  // 3 mm below the lower border: under vertex 6 of row 0, and under the
  // middle of the edge from vertex 3 to 4.
  beads.push_back(truth.vertices[6] + Eigen::Vector3d(0, -0.003, 0));
  beads.push_back(0.5 * (truth.vertices[3] + truth.vertices[4]) + Eigen::Vector3d(0, -0.003, 0));
  // 3 mm inside the border (triangle 16 is cell (0, 8)'s first).
  beads.push_back(truth.PointAt(16, Eigen::Vector3d(0.4, 0.4, 0.2)) + options.bead_radius_m * truth.TriangleNormal(16));
  // 1 mm into the hole from the middle of its lower edge, as a bead at the lips' edge.
  const int h = 6 * 13 + 6;  // the hole's lower-left corner
  beads.push_back(0.5 * (truth.vertices[h] + truth.vertices[h + 1]) + Eigen::Vector3d(0, 0.001, 0) +
                  options.bead_radius_m * Eigen::Vector3d::UnitZ());
  const MeshFit fit = FitMeshToBeads(generic, beads, options);
  EXPECT_EQ(fit.attachments[beyond].triangle, -1);
  EXPECT_EQ(fit.attachments[beyond + 1].triangle, -1);
  EXPECT_TRUE(std::isnan(fit.residual_m[beyond]));
  for (size_t b = 0; b < beads.size(); ++b) {
    if (b != beyond && b != beyond + 1) {
      EXPECT_GE(fit.attachments[b].triangle, 0) << "bead " << b;
    }
  }
  EXPECT_LT(fit.max_laplacian_m, 0.001);
}

TEST(MeshFittingTest, BadInput) {
  const TriangleMesh generic = Patch(4);
  EXPECT_THROW(FitMeshToBeads(generic, {{0, 0, 0}, {0, 0, 0.1}}, MeshFitOptions{}), Error);  // too few beads
  MeshFitOptions o;
  o.stiffness = 0;
  EXPECT_THROW(o.Check(), Error);
  // Beads nowhere near the surface are not attached: an error.
  std::vector<Eigen::Vector3d> far;
  for (int b = 0; b < 10; ++b) far.emplace_back(0.1 * b, 0, 0);
  EXPECT_THROW(FitMeshToBeads(generic, far, MeshFitOptions{}), Error);
}

}  // namespace
}  // namespace facework
