#include "samples/virtual_face.h"

#include <set>

#include <gtest/gtest.h>

#include "capture/session.h"
#include "core/error.h"
#include "samples/bead_layout.h"
#include "samples/virtual_speaker.h"

namespace facework {
namespace {

const VirtualSpeaker& Speaker() {
  static const VirtualSpeaker speaker{BeadLayoutOptions{}};
  return speaker;
}

int FindBead(const std::string& name) {
  const auto& beads = Speaker().beads();
  for (size_t i = 0; i < beads.size(); ++i) {
    if (beads[i].name == name) return static_cast<int>(i);
  }
  return -1;
}

TEST(VirtualFace, ScaledToARealHead) {
  const TriangleMesh& mesh = Speaker().face().rest_mesh();
  const Eigen::Vector3d lo = mesh.MinCorner(), hi = mesh.MaxCorner();
  EXPECT_NEAR(hi.x() - lo.x(), 0.14, 1e-3);  // 14 cm wide (the collar stands a little wider)
  EXPECT_GT(mesh.num_vertices(), 468);       // face + neck
  int mouth = 0, collar = 0;
  for (const SurfaceMaterial m : Speaker().face().triangle_materials()) {
    mouth += m == SurfaceMaterial::kMouth;
    collar += m == SurfaceMaterial::kCollar;
  }
  EXPECT_GT(mouth, 5);
  EXPECT_GT(collar, 5);
  mesh.Check("virtual face");
}

TEST(BeadLayout, DefaultLayout) {
  const auto& beads = Speaker().beads();
  ASSERT_EQ(beads.size(), 131u);
  int rigid = 0;
  std::set<std::string> ids, regions(BeadRegions().begin(), BeadRegions().end()), used_regions, colours;
  for (const VirtualBead& b : beads) {
    rigid += b.rigid;
    EXPECT_TRUE(ids.insert(b.id).second) << b.id;
    EXPECT_TRUE(regions.count(b.region)) << b.region;
    used_regions.insert(b.region);
    colours.insert(b.colour);
    EXPECT_GE(b.triangle, 0);
    EXPECT_NEAR(b.barycentric.sum(), 1.0, 1e-9);
    EXPECT_GE(b.barycentric.minCoeff(), -1e-9);
    EXPECT_NEAR(b.rest_normal.norm(), 1.0, 1e-9);
    EXPECT_GT(b.rest_normal.z() + 1.0, 0.5) << b.name << " faces backwards";
  }
  EXPECT_EQ(rigid, 6);
  EXPECT_GE(colours.size(), 3u);
  for (const char* r : {"upper_lip", "lower_lip", "lip_corner", "inner_lip", "cheek", "chin", "jaw", "throat",
                        "forehead", "nose", "temple"}) {
    EXPECT_TRUE(used_regions.count(r)) << r;
  }
}

TEST(BeadLayout, NeighboursDifferInColour) {
  const auto& beads = Speaker().beads();
  for (size_t i = 0; i < beads.size(); ++i) {
    size_t nearest = i;
    double best = 1e9;
    for (size_t j = 0; j < beads.size(); ++j) {
      const double d = (beads[j].rest_centre - beads[i].rest_centre).norm();
      if (j != i && d < best) {
        best = d;
        nearest = j;
      }
    }
    EXPECT_NE(beads[i].colour, beads[nearest].colour) << beads[i].name << " and " << beads[nearest].name;
    // 3 mm beads: centres more than a diameter (plus 0.2 mm) apart.
    EXPECT_GT(best, 0.0032) << beads[i].name << " overlaps " << beads[nearest].name;
  }
}

TEST(BeadLayout, Configurable) {
  BeadLayoutOptions options;
  options.num_beads = 60;
  options.num_rigid = 8;
  const std::vector<VirtualBead> beads = PlaceBeads(Speaker().face(), options);
  EXPECT_EQ(beads.size(), 68u);
  options.num_beads = 3;
  EXPECT_THROW(PlaceBeads(Speaker().face(), options), Error);
}

TEST(VirtualFace, ComponentsMoveTheRightBeads) {
  std::vector<Eigen::Vector3d> rest, moved;
  Speaker().Pose(FaceParams::Zero(), nullptr, nullptr, &rest);
  const int chin = FindBead("chin_lower_3");
  const int upper = FindBead("upper_lip_outer_4");
  const int lower = FindBead("lower_lip_outer_4");
  const int corner = FindBead("lip_corner_2");
  const int throat = FindBead("throat_2_3");
  const int forehead = FindBead("forehead_centre");
  ASSERT_TRUE(chin >= 0 && upper >= 0 && lower >= 0 && corner >= 0 && throat >= 0 && forehead >= 0);
  auto move = [&](FaceParam k, double value) {
    FaceParams p = FaceParams::Zero();
    p[k] = value;
    Speaker().Pose(p, nullptr, nullptr, &moved);
  };
  move(kJawOpen, 1.0);  // 5 degrees: the chin drops by about 9 mm
  EXPECT_GT((moved[chin] - rest[chin]).norm(), 0.007);
  EXPECT_LT((moved[chin] - rest[chin]).norm(), 0.011);
  EXPECT_LT(moved[chin].y() - rest[chin].y(), -0.004);
  EXPECT_LT(moved[lower].y() - rest[lower].y(), -0.004);          // the lower lip rides on the jaw
  EXPECT_LT((moved[upper] - rest[upper]).norm(), 2e-4);           // the upper lip does not
  EXPECT_LT((moved[forehead] - rest[forehead]).norm(), 1e-12);    // rigid
  move(kLipRounding, 1.0);
  EXPECT_GT(moved[upper].z() - rest[upper].z(), 0.003);           // protrusion
  EXPECT_LT(std::abs(moved[corner].x()), std::abs(rest[corner].x()) - 0.003);  // corners drawn in
  move(kLowerLip, 1.0);
  EXPECT_GT(moved[lower].y() - rest[lower].y(), 0.002);
  EXPECT_LT((moved[upper] - rest[upper]).norm(), 2e-4);
  move(kUpperLip, 1.0);
  EXPECT_GT(moved[upper].y() - rest[upper].y(), 0.0015);
  move(kThroat, 1.0);
  EXPECT_GT(moved[throat].y() - rest[throat].y(), 0.003);
  EXPECT_LT((moved[chin] - rest[chin]).norm(), 1e-3);
  move(kSmile, 1.0);
  EXPECT_GT(std::abs(moved[corner].x()), std::abs(rest[corner].x()) + 0.002);
}

}  // namespace
}  // namespace facework
