#include "samples/renderer.h"

#include <cmath>

#include <Eigen/Geometry>
#include <gtest/gtest.h>

#include "capture/board.h"
#include "samples/board_footage.h"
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


// Position [px] of the step edge in a line of linear intensities starting at
// pixel `first` (pixel i spans [i - 0.5, i + 0.5]), by integrating the profile
// between its two plateaus: the first plateau's level covers the line from
// first - 0.5 to the edge.
double EdgeFromProfile(const std::vector<double>& line, int first) {
  const size_t n = line.size();
  const double a = 0.5 * (line[0] + line[1]), b = 0.5 * (line[n - 2] + line[n - 1]);
  double covered = 0.0;
  for (const double value : line) covered += (value - b) / (a - b);
  return first - 0.5 + covered;
}

// Board footage integrates each pixel over its area: an image-aligned edge of
// the board moves with the board by any sub-pixel amount. A regular 3 x 3 grid
// of samples moves it in steps of 1/3 px, up to 1/6 px from the truth; the
// sampling pattern has one sample per 1/16 px column and row, so the error
// stays within 1/32 px plus 8-bit quantisation.
TEST(RenderBoardView, AlignedEdgeMovesSmoothlyWithSubpixelShifts) {
  Camera camera;
  camera.id = "cam";
  camera.width = 640;
  camera.height = 480;
  camera.intrinsics = CameraIntrinsics(1000, 1000, 320, 240, 0, 0, 0, 0, 0);
  camera.world_from_camera = LookAt(Eigen::Vector3d(0, 0, 0.5), Eigen::Vector3d::Zero());
  CameraLook look;
  look.vignetting = 0.0;
  look.read_noise = 0.0;
  look.shot_noise = 0.0;
  const FaceRenderer renderer(camera, look, 3);
  const BoardSpec board = DefaultCalibrationBoard();
  const double px_per_m = 8000.0, s = board.square_size_m;
  const cv::Mat pattern = DrawBoardPattern(board, px_per_m);
  const auto is_black = [&](int i, int j) {
    return pattern.at<uint8_t>(static_cast<int>((j + 0.5) * s * px_per_m), static_cast<int>((i + 0.5) * s * px_per_m)) < 128;
  };
  // A black square on the left column and one on the top row: their outer
  // edges border the white margin.
  const int left_j = is_black(0, 0) ? 0 : 1, top_i = left_j;
  ASSERT_TRUE(is_black(0, left_j) && is_black(top_i, 0));
  // Printed side towards the camera, board x along world x (as MakeBoardPoses).
  const Eigen::Quaterniond facing(Eigen::AngleAxisd(M_PI, Eigen::Vector3d::UnitX()));
  const Eigen::Vector3d half_board(0.5 * board.squares_x * s, 0.5 * board.squares_y * s, 0.0);
  constexpr int kSteps = 24;
  std::vector<double> errors_u, errors_v;
  for (int k = 0; k < kSteps; ++k) {
    const double shift_m = (static_cast<double>(k) / kSteps) * 0.5 / 1000.0;  // k/kSteps px
    const Rigid3d world_from_board(facing, Eigen::Vector3d(shift_m, shift_m, 0) - facing * half_board);
    const auto project = [&](double bx, double by) {
      return *camera.Project(world_from_board * Eigen::Vector3d(bx, by, 0));
    };
    // The true edges, checked to be image-aligned.
    const double u_true = project(0, (left_j + 0.5) * s).x();
    const double v_true = project((top_i + 0.5) * s, 0).y();
    ASSERT_NEAR(project(0, (left_j + 0.1) * s).x(), u_true, 1e-9);
    ASSERT_NEAR(project((top_i + 0.1) * s, 0).y(), v_true, 1e-9);
    cv::Mat bgr;
    int corners = 0;
    RenderBoardView(renderer, board, pattern, px_per_m, world_from_board, 7, &bgr, &corners);
    const auto linear = [&](int x, int y) { return std::pow(bgr.at<cv::Vec3b>(y, x)[1] / 255.0, 2.2); };
    const int u0 = static_cast<int>(std::lround(u_true)) - 6, v0 = static_cast<int>(std::lround(v_true)) - 6;
    const int row = static_cast<int>(std::lround(project(0, (left_j + 0.5) * s).y()));
    const int col = static_cast<int>(std::lround(project((top_i + 0.5) * s, 0).x()));
    std::vector<double> across_u, across_v;
    for (int i = 0; i <= 12; ++i) {
      across_u.push_back(linear(u0 + i, row));
      across_v.push_back(linear(col, v0 + i));
    }
    errors_u.push_back(EdgeFromProfile(across_u, u0) - u_true);
    errors_v.push_back(EdgeFromProfile(across_v, v0) - v_true);
  }
  for (const std::vector<double>* errors : {&errors_u, &errors_v}) {
    double mean = 0.0;
    for (const double e : *errors) mean += e / kSteps;
    EXPECT_LT(std::abs(mean), 0.03);
    for (int k = 0; k < kSteps; ++k) {
      EXPECT_LT(std::abs((*errors)[k] - mean), 0.045) << (errors == &errors_u ? "u" : "v") << " shift " << k << "/" << kSteps;
    }
  }
}

}  // namespace
}  // namespace facework
