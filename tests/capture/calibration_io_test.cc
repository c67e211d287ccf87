#include "capture/calibration_io.h"

#include <array>
#include <filesystem>

#include <unistd.h>

#include <gtest/gtest.h>

#include "core/atomic_file.h"
#include "core/error.h"

namespace facework {
namespace {
namespace fs = std::filesystem;

TEST(CalibrationIo, RoundTrip) {
  Calibration calibration;
  CameraCalibration c;
  c.camera.id = "cam3";
  c.camera.width = 640;
  c.camera.height = 480;
  c.camera.intrinsics = CameraIntrinsics(1101.25, 1100.5, 318.125, 241.75, -0.13, 0.07, 3e-4, -2e-4, 0.01);
  c.camera.world_from_camera = Rigid3d::FromAngleAxis(Eigen::Vector3d(0.1, 0.7, -0.05), Eigen::Vector3d(0.3, 0.01, 0.4));
  c.rms_px = 0.21;
  c.views = {{"board_00", 0.18}, {"board_03", 0.25}};
  c.intrinsics_sd = std::array<double, CameraIntrinsics::kNumParams>{0.2, 0.25, 0.5, 0.375, 1e-3, 2e-3, 1e-5, 2e-5, 0};
  calibration.cameras.push_back(c);
  CameraCalibration truth = c;  // ground truth has neither RMS nor deviations
  truth.camera.id = "cam4";
  truth.rms_px.reset();
  truth.views.clear();
  truth.intrinsics_sd.reset();
  calibration.cameras.push_back(truth);
  const fs::path path = fs::temp_directory_path() / ("facework_cal_" + std::to_string(::getpid()) + ".json");
  WriteCalibration(calibration, path);
  const Calibration read = ReadCalibration(path);
  ASSERT_EQ(read.cameras.size(), 2u);
  ASSERT_TRUE(read.cameras[0].intrinsics_sd.has_value());
  for (int i = 0; i < CameraIntrinsics::kNumParams; ++i) {
    EXPECT_EQ((*read.cameras[0].intrinsics_sd)[i], (*c.intrinsics_sd)[i]);
  }
  EXPECT_FALSE(read.cameras[1].intrinsics_sd.has_value());
  EXPECT_FALSE(read.cameras[1].rms_px.has_value());
  const Camera& r = read.cameras[0].camera;
  EXPECT_EQ(r.id, "cam3");
  for (int i = 0; i < CameraIntrinsics::kNumParams; ++i) EXPECT_EQ(r.intrinsics.params[i], c.camera.intrinsics.params[i]);
  EXPECT_NEAR(r.world_from_camera.rotation.angularDistance(c.camera.world_from_camera.rotation), 0.0, 1e-12);
  EXPECT_EQ(r.world_from_camera.translation, c.camera.world_from_camera.translation);
  EXPECT_DOUBLE_EQ(*read.cameras[0].rms_px, 0.21);
  ASSERT_EQ(read.cameras[0].views.size(), 2u);
  EXPECT_EQ(read.cameras[0].views[1].view, "board_03");
  ASSERT_NE(read.Find("cam3"), nullptr);
  EXPECT_EQ(read.Find("cam0"), nullptr);
  fs::remove(path);
}

TEST(CalibrationIo, InvalidInput) {
  const fs::path path = fs::temp_directory_path() / ("facework_badcal_" + std::to_string(::getpid()) + ".json");
  const auto expect = [&](const std::string& text, const std::string& fragment) {
    WriteFileAtomically(path, text);
    try {
      ReadCalibration(path);
      ADD_FAILURE() << "accepted " << text;
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find(fragment), std::string::npos) << e.what();
    }
  };
  const std::string head = R"({"format": "facework-calibration", "format_version": 1, "model": "opencv-pinhole-k1k2p1p2k3", "cameras": [)";
  const std::string cam = R"({"id": "c", "width": 640, "height": 480, "fx": 1000, "fy": 1000, "cx": 320, "cy": 240, "distortion": [0, 0, 0, 0, 0], "world_from_camera": {"rotation_wxyz": [1, 0, 0, 0], "translation_m": [0, 0, 0]}})";
  WriteFileAtomically(path, head + cam + "]}");
  EXPECT_EQ(ReadCalibration(path).cameras.size(), 1u);
  expect(R"({"format": "x"})", "/format");
  expect(head + R"({"id": "c"}]})", "/cameras/0");
  std::string bad = cam;
  bad.replace(bad.find("[1, 0, 0, 0]"), 12, "[2, 0, 0, 0]");
  expect(head + bad + "]}", "unit quaternion");
  bad = cam;
  bad.replace(bad.find("[0, 0, 0, 0, 0]"), 15, "[0, 0, 0]");
  expect(head + bad + "]}", "/cameras/0/distortion");
  bad = cam;
  bad.replace(bad.find("\"fx\": 1000"), 10, "\"fx\": -5");
  expect(head + bad + "]}", "/cameras/0/fx");
  expect(head + cam + "," + cam + "]}", "duplicate camera id");
  const std::string with_sd = cam.substr(0, cam.size() - 1) +
                              R"(, "intrinsics_sd": {"fx": 0.2, "fy": 0.2, "cx": 0.5, "cy": 0.4, )"
                              R"("distortion": [0, 0, 0, 0, 0]}})";
  WriteFileAtomically(path, head + with_sd + "]}");
  EXPECT_DOUBLE_EQ((*ReadCalibration(path).cameras[0].intrinsics_sd)[CameraIntrinsics::kCx], 0.5);
  const auto replaced = [](std::string text, const std::string& from, const std::string& to) {
    return text.replace(text.find(from), from.size(), to);
  };
  expect(head + replaced(with_sd, "\"cx\": 0.5", "\"cx\": -1") + "]}", "/cameras/0/intrinsics_sd/cx");
  expect(head + replaced(with_sd, "[0, 0, 0, 0, 0]}}", "[0]}}") + "]}", "/cameras/0/intrinsics_sd/distortion");
  fs::remove(path);
}

}  // namespace
}  // namespace facework
