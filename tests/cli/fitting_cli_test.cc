// facework fit / pca / analyze end to end on a small generated session, and
// their errors on bad input.
#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <map>
#include <string>

#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include "capture/calibration_io.h"
#include "capture/detection_io.h"
#include "capture/marker_io.h"
#include "capture/marker_set.h"
#include "core/atomic_file.h"
#include "core/strings.h"
#include "core/trajectory_io.h"
#include "fitting/articulatory_model.h"
#include "tests/cli/cli_test_util.h"
#include "tests/temp_path.h"

namespace fs = std::filesystem;

namespace facework {
namespace {

class FittingCli : public testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new fs::path(fs::temp_directory_path() / ("facework_fitting_cli_" + std::to_string(::getpid())));
    fs::remove_all(*dir_);
    const RunResult synth =
        RunFacework("synth session " + dir_->string() + " --utterances 1 --board-poses 14 --quiet");
    ASSERT_EQ(synth.status, 0) << synth.out;
  }
  static void TearDownTestSuite() {
    fs::remove_all(*dir_);
    delete dir_;
  }
  static fs::path* dir_;
};
fs::path* FittingCli::dir_ = nullptr;

TEST_F(FittingCli, StepsNeedTheirInputs) {
  // Before anything ran: each step names the file it misses and the step that makes it.
  const RunResult analyze = RunFacework("analyze --session " + dir_->string());
  EXPECT_EQ(analyze.status, 1);
  EXPECT_NE(analyze.out.find("model.json: missing; expected the output of `facework pca`"), std::string::npos)
      << analyze.out;
  const RunResult fit = RunFacework("fit --session " + dir_->string());
  EXPECT_EQ(fit.status, 1);
  EXPECT_NE(fit.out.find("beads_3d.ftraj: missing; expected the output of `facework triangulate`"), std::string::npos)
      << fit.out;
}

TEST_F(FittingCli, CalibrateReportsTheIntrinsicsUncertainty) {
  // Each camera's line gives value +- sd; 14 clean board views leave the
  // principal points a few tenths of a pixel uncertain, so no warning.
  const RunResult calibrate = RunFacework("calibrate --session " + dir_->string());
  ASSERT_EQ(calibrate.status, 0) << calibrate.out;
  EXPECT_NE(calibrate.out.find("principal point "), std::string::npos) << calibrate.out;
  EXPECT_NE(calibrate.out.find(" +- "), std::string::npos) << calibrate.out;
  EXPECT_EQ(calibrate.out.find("warning: camera"), std::string::npos) << calibrate.out;
  const Calibration written = ReadCalibration(*dir_ / "derived" / "calibration.json");
  ASSERT_EQ(written.cameras.size(), 4u);
  for (const CameraCalibration& c : written.cameras) {
    ASSERT_TRUE(c.intrinsics_sd.has_value()) << c.camera.id;
    EXPECT_GT((*c.intrinsics_sd)[CameraIntrinsics::kCx], 0.02) << c.camera.id;
    EXPECT_LT((*c.intrinsics_sd)[CameraIntrinsics::kCx], 1.0) << c.camera.id;
  }
}

TEST_F(FittingCli, CalibrateWarnsOfAnUncertainPrincipalPoint) {
  // The same session with cam3's board views drowned in sensor noise: its
  // principal point is then uncertain by more than a pixel, and the warning
  // names that camera and no other.
  const fs::path noisy = TempPath("fitting_cli_noisy");
  fs::create_directories(noisy);
  fs::copy_file(*dir_ / "session.json", noisy / "session.json");
  fs::copy(*dir_ / "calibration", noisy / "calibration", fs::copy_options::recursive);
  for (const char* d : {"frames", "audio", "labels"}) fs::create_directory_symlink(*dir_ / d, noisy / d);
  cv::RNG rng(7);
  for (const fs::directory_entry& e : fs::directory_iterator(noisy / "calibration" / "cam3")) {
    const cv::Mat image = cv::imread(e.path().string());
    ASSERT_FALSE(image.empty()) << e.path();
    cv::Mat noise(image.size(), CV_32FC3), noisy_image;
    rng.fill(noise, cv::RNG::NORMAL, 0, 60);  // grey levels
    image.convertTo(noisy_image, CV_32FC3);
    noisy_image += noise;
    noisy_image.convertTo(noisy_image, CV_8UC3);
    ASSERT_TRUE(cv::imwrite(e.path().string(), noisy_image)) << e.path();
  }
  const RunResult calibrate = RunFacework("calibrate --session " + noisy.string());
  ASSERT_EQ(calibrate.status, 0) << calibrate.out;
  EXPECT_NE(calibrate.out.find("warning: camera cam3: principal point uncertain"), std::string::npos)
      << calibrate.out;
  for (const char* clean : {"cam0", "cam1", "cam2"}) {
    EXPECT_EQ(calibrate.out.find(std::string("warning: camera ") + clean), std::string::npos) << calibrate.out;
  }
}

