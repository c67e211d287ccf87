#include "fitting/face_mesh.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <string>

#include "core/atomic_file.h"
#include "tests/hmm/test_util.h"

namespace facework {
namespace {

namespace fs = std::filesystem;

// Every form the reader takes: comments, ignored statements, CRLF, v/vt,
// v//vn and plain faces, a quad (fanned), negative indices.
constexpr const char* kObj =
    "# a square and a triangle\r\n"
    "mtllib x.mtl\n"
    "o square\n"
    "v 0 0 0\n"
    "v 1 0 0\n"
    "v 1 1 0\n"
    "v 0 1 0\n"
    "vt 0 0\n"
    "vt 1 0\n"
    "vt 1 1\n"
    "vn 0 0 1\n"
    "s off\n"
    "usemtl m\n"
    "f 1/1 2/2/1 3/3 4\n"
    "v 2 0 0.5\n"
    "f -1//1 -4 -3\n";

TEST(FaceMeshObj, ReadsEveryFormAndRoundTrips) {
  const TriangleMesh mesh = ParseObj(kObj, "test.obj");
  ASSERT_EQ(mesh.num_vertices(), 5);
  EXPECT_EQ(mesh.vertices[4], Eigen::Vector3d(2, 0, 0.5));
  // The quad 1 2 3 4 fans into (1 2 3), (1 3 4); the last face is 5 2 3.
  ASSERT_EQ(mesh.num_triangles(), 3);
  EXPECT_EQ(mesh.triangles[0], (std::array<int, 3>{0, 1, 2}));
  EXPECT_EQ(mesh.triangles[1], (std::array<int, 3>{0, 2, 3}));
  EXPECT_EQ(mesh.triangles[2], (std::array<int, 3>{4, 1, 2}));
  // UVs: the first one each vertex was used with; none is zero.
  ASSERT_EQ(mesh.uvs.size(), 5u);
  EXPECT_EQ(mesh.uvs[1], Eigen::Vector2d(1, 0));
  EXPECT_EQ(mesh.uvs[3], Eigen::Vector2d(0, 0));
  mesh.Check("test.obj");
  const fs::path path = TestDir("face_mesh") / "round_trip.obj";
  WriteObj(mesh, path);
  const TriangleMesh back = ReadObj(path);
  EXPECT_EQ(back.vertices, mesh.vertices);
  EXPECT_EQ(back.triangles, mesh.triangles);
  EXPECT_EQ(back.uvs, mesh.uvs);
}

TEST(FaceMeshObj, BadInputNamesTheLine) {
  EXPECT_ERROR_CONTAINS(ParseObj("v 0 0 0\nv 1 0\n", "a.obj"), "a.obj:2: expected 3 finite numbers after \"v\"");
  EXPECT_ERROR_CONTAINS(ParseObj("v 0 0 0\nv 1 0 nan\n", "a.obj"), "a.obj:2: expected 3 finite numbers");
  EXPECT_ERROR_CONTAINS(ParseObj("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 4\n", "a.obj"),
                        "a.obj:4: vertex index 4 out of range (3 vertices so far)");
  EXPECT_ERROR_CONTAINS(ParseObj("v 0 0 0\nv 1 0 0\nf 1 2\n", "a.obj"),
                        "a.obj:3: expected a face of at least 3 vertices, got 2");
  EXPECT_ERROR_CONTAINS(ParseObj("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 x 3\n", "a.obj"),
                        "a.obj:4: expected a vertex index in face element \"x\"");
  EXPECT_ERROR_CONTAINS(ParseObj("v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nf 1/2 2 3\n", "a.obj"),
                        "a.obj:5: texture index 2 out of range");
  EXPECT_ERROR_CONTAINS(ParseObj("# nothing\n", "a.obj"), "a.obj: no vertices (expected an OBJ mesh)");
  EXPECT_ERROR_CONTAINS(ReadObj("/nonexistent/face.obj"), "/nonexistent/face.obj");
}

// The real file beside CANDIDE-3: MediaPipe's canonical face model as Apple
// ModelIO writes it (mtllib, g, usemtl, s, v/vt/vn faces).
TEST(FaceMeshObj, ReadsTheCanonicalFaceModel) {
  const fs::path path = fs::path(FACEWORK_SHARED_DATA_DIR) / "face" / "canonical_face_model.obj";
  if (!fs::is_regular_file(path)) GTEST_SKIP() << path << " not found (FACEWORK_SHARED_DATA_DIR)";
  const TriangleMesh mesh = ReadObj(path);
  EXPECT_EQ(mesh.num_vertices(), 468);
  EXPECT_EQ(mesh.num_triangles(), 898);
  EXPECT_EQ(mesh.uvs.size(), 468u);
  mesh.Check(path.string());
  // A face about 15 cm across in its own units (cm).
  const Eigen::Vector3d extent = mesh.MaxCorner() - mesh.MinCorner();
  EXPECT_GT(extent.x(), 10.0);
  EXPECT_LT(extent.x(), 20.0);
}

}  // namespace
}  // namespace facework
