#include "capture/session.h"

#include <filesystem>
#include <functional>

#include <unistd.h>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "core/atomic_file.h"
#include "core/error.h"

namespace facework {
namespace {
namespace fs = std::filesystem;
using nlohmann::json;

// A valid session folder with placeholder media files.
class SessionTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("facework_session_" + std::to_string(::getpid()) + "_" +
                                        ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
    for (const char* f : {"video/cam0.avi", "video/cam1.avi", "calibration/cam0/board_00.png",
                          "calibration/cam0/board_02.png", "calibration/cam1/board_00.png",
                          "calibration/cam1/board_02.png", "labels/u1.TextGrid", "labels/u2.lab",
                          "audio/session.wav"}) {
      WriteFileAtomically(dir_ / f, "placeholder");
    }
    session_ = json::parse(R"({
      "format": "facework-session", "format_version": 1, "name": "test",
      "cameras": [
        {"id": "cam0", "video": "video/cam0.avi", "fps": 100, "width": 640, "height": 480, "time_offset_s": 0},
        {"id": "cam1", "video": "video/cam1.avi", "fps": 100, "width": 640, "height": 480}
      ],
      "calibration": {
        "board": {"type": "charuco", "squares_x": 7, "squares_y": 5, "square_size_m": 0.022,
                  "marker_size_m": 0.016, "dictionary": "DICT_4X4_50"},
        "footage": {"cam0": {"images": {"pattern": "calibration/cam0/board_%02d.png", "count": 3}},
                    "cam1": {"images": {"pattern": "calibration/cam1/board_%02d.png", "count": 3}}}
      },
      "audio": "audio/session.wav",
      "utterances": [{"id": "u1", "start_s": 0, "end_s": 2.5, "labels": "labels/u1.TextGrid"},
                     {"id": "u2", "start_s": 2.5, "end_s": 4.0, "labels": "labels/u2.lab"}],
      "palette": [{"name": "blue", "rgb": [30, 70, 230]}, {"name": "green", "rgb": [30, 190, 60]}],
      "beads": [{"id": "b000", "name": "upper_lip_1", "colour": "blue", "region": "upper_lip", "rigid": false},
                {"id": "b001", "colour": "green", "region": "forehead", "rigid": true}]
    })");
    Write();
  }
  void TearDown() override { fs::remove_all(dir_); }

  void Write() { WriteFileAtomically(dir_ / "session.json", session_.dump(2)); }

  // Applies an edit, writes the file and expects a load error containing
  // every fragment.
  void ExpectError(const std::function<void(json&)>& edit, const std::vector<std::string>& fragments) {
    json saved = session_;
    edit(session_);
    Write();
    try {
      LoadSession(dir_);
      ADD_FAILURE() << "accepted: " << session_.dump();
    } catch (const Error& e) {
      const std::string message = e.what();
      EXPECT_EQ(message.find('\n'), std::string::npos) << "not one line: " << message;
      EXPECT_NE(message.find("session.json"), std::string::npos) << message;
      for (const std::string& f : fragments) EXPECT_NE(message.find(f), std::string::npos) << message;
    }
    session_ = saved;
    Write();
  }

  fs::path dir_;
  json session_;
};

TEST_F(SessionTest, Nominal) {
  const Session s = LoadSession(dir_);
  EXPECT_EQ(s.name, "test");
  ASSERT_EQ(s.cameras.size(), 2u);
  EXPECT_EQ(s.cameras[1].id, "cam1");
  EXPECT_EQ(s.cameras[0].footage.kind, MediaSource::Kind::kVideo);
  EXPECT_DOUBLE_EQ(s.cameras[1].fps, 100.0);
  ASSERT_EQ(s.calibration.footage.size(), 2u);
  EXPECT_EQ(s.calibration.footage[0].second.ImagePath(2), "calibration/cam0/board_02.png");
  EXPECT_EQ(s.calibration.board.type, BoardSpec::Type::kCharuco);
  EXPECT_EQ(*s.audio, "audio/session.wav");
  ASSERT_EQ(s.utterances.size(), 2u);
  EXPECT_DOUBLE_EQ(s.utterances[1].end_s, 4.0);
  ASSERT_EQ(s.beads.size(), 2u);
  EXPECT_EQ(s.beads[1].name, "b001");  // defaults to the id
  EXPECT_TRUE(s.beads[1].rigid);
  EXPECT_EQ(s.BeadIndex("b001"), 1);
  EXPECT_EQ(s.BeadIndex("zzz"), -1);
  EXPECT_EQ(s.DerivedDir(), fs::absolute(dir_) / "derived");
  // A session file path works as well as its folder.
  EXPECT_EQ(LoadSession(dir_ / "session.json").cameras.size(), 2u);
}

TEST_F(SessionTest, RoundTrip) {
  Session s = LoadSession(dir_);
  WriteSession(s);
  const Session again = LoadSession(dir_);
  EXPECT_EQ(again.cameras.size(), s.cameras.size());
  EXPECT_EQ(again.beads[0].name, s.beads[0].name);
  EXPECT_EQ(again.calibration.footage[1].second.num_frames, 3);
  EXPECT_EQ(again.utterances[0].labels, s.utterances[0].labels);
}