TEST_F(FittingCli, RunGivesArticulationAndMeshes) {
  const RunResult run = RunFacework("run --quiet --session " + dir_->string());
  ASSERT_EQ(run.status, 0) << run.out;
  const fs::path derived = *dir_ / "derived";
  for (const char* f : {"head_pose.ftraj", "beads_head.ftraj", "mesh_fit.json", "face_fitted.obj", "model.json",
                        "articulation/session.ftraj", "articulation/session.csv", "articulation/utt01.csv",
                        "articulation/head_pose.ftraj", "mesh/frame_000000.obj"}) {
    EXPECT_TRUE(fs::exists(derived / f)) << f;
  }
  const ArticulatoryModel model = ReadArticulatoryModel(derived / "model.json");
  EXPECT_EQ(model.pca.names, (std::vector<std::string>{"jaw_open", "lip_rounding", "jaw_advance", "smile", "upper_lip",
                                                        "lower_lip", "throat"}));
  EXPECT_TRUE(model.mesh.has_value());
  // Every bead has a weight, the typical ones 1; `pca` names the least (on
  // this speaker an inner-lip bead, partly hidden in every camera).
  ASSERT_EQ(model.bead_weight.size(), model.num_beads());
  EXPECT_EQ(model.bead_weight.maxCoeff(), 1.0);
  Eigen::Index least = 0;
  EXPECT_LE(model.bead_weight.minCoeff(&least), 0.25);
  const RunResult relearn = RunFacework("pca --session " + dir_->string());
  ASSERT_EQ(relearn.status, 0) << relearn.out;
  EXPECT_NE(relearn.out.find("beads weighing least " + model.bead_ids[static_cast<size_t>(least)]),
            std::string::npos)
      << relearn.out;
  const Trajectory params = ReadTrajectory(derived / "articulation" / "session.ftraj");
  EXPECT_EQ(params.channel_names(), model.pca.names);
  EXPECT_GT(params.CountValid(), params.num_frames() * params.num_channels() * 9 / 10);
  // The parameters stay inside a margin of the range they were learnt on.
  for (int64_t f = 0; f < params.num_frames(); ++f) {
    for (int k = 0; k < params.num_channels(); ++k) {
      if (!params.IsValid(f, k)) continue;
      const double span = model.parameter_max[k] - model.parameter_min[k];
      EXPECT_GT(params.value(f, k), model.parameter_min[k] - 0.5 * span) << "frame " << f << " " << model.pca.names[k];
      EXPECT_LT(params.value(f, k), model.parameter_max[k] + 0.5 * span) << "frame " << f << " " << model.pca.names[k];
    }
  }

  // Export: C3D and CSV keep gap-filled samples marked; TRC cannot, so it
  // leaves them out unless asked, and says so either way.
  const MarkerSet filled_set = ReadMarkerSetBinary(derived / "beads_3d_filled");
  int64_t filled = 0;
  for (int64_t f = 0; f < filled_set.num_frames(); ++f) {
    for (int m = 0; m < filled_set.num_markers(); ++m) filled += filled_set.IsFilled(f, m);
  }
  ASSERT_GT(filled, 0) << "the sample session should have gaps to fill";
  const RunResult trc = RunFacework("export --format trc --session " + dir_->string());
  ASSERT_EQ(trc.status, 0) << trc.out;
  EXPECT_NE(trc.out.find(StrCat(filled, " gap-filled samples left out as gaps")), std::string::npos) << trc.out;
  const MarkerSet from_trc = ReadMarkers(derived / "beads.trc");
  const RunResult trc_filled =
      RunFacework("export --format trc --trc-filled --name filled.trc --session " + dir_->string());
  ASSERT_EQ(trc_filled.status, 0) << trc_filled.out;
  EXPECT_NE(trc_filled.out.find("warning: "), std::string::npos) << trc_filled.out;
  const MarkerSet with_filled = ReadMarkers(derived / "filled.trc");
  EXPECT_EQ(with_filled.positions.CountValid() - from_trc.positions.CountValid(), 3 * filled);
  const RunResult csv = RunFacework("export --format csv --session " + dir_->string());
  ASSERT_EQ(csv.status, 0) << csv.out;
  const MarkerSet from_csv = ReadMarkers(derived / "beads.csv");
  EXPECT_EQ(from_csv.positions.flag_matrix(), filled_set.positions.flag_matrix());
  // import: the exported C3D read back as the session's beads, filled
  // samples still marked; a file of other labels is refused by name.
  const RunResult c3d = RunFacework("export --format c3d --session " + dir_->string());
  ASSERT_EQ(c3d.status, 0) << c3d.out;
  const fs::path imported = *dir_ / "imported";
  const RunResult import = RunFacework("import --session " + dir_->string() + " --out " + imported.string() + " " +
                                       (derived / "beads.c3d").string());
  ASSERT_EQ(import.status, 0) << import.out;
  EXPECT_NE(import.out.find(StrCat("import: ", filled_set.num_markers(), " of ", filled_set.num_markers(), " beads")),
            std::string::npos)
      << import.out;
  const MarkerSet back = ReadMarkerSetBinary(imported / "beads_3d");
  EXPECT_EQ(back.labels, filled_set.labels);
  EXPECT_EQ(back.positions.flag_matrix(), filled_set.positions.flag_matrix());
  for (int64_t f = 0; f < back.num_frames(); f += 17) {
    for (int m = 0; m < back.num_markers(); ++m) {
      if (back.IsValid(f, m)) {
        EXPECT_LT((back.Position(f, m) - filled_set.Position(f, m)).norm(), 1e-6);
      }
    }
  }
  const fs::path foreign = *dir_ / "foreign.trc";
  WriteMarkers(MakeMarkerSet({"LASI", "RASI"}, TimeBase(100.0), 3), foreign);
  const RunResult refused = RunFacework("import --session " + dir_->string() + " --out " + imported.string() + " " +
                                        foreign.string());
  EXPECT_EQ(refused.status, 1);
  EXPECT_NE(refused.out.find("foreign.trc: none of its 2 labels is a bead id or name"), std::string::npos)
      << refused.out;
  const RunResult wrong = RunFacework("export --format csv --trc-filled --session " + dir_->string());
  EXPECT_EQ(wrong.status, 1);
  EXPECT_NE(wrong.out.find("--trc-filled applies to --format trc only"), std::string::npos) << wrong.out;

  // analyze runs each utterance on its own: the same on 1 and 2 threads.
  const RunResult one = RunFacework("analyze --quiet --no-meshes --threads 1 --session " + dir_->string());
  ASSERT_EQ(one.status, 0) << one.out;
  const std::string params_one = ReadFile(derived / "articulation" / "session.ftraj");
  const RunResult two = RunFacework("analyze --quiet --no-meshes --threads 2 --session " + dir_->string());
  ASSERT_EQ(two.status, 0) << two.out;
  EXPECT_EQ(ReadFile(derived / "articulation" / "session.ftraj"), params_one);
  // Detections of another palette are refused by name.
  const fs::path fdet = derived / "tracks" / "cam0.fdet";
  const std::string kept_fdet = ReadFile(fdet);
  {
    DetectionWriter other(fdet, 2);
    other.Add(0, {});
    other.Close();
  }
  const RunResult palette = RunFacework("analyze --quiet --no-meshes --session " + dir_->string());
  EXPECT_EQ(palette.status, 1);
  EXPECT_NE(palette.out.find("cam0.fdet: 2 colours; expected the "), std::string::npos) << palette.out;
  WriteFileAtomically(fdet, kept_fdet);

  // A recipe naming an unknown bead is refused with the file and place.
  const fs::path recipe = *dir_ / "bad_recipe.json";
  std::ofstream(recipe) << R"({"steps": [{"name": "jaw", "beads": ["b001", "nope"], "frames": "all",
                               "predictor": "first_component"}]})";
  const RunResult pca = RunFacework("pca --session " + dir_->string() + " --recipe " + recipe.string());
  EXPECT_EQ(pca.status, 1);
  EXPECT_NE(pca.out.find("bad_recipe.json"), std::string::npos) << pca.out;
  EXPECT_NE(pca.out.find("nope"), std::string::npos) << pca.out;
  // The earlier model is untouched.
  EXPECT_EQ(ReadArticulatoryModel(derived / "model.json").pca.names, model.pca.names);

  // The tracks' sub-pixel phase correction, one per camera and colour; none
  // when asked.
  const auto phase_offsets = [&]() {
    const nlohmann::json j = nlohmann::json::parse(std::ifstream(derived / "tracks" / "subpixel_phase.json"));
    EXPECT_EQ(j.at("format"), "facework-subpixel-phase");
    size_t cameras = 0, offsets = 0;
    for (const auto& [camera, colours] : j.at("cameras").items()) {
      ++cameras;
      for (const auto& [colour, table] : colours.items()) offsets += table.at("x_offsets_px").size();
    }
    EXPECT_EQ(cameras, 4u);
    return offsets;
  };
  // The .fdet detections are streamed raw and corrected when tracking ends:
  // every labelled centre of the tracks is one of its frame's detections.
  const auto tracks_in_detections = [&]() {
    for (const char* camera : {"cam0", "cam3"}) {
      const Trajectory track = ReadTrajectory(derived / "tracks" / (std::string(camera) + ".ftraj"));
      const CameraDetections found = ReadDetections(derived / "tracks" / (std::string(camera) + ".fdet"));
      int64_t labelled = 0, matched = 0;
      for (int64_t f = 0; f < track.num_frames(); f += 7) {
        const std::vector<BeadDetection>* list = found.Find(f);
        ASSERT_NE(list, nullptr) << camera << " frame " << f;
        for (int k = 0; k + 2 < track.num_channels(); k += 3) {
          if (!track.IsValid(f, k)) continue;
          ++labelled;
          const Eigen::Vector2d p(track.value(f, k), track.value(f, k + 1));
          // The tracks are stored as float32.
          matched += std::any_of(list->begin(), list->end(),
                                 [&](const BeadDetection& d) { return (d.centre_px - p).norm() < 1e-3; });
        }
      }
      EXPECT_GT(labelled, 0) << camera;
      EXPECT_EQ(matched, labelled) << camera;
    }
  };
  EXPECT_GT(phase_offsets(), 0u);
  tracks_in_detections();
  const RunResult raw = RunFacework("track --quiet --no-phase-correction --session " + dir_->string());
  ASSERT_EQ(raw.status, 0) << raw.out;
  EXPECT_EQ(phase_offsets(), 0u);
  tracks_in_detections();

  // fix-tracks: a swap and a removal by hand, listed in edits.json; a bad
  // one writes nothing; tracking again needs --discard-edits.
  const fs::path cam1 = derived / "tracks" / "cam1.ftraj";
  const Trajectory tracked = ReadTrajectory(cam1);
  const std::string session_flag = " --session " + dir_->string();
  const RunResult fixed =
      RunFacework("fix-tracks --swap cam1:b001:b002:3-8 --remove cam1:b003:0-4" + session_flag);
  ASSERT_EQ(fixed.status, 0) << fixed.out;
  EXPECT_NE(fixed.out.find("Swap b001 and b002 in cam1, frames 3-8; Remove b003 from cam1, frames 0-4"),
            std::string::npos)
      << fixed.out;
  const Trajectory edited = ReadTrajectory(cam1);
  const int u1 = tracked.ChannelIndex("b001.u"), u2 = tracked.ChannelIndex("b002.u"),
            u3 = tracked.ChannelIndex("b003.u");
  for (int64_t f = 0; f < 12; ++f) {
    const bool swapped = f >= 3 && f <= 8;
    EXPECT_EQ(edited.IsValid(f, u1), tracked.IsValid(f, swapped ? u2 : u1)) << f;
    if (edited.IsValid(f, u1)) {
      EXPECT_EQ(edited.value(f, u1), tracked.value(f, swapped ? u2 : u1)) << f;
    }
    EXPECT_EQ(edited.IsValid(f, u3), f > 4 && tracked.IsValid(f, u3)) << f;
  }
  const nlohmann::json log = nlohmann::json::parse(std::ifstream(derived / "tracks" / "edits.json"));
  ASSERT_EQ(log.at("edits").size(), 2u);
  EXPECT_EQ(log["edits"][0].at("edit"), "cam1:b001:b002:3-8");
  EXPECT_EQ(log["edits"][1].at("kind"), "remove");
  const RunResult bad_edit =
      RunFacework("fix-tracks --swap cam1:b001:b002:0-2 --remove cam7:b001:0-1" + session_flag);
  EXPECT_EQ(bad_edit.status, 1);
  EXPECT_NE(bad_edit.out.find("--remove cam7:b001:0-1: no camera \"cam7\""), std::string::npos) << bad_edit.out;
  EXPECT_EQ(ReadTrajectory(cam1), edited);  // nothing written
  const RunResult malformed = RunFacework("fix-tracks --swap cam1:b001:3-8" + session_flag);
  EXPECT_EQ(malformed.status, 1);
  EXPECT_NE(malformed.out.find("expected CAMERA:BEAD_A:BEAD_B:FIRST-LAST"), std::string::npos) << malformed.out;
  const RunResult over_edits = RunFacework("track --quiet" + session_flag);
  EXPECT_EQ(over_edits.status, 1);
  EXPECT_NE(over_edits.out.find("edits.json: the tracks carry hand corrections"), std::string::npos)
      << over_edits.out;
  EXPECT_EQ(ReadTrajectory(cam1), edited);
  // --undo reverts the last correction listed, a removal too (edits.json
  // keeps what it took), then the swap; then there is nothing to undo.
  const RunResult undo_remove = RunFacework("fix-tracks --undo" + session_flag);
  ASSERT_EQ(undo_remove.status, 0) << undo_remove.out;
  EXPECT_NE(undo_remove.out.find("Restore b003 in cam1, frames 0-4"), std::string::npos) << undo_remove.out;
  const Trajectory swapped_only = ReadTrajectory(cam1);
  for (int64_t f = 0; f < 12; ++f) {
    EXPECT_EQ(swapped_only.IsValid(f, u3), tracked.IsValid(f, u3)) << f;
    if (tracked.IsValid(f, u3)) {
      EXPECT_EQ(swapped_only.value(f, u3), tracked.value(f, u3)) << f;
    }
    EXPECT_EQ(swapped_only.IsValid(f, u1), edited.IsValid(f, u1)) << f;
  }
  ASSERT_EQ(RunFacework("fix-tracks --undo --quiet" + session_flag).status, 0);
  EXPECT_EQ(ReadTrajectory(cam1), tracked);
  EXPECT_FALSE(fs::exists(derived / "tracks" / "edits.json"));
  const RunResult nothing = RunFacework("fix-tracks --undo" + session_flag);
  EXPECT_EQ(nothing.status, 1);
  EXPECT_NE(nothing.out.find("edits.json: no hand corrections to undo"), std::string::npos) << nothing.out;
  ASSERT_EQ(RunFacework("fix-tracks --quiet --swap cam1:b001:b002:3-8" + session_flag).status, 0);
  const RunResult again = RunFacework("track --quiet --discard-edits --no-phase-correction" + session_flag);
  ASSERT_EQ(again.status, 0) << again.out;
  EXPECT_EQ(ReadTrajectory(cam1), tracked);
  EXPECT_FALSE(fs::exists(derived / "tracks" / "edits.json"));
  EXPECT_TRUE(fs::exists(derived / "tracks" / "edits.discarded.json"));
  // track --hand-labels: from the virtual user's clicks on frame 0, and the
  // same clicks again on frame 1 (at 100 fps no bead moves 4 px in a frame),
  // into a folder of its own; a malformed file is named with its line.
  const fs::path hand_out = *dir_ / "derived_hand";
  std::string clicks = ReadFile(*dir_ / "labels" / "hand_labels.csv");
  for (const std::string& line : Split(std::string(clicks), '\n')) {
    if (line.rfind("0,", 0) == 0) clicks += "1," + line.substr(2) + "\n";
  }
  const fs::path two_frames = *dir_ / "hand_labels_2.csv";
  WriteFileAtomically(two_frames, clicks);
  const RunResult hand =
      RunFacework("track --hand-labels " + two_frames.string() + " --out " + hand_out.string() + session_flag);
  ASSERT_EQ(hand.status, 0) << hand.out;
  EXPECT_NE(hand.out.find("from frame 0 (started from "), std::string::npos) << hand.out;
  EXPECT_NE(hand.out.find(" hand labels on 2 frames)"), std::string::npos) << hand.out;
  // The bead with the most likely-swap reports in events.csv is named first
  // (this session has some).
  std::map<std::string, int> swaps;
  for (const std::string& line : Split(ReadFile(hand_out / "tracks" / "events.csv"), '\n')) {
    const std::vector<std::string> fields = Split(line, ',');
    if (fields.size() == 5 && fields[0] == "ambiguous") ++swaps[fields[3]];
  }
  ASSERT_FALSE(swaps.empty());
  const auto top =
      std::max_element(swaps.begin(), swaps.end(), [](const auto& a, const auto& b) { return a.second < b.second; });
  EXPECT_NE(
      hand.out.find(StrCat("the beads most often reported as likely swaps: ", top->first, " (", top->second, " times")),
      std::string::npos)
      << hand.out;
  EXPECT_TRUE(fs::exists(hand_out / "tracks" / "cam1.ftraj"));
  const fs::path bad_labels = *dir_ / "bad_labels.csv";
  WriteFileAtomically(bad_labels, "frame,camera,bead,u,v\n0,cam1,nobead,10,10\n");
  const RunResult bad_hand =
      RunFacework("track --hand-labels " + bad_labels.string() + " --out " + hand_out.string() + session_flag);
  EXPECT_EQ(bad_hand.status, 1);
  EXPECT_NE(bad_hand.out.find(bad_labels.string() + ":2: bead \"nobead\" is not a bead of the session"),
            std::string::npos)
      << bad_hand.out;

  // fit --mesh: another generic mesh (CANDIDE-3's .wfm, when ../shared has
  // it), or a malformed OBJ named with its line.
  const fs::path candide = fs::path(FACEWORK_SHARED_DATA_DIR) / "face" / "candide3.wfm";
  if (fs::is_regular_file(candide)) {
    const RunResult wfm = RunFacework("fit --session " + dir_->string() + " --mesh " + candide.string());
    EXPECT_EQ(wfm.status, 0) << wfm.out;
    EXPECT_NE(wfm.out.find("fit: head pose"), std::string::npos) << wfm.out;
  }
  const fs::path bad = *dir_ / "bad_mesh.obj";
  WriteFileAtomically(bad, "v 0 0 0\nv 1 0\n");
  const RunResult bad_mesh = RunFacework("fit --session " + dir_->string() + " --mesh " + bad.string());
  EXPECT_EQ(bad_mesh.status, 1);
  EXPECT_NE(bad_mesh.out.find("bad_mesh.obj:2: expected 3 finite numbers"), std::string::npos) << bad_mesh.out;
}


