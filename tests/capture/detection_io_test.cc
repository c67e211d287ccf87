#include "capture/detection_io.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "core/atomic_file.h"
#include "core/error.h"
#include "tests/temp_path.h"

namespace fs = std::filesystem;

namespace facework {
namespace {

BeadDetection Make(double u, double v, int colour) {
  BeadDetection d;
  d.centre_px = Eigen::Vector2d(u, v);
  d.colour = colour;
  d.area_px = 30.5;
  d.roundness = 0.75;
  d.confidence = 0.5;
  return d;
}

TEST(DetectionIoTest, RoundTripsFramesInOrder) {
  const fs::path path = TempPath("detection_io_roundtrip.fdet");
  fs::remove(path);
  DetectionWriter w(path, 4);
  w.Add(0, {Make(1.25, 2.5, 0), Make(100.125, 7, 3)});
  w.Add(2, {});
  w.Add(5, {Make(-1, 480.5, 1)});
  EXPECT_FALSE(fs::exists(path));  // nothing until Close
  w.Close();
  const CameraDetections d = ReadDetections(path);
  EXPECT_EQ(d.num_colours, 4);
  EXPECT_EQ(d.frames, (std::vector<int64_t>{0, 2, 5}));
  ASSERT_NE(d.Find(0), nullptr);
  EXPECT_EQ(d.Find(0)->size(), 2u);
  EXPECT_EQ((*d.Find(0))[1].centre_px, Eigen::Vector2d(100.125, 7));
  EXPECT_EQ((*d.Find(0))[1].colour, 3);
  EXPECT_FLOAT_EQ((*d.Find(0))[1].area_px, 30.5);
  EXPECT_TRUE(d.Find(2)->empty());
  EXPECT_EQ(d.Find(1), nullptr);
  EXPECT_EQ(d.Find(6), nullptr);
}

TEST(DetectionIoTest, CorrectsTheCentresInPlaceOnClose) {
  const fs::path path = TempPath("detection_io_corrected.fdet");
  fs::remove(path);
  DetectionWriter w(path, 4);
  w.Add(0, {Make(1.25, 2.5, 0), Make(100.125, 7, 3)});
  w.Add(2, {});
  w.Add(5, {Make(-1, 480.5, 1)});
  // A shift that depends on the colour, as the phase correction does.
  w.Close([](const BeadDetection& d) { return Eigen::Vector2d(d.centre_px.x() + d.colour, d.centre_px.y() - 0.5); });
  const CameraDetections d = ReadDetections(path);
  ASSERT_EQ(d.frames, (std::vector<int64_t>{0, 2, 5}));
  ASSERT_EQ(d.Find(0)->size(), 2u);
  EXPECT_EQ((*d.Find(0))[0].centre_px, Eigen::Vector2d(1.25, 2.0));
  EXPECT_EQ((*d.Find(0))[1].centre_px, Eigen::Vector2d(103.125, 6.5));
  EXPECT_TRUE(d.Find(2)->empty());
  EXPECT_EQ((*d.Find(5))[0].centre_px, Eigen::Vector2d(0, 480.0));
  // Only the centres change.
  EXPECT_EQ((*d.Find(5))[0].colour, 1);
  EXPECT_FLOAT_EQ((*d.Find(5))[0].area_px, 30.5);
  EXPECT_FLOAT_EQ((*d.Find(5))[0].roundness, 0.75);
  EXPECT_FLOAT_EQ((*d.Find(5))[0].confidence, 0.5);
}

TEST(DetectionIoTest, CorruptFilesNameTheByte) {
  const fs::path path = TempPath("good.fdet");
  {
    DetectionWriter w(path, 2);
    w.Add(3, {Make(1, 2, 1), Make(3, 4, 0)});
    w.Close();
  }
  const std::string bytes = ReadFile(path);
  const fs::path bad = TempPath("bad.fdet");
  // Both readers give the same errors: the whole file, and the one read a
  // frame at a time (on opening, or on reading the frame).
  const auto expect_error = [&](const std::string& content, const std::string& fragment) {
    WriteFileAtomically(bad, content);
    const auto expect = [&](const auto& read, const char* reader) {
      try {
        read();
        ADD_FAILURE() << reader << ": no error";
      } catch (const Error& e) {
        EXPECT_NE(std::string(e.what()).find(fragment), std::string::npos) << reader << ": " << e.what();
        EXPECT_NE(std::string(e.what()).find("bad.fdet"), std::string::npos) << reader << ": " << e.what();
      }
    };
    expect([&] { ReadDetections(bad); }, "ReadDetections");
    expect(
        [&] {
          const DetectionFile file(bad);
          std::vector<BeadDetection> list;
          for (const int64_t f : file.frames()) file.Read(f, &list);
        },
        "DetectionFile");
  };
  expect_error("not a detection file", "byte 0: not a facework detection file");
  expect_error(bytes.substr(0, bytes.size() - 3), "the file ends before them");
  expect_error(bytes.substr(0, 14), "truncated");
  std::string colour = bytes;
  colour[12 + 8 + 4 + 16] = 9;  // first detection's colour
  expect_error(colour, "colour 9; expected 0..1");
  expect_error(bytes + bytes.substr(12), "expected increasing frame indices");
  // Every truncation fails cleanly or reads a prefix of the frames.
  for (size_t n = 0; n < bytes.size(); ++n) {
    WriteFileAtomically(bad, bytes.substr(0, n));
    try {
      const CameraDetections d = ReadDetections(bad);
      EXPECT_TRUE(n == 12) << n;
      EXPECT_TRUE(d.frames.empty());
    } catch (const Error&) {
    }
    try {
      const DetectionFile file(bad);
      EXPECT_TRUE(n == 12) << n;
      EXPECT_TRUE(file.frames().empty());
    } catch (const Error&) {
    }
  }
  try {
    DetectionFile(TempPath("detection_io") / "no_such.fdet");
    ADD_FAILURE() << "no error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("no_such.fdet: cannot read"), std::string::npos) << e.what();
  }
}

TEST(DetectionIoTest, AFileReadFrameByFrameGivesWhatTheWholeFileGives) {
  const fs::path path = TempPath("detection_io_frames.fdet");
  fs::remove(path);
  DetectionWriter w(path, 4);
  std::vector<int64_t> frames;
  for (int64_t f = 0; f < 50; f += 1 + f % 3) {
    std::vector<BeadDetection> list;
    for (int k = 0; k < f % 7; ++k) list.push_back(Make(0.5 * f + k, 100.25 - k, k % 4));
    w.Add(f, list);
    frames.push_back(f);
  }
  w.Close();
  const CameraDetections whole = ReadDetections(path);
  DetectionFile moved(path);
  const DetectionFile file(std::move(moved));
  EXPECT_EQ(file.num_colours(), 4);
  EXPECT_EQ(file.frames(), frames);
  std::vector<BeadDetection> list;
  for (int64_t f = -1; f < 52; ++f) {
    const std::vector<BeadDetection>* expected = whole.Find(f);
    ASSERT_EQ(file.Read(f, &list), expected != nullptr) << f;
    if (expected == nullptr) {
      EXPECT_TRUE(list.empty());
      continue;
    }
    ASSERT_EQ(list.size(), expected->size()) << f;
    for (size_t k = 0; k < list.size(); ++k) {
      EXPECT_EQ(list[k].centre_px, (*expected)[k].centre_px);
      EXPECT_EQ(list[k].colour, (*expected)[k].colour);
      EXPECT_EQ(list[k].area_px, (*expected)[k].area_px);
      EXPECT_EQ(list[k].roundness, (*expected)[k].roundness);
      EXPECT_EQ(list[k].confidence, (*expected)[k].confidence);
    }
  }
}

}  // namespace
}  // namespace facework
