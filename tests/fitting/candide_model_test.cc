#include "fitting/candide_model.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <set>
#include <string>

#include "core/atomic_file.h"
#include "core/error.h"

namespace facework {
namespace {

namespace fs = std::filesystem;

// CANDIDE-3.1.6 from ../shared/data/face (not vendored: it has no licence).
fs::path CandideFile() { return fs::path(FACEWORK_SHARED_DATA_DIR) / "face" / "candide3.wfm"; }

#define SKIP_WITHOUT_CANDIDE()                                                                      \
  do {                                                                                              \
    if (!fs::is_regular_file(CandideFile())) {                                                      \
      GTEST_SKIP() << "CANDIDE-3 not found at " << CandideFile()                                    \
                   << " (FACEWORK_SHARED_DATA_DIR); the real-file checks need ../shared/data/face"; \
    }                                                                                               \
  } while (false)

// A small model using every section: 4 vertices, 2 faces, 2 AUs, 1 SU.
// Line numbers matter to the error tests below.
constexpr const char* kSmall =
    "# tiny model\n"             // 1
    "# VERTEX LIST:\n"           // 2
    "4\n"                        // 3
    "0 0 0\n"                    // 4
    "1 0 0\n"                    // 5
    "0 1 0\n"                    // 6
    "1 1 0.5\n"                  // 7
    "\n"                         // 8
    "# FACE LIST:\n"             // 9
    "2\n"                        // 10
    "0 1 2\n"                    // 11
    "1 3 2\n"                    // 12
    "\n"                         // 13
    "# ANIMATION UNITS LIST:\n"  // 14
    "2\n"                        // 15
    "\n"                         // 16
    "# AUV0   Lift\n"            // 17
    "2\n"                        // 18
    "2 0 1 0\n"                  // 19
    "3 0 1 0\n"                  // 20
    "\n"                         // 21
    "# FAP 3 open_jaw\n"         // 22
    "# MNS\n"                    // 23
    "1\n"                        // 24
    "0 0 -1 0.25\n"              // 25
    "\n"                         // 26
    "# SHAPE UNITS LIST:\n"      // 27
    "1\n"                        // 28
    "# Width\n"                  // 29
    "2\n"                        // 30
    "1 0.5 0 0\n"                // 31
    "3 0.5 0 0\n"                // 32
    "# ANIMATION PARAMETERS:\n"  // 33
    "1\n"                        // 34
    "1 0.75\n"                   // 35
    "# SHAPE PARAMETERS:\n"      // 36
    "0\n"                        // 37
    "# TEXTURE:\n"               // 38
    "2\n"                        // 39
    "0 0.1 0.2\n"                // 40
    "3 0.9 0.8\n"                // 41
    "face.png\n"                 // 42
    "# GLOBAL MOTION:\n"         // 43
    "10 20 30\n"                 // 44
    "2 2 2\n"                    // 45
    "0.5 0 -1\n"                 // 46
    "# END OF FILE\n"            // 47
    "anything here is ignored\n";

// Replaces line `number` (1-based) of text.
std::string WithLine(const std::string& text, int number, const std::string& replacement) {
  size_t start = 0;
  for (int i = 1; i < number; ++i) start = text.find('\n', start) + 1;
  const size_t end = text.find('\n', start);
  return text.substr(0, start) + replacement + text.substr(end);
}

// The first `count` lines of text.
std::string FirstLines(const std::string& text, int count) {
  size_t end = 0;
  for (int i = 0; i < count; ++i) end = text.find('\n', end) + 1;
  return text.substr(0, end);
}

// Parses text and expects a facework::Error whose message contains each of
// the given fragments.
void ExpectError(const std::string& text, const std::vector<std::string>& fragments) {
  try {
    ParseCandideWfm(text, "bad.wfm");
    ADD_FAILURE() << "no error for:\n" << text;
  } catch (const Error& e) {
    for (const std::string& fragment : fragments) {
      EXPECT_NE(std::string(e.what()).find(fragment), std::string::npos)
          << "message \"" << e.what() << "\" lacks \"" << fragment << "\"";
    }
  }
}

TEST(ReadCandideWfm, RealFileCounts) {
  SKIP_WITHOUT_CANDIDE();
  const CandideModel model = ReadCandideWfm(CandideFile());
  EXPECT_EQ(model.mesh.num_vertices(), 113);
  EXPECT_EQ(model.mesh.num_triangles(), 184);
  EXPECT_EQ(model.num_animation_units(), 65);
  EXPECT_EQ(model.num_shape_units(), 14);
  for (const auto& t : model.mesh.triangles) {
    for (const int v : t) {
      EXPECT_GE(v, 0);
      EXPECT_LT(v, 113);
    }
  }
  // First and last vertex and face, as written in the file.
  EXPECT_EQ(model.mesh.vertices.front(), Eigen::Vector3d(0.0, 1.061, -0.371));
  EXPECT_EQ(model.mesh.vertices.back(), Eigen::Vector3d(-0.12, -0.265, 0.1));
  EXPECT_EQ(model.mesh.triangles.front(), (std::array<int, 3>{0, 11, 1}));
  EXPECT_EQ(model.mesh.triangles.back(), (std::array<int, 3>{107, 23, 72}));
  // Every displacement line was read: totals counted independently (python).
  int au_entries = 0, su_entries = 0, with_fapu = 0;
  for (const CandideUnit& u : model.animation_units) {
    au_entries += u.num_vertices();
    with_fapu += !u.fapu.empty();
  }
  for (const CandideUnit& u : model.shape_units) su_entries += u.num_vertices();
  EXPECT_EQ(au_entries, 257);
  EXPECT_EQ(su_entries, 241);
  EXPECT_EQ(with_fapu, 46);  // "3.1.3: Added 46 MPEG-4 FAPs"; the 8 eyeball FAPs have none
  // The trailing sections store nothing but the identity motion.
  EXPECT_EQ(model.animation_parameters, Eigen::VectorXd::Zero(65));
  EXPECT_EQ(model.shape_parameters, Eigen::VectorXd::Zero(14));
  EXPECT_TRUE(model.mesh.uvs.empty());
  EXPECT_TRUE(model.texture_file.empty());
  EXPECT_EQ(model.global_motion.rotation, Eigen::Vector3d::Zero());
  EXPECT_EQ(model.global_motion.scale, Eigen::Vector3d::Ones());
  EXPECT_EQ(model.global_motion.translation, Eigen::Vector3d::Zero());
  // The frame documented in the header: y up, z towards the viewer.
  EXPECT_DOUBLE_EQ(model.mesh.MinCorner().y(), -0.852);
  EXPECT_DOUBLE_EQ(model.mesh.MaxCorner().y(), 1.061);
  EXPECT_DOUBLE_EQ(model.mesh.MaxCorner().z(), 0.21);
}

TEST(ReadCandideWfm, RealFileNamedUnits) {
  SKIP_WITHOUT_CANDIDE();
  const CandideModel model = ReadCandideWfm(CandideFile());
  // Vertex counts counted independently from the file with a python script.
  const std::vector<std::pair<std::string, int>> animation = {
      {"AUV0 Upper lip raiser (AU10)", 10}, {"AUV11 Jaw drop (AU26/27)", 12},
      {"AUV2 Lip stretcher (AU20)", 18},    {"FAP 3 open_jaw", 3},
      {"FAP 6 stretch_l_cornerlip", 1},     {"FAP64 bend_nose", 3}};
  for (const auto& [name, count] : animation) {
    const std::optional<int> index = model.FindAnimationUnit(name);
    ASSERT_TRUE(index) << name;
    EXPECT_EQ(model.animation_units[*index].name, name);
    EXPECT_EQ(model.animation_units[*index].num_vertices(), count) << name;
  }
  EXPECT_EQ(model.animation_units.front().name, "AUV0 Upper lip raiser (AU10)");
  EXPECT_EQ(model.animation_units.back().name, "FAP64 bend_nose");
  EXPECT_EQ(model.animation_units.back().fapu, "ENS");
  EXPECT_EQ(model.animation_units[*model.FindAnimationUnit("FAP 6")].fapu, "MW");
  EXPECT_EQ(model.animation_units[*model.FindAnimationUnit("FAP23")].fapu, "");

  const std::vector<std::pair<std::string, int>> shape = {{"Head height", 16},
                                                          {"Eyebrows vertical position", 8},
                                                          {"Eyes vertical position", 36},
                                                          {"Eye separation distance", 36},
                                                          {"Mouth width", 14},
                                                          {"Chin width", 2}};
  for (const auto& [name, count] : shape) {
    const std::optional<int> index = model.FindShapeUnit(name);
    ASSERT_TRUE(index) << name;
    EXPECT_EQ(model.shape_units[*index].num_vertices(), count) << name;
  }
  EXPECT_EQ(model.FindShapeUnit("Chin width"), 13);
  // "Chin width" moves vertex 30 by +0.1 and vertex 63 by -0.1 in x.
  EXPECT_EQ(model.shape_units[13].DisplacementOf(30), Eigen::Vector3d(0.1, 0, 0));
  EXPECT_EQ(model.shape_units[13].DisplacementOf(63), Eigen::Vector3d(-0.1, 0, 0));
  EXPECT_EQ(model.shape_units[13].DisplacementOf(0), Eigen::Vector3d::Zero());
}

TEST(CandideModel, FindUnitByIdentifier) {
  SKIP_WITHOUT_CANDIDE();
  const CandideModel model = ReadCandideWfm(CandideFile());
  EXPECT_EQ(model.FindAnimationUnit("AUV11"), model.FindAnimationUnit("AUV11 Jaw drop (AU26/27)"));
  EXPECT_EQ(model.FindAnimationUnit("AUV11"), 1);  // second in the file
  EXPECT_FALSE(model.FindAnimationUnit("AUV1"));   // not a prefix match on "AUV11"
  EXPECT_FALSE(model.FindAnimationUnit("FAP43"));  // under the file's "FAPs not implemented": no unit
  EXPECT_FALSE(model.FindShapeUnit("AUV11"));
  EXPECT_EQ(model.animation_units[*model.FindAnimationUnit("FAP 3")].name, "FAP 3 open_jaw");
}

TEST(CandideModel, JawDropMovesOnlyChinAndLowerLip) {
  SKIP_WITHOUT_CANDIDE();
  const CandideModel model = ReadCandideWfm(CandideFile());
  const int jaw = *model.FindAnimationUnit("AUV11");
  Eigen::VectorXd a = Eigen::VectorXd::Zero(model.num_animation_units());
  a[jaw] = 0.5;
  const std::vector<Eigen::Vector3d> opened = model.Deform(Eigen::VectorXd(), a);
  ASSERT_EQ(opened.size(), 113u);
  // The jaw drop's vertices, read from the file independently: the chin
  // (9 chin boss, 10 lowest point, 32, 65), the lower lip and lip contact.
  const std::set<int> moved = {8, 9, 10, 32, 40, 65, 83, 84, 85, 86, 88, 89};
  for (int v = 0; v < 113; ++v) {
    if (moved.count(v)) {
      EXPECT_LT(opened[v].y(), model.mesh.vertices[v].y()) << "vertex " << v << " should move down";
      EXPECT_EQ(opened[v].x(), model.mesh.vertices[v].x()) << "vertex " << v;
    } else {
      EXPECT_EQ(opened[v], model.mesh.vertices[v]) << "vertex " << v << " should not move";
    }
  }
  // Exactly half the listed displacement: 9 moves by (0, -0.26, -0.1) / 2.
  EXPECT_NEAR(opened[9].y() - model.mesh.vertices[9].y(), -0.13, 1e-12);
  EXPECT_NEAR(opened[9].z() - model.mesh.vertices[9].z(), -0.05, 1e-12);
  // The lowest vertex of the face is the chin, and it is moved.
  int lowest = 0;
  for (int v = 1; v < 113; ++v) {
    if (model.mesh.vertices[v].y() < model.mesh.vertices[lowest].y()) lowest = v;
  }
  EXPECT_EQ(lowest, 10);
  // Zero weights give the base shape.
  EXPECT_EQ(model.Deform(Eigen::VectorXd::Zero(14), Eigen::VectorXd::Zero(65)), model.mesh.vertices);
}

TEST(ParseCandideWfm, AllSections) {
  const CandideModel model = ParseCandideWfm(kSmall, "small.wfm");
  ASSERT_EQ(model.mesh.num_vertices(), 4);
  EXPECT_EQ(model.mesh.vertices[3], Eigen::Vector3d(1, 1, 0.5));
  ASSERT_EQ(model.mesh.num_triangles(), 2);
  EXPECT_EQ(model.mesh.triangles[1], (std::array<int, 3>{1, 3, 2}));
  ASSERT_EQ(model.num_animation_units(), 2);
  EXPECT_EQ(model.animation_units[0].name, "AUV0 Lift");
  EXPECT_EQ(model.animation_units[0].fapu, "");
  EXPECT_EQ(model.animation_units[1].name, "FAP 3 open_jaw");
  EXPECT_EQ(model.animation_units[1].fapu, "MNS");
  EXPECT_EQ(model.animation_units[1].DisplacementOf(0), Eigen::Vector3d(0, -1, 0.25));
  ASSERT_EQ(model.num_shape_units(), 1);
  EXPECT_EQ(model.shape_units[0].name, "Width");
  EXPECT_EQ(model.animation_parameters, Eigen::Vector2d(0, 0.75));
  EXPECT_EQ(model.shape_parameters, Eigen::VectorXd::Zero(1));
  ASSERT_EQ(model.mesh.uvs.size(), 4u);
  EXPECT_EQ(model.mesh.uvs[0], Eigen::Vector2d(0.1, 0.2));
  EXPECT_EQ(model.mesh.uvs[1], Eigen::Vector2d(0, 0));
  EXPECT_EQ(model.mesh.uvs[3], Eigen::Vector2d(0.9, 0.8));
  EXPECT_EQ(model.texture_file, "face.png");
  EXPECT_EQ(model.global_motion.rotation, Eigen::Vector3d(10, 20, 30));
  EXPECT_EQ(model.global_motion.scale, Eigen::Vector3d(2, 2, 2));
  EXPECT_EQ(model.global_motion.translation, Eigen::Vector3d(0.5, 0, -1));
}

TEST(CandideModel, DeformSumsWeightedUnits) {
  const CandideModel model = ParseCandideWfm(kSmall, "small.wfm");
  // g = g0 + s0 S0 + a0 A0 + a1 A1, worked by hand for every vertex.
  const std::vector<Eigen::Vector3d> g = model.Deform(Eigen::VectorXd::Constant(1, 2.0), Eigen::Vector2d(0.5, -1));
  EXPECT_EQ(g[0], Eigen::Vector3d(0, 1, -0.25));  // -1 * (0, -1, 0.25)
  EXPECT_EQ(g[1], Eigen::Vector3d(2, 0, 0));      // 1 + 2 * 0.5
  EXPECT_EQ(g[2], Eigen::Vector3d(0, 1.5, 0));    // 1 + 0.5 * 1
  EXPECT_EQ(g[3], Eigen::Vector3d(2, 1.5, 0.5));  // both
  const TriangleMesh mesh = model.DeformedMesh(Eigen::VectorXd(), model.animation_parameters);
  EXPECT_EQ(mesh.vertices[0], Eigen::Vector3d(0, -0.75, 0.1875));
  EXPECT_EQ(mesh.triangles, model.mesh.triangles);
  EXPECT_THROW(model.Deform(Eigen::VectorXd::Zero(2), Eigen::VectorXd()), InternalError);
  EXPECT_THROW(model.Deform(Eigen::VectorXd(), Eigen::VectorXd::Zero(3)), InternalError);
}

TEST(ParseCandideWfm, TolerantLayout) {
  // CR LF line ends, tabs, lower-case headers, a comment after a header, a
  // Latin-1 unit name, and no trailing sections.
  const std::string text =
      "#vertex list:\r\n# three points\r\n3\r\n0\t0 0\r\n1 0 0\r\n\r\n0 1 0\r\n"
      "#  Face List:  \r\n1\r\n0 1 2\r\n"
      "# ANIMATION UNITS LIST:\r\n1\r\n# L\xE4ppen\r\n1\r\n2 0 1 0\r\n";
  const CandideModel model = ParseCandideWfm(text, "crlf.wfm");
  EXPECT_EQ(model.mesh.num_vertices(), 3);
  EXPECT_EQ(model.mesh.num_triangles(), 1);
  ASSERT_EQ(model.num_animation_units(), 1);
  EXPECT_EQ(model.animation_units[0].name, "L\xC3\xA4ppen");  // UTF-8
  EXPECT_EQ(model.num_shape_units(), 0);
  EXPECT_EQ(model.animation_parameters.size(), 1);
}

TEST(ParseCandideWfm, InvalidInput) {
  const std::string small = kSmall;
  ExpectError("", {"bad.wfm: no \"# VERTEX LIST:\" section"});
  ExpectError("# just a comment\n", {"no \"# VERTEX LIST:\""});
  ExpectError(FirstLines(small, 8), {"bad.wfm: no \"# FACE LIST:\" section"});
  // Truncated sections: at the end of the file, and before the next header.
  ExpectError(FirstLines(small, 5), {"bad.wfm:5:", "expected 4 vertex lines, got 2 before the end of the file"});
  ExpectError(FirstLines(small, 2), {"bad.wfm:2:", "expected the number of vertices"});
  ExpectError(WithLine(small, 3, "5"), {"bad.wfm:9:", "(line 2): expected 5 vertex lines, got 4", "FACE LIST"});
  ExpectError(WithLine(small, 10, "3"), {"bad.wfm:14:", "expected 3 face lines, got 2"});
  ExpectError(FirstLines(small, 19), {"bad.wfm:19:", "animation unit 0 \"AUV0 Lift\": expected 2 displacement lines"});
  // Too many units declared: the next section's header arrives first.
  ExpectError(WithLine(small, 15, "3"), {"bad.wfm:27:", "expected 3 animation units, got 2", "SHAPE UNITS LIST"});
  // Too few: the left-over unit's count is a stray data line.
  ExpectError(WithLine(small, 15, "1"), {"bad.wfm:24:", "got the data line \"1\""});
  // A unit count too large swallows the next unit's name.
  ExpectError(WithLine(small, 18, "3"), {"bad.wfm:22:", "expected 3 displacement lines, got 2 before \"# FAP 3"});
  // Bad counts.
  ExpectError(WithLine(small, 3, "-4"), {"bad.wfm:3:", "the number of vertices (an integer >= 0), got \"-4\""});
  ExpectError(WithLine(small, 3, "4.0"), {"bad.wfm:3:", "an integer >= 0"});
  ExpectError(WithLine(small, 3, "0"), {"bad.wfm:3:", "at least one vertex"});
  ExpectError(WithLine(small, 3, "99999999999999999999"), {"bad.wfm:3:"});
  ExpectError(WithLine(small, 24, "one"), {"bad.wfm:24:", "number of vertices of animation unit 1 \"FAP 3 open_jaw\""});
  // Bad indices.
  ExpectError(WithLine(small, 12, "1 4 2"),
              {"bad.wfm:12:", "vertex index in face 1 is 4, out of range: expected 0..3"});
  ExpectError(WithLine(small, 11, "0 -1 2"), {"bad.wfm:11:", "out of range"});
  ExpectError(WithLine(small, 20, "7 0 1 0"),
              {"bad.wfm:20:", "vertex index in animation unit 0 \"AUV0 Lift\" is 7, out of range"});
  ExpectError(WithLine(small, 32, "1 0.5 0 0"), {"bad.wfm:32:", "moves vertex 1 twice (first at line 31)"});
  ExpectError(WithLine(small, 35, "2 0.75"), {"bad.wfm:35:", "animation unit index is 2, out of range: expected 0..1"});
  ExpectError(WithLine(small, 41, "4 0.9 0.8"), {"bad.wfm:41:", "vertex index is 4, out of range"});
  // Non-numeric values and wrong field counts.
  ExpectError(WithLine(small, 5, "1 zero 0"), {"bad.wfm:5:", "finite number for y of vertex 1, got \"zero\""});
  ExpectError(WithLine(small, 5, "1 nan 0"), {"bad.wfm:5:", "finite number"});
  ExpectError(WithLine(small, 5, "1 0"), {"bad.wfm:5:", "got 2 fields"});
  ExpectError(WithLine(small, 5, "1 0 0 0"), {"bad.wfm:5:", "got 4 fields"});
  ExpectError(WithLine(small, 11, "0 1.5 2"),
              {"bad.wfm:11:", "expected an integer vertex index in face 0, got \"1.5\""});
  ExpectError(WithLine(small, 25, "0 0 -1"), {"bad.wfm:25:", "\"vertex dx dy dz\""});
  ExpectError(WithLine(small, 45, "2 2 x"), {"bad.wfm:45:", "global scale"});
  ExpectError(FirstLines(small, 41), {"bad.wfm:41:", "texture image file name"});
  ExpectError(FirstLines(small, 45), {"bad.wfm:45:", "expected 3 lines (rotation, scale, translation), got 2"});
  // Section order.
  ExpectError(WithLine(small, 27, "# FACE LIST:"), {"bad.wfm:27:", "second \"# FACE LIST:\" section", "line 9"});
  ExpectError(WithLine(small, 33, "# ANIMATION UNITS LIST:"), {"bad.wfm:33:", "second"});
  ExpectError(WithLine(small, 36, "# SHAPE UNITS LIST:"), {"bad.wfm:36:", "second"});
  ExpectError("# FACE LIST:\n0\n# VERTEX LIST:\n1\n0 0 0\n", {"bad.wfm:1:", "vertex list first"});
  ExpectError(WithLine(small, 2, "stray 1 2 3"), {"bad.wfm:2:", "expected a comment or a section header"});
}

TEST(ReadCandideWfm, InvalidRealFile) {
  SKIP_WITHOUT_CANDIDE();
  const std::string text = ReadFile(CandideFile());
  // Every prefix that ends inside a counted block fails with file:line, and
  // none crashes or hangs.
  int failures = 0, successes = 0;
  size_t end = 0;
  while ((end = text.find('\n', end)) != std::string::npos) {
    ++end;
    try {
      ParseCandideWfm(text.substr(0, end), "cut.wfm");
      ++successes;
    } catch (const Error& e) {
      ++failures;
      EXPECT_EQ(std::string(e.what()).rfind("cut.wfm", 0), 0u) << e.what();
    }
  }
  EXPECT_GT(failures, 1000);
  EXPECT_GT(successes, 0);  // those that end between sections
  // A cut inside the vertex list names the last line.
  try {
    ParseCandideWfm(FirstLines(text, 100), "cut.wfm");
    ADD_FAILURE() << "no error for a cut vertex list";
  } catch (const Error& e) {
    EXPECT_EQ(
        std::string(e.what()),
        "cut.wfm:100: \"# VERTEX LIST:\" (line 38): expected 113 vertex lines, got 61 before the end of the file");
  }
  // A wrong count in the real file names its line.
  const size_t at = text.find("# SHAPE UNITS LIST:\n14\n");
  ASSERT_NE(at, std::string::npos);
  std::string wrong = text;
  wrong.replace(at, 23, "# SHAPE UNITS LIST:\n15\n");
  try {
    ParseCandideWfm(wrong, "candide3.wfm");
    ADD_FAILURE() << "no error for 15 shape units";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("expected 15 shape units, got 14 before \"# ANIMATION PARAMETERS:\""),
              std::string::npos)
        << e.what();
    EXPECT_NE(std::string(e.what()).find("candide3.wfm:1143:"), std::string::npos) << e.what();
  }
  // A vertex index out of range in the jaw drop's first line.
  const std::string first_jaw_line = "40   0.000000   -0.260000   -0.050000";
  const size_t jaw_at = text.find(first_jaw_line);
  ASSERT_NE(jaw_at, std::string::npos);
  std::string bad_index = text;
  bad_index.replace(jaw_at, 2, "113");
  try {
    ParseCandideWfm(bad_index, "candide3.wfm");
    ADD_FAILURE() << "no error for vertex 113";
  } catch (const Error& e) {
    EXPECT_EQ(std::string(e.what()),
              "candide3.wfm:359: vertex index in animation unit 1 \"AUV11 Jaw drop (AU26/27)\" is 113, out of range: "
              "expected 0..112");
  }
  EXPECT_THROW(ReadCandideWfm(CandideFile().string() + ".missing"), Error);
}

}  // namespace
}  // namespace facework