// Bad capture input, each one line naming the file or camera and what was
// expected: a camera's footage missing, a truncated frame, cameras of
// different lengths (unless --truncate-to-shortest), a board never seen.
TEST_F(FittingCli, BadCaptureInputIsOneLine) {
  const fs::path copy = *dir_ / "bad_input";
  fs::remove_all(copy);
  fs::create_directories(copy / "frames");
  for (const char* item : {"session.json", "calibration", "labels", "audio"}) {
    fs::copy(*dir_ / item, copy / item, fs::copy_options::recursive);
  }
  for (const char* camera : {"cam0", "cam1", "cam2", "cam3"}) {
    fs::create_directory_symlink(*dir_ / "frames" / camera, copy / "frames" / camera);
  }
  const std::string session = " --session " + copy.string();
  const auto one_line = [](const RunResult& r) { return std::count(r.out.begin(), r.out.end(), '\n') <= 1; };
  const RunResult calibrate = RunFacework("calibrate --quiet" + session);
  ASSERT_EQ(calibrate.status, 0) << calibrate.out;

  fs::remove(copy / "frames" / "cam2");
  const RunResult missing = RunFacework("track --quiet" + session);
  EXPECT_EQ(missing.status, 1);
  EXPECT_TRUE(one_line(missing)) << missing.out;
  EXPECT_NE(missing.out.find("frames/cam2/00000.jpg\" does not exist"), std::string::npos) << missing.out;

  fs::create_directory(copy / "frames" / "cam2");
  for (const fs::directory_entry& e : fs::directory_iterator(*dir_ / "frames" / "cam2")) {
    fs::copy_file(e.path(), copy / "frames" / "cam2" / e.path().filename());
  }
  const std::string frame = ReadFile(copy / "frames" / "cam2" / "00007.jpg");
  WriteFileAtomically(copy / "frames" / "cam2" / "00007.jpg", frame.substr(0, frame.size() / 3));
  const RunResult truncated = RunFacework("track --quiet" + session);
  EXPECT_EQ(truncated.status, 1);
  EXPECT_TRUE(one_line(truncated)) << truncated.out;
  EXPECT_NE(truncated.out.find("camera cam2: "), std::string::npos) << truncated.out;
  EXPECT_NE(truncated.out.find("00007.jpg: truncated image"), std::string::npos) << truncated.out;
  WriteFileAtomically(copy / "frames" / "cam2" / "00007.jpg", frame);

  // A gluing chart that fits nothing (each bead given another's place): no
  // frame is labelled, which is an error that points to the hand labels;
  // started from them, tracking works.
  const std::string session_text = ReadFile(copy / "session.json");
  nlohmann::json scrambled = nlohmann::json::parse(session_text);
  nlohmann::json& beads = scrambled["beads"];
  const nlohmann::json first_place = beads[0]["nominal_m"];
  for (size_t b = 0; b + 1 < beads.size(); ++b) {
    beads[b]["nominal_m"] = beads[(b * 37 + 11) % beads.size()]["nominal_m"];
  }
  beads[beads.size() - 1]["nominal_m"] = first_place;
  WriteFileAtomically(copy / "session.json", scrambled.dump(1));
  const RunResult unlabelled = RunFacework("track --quiet" + session);
  EXPECT_EQ(unlabelled.status, 1);
  EXPECT_TRUE(one_line(unlabelled)) << unlabelled.out;
  EXPECT_NE(unlabelled.out.find("no frame was labelled"), std::string::npos) << unlabelled.out;
  EXPECT_NE(unlabelled.out.find("--hand-labels"), std::string::npos) << unlabelled.out;
  const RunResult by_hand =
      RunFacework("track --quiet --hand-labels " + (copy / "labels" / "hand_labels.csv").string() + session);
  EXPECT_EQ(by_hand.status, 0) << by_hand.out;
  WriteFileAtomically(copy / "session.json", session_text);

  nlohmann::json json = nlohmann::json::parse(ReadFile(copy / "session.json"));
  const int64_t count = json["cameras"][3]["images"]["count"];
  json["cameras"][3]["images"]["count"] = count - 5;
  WriteFileAtomically(copy / "session.json", json.dump(1));
  const RunResult lengths = RunFacework("track --quiet" + session);
  EXPECT_EQ(lengths.status, 1);
  EXPECT_TRUE(one_line(lengths)) << lengths.out;
  EXPECT_NE(lengths.out.find("cameras have different frame counts"), std::string::npos) << lengths.out;
  EXPECT_NE(lengths.out.find(StrCat("cam3: ", count - 5)), std::string::npos) << lengths.out;
  EXPECT_NE(lengths.out.find("--truncate-to-shortest"), std::string::npos) << lengths.out;
  const RunResult shortest = RunFacework("track --quiet --truncate-to-shortest" + session);
  EXPECT_EQ(shortest.status, 0) << shortest.out;

  // Board footage of camera 1 replaced by a plain frame of the face.
  for (const fs::directory_entry& e : fs::directory_iterator(copy / "calibration" / "cam1")) {
    fs::copy_file(*dir_ / "frames" / "cam1" / "00000.jpg", e.path(), fs::copy_options::overwrite_existing);
  }
  const RunResult board = RunFacework("calibrate --quiet" + session);
  EXPECT_EQ(board.status, 1);
  EXPECT_TRUE(one_line(board)) << board.out;
  EXPECT_NE(board.out.find("camera \"cam1\": the board was found"), std::string::npos) << board.out;
}

}  // namespace
}  // namespace facework
