#include "samples/renderer.h"

#include <gtest/gtest.h>

#include "samples/camera_rig.h"
#include "samples/virtual_speaker.h"

namespace facework {
namespace {

// Renders the speaker at rest with jaw open through a side camera, so that
// some beads are hidden by the face itself.
struct RenderedView {
  Camera camera;
  FaceScene scene;
  std::vector<BeadView> views;
  cv::Mat image, depth;
};

RenderedView Render(double azimuth_deg, int blur_samples) {
  static const VirtualSpeaker speaker{BeadLayoutOptions{}};
  RenderedView r;
  r.camera.id = "cam";
  r.camera.width = 640;
  r.camera.height = 480;
  r.camera.intrinsics = CameraIntrinsics(1110, 1108, 322, 237, -0.12, 0.08, 2e-4, -3e-4, 0);
  const double a = azimuth_deg * M_PI / 180;
  r.camera.world_from_camera =
      LookAt(Eigen::Vector3d(0.5 * std::sin(a), -0.02, 0.5 * std::cos(a)), Eigen::Vector3d(0, -0.03, 0.01));
  FaceParams p = FaceParams::Zero();
  p[kJawOpen] = 1.2;
  p[kLipRounding] = 0.5;
  r.scene.face = &speaker.face();
  r.scene.bead_radius_m = 0.0015;
  std::vector<Eigen::Vector3d> centres;
  speaker.Pose(p, &r.scene.vertices, &r.scene.normals, &centres);
  r.scene.bead_centres.assign(blur_samples, centres);
  r.scene.bead_albedo.assign(centres.size(), {0.02f, 0.06f, 0.8f});
  const FaceRenderer renderer(r.camera, CameraLook(), 5);
  renderer.Render(r.scene, 9, &r.image, &r.views, &r.depth);
  return r;
}

// Visibility agrees with the z-buffer: a bead reported visible has no skin in
// front of it at its centre, a bead reported hidden has.
TEST(FaceRenderer, VisibilityAgreesWithDepthBuffer) {
  int visible = 0, hidden = 0;
  for (const double azimuth : {0.0, 55.0, -70.0}) {
    const RenderedView r = Render(azimuth, 1);
    const Rigid3d camera_from_world = r.camera.CameraFromWorld();
    for (size_t b = 0; b < r.views.size(); ++b) {
      const Eigen::Vector3d c = camera_from_world * r.scene.bead_centres[0][b];
      const std::optional<Eigen::Vector2d> px = r.camera.Project(r.scene.bead_centres[0][b]);
      ASSERT_TRUE(px);
      if (!r.camera.InImage(*px, 4)) continue;
      const float skin_depth = r.depth.at<float>(static_cast<int>(std::lround(px->y())), static_cast<int>(std::lround(px->x())));
      // The depth of the bead's front surface along the ray through its centre.
      const double front = c.z() - 0.0015 * c.z() / c.norm();
      const float fraction = r.views[b].visible_fraction;
      if (fraction >= 0.9f) {
        ++visible;
        EXPECT_GT(skin_depth, front - 1e-4) << "bead " << b << " at " << azimuth;
      } else if (fraction <= 0.1f) {
        ++hidden;
        EXPECT_LT(skin_depth, c.z()) << "bead " << b << " at " << azimuth;
      }
    }
  }
  EXPECT_GT(visible, 200);
  EXPECT_GT(hidden, 10);
}

// A visible bead is drawn: its pixels turn towards its colour.
TEST(FaceRenderer, BeadsAreDrawnWhereTheyProject) {
  const RenderedView r = Render(0.0, 4);
  int checked = 0;
  for (size_t b = 0; b < r.views.size(); ++b) {
    if (r.views[b].visible_fraction < 0.99f) continue;
    const Eigen::Vector2d px = *r.camera.Project(r.scene.bead_centres[0][b]);
    const cv::Vec3b bgr = r.image.at<cv::Vec3b>(static_cast<int>(std::lround(px.y())), static_cast<int>(std::lround(px.x())));
    EXPECT_GT(bgr[0], bgr[2] + 30) << "bead " << b;  // blue beads on skin
    ++checked;
  }
  EXPECT_GT(checked, 100);
}

TEST(FaceRenderer, DeterministicNoise) {
  const RenderedView a = Render(10.0, 2);
  const RenderedView b = Render(10.0, 2);
  EXPECT_EQ(cv::norm(a.image, b.image, cv::NORM_INF), 0.0);
}

}  // namespace
}  // namespace facework
