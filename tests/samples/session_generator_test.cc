#include "samples/session_generator.h"

#include <filesystem>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>

#include <unistd.h>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <opencv2/aruco/charuco.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "bench/alignment.h"
#include "capture/board.h"
#include "capture/calibration_io.h"
#include "capture/rig_calibration.h"
#include "capture/session.h"
#include "core/error.h"
#include "core/atomic_file.h"
#include "core/json_reader.h"
#include "core/trajectory_io.h"
#include "segmentation/textgrid_io.h"
#include "tests/temp_path.h"

namespace facework {
namespace {
namespace fs = std::filesystem;

SessionSynthOptions SmallSession(int threads) {
  SessionSynthOptions o;
  o.num_utterances = 1;
  o.rig.num_cameras = 3;
  o.fps = 30;
  o.exposure_s = 0.004;
  o.board_poses = 12;
  o.codec = "png";
  o.seed = 17;
  o.threads = threads;
  o.utterance.min_words = 1;
  o.utterance.max_words = 2;
  return o;
}

fs::path TempDir(const std::string& name) {
  const fs::path dir = TempPath("synth_" + name);
  fs::remove_all(dir);
  return dir;
}

// One session generated once for the tests that read it.
const fs::path& Generated() {
  static const fs::path dir = [] {
    const fs::path d = TempDir("shared");
    GenerateSession(d, SmallSession(2), NullJob());
    return d;
  }();
  return dir;
}

std::map<std::string, std::string> AllFiles(const fs::path& root) {
  std::map<std::string, std::string> files;
  for (const auto& entry : fs::recursive_directory_iterator(root)) {
    if (entry.is_regular_file()) files[fs::relative(entry.path(), root).string()] = ReadFile(entry.path());
  }
  return files;
}

TEST(GenerateSession, DeterministicForAnyThreadCount) {
  const fs::path other = TempDir("one_thread");
  GenerateSession(other, SmallSession(1), NullJob());
  const auto a = AllFiles(Generated());
  const auto b = AllFiles(other);
  ASSERT_EQ(a.size(), b.size());
  for (const auto& [name, bytes] : a) {
    ASSERT_TRUE(b.count(name)) << name;
    if (name == "session.json") continue;  // holds its own folder name only through "name"
    EXPECT_TRUE(bytes == b.at(name)) << name << " differs";
  }
  // A different seed gives a different session.
  SessionSynthOptions changed = SmallSession(2);
  changed.seed = 18;
  const fs::path third = TempDir("seed18");
  GenerateSession(third, changed, NullJob());
  EXPECT_NE(ReadFile(third / "ground_truth" / "params.ftraj"), a.at("ground_truth/params.ftraj"));
  fs::remove_all(other);
  fs::remove_all(third);
}

TEST(GenerateSession, WritesAValidSessionWithoutGroundTruthInIt) {
  const Session session = LoadSession(Generated());
  EXPECT_EQ(session.cameras.size(), 3u);
  EXPECT_EQ(session.utterances.size(), 1u);
  EXPECT_EQ(session.beads.size(), 131u);
  ASSERT_TRUE(session.audio);
  const std::string text = ReadFile(Generated() / "session.json");
  EXPECT_EQ(text.find("ground_truth"), std::string::npos);
  const TierDocument labels = ReadTextGrid(session.Resolve(session.utterances[0].labels));
  ASSERT_NE(labels.FindIntervalTier("phones"), nullptr);
  EXPECT_EQ(labels.FindIntervalTier("gestural"), nullptr);
  const TierDocument truth = ReadTextGrid(Generated() / "ground_truth" / "gestural" / "utt01.TextGrid");
  ASSERT_NE(truth.FindIntervalTier("gestural"), nullptr);
  EXPECT_EQ(truth.FindIntervalTier("gestural")->Labels(), labels.FindIntervalTier("phones")->Labels());
  EXPECT_TRUE(*truth.FindIntervalTier("acoustic") == [&] {
    IntervalTier t = *labels.FindIntervalTier("phones");
    t.set_name("acoustic");
    return t;
  }());
}

// Ground-truth 3-D beads projected with the ground-truth cameras reproduce
// the ground-truth 2-D positions.
TEST(GenerateSession, ProjectionsMatchCalibrationAndBeads) {
  const fs::path truth = Generated() / "ground_truth";
  const Calibration calibration = ReadCalibration(truth / "calibration.json");
  const Trajectory world = ReadTrajectory(truth / "beads_world.ftraj");
  int checked = 0, visible = 0;
  double worst = 0;
  for (const CameraCalibration& c : calibration.cameras) {
    const Trajectory projections = ReadTrajectory(truth / "projections" / (c.camera.id + ".ftraj"));
    ASSERT_EQ(projections.num_frames(), world.num_frames());
    for (int64_t f = 0; f < world.num_frames(); ++f) {
      for (int b = 0; b < world.num_channels() / 3; ++b) {
        const Eigen::Vector3d x(world.value(f, 3 * b), world.value(f, 3 * b + 1), world.value(f, 3 * b + 2));
        const Eigen::Vector2d px = *c.camera.Project(x);
        worst = std::max(worst, (px - Eigen::Vector2d(projections.value(f, 3 * b), projections.value(f, 3 * b + 1))).norm());
        ++checked;
        visible += projections.value(f, 3 * b + 2) >= 0.5;
      }
    }
  }
  EXPECT_LT(worst, 1e-6);
  EXPECT_GT(checked, 10000);
  EXPECT_GT(visible, checked / 2);
  EXPECT_LT(visible, checked);
}

TEST(GenerateSession, BoardIsDetectable) {
  const Session session = LoadSession(Generated());
  const cv::Ptr<cv::aruco::CharucoBoard> board = CreateCharucoBoard(session.calibration.board);
  const nlohmann::json poses = JsonValue::ParseFile(Generated() / "ground_truth" / "board_poses.json");
  const Calibration calibration = ReadCalibration(Generated() / "ground_truth" / "calibration.json");
  const std::vector<Eigen::Vector3d> corners_in_board = BoardCorners(session.calibration.board);
  int full_views = 0, good_views = 0;
  std::vector<double> errors;
  for (const auto& [camera_id, footage] : session.calibration.footage) {
    const Camera& camera = calibration.Find(camera_id)->camera;
    for (int p = 0; p < footage.num_frames; ++p) {
      const auto& pose = poses["poses"][p];
      const int in_view = pose["corners_in_view"][camera_id].get<int>();
      const cv::Mat image = cv::imread(session.Resolve(footage.ImagePath(p)).string());
      ASSERT_FALSE(image.empty());
      std::vector<int> ids;
      std::vector<std::vector<cv::Point2f>> markers;
      cv::aruco::detectMarkers(image, board->dictionary, markers, ids);
      std::vector<cv::Point2f> corners;
      std::vector<int> corner_ids;
      if (!ids.empty()) cv::aruco::interpolateCornersCharuco(markers, ids, image, board, corners, corner_ids);
      EXPECT_LE(corner_ids.size(), static_cast<size_t>(in_view)) << camera_id << " pose " << p;
      // OpenCV 4.6's interpolateCornersCharuco returns corners half a pixel
      // off (cornerSubPix run from the true corners converges onto them), so
      // refine its output as a calibration would.
      if (!corners.empty()) {
        cv::Mat grey;
        cv::cvtColor(image, grey, cv::COLOR_BGR2GRAY);
        cv::cornerSubPix(grey, corners, cv::Size(4, 4), cv::Size(-1, -1),
                         cv::TermCriteria(cv::TermCriteria::EPS + cv::TermCriteria::COUNT, 50, 1e-3));
      }
      if (in_view == static_cast<int>(corners_in_board.size())) {
        ++full_views;
        good_views += corner_ids.size() >= corners_in_board.size() * 8 / 10;
      }
      // Detected corners sit where the true board projects them.
      const auto& r = pose["world_from_board"]["rotation_wxyz"];
      const auto& t = pose["world_from_board"]["translation_m"];
      const Rigid3d world_from_board(Eigen::Quaterniond(r[0], r[1], r[2], r[3]), Eigen::Vector3d(t[0], t[1], t[2]));
      for (size_t k = 0; k < corner_ids.size(); ++k) {
        const Eigen::Vector2d truth = *camera.Project(world_from_board * corners_in_board[corner_ids[k]]);
        errors.push_back((truth - Eigen::Vector2d(corners[k].x, corners[k].y)).norm());
      }
    }
  }
  // Most views that hold the whole board are detected by OpenCV's ArUco
  // path; a few are too oblique (20 of 28 here since the board is integrated
  // over the whole pixel rather than a 3 x 3 grid spanning 2/3 of it; 22
  // before).
  EXPECT_GE(full_views, 6);
  EXPECT_GE(good_views, full_views * 2 / 3) << good_views << " of " << full_views;
  ASSERT_GT(errors.size(), 100u);
  std::sort(errors.begin(), errors.end());
  EXPECT_LT(errors[errors.size() / 2], 0.2) << "median corner error [px]";
  EXPECT_LT(errors[errors.size() * 95 / 100], 0.6) << "95th percentile corner error [px]";
}

TEST(SessionSynthOptions, InvalidInput) {
  SessionSynthOptions o;
  o.codec = "h264";
  EXPECT_THROW(o.Check(), Error);
  o = SessionSynthOptions();
  o.rig.num_cameras = 0;
  EXPECT_THROW(o.Check(), Error);
  o = SessionSynthOptions();
  o.fps = 2;
  EXPECT_THROW(o.Check(), Error);
}

}  // namespace
}  // namespace facework

