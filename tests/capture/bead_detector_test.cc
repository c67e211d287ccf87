#include "capture/bead_detector.h"

#include <gtest/gtest.h>

#include "core/error.h"
#include "samples/bead_layout.h"
#include "samples/camera_rig.h"
#include "samples/renderer.h"
#include "samples/virtual_speaker.h"

namespace facework {
namespace {

struct Frame {
  cv::Mat image;
  std::vector<Eigen::Vector2d> truth;
  std::vector<float> visible;
  std::vector<int> colour;
};

// A rendered frame of the virtual speaker with its true bead projections.
Frame Render(double azimuth_deg, double jaw, uint64_t seed) {
  static const VirtualSpeaker speaker{BeadLayoutOptions{}};
  Camera camera;
  camera.id = "cam";
  camera.width = 640;
  camera.height = 480;
  camera.intrinsics = CameraIntrinsics(1116, 1114, 321, 238, -0.12, 0.08, 2e-4, -3e-4, 0);
  const double a = azimuth_deg * M_PI / 180;
  camera.world_from_camera = LookAt(Eigen::Vector3d(0.5 * std::sin(a), -0.03, 0.5 * std::cos(a)), Eigen::Vector3d(0, -0.03, 0.01));
  FaceParams p = FaceParams::Zero();
  p[kJawOpen] = jaw;
  FaceScene scene;
  scene.face = &speaker.face();
  std::vector<Eigen::Vector3d> centres;
  speaker.Pose(p, &scene.vertices, &scene.normals, &centres);
  scene.bead_centres = {centres};
  const std::vector<PaletteColour> palette = DefaultPalette();
  Frame f;
  for (const VirtualBead& b : speaker.beads()) {
    for (size_t k = 0; k < palette.size(); ++k) {
      if (palette[k].name != b.colour) continue;
      f.colour.push_back(static_cast<int>(k));
      scene.bead_albedo.push_back(LinearAlbedo(palette[k]));
    }
  }
  std::vector<BeadView> views;
  FaceRenderer(camera, CameraLook::Random(seed), seed).Render(scene, seed, &f.image, &views);
  for (size_t b = 0; b < centres.size(); ++b) {
    f.truth.push_back(*camera.Project(centres[b]));
    f.visible.push_back(views[b].visible_fraction);
  }
  return f;
}

struct Tally {
  int truth = 0, hits = 0, wrong = 0;
  std::vector<double> errors;
};

Tally Score(const Frame& f, const std::vector<BeadDetection>& found) {
  Tally t;
  std::vector<bool> used(found.size(), false);
  for (size_t b = 0; b < f.truth.size(); ++b) {
    const bool counts = f.visible[b] >= 0.5f;
    t.truth += counts;
    for (size_t i = 0; i < found.size(); ++i) {
      if (used[i] || found[i].colour != f.colour[b] || (found[i].centre_px - f.truth[b]).norm() > 2.5) continue;
      used[i] = true;
      if (counts) {
        ++t.hits;
        t.errors.push_back((found[i].centre_px - f.truth[b]).norm());
      }
      break;
    }
  }
  for (size_t i = 0; i < found.size(); ++i) t.wrong += !used[i];
  std::sort(t.errors.begin(), t.errors.end());
  return t;
}

BeadDetector MakeDetector(const Frame& first) {
  BeadColourModel model = BeadColourModel::FromPalette(DefaultPalette());
  model.Learn({first.image}, BeadDetectorOptions().min_chroma);
  return BeadDetector(model, BeadDetectorOptions());
}

TEST(BeadDetector, FindsTheVisibleBeads) {
  for (const double azimuth : {0.0, 40.0}) {
    const Frame f = Render(azimuth, 0.8, 3);
    const BeadDetector detector = MakeDetector(f);
    const std::vector<BeadDetection> found = detector.Detect(f.image);
    const Tally t = Score(f, found);
    EXPECT_GE(t.hits, t.truth * 95 / 100) << azimuth;
    EXPECT_LE(t.wrong, 2) << azimuth;
    ASSERT_FALSE(t.errors.empty());
    EXPECT_LT(t.errors[t.errors.size() / 2], 0.25) << azimuth;
    for (const BeadDetection& d : found) {
      EXPECT_GE(d.confidence, 0.0);
      EXPECT_LE(d.confidence, 1.0);
      EXPECT_GE(d.roundness, BeadDetectorOptions().min_roundness);
    }
  }
}

TEST(BeadDetector, RoiModeFindsWhatTheFullFrameFinds) {
  const Frame f = Render(10.0, 0.5, 4);
  const BeadDetector detector = MakeDetector(f);
  const std::vector<BeadDetection> full = detector.Detect(f.image);
  std::vector<cv::Rect> windows;
  for (const BeadDetection& d : full) {
    windows.emplace_back(static_cast<int>(d.centre_px.x()) - 12, static_cast<int>(d.centre_px.y()) - 12, 25, 25);
  }
  const std::vector<BeadDetection> roi = detector.DetectInRois(f.image, windows);
  ASSERT_EQ(roi.size(), full.size());
  for (const BeadDetection& d : full) {
    double best = 1e9;
    for (const BeadDetection& e : roi) best = std::min(best, (e.centre_px - d.centre_px).norm());
    EXPECT_LT(best, 1e-9);
  }
  EXPECT_TRUE(detector.DetectInRois(f.image, {}).empty());
  EXPECT_TRUE(detector.DetectInRois(f.image, {cv::Rect(-50, -50, 10, 10)}).empty());
}

TEST(BeadColourModel, LearnsEachCamerasHues) {
  const Frame f = Render(0.0, 0.3, 5);
  BeadColourModel model = BeadColourModel::FromPalette(DefaultPalette());
  const std::vector<double> nominal = model.hue_deg;
  model.Learn({f.image}, 70);
  ASSERT_EQ(model.hue_deg.size(), nominal.size());
  for (size_t k = 0; k < nominal.size(); ++k) {
    const double d = std::fmod(std::abs(model.hue_deg[k] - nominal[k]), 360.0);
    EXPECT_LT(std::min(d, 360 - d), 25.0) << model.names[k];
  }
  EXPECT_EQ(model.Classify(model.hue_deg[0]), 0);
  EXPECT_EQ(model.Classify(model.skin_hue_deg), -1);
  EXPECT_NEAR(HueDegrees(0, 0, 255), 0.0, 1e-9);    // red
  EXPECT_NEAR(HueDegrees(0, 255, 0), 120.0, 1e-9);  // green
  EXPECT_NEAR(HueDegrees(255, 0, 0), 240.0, 1e-9);  // blue
}

TEST(BeadDetector, InvalidInput) {
  BeadDetectorOptions o;
  o.min_area_px = 50;
  o.max_area_px = 10;
  EXPECT_THROW(BeadDetector(BeadColourModel::FromPalette(DefaultPalette()), o), Error);
  EXPECT_THROW(BeadDetector(BeadColourModel(), BeadDetectorOptions()), Error);
}

}  // namespace
}  // namespace facework