TEST_F(SessionTest, MissingFields) {
  ExpectError([](json& j) { j.erase("cameras"); }, {"missing required field \"cameras\""});
  ExpectError([](json& j) { j["cameras"][1].erase("fps"); }, {"/cameras/1", "\"fps\""});
  ExpectError([](json& j) { j["calibration"].erase("board"); }, {"/calibration", "\"board\""});
  ExpectError([](json& j) { j["beads"][0].erase("colour"); }, {"/beads/0", "\"colour\""});
  ExpectError([](json& j) { j["utterances"][0].erase("labels"); }, {"/utterances/0", "\"labels\""});
  ExpectError([](json& j) { j["cameras"][0].erase("video"); }, {"/cameras/0", "exactly one of \"video\""});
}

TEST_F(SessionTest, WrongTypes) {
  ExpectError([](json& j) { j["cameras"][0]["fps"] = "fast"; }, {"/cameras/0/fps", "expected a number > 0", "got \"fast\""});
  ExpectError([](json& j) { j["cameras"][0]["width"] = 640.5; }, {"/cameras/0/width", "expected an integer"});
  ExpectError([](json& j) { j["cameras"] = json::object(); }, {"/cameras", "expected an array"});
  ExpectError([](json& j) { j["beads"][1]["rigid"] = "yes"; }, {"/beads/1/rigid", "expected true or false"});
  ExpectError([](json& j) { j["palette"][0]["rgb"] = {1, 2}; }, {"/palette/0/rgb", "expected [r, g, b]"});
}

TEST_F(SessionTest, OutOfRangeNumbers) {
  ExpectError([](json& j) { j["cameras"][0]["fps"] = 0; }, {"/cameras/0/fps", "expected a number > 0, got 0"});
  ExpectError([](json& j) { j["cameras"][1]["fps"] = -25; }, {"/cameras/1/fps", "got -25"});
  ExpectError([](json& j) { j["cameras"][0]["height"] = 2; }, {"/cameras/0/height", "[16, 16384]"});
  ExpectError([](json& j) { j["utterances"][0]["end_s"] = 0; }, {"/utterances/0/end_s", "end_s > start_s"});
  ExpectError([](json& j) { j["utterances"][1]["start_s"] = 1.0; }, {"/utterances/1/start_s", "before utterance \"u1\" ends"});
  ExpectError([](json& j) { j["palette"][1]["rgb"][2] = 300; }, {"/palette/1/rgb/2", "[0, 255]"});
  ExpectError([](json& j) { j["calibration"]["board"]["marker_size_m"] = 0.03; }, {"marker smaller than the square"});
  ExpectError([](json& j) { j["calibration"]["board"]["dictionary"] = "DICT_9X9_9"; },
              {"/calibration/board/dictionary", "unknown ArUco dictionary \"DICT_9X9_9\""});
  ExpectError([](json& j) { j["calibration"]["board"]["squares_x"] = 30; },
              {"/calibration/board/dictionary", "needs 75 markers"});
  ExpectError([](json& j) { j["format_version"] = 7; }, {"/format_version", "newer facework"});
}

TEST_F(SessionTest, MissingReferencedFiles) {
  ExpectError([](json& j) { j["cameras"][1]["video"] = "video/cam9.avi"; }, {"/cameras/1/video", "\"video/cam9.avi\" does not exist"});
  ExpectError([](json& j) { j["calibration"]["footage"]["cam0"]["images"]["count"] = 9; }, {"/calibration/footage/cam0/images/pattern", "last image", "board_08.png"});
  ExpectError([](json& j) { j["utterances"][0]["labels"] = "labels/none.TextGrid"; }, {"/utterances/0/labels", "label file"});
  ExpectError([](json& j) { j["audio"] = "audio/missing.wav"; }, {"/audio", "audio file"});
  ExpectError([](json& j) { j["calibration"]["file"] = "calibration.json"; }, {"/calibration/file", "calibration file"});
}

TEST_F(SessionTest, BadReferencesAndDuplicates) {
  ExpectError([](json& j) { j["cameras"][1]["id"] = "cam0"; }, {"/cameras/1/id", "duplicate camera id \"cam0\""});
  ExpectError([](json& j) { j["beads"][1]["id"] = "b000"; }, {"/beads/1/id", "duplicate bead id"});
  ExpectError([](json& j) { j["beads"][0]["colour"] = "purple"; }, {"/beads/0/colour", "palette", "got \"purple\""});
  ExpectError([](json& j) { j["beads"][0]["region"] = "ear"; }, {"/beads/0/region", "face region"});
  ExpectError([](json& j) { j["calibration"]["footage"]["cam7"] = j["calibration"]["footage"]["cam0"]; }, {"/calibration/footage/cam7", "no camera with id \"cam7\""});
  ExpectError([](json& j) { j["cameras"][0]["id"] = "cam 0"; }, {"/cameras/0/id", "identifier"});
  ExpectError([](json& j) { j["calibration"]["footage"]["cam0"]["images"]["pattern"] = "calibration/cam0/board.png"; }, {"one integer field"});
}

TEST_F(SessionTest, UnknownFieldsAndFormat) {
  ExpectError([](json& j) { j["cameras"][0]["fsp"] = 100; }, {"/cameras/0", "unknown field \"fsp\""});
  ExpectError([](json& j) { j["format"] = "something-else"; }, {"/format", "facework-session"});
  ExpectError([](json& j) { j = json::array(); }, {"expected a JSON object"});
}

TEST_F(SessionTest, SyntaxErrorNamesLineAndColumn) {
  WriteFileAtomically(dir_ / "session.json", "{\n  \"format\": \"facework-session\",\n  \"cameras\": [,]\n}\n");
  try {
    LoadSession(dir_);
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("session.json:3:"), std::string::npos) << e.what();
  }
}

TEST(Session, NoSessionHere) {
  try {
    LoadSession("/nonexistent/folder");
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent/folder/session.json"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace facework