namespace facework {
namespace {

// The calibrate step on the generated footage: a working rig, close to the
// truth; the second detection through the first pass's lenses lowers the
// rig's scale error (the boards shrunk by the lens's bend of their edges:
// +284 -> +146 ppm on these 12 views; on 60 views +68...+182 ->
// -25...+36 ppm, docs/RESULTS.md).
TEST(GenerateSession, FootageCalibrates) {
  const Session session = LoadSession(Generated());
  const Calibration truth = ReadCalibration(Generated() / "ground_truth" / "calibration.json");
  RigCalibrationOptions one_pass;
  one_pass.lens_pass = false;
  const RigCalibrationResult first = CalibrateSession(session, one_pass, NullJob());
  const RigCalibrationResult r = CalibrateSession(session, RigCalibrationOptions{}, NullJob());
  EXPECT_LT(r.rms_px, 0.5);
  for (const CameraCalibration& c : r.calibration.cameras) {
    const Camera& g = truth.Find(c.camera.id)->camera;
    EXPECT_NEAR(c.camera.intrinsics.fx() / g.intrinsics.fx(), 1.0, 0.01) << c.camera.id;
  }
  const double scale_first = RigScaleError(first.calibration, truth), scale = RigScaleError(r.calibration, truth);
  std::printf("rig scale error: %+.0f ppm in one pass, %+.0f ppm through the lenses\n", 1e6 * scale_first,
              1e6 * scale);
  EXPECT_LT(std::abs(scale), std::abs(scale_first));
}

}  // namespace
}  // namespace facework
