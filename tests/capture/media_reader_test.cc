#include "capture/media_reader.h"

#include <filesystem>

#include <unistd.h>

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>

#include "core/atomic_file.h"
#include "core/error.h"

namespace facework {
namespace {
namespace fs = std::filesystem;

class MediaReaderTest : public ::testing::Test {
 protected:
  void SetUp() override {
    session_.directory = fs::temp_directory_path() / ("facework_media_" + std::to_string(::getpid()));
    fs::create_directories(session_.directory / "frames");
    for (int i = 0; i < 3; ++i) {
      cv::imwrite((session_.directory / "frames" / (std::to_string(i) + ".png")).string(),
                  cv::Mat(48, 64, CV_8UC3, cv::Scalar(i * 40, 0, 0)));
    }
  }
  void TearDown() override { fs::remove_all(session_.directory); }
  // The three PNG frames SetUp writes.
  static MediaSource ThreeFrames() {
    MediaSource source;
    source.kind = MediaSource::Kind::kImageSequence;
    source.path = "frames/%d.png";
    source.num_frames = 3;
    return source;
  }
  Session session_;
};

TEST_F(MediaReaderTest, ImageSequence) {
  const MediaSource source = ThreeFrames();
  FrameReader reader(session_, source, "camera c", 64, 48);
  EXPECT_EQ(reader.num_frames(), 3);
  EXPECT_EQ(reader.Read(2).at<cv::Vec3b>(0, 0)[0], 80);
  EXPECT_EQ(reader.FrameName(1), "1");
  FrameReader wrong_size(session_, source, "camera c", 640, 480);
  try {
    wrong_size.Read(0);
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("expected 640x480"), std::string::npos) << e.what();
  }
  WriteFileAtomically(session_.directory / "frames" / "1.png", "not a png");
  try {
    reader.Read(1);
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("1.png: cannot decode"), std::string::npos) << e.what();
  }
}

// Frames read into one reused Mat keep its buffer and each get their own
// pixels; a frame that does not decode is an error, not the previous frame
// left in the buffer.
TEST_F(MediaReaderTest, ReadsIntoAReusedBuffer) {
  FrameReader reader(session_, ThreeFrames(), "camera c", 64, 48);
  cv::Mat frame;
  reader.Read(0, &frame);
  const uchar* buffer = frame.data;
  for (int i : {1, 2, 0, 2}) {
    reader.Read(i, &frame);
    EXPECT_EQ(frame.at<cv::Vec3b>(5, 7)[0], i * 40) << i;
    EXPECT_EQ(frame.data, buffer) << i;
  }
  // A header that does not parse, then no decoder at all.
  std::vector<uchar> png;
  cv::imencode(".png", cv::Mat(48, 64, CV_8UC3, cv::Scalar(1, 2, 3)), png);
  std::string bad_header(png.begin(), png.end());
  for (size_t k = 8; k < 33; ++k) bad_header[k] = '\x11';
  for (const std::string& bytes : {bad_header, std::string("not a png")}) {
    WriteFileAtomically(session_.directory / "frames" / "1.png", bytes);
    try {
      reader.Read(1, &frame);
      ADD_FAILURE() << "no error; the frame reads as " << frame.at<cv::Vec3b>(5, 7);
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find("1.png: cannot decode"), std::string::npos) << e.what();
    }
  }
}

// A truncated JPEG or PNG is an error naming the file, not a frame whose
// lost rows decode grey; a missing one is named too.
TEST_F(MediaReaderTest, TruncatedAndMissingImages) {
  const fs::path dir = session_.directory / "frames";
  cv::Mat image(48, 64, CV_8UC3, cv::Scalar(10, 200, 30));
  cv::randu(image, cv::Scalar::all(0), cv::Scalar::all(255));  // incompressible: a long file
  ASSERT_TRUE(cv::imwrite((dir / "0.jpg").string(), image));
  ASSERT_TRUE(cv::imwrite((dir / "1.jpg").string(), image));
  ASSERT_TRUE(cv::imwrite((dir / "2.png").string(), image));
  ASSERT_TRUE(cv::imwrite((dir / "3.png").string(), image));
  const std::string jpeg = ReadFile(dir / "1.jpg"), png = ReadFile(dir / "3.png");
  WriteFileAtomically(dir / "1.jpg", jpeg.substr(0, jpeg.size() / 2));
  WriteFileAtomically(dir / "3.png", png.substr(0, png.size() - 20));
  MediaSource source;
  source.kind = MediaSource::Kind::kImageSequence;
  source.num_frames = 4;
  const auto error_of = [&](const std::string& pattern, int64_t index) {
    source.path = pattern;
    FrameReader reader(session_, source, "camera c", 64, 48);
    try {
      reader.Read(index);
    } catch (const Error& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  EXPECT_EQ(error_of("frames/%d.jpg", 0), "");
  EXPECT_EQ(error_of("frames/%d.png", 2), "");
  EXPECT_NE(error_of("frames/%d.jpg", 1).find("1.jpg: truncated image ("), std::string::npos)
      << error_of("frames/%d.jpg", 1);
  EXPECT_NE(error_of("frames/%d.png", 3).find("3.png: truncated image"), std::string::npos);
  EXPECT_NE(error_of("frames/%d.jpg", 2).find("2.jpg: cannot read the image (missing or unreadable)"),
            std::string::npos)
      << error_of("frames/%d.jpg", 2);
}

TEST_F(MediaReaderTest, CorruptVideo) {
  WriteFileAtomically(session_.directory / "broken.avi", std::string(1000, 'x'));
  MediaSource source;
  source.kind = MediaSource::Kind::kVideo;
  source.path = "broken.avi";
  try {
    FrameReader reader(session_, source, "camera c");
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("camera c: "), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("broken.avi"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace facework
