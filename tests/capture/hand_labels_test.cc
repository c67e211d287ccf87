#include "capture/hand_labels.h"

#include <gtest/gtest.h>

#include <string>
#include <vector>

#include "core/error.h"
#include "tests/capture/small_session.h"

namespace facework {
namespace {

std::string ErrorOf(const std::string& text) {
  try {
    ParseHandLabels(text, "labels.csv", SmallSession());
  } catch (const Error& e) {
    return e.what();
  }
  return "";
}

TEST(HandLabelsTest, ReadsLabelsOfSeveralFrames) {
  const HandLabels h = ParseHandLabels(
      "# clicked by hand\nframe,camera,bead,u,v\n12,cam1,b002,100.5,200\n\n12, cam0 ,b000,+3,479.5\n"
      "3,cam0,b000,7,8\n12,cam1,b000,9,10\n",
      "labels.csv", SmallSession());
  EXPECT_EQ(h.source, "labels.csv");
  EXPECT_EQ(h.Frames(), (std::vector<int64_t>{3, 12}));
  ASSERT_EQ(h.labels.size(), 4u);
  EXPECT_EQ(h.labels[0].frame, 12);
  EXPECT_EQ(h.labels[2].frame, 3);
  EXPECT_EQ(h.labels[0].camera, 1);
  EXPECT_EQ(h.labels[0].bead, 2);
  EXPECT_EQ(h.labels[0].pixel, Eigen::Vector2d(100.5, 200));
  EXPECT_EQ(h.labels[0].line, 3);
  EXPECT_EQ(h.labels[1].camera, 0);
  EXPECT_EQ(h.labels[1].bead, 0);
  EXPECT_EQ(h.labels[1].pixel, Eigen::Vector2d(3, 479.5));
  EXPECT_EQ(h.labels[1].line, 5);
}

TEST(HandLabelsTest, BadFilesAreNamedWithTheLine) {
  const std::string header = "frame,camera,bead,u,v\n";
  const struct {
    std::string text, expected;
  } cases[] = {
      {"", "labels.csv: empty; expected the header"},
      {"frame,camera,bead,x,y\n", "labels.csv:1: expected the header"},
      {header, "labels.csv: no labels after the header"},
      {header + "1,cam0,b000,3\n", "labels.csv:2: 4 fields; expected 5"},
      {header + "-1,cam0,b000,3,4\n", "labels.csv:2: frame \"-1\" is not a frame number"},
      {header + "1,cam9,b000,3,4\n", "labels.csv:2: camera \"cam9\" is not a camera of the session (cam0, cam1)"},
      {header + "1,cam0,b999,3,4\n", "labels.csv:2: bead \"b999\" is not a bead of the session"},
      {header + "1,cam0,b000,nan,4\n", "labels.csv:2: u \"nan\" is not a pixel of camera cam0's 640x480 image"},
      {header + "1,cam0,b000,3,480\n", "labels.csv:2: v \"480\" is not a pixel"},
      {header + "1,cam0,b000,3,4\n2,cam0,b000,3,4\n1,cam0,b000,5,6\n",
       "labels.csv:4: bead b000 is labelled in camera cam0 of frame 1 already (line 2)"},
  };
  for (const auto& c : cases) {
    const std::string message = ErrorOf(c.text);
    EXPECT_EQ(message.rfind(c.expected, 0), 0u) << "got: " << message << "\nexpected: " << c.expected;
  }
}

BeadDetection At(double u, double v, int colour) {
  BeadDetection d;
  d.centre_px = Eigen::Vector2d(u, v);
  d.colour = colour;
  return d;
}

TEST(HandLabelsTest, ClicksTakeTheNearestDetectionOfTheirBeadsColour) {
  const Session session = SmallSession();
  const HandLabels h = ParseHandLabels(
      "frame,camera,bead,u,v\n0,cam0,b000,101,100\n0,cam0,b001,99,100\n0,cam1,b002,300,300\n", "labels.csv", session);
  // In camera 0 a green detection lies nearest to b000's click, a blue one
  // 2 px away; camera 1 holds a far and a near blue detection.
  std::vector<std::vector<BeadDetection>> found = {{At(100, 100, 1), At(103, 100, 0)},
                                                   {At(310, 300, 0), At(301, 302, 0)}};
  const std::vector<std::vector<int>> labels = SnapHandLabels(h, 0, session, found, 4.0);
  EXPECT_EQ(labels, (std::vector<std::vector<int>>{{1, 0, -1}, {-1, -1, 1}}));
  // Nothing of the bead's colour within reach; two labels on one detection.
  found[1] = {At(310, 300, 0)};
  try {
    SnapHandLabels(h, 0, session, found, 4.0);
    ADD_FAILURE() << "no error";
  } catch (const Error& e) {
    EXPECT_STREQ(e.what(),
                 "labels.csv:4: bead b002 in camera cam1 at (300, 300) in frame 0: no blue bead detected "
                 "within 4 px; expected a click on the bead");
  }
  const HandLabels twice =
      ParseHandLabels("frame,camera,bead,u,v\n0,cam0,b000,101,100\n0,cam0,b002,104,100\n", "labels.csv", session);
  EXPECT_THROW(SnapHandLabels(twice, 0, session, found, 4.0), Error);
  // Only the labels of the frame asked for: frame 1's click would find nothing.
  const HandLabels two = ParseHandLabels(
      "frame,camera,bead,u,v\n0,cam0,b000,101,100\n1,cam0,b001,400,400\n", "labels.csv", session);
  EXPECT_EQ(SnapHandLabels(two, 0, session, found, 4.0), (std::vector<std::vector<int>>{{1, -1, -1}, {-1, -1, -1}}));
  EXPECT_THROW(SnapHandLabels(two, 1, session, found, 4.0), Error);
}

}  // namespace
}  // namespace facework
