#include "capture/bead_detector.h"

#include <gtest/gtest.h>

#include <cmath>

#include <random>

#include "capture/bead_tracker.h"
#include "core/error.h"
#include "core/parallel.h"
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
  camera.world_from_camera =
      LookAt(Eigen::Vector3d(0.5 * std::sin(a), -0.03, 0.5 * std::cos(a)), Eigen::Vector3d(0, -0.03, 0.01));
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

BeadDetector MakeDetector(const Frame& first, const BeadDetectorOptions& options = BeadDetectorOptions()) {
  BeadColourModel model = BeadColourModel::FromPalette(DefaultPalette());
  model.Learn({first.image}, options.min_chroma);
  return BeadDetector(model, options);
}

// The detector's options without and with the disc fit of touching blobs.
std::vector<BeadDetectorOptions> WithoutAndWithFit() {
  BeadDetectorOptions fit;
  fit.fit_touching = true;
  return {BeadDetectorOptions(), fit};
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

// Exposure and white balance differ between cameras and sessions: the
// colour model learnt from the camera's own frames keeps the detector's
// recall and precision through a darker or brighter exposure (with
// clipping) and a white balance a few hundred kelvin off either way.
TEST(BeadDetector, RobustToExposureAndWhiteBalance) {
  const Frame f = Render(15.0, 0.6, 8);
  struct Look {
    const char* name;
    double b, g, r;  // gains per channel
  };
  for (const Look& look : {Look{"under-exposed", 0.6, 0.6, 0.6}, Look{"over-exposed", 1.3, 1.3, 1.3},
                           Look{"warm", 0.8, 1.0, 1.2}, Look{"cool", 1.25, 1.0, 0.8}}) {
    SCOPED_TRACE(look.name);
    Frame shifted = f;
    std::vector<cv::Mat> channels;
    cv::split(f.image, channels);
    const double gains[3] = {look.b, look.g, look.r};
    for (int c = 0; c < 3; ++c) channels[c].convertTo(channels[c], CV_8U, gains[c]);
    cv::merge(channels, shifted.image);
    const BeadDetector detector = MakeDetector(shifted);
    const Tally t = Score(shifted, detector.Detect(shifted.image));
    EXPECT_GE(t.hits, t.truth * 95 / 100);
    EXPECT_LE(t.wrong, 2);
    ASSERT_FALSE(t.errors.empty());
    EXPECT_LT(t.errors[t.errors.size() / 2], 0.3);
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

TEST(TrackedRoiHalfSize, FromTheBeadsExtentAndItsPredictionError) {
  RoiWindowOptions options;
  options.margin_px = 6.0;
  options.min_slack_px = 1.5;
  options.slack_factor = 3.0;
  const double disc = M_PI * 3.0 * 3.0;  // a disc of radius 3 px: extent 4 px
  EXPECT_EQ(TrackedRoiHalfSize(disc, 1.0, 0.1, 5.0, options), 6);   // 4 + 1.5
  EXPECT_EQ(TrackedRoiHalfSize(disc, 1.0, 1.0, 5.0, options), 7);   // 4 + 3
  EXPECT_EQ(TrackedRoiHalfSize(disc, 1.0, 10.0, 5.0, options), 9);  // the slack stops at the gate
  // An ellipse of the same area and roundness 0.5: major semi-axis 3 sqrt(2).
  EXPECT_EQ(TrackedRoiHalfSize(disc, 0.5, 0.1, 5.0, options), static_cast<int>(std::ceil(3 * std::sqrt(2.0) + 2.5)));
  // Unknown error or size: the gate and the margin.
  EXPECT_EQ(TrackedRoiHalfSize(disc, 1.0, NAN, 5.0, options), 11);
  EXPECT_EQ(TrackedRoiHalfSize(0.0, 1.0, 0.1, 5.0, options), 11);
  EXPECT_EQ(RoiWindow(Eigen::Vector2d(10.4, 20.6), 5), cv::Rect(5, 16, 11, 11));
  RoiWindowOptions bad;
  bad.min_slack_px = -1;
  EXPECT_THROW(bad.Check(), Error);
}

TEST(BeadDetector, RoiModeInWindowsSizedFromTheBeads) {
  // Windows of TrackedRoiHalfSize around exact predictions hold each blob
  // whole, so they find what the full frame finds, at a fraction of the area
  // of windows sized from the gate.
  const Frame f = Render(-15.0, 0.6, 6);
  const BeadDetector detector = MakeDetector(f);
  const std::vector<BeadDetection> full = detector.Detect(f.image);
  ASSERT_GT(full.size(), 50u);
  std::vector<cv::Rect> windows;
  int64_t area = 0;
  const RoiWindowOptions options;
  for (const BeadDetection& d : full) {
    windows.push_back(RoiWindow(d.centre_px, TrackedRoiHalfSize(d.area_px, d.roundness, 0.0, 5.0, options)));
    area += windows.back().area();
  }
  EXPECT_LT(area, full.size() * 23 * 23 / 2);
  const std::vector<BeadDetection> roi = detector.DetectInRois(f.image, windows);
  ASSERT_EQ(roi.size(), full.size());
  for (const BeadDetection& d : full) {
    const BeadDetection* best = nullptr;
    for (const BeadDetection& e : roi) {
      if (!best || (e.centre_px - d.centre_px).norm() < (best->centre_px - d.centre_px).norm()) best = &e;
    }
    EXPECT_LT((best->centre_px - d.centre_px).norm(), 1e-9);
    EXPECT_EQ(best->colour, d.colour);
    // The seeds' parity after a window's edge can differ from the full
    // frame's: a lone pixel of the bead's rim may then join the blob or only
    // its ring, which weighs it alike (the same centre), not in its area.
    EXPECT_NEAR(best->area_px, d.area_px, 2.0);
  }
}

// A grey image with anti-aliased discs (4 x 4 supersampled) of one colour;
// a disc moving from `from` to `to` over the exposure is a capsule.
cv::Mat DrawDiscs(const std::vector<std::pair<Eigen::Vector2d, Eigen::Vector2d>>& strokes, double radius_px,
                  const cv::Vec3b& bgr, cv::Size size = cv::Size(96, 64)) {
  cv::Mat image(size, CV_8UC3, cv::Scalar(120, 130, 140));
  for (int y = 0; y < size.height; ++y) {
    for (int x = 0; x < size.width; ++x) {
      int inside = 0;
      for (int s = 0; s < 16; ++s) {
        const Eigen::Vector2d p(x + (s % 4 + 0.5) / 4 - 0.5, y + (s / 4 + 0.5) / 4 - 0.5);
        for (const auto& [from, to] : strokes) {
          const Eigen::Vector2d d = to - from;
          const double t = d.squaredNorm() > 0 ? std::clamp((p - from).dot(d) / d.squaredNorm(), 0.0, 1.0) : 0.0;
          if ((p - from - t * d).norm() <= radius_px) {
            ++inside;
            break;
          }
        }
      }
      cv::Vec3b& px = image.at<cv::Vec3b>(y, x);
      for (int c = 0; c < 3; ++c) px[c] = static_cast<uint8_t>((px[c] * (16 - inside) + bgr[c] * inside + 8) / 16);
    }
  }
  return image;
}

const cv::Vec3b kBlue(230, 70, 30);

BeadDetector BlueDetector(BeadDetectorOptions options = BeadDetectorOptions()) {
  return BeadDetector(BeadColourModel::FromPalette(DefaultPalette()), options);
}

// The scan tests every other column, several at a time while they are
// background: a bead moved by an even number of pixels along a row must be
// found exactly as before, moved, whichever of those groups its pixels fall
// in (and another bead earlier in the row shifts the groups too).
TEST(BeadDetector, SameBeadWhereverItFallsInTheScan) {
  const BeadDetector detector = BlueDetector();
  std::vector<BeadDetection> first;
  for (int shift = 0; shift <= 10; shift += 2) {
    for (const bool other : {false, true}) {
      std::vector<std::pair<Eigen::Vector2d, Eigen::Vector2d>> strokes = {
          {Eigen::Vector2d(40.3 + shift, 30.6), Eigen::Vector2d(40.3 + shift, 30.6)}};
      if (other) strokes.push_back({Eigen::Vector2d(9.7, 30.2), Eigen::Vector2d(9.7, 30.2)});
      const std::vector<BeadDetection> found = detector.Detect(DrawDiscs(strokes, 3.2, kBlue));
      ASSERT_EQ(found.size(), other ? 2u : 1u) << "shift " << shift;
      const BeadDetection& d = found.back().centre_px.x() > 25 ? found.back() : found.front();
      if (first.empty()) first.push_back(d);
      EXPECT_NEAR(d.centre_px.x() - shift, first[0].centre_px.x(), 1e-9) << "shift " << shift << " other " << other;
      EXPECT_NEAR(d.centre_px.y(), first[0].centre_px.y(), 1e-9) << "shift " << shift << " other " << other;
      EXPECT_EQ(d.area_px, first[0].area_px) << "shift " << shift << " other " << other;
    }
  }
}

TEST(BeadDetector, ClassifiesPixelsByTheirExactHueBin) {
  const BeadDetector detector = MakeDetector(Render(0.0, 0.3, 5));
  const BeadColourModel& model = detector.model();
  const int min_chroma = BeadDetectorOptions().min_chroma;
  constexpr int kBins = BeadDetector::kHueBins;
  int chromatic = 0;
  for (int b = 0; b < 256; b += 3) {
    for (int g = 0; g < 256; g += 3) {
      for (int r = 0; r < 256; r += 3) {
        const int mx = std::max({b, g, r}), c = mx - std::min({b, g, r});
        int expected = -1;
        if (c >= min_chroma) {
          // floor(kBins / 6 * n / c) by exact integer division.
          const int n = mx == r ? g - b : (mx == g ? b - r : r - g);
          const int start = mx == r ? 0 : (mx == g ? kBins / 3 : 2 * kBins / 3);
          const int q = kBins / 6 * n;
          const int bin = (start + (q >= 0 ? q / c : -((-q + c - 1) / c)) + kBins) % kBins;
          expected = model.Classify((bin + 0.5) * 360.0 / kBins);
          ++chromatic;
        }
        ASSERT_EQ(detector.ClassifyPixel(b, g, r), expected) << b << " " << g << " " << r;
      }
    }
  }
  EXPECT_GT(chromatic, 1000);
}

TEST(BeadDetector, SplitsBeadsThatTouch) {
  const Eigen::Vector2d a(40.3, 30.6), b(48.9, 33.1);  // 8.96 px apart, radius 4.2
  const cv::Mat image = DrawDiscs({{a, a}, {b, b}}, 4.2, kBlue);
  const std::vector<BeadDetection> found = BlueDetector().Detect(image);
  ASSERT_EQ(found.size(), 2u);
  for (const Eigen::Vector2d& truth : {a, b}) {
    double best = 1e9;
    for (const BeadDetection& d : found) best = std::min(best, (d.centre_px - truth).norm());
    EXPECT_LT(best, 0.35);
  }
  // Without the split: one blob between them.
  BeadDetectorOptions no_split;
  no_split.split_roundness = 0.0;
  const std::vector<BeadDetection> merged = BlueDetector(no_split).Detect(image);
  ASSERT_EQ(merged.size(), 1u);
  EXPECT_LT((merged[0].centre_px - 0.5 * (a + b)).norm(), 0.3);
}

TEST(BeadDetector, CentreOfABeadPartlyBehindOneOfAnotherColour) {
  // A blue disc partly behind a nearer green one, anti-aliased (4 x 4
  // supersampled, so the pixels of their shared edge mix the two colours),
  // at sub-pixel offsets: the hidden disc's centre is that of the disc, not
  // of its visible part, which lies away from the green one.
  const cv::Vec3b green(60, 190, 30);
  const double radius = 3.2;
  double worst_fit = 0, worst_centroid = 0;
  for (const double dx : {4.4, 4.9, 5.4}) {
    for (const double phase : {0.0, 0.3, 0.6}) {
      const Eigen::Vector2d hidden(40.2 + phase, 31.7 + 0.5 * phase), front = hidden + Eigen::Vector2d(dx, 0.4);
      cv::Mat image(64, 96, CV_8UC3, cv::Scalar(120, 130, 140));
      for (int y = 0; y < image.rows; ++y) {
        for (int x = 0; x < image.cols; ++x) {
          int sum[3] = {0, 0, 0};
          for (int s = 0; s < 16; ++s) {
            const Eigen::Vector2d p(x + (s % 4 + 0.5) / 4 - 0.5, y + (s / 4 + 0.5) / 4 - 0.5);
            const cv::Vec3b& colour = (p - front).norm() <= radius    ? green
                                      : (p - hidden).norm() <= radius ? kBlue
                                                                      : image.at<cv::Vec3b>(y, x);
            for (int c = 0; c < 3; ++c) sum[c] += colour[c];
          }
          for (int c = 0; c < 3; ++c) image.at<cv::Vec3b>(y, x)[c] = static_cast<uint8_t>((sum[c] + 8) / 16);
        }
      }
      BeadDetectorOptions with;
      with.fit_touching = true;
      for (const bool fit : {true, false}) {
        const std::vector<BeadDetection> found = (fit ? BlueDetector(with) : BlueDetector()).Detect(image);
        ASSERT_EQ(found.size(), 2u) << dx << " " << phase;
        const BeadDetection& blue = found[0].colour == 0 ? found[0] : found[1];
        const BeadDetection& other = found[0].colour == 0 ? found[1] : found[0];
        ASSERT_EQ(blue.colour, 0);
        const double error = (blue.centre_px - hidden).norm();
        (fit ? worst_fit : worst_centroid) = std::max(fit ? worst_fit : worst_centroid, error);
        if (fit) {
          EXPECT_LT(error, 0.3) << dx << " " << phase;
          EXPECT_LT((other.centre_px - front).norm(), 0.3) << dx << " " << phase;
        }
      }
    }
  }
  // The visible part's centroid is off by much more.
  EXPECT_GT(worst_centroid, 2 * worst_fit);
}

TEST(BeadDetector, KeepsAMotionBlurredBeadWhole) {
  const Eigen::Vector2d from(38.2, 30.4), to(47.0, 33.5);  // a streak without a waist
  const std::vector<BeadDetection> found = BlueDetector().Detect(DrawDiscs({{from, to}}, 3.6, kBlue));
  ASSERT_EQ(found.size(), 1u);
  EXPECT_LT(found[0].roundness, BeadDetectorOptions().split_roundness);
  EXPECT_LT((found[0].centre_px - 0.5 * (from + to)).norm(), 0.2);
}

TEST(BeadDetector, CentroidKeepsTheShadedSideOfABead) {
  // The outer pixel of the lower half is in shadow: chroma below the
  // threshold, saturation as high as in the light. The threshold alone cuts
  // it off and moves the centroid up by 0.51 px (0.15 px with the ring).
  const Eigen::Vector2d centre(40.4, 30.3);
  const double radius = 4.0;
  cv::Mat image = DrawDiscs({{centre, centre}}, radius, kBlue);
  for (int y = 0; y < image.rows; ++y) {
    for (int x = 0; x < image.cols; ++x) {
      const Eigen::Vector2d d = Eigen::Vector2d(x, y) - centre;
      if (d.y() <= 0 || d.norm() < radius - 1.0 || d.norm() > radius) continue;
      cv::Vec3b& px = image.at<cv::Vec3b>(y, x);
      px = cv::Vec3b(static_cast<uint8_t>(kBlue[0] * 0.3), static_cast<uint8_t>(kBlue[1] * 0.3),
                     static_cast<uint8_t>(kBlue[2] * 0.3));
    }
  }
  const std::vector<BeadDetection> found = BlueDetector().Detect(image);
  ASSERT_EQ(found.size(), 1u);
  EXPECT_LT((found[0].centre_px - centre).norm(), 0.2);
}

TEST(BeadDetector, LowersTheConfidenceOfTouchingAndElongatedBlobs) {
  // A blue bead alone, a blue bead touching a green one, and a blue bead
  // half hidden (a half disc).
  const Eigen::Vector2d alone(20.0, 30.0), touching(50.0, 30.0), beside(57.5, 30.0), half(80.0, 30.0);
  cv::Mat image = DrawDiscs({{alone, alone}, {touching, touching}, {half, half}}, 4.0, kBlue, cv::Size(110, 64));
  const cv::Mat green = DrawDiscs({{beside, beside}}, 4.0, cv::Vec3b(40, 200, 60), cv::Size(110, 64));
  for (int y = 0; y < image.rows; ++y) {
    for (int x = 0; x < image.cols; ++x) {
      if (x >= 54 && x <= 62) image.at<cv::Vec3b>(y, x) = green.at<cv::Vec3b>(y, x);
      if (x > 80 && std::abs(y - 30) <= 6) image.at<cv::Vec3b>(y, x) = cv::Vec3b(120, 130, 140);
    }
  }
  const std::vector<BeadDetection> found = BlueDetector().Detect(image);
  const auto near = [&](const Eigen::Vector2d& p) {
    for (const BeadDetection& d : found) {
      if ((d.centre_px - p).norm() < 2.5 && d.colour == 0) return d;
    }
    return BeadDetection();
  };
  const BeadDetection a = near(alone), t = near(touching), h = near(half);
  ASSERT_GE(a.colour, 0);
  ASSERT_GE(t.colour, 0);
  ASSERT_GE(h.colour, 0);
  EXPECT_GT(a.confidence, 0.8);
  EXPECT_LT(t.confidence, 0.75);
  EXPECT_LT(h.confidence, 0.5);
}

TEST(BeadDetector, RejectsBlobsCutByTheImageBorder) {
  const Eigen::Vector2d cut(1.0, 30.0), whole(50.0, 30.0);
  const cv::Mat image = DrawDiscs({{cut, cut}, {whole, whole}}, 4.0, kBlue);
  const std::vector<BeadDetection> found = BlueDetector().Detect(image);
  ASSERT_EQ(found.size(), 1u);
  EXPECT_LT((found[0].centre_px - whole).norm(), 0.1);
  BeadDetectorOptions keep;
  keep.reject_border_blobs = false;
  EXPECT_EQ(BlueDetector(keep).Detect(image).size(), 2u);
}

TEST(BeadDetector, DropsFragmentsOfABead) {
  const Eigen::Vector2d centre(40.0, 30.0);
  cv::Mat image = DrawDiscs({{centre, centre}}, 4.2, kBlue);
  // A grey line cuts a piece of about 2 x 4 pixels off the right of the bead.
  for (int y = 20; y <= 40; ++y) image.at<cv::Vec3b>(y, 42) = cv::Vec3b(140, 140, 140);
  for (int y = 28; y <= 31; ++y) {
    for (int x = 43; x <= 44; ++x) image.at<cv::Vec3b>(y, x) = kBlue;
  }
  const std::vector<BeadDetection> found = BlueDetector().Detect(image);
  ASSERT_EQ(found.size(), 1u);
  EXPECT_LT((found[0].centre_px - centre).norm(), 1.0);
  BeadDetectorOptions keep;
  keep.drop_fragments = false;
  EXPECT_EQ(BlueDetector(keep).Detect(image).size(), 2u);
}

TEST(BeadDetector, RoiModeWithOverlappingAndWholeFrameWindows) {
  const Frame f = Render(-20.0, 0.6, 6);
  for (const BeadDetectorOptions& options : WithoutAndWithFit()) {
    SCOPED_TRACE(options.fit_touching ? "with the disc fit" : "without the disc fit");
    const BeadDetector detector = MakeDetector(f, options);
    const std::vector<BeadDetection> full = detector.Detect(f.image);
    ASSERT_GT(full.size(), 50u);
    const auto same = [](const std::vector<BeadDetection>& a, const std::vector<BeadDetection>& b) {
      if (a.size() != b.size()) return false;
      for (const BeadDetection& d : a) {
        bool found = false;
        for (const BeadDetection& e : b) {
          found |= (e.centre_px - d.centre_px).norm() < 1e-9 && e.colour == d.colour && e.area_px == d.area_px;
        }
        if (!found) return false;
      }
      return true;
    };
    EXPECT_TRUE(same(detector.DetectInRois(f.image, {cv::Rect(0, 0, f.image.cols, f.image.rows)}), full));
    EXPECT_TRUE(same(detector.DetectInRois(f.image, {cv::Rect(-10, -10, 1000, 1000)}), full));
    // Many windows, overlapping and adjacent, with odd edges: the union is the
    // whole frame.
    std::vector<cv::Rect> windows;
    std::mt19937 rng(7);
    for (int y = 0; y < f.image.rows; y += 37) {
      for (int x = 0; x < f.image.cols; x += 29) {
        windows.emplace_back(x - static_cast<int>(rng() % 5), y - static_cast<int>(rng() % 5), 33 + rng() % 3, 41);
      }
    }
    EXPECT_TRUE(same(detector.DetectInRois(f.image, windows), full));
  }
}

TEST(BeadDetector, ThreadSafeAndDeterministic) {
  std::vector<Frame> frames;
  for (int i = 0; i < 4; ++i) frames.push_back(Render(-30.0 + 20 * i, 0.2 * i, 10 + i));
  for (const BeadDetectorOptions& options : WithoutAndWithFit()) {
    SCOPED_TRACE(options.fit_touching ? "with the disc fit" : "without the disc fit");
    const BeadDetector detector = MakeDetector(frames[0], options);
    std::vector<std::vector<BeadDetection>> serial;
    for (const Frame& f : frames) serial.push_back(detector.Detect(f.image));
    std::vector<std::vector<BeadDetection>> parallel(16);
    ParallelFor(0, 16, 4, [&](int64_t i) {
      const cv::Mat& image = frames[i % 4].image;
      parallel[i] = i % 2 ? detector.Detect(image) : detector.DetectInRois(image, {cv::Rect(0, 0, 640, 480)});
    });
    for (int i = 0; i < 16; ++i) {
      ASSERT_EQ(parallel[i].size(), serial[i % 4].size()) << i;
      for (size_t k = 0; k < parallel[i].size(); ++k) {
        EXPECT_EQ(parallel[i][k].centre_px, serial[i % 4][k].centre_px) << i;
        EXPECT_EQ(parallel[i][k].colour, serial[i % 4][k].colour) << i;
      }
    }
  }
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
  BeadDetectorOptions saturation;
  saturation.core_saturation = saturation.rim_saturation;
  EXPECT_THROW(BeadDetector(BeadColourModel::FromPalette(DefaultPalette()), saturation), Error);
  BeadDetectorOptions split;
  split.split_valley = 0.0;
  EXPECT_THROW(BeadDetector(BeadColourModel::FromPalette(DefaultPalette()), split), Error);
}

}  // namespace
}  // namespace facework
