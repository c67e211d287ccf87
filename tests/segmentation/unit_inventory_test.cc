#include "segmentation/unit_inventory.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <string>
#include <vector>

#include "core/atomic_file.h"
#include "core/error.h"
#include "core/json_reader.h"
#include "core/trajectory_io.h"
#include "segmentation/mlf_io.h"
#include "segmentation/textgrid_io.h"
#include "tests/segmentation/test_util.h"

namespace facework {
namespace {

namespace fs = std::filesystem;

// A session-wide trajectory at 100 Hz from t = 1 s whose channel "t" holds
// each frame's time, so that a slice's content shows where it came from.
Trajectory SessionTrajectory() {
  Trajectory t(TimeBase(100.0, 1.0), {"t", "jaw_open"}, 400);
  for (int64_t f = 0; f < 400; ++f) {
    t.Set(f, 0, t.time_base().SecondsAt(static_cast<double>(f)));
    t.Set(f, 1, 0.5);
  }
  return t;
}

InventoryUtterance Utterance(const std::string& id, double start_s) {
  InventoryUtterance u;
  u.id = id;
  const auto at = [&](std::vector<double> b) {
    for (double& x : b) x += start_s;
    return b;
  };
  u.acoustic = IntervalTier::FromBoundaries("phones", at({0.0, 0.2, 0.3, 0.45, 0.6}), {"_", "b", "a", "_"});
  u.gestural = IntervalTier::FromBoundaries("gestural", at({0.0, 0.164, 0.276, 0.45, 0.6}), {"_", "b", "a", "_"});
  u.trajectory = SessionTrajectory();
  return u;
}

TEST(BuildUnitInventory, FramesAndContexts) {
  const UnitInventory inventory = BuildUnitInventory({Utterance("u1", 1.5), Utterance("u2", 2.5)});
  ASSERT_EQ(inventory.utterances.size(), 2u);
  EXPECT_EQ(inventory.rate_hz, 100.0);
  // u1 spans [1.5, 2.1]: frames sampled at 1.50 .. 2.10, 61 frames.
  const InventoryUtteranceData& u1 = inventory.utterances[0];
  EXPECT_EQ(u1.trajectory.num_frames(), 61);
  EXPECT_DOUBLE_EQ(u1.trajectory.time_base().SecondsAt(0), 1.5);
  ASSERT_EQ(inventory.units.size(), 8u);
  const InventoryUnit& b = inventory.units[1];
  EXPECT_EQ(b.Id(), "u1:1");
  EXPECT_EQ(b.label, "b");
  EXPECT_EQ(b.left_context, "_");
  EXPECT_EQ(b.right_context, "a");
  EXPECT_EQ(inventory.units[0].left_context, "");
  EXPECT_EQ(inventory.units[3].right_context, "");
  // Gestural start 1.664 s -> nearest frame 1.66 s = frame 16 of the slice;
  // end 1.776 -> 1.78 = frame 28. Acoustic 1.7 -> 20, 1.8 -> 30.
  EXPECT_EQ(b.gestural_start_frame, 16);
  EXPECT_EQ(b.gestural_end_frame, 28);
  EXPECT_EQ(b.acoustic_start_frame, 20);
  EXPECT_EQ(b.acoustic_end_frame, 30);
  // Units tile the trajectory.
  for (size_t i = 1; i < 4; ++i) {
    EXPECT_EQ(inventory.units[i].gestural_start_frame, inventory.units[i - 1].gestural_end_frame);
  }
  EXPECT_EQ(inventory.units[3].gestural_end_frame, 60);
  const Trajectory slice = UnitTrajectory(inventory, b);
  ASSERT_EQ(slice.num_frames(), 12);
  EXPECT_DOUBLE_EQ(slice.value(0, 0), 1.66);  // the frame's own time
  EXPECT_DOUBLE_EQ(slice.time_base().SecondsAt(0), 1.66);
}

TEST(BuildUnitInventory, SkipLabels) {
  UnitInventoryOptions options;
  options.skip_labels = {"_"};
  const UnitInventory inventory = BuildUnitInventory({Utterance("u1", 1.5)}, options);
  ASSERT_EQ(inventory.units.size(), 2u);
  EXPECT_EQ(inventory.units[0].left_context, "_");  // pauses remain context
}

TEST(BuildUnitInventory, InvalidInput) {
  InventoryUtterance bad_id = Utterance("a/b", 1.5);
  EXPECT_THROW(BuildUnitInventory({bad_id}), Error);
  EXPECT_THROW(BuildUnitInventory({Utterance("u", 1.5), Utterance("u", 2.5)}), Error);
  InventoryUtterance mismatch = Utterance("u", 1.5);
  mismatch.gestural = IntervalTier::FromBoundaries("g", {1.5, 2.1}, {"x"});
  try {
    BuildUnitInventory({mismatch});
    ADD_FAILURE();
  } catch (const Error& e) {
    EXPECT_EQ(std::string(e.what()).rfind("utterance \"u\": comparing tier", 0), 0u) << e.what();
  }
  InventoryUtterance outside = Utterance("u", 4.0);  // the trajectory ends at 4.99 s
  EXPECT_NO_THROW(BuildUnitInventory({outside}));
  outside = Utterance("u", 4.5);
  EXPECT_THROW(BuildUnitInventory({outside}), Error);
  InventoryUtterance other_rate = Utterance("v", 1.5);
  other_rate.trajectory = Trajectory(TimeBase(50.0, 1.0), {"t", "jaw_open"}, 200);
  EXPECT_THROW(BuildUnitInventory({Utterance("u", 1.5), other_rate}), Error);
}

TEST(WriteUnitInventory, Files) {
  const fs::path root = TestDir("units");
  const fs::path dir = root / "inventory";  // WriteUnitInventory creates the folder
  UnitInventoryOptions options;
  options.unit_trajectory_files = true;
  const UnitInventory inventory = BuildUnitInventory({Utterance("u1", 1.5), Utterance("u2", 2.5)}, options);
  WriteUnitInventory(inventory, dir, options);
  const nlohmann::json json = JsonValue::ParseFile(dir / "units.json");
  EXPECT_EQ(json["format"], "facework-unit-inventory");
  ASSERT_EQ(json["units"].size(), 8u);
  const nlohmann::json& b = json["units"][1];
  EXPECT_EQ(b["id"], "u1:1");
  EXPECT_EQ(b["left"], "_");
  EXPECT_TRUE(json["units"][0]["left"].is_null());
  EXPECT_TRUE(json["units"][3]["right"].is_null());
  EXPECT_EQ(b["gestural"]["start_frame"], 16);
  EXPECT_EQ(b["trajectory"]["file"], "trajectories/u1.ftraj");
  EXPECT_EQ(b["unit_file"], "units/u1_0001.ftraj");
  EXPECT_EQ(ReadTrajectoryBinary(dir / "trajectories/u1.ftraj"), inventory.utterances[0].trajectory);
  EXPECT_EQ(ReadTrajectoryBinary(dir / "units/u1_0001.ftraj"), UnitTrajectory(inventory, inventory.units[1]));
  const std::string csv = ReadFile(dir / "units.csv");
  EXPECT_NE(csv.find("\nu1:1,u1,1,b,_,a,1.664,1.776,1.7,1.8,16,28,20,30,trajectories/u1.ftraj\n"), std::string::npos)
      << csv;
  const std::vector<MlfEntry> mlf = ReadMlf(dir / "gestural.mlf", {"gestural"});
  ASSERT_EQ(mlf.size(), 2u);
  EXPECT_EQ(MlfUtteranceId(mlf[1].pattern), "u2");
  EXPECT_EQ(mlf[0].tiers.FindIntervalTier("gestural")->Labels(), inventory.utterances[0].gestural.Labels());
  const TierDocument tg = ReadTextGrid(dir / "textgrids/u2.TextGrid");
  EXPECT_EQ(*tg.FindIntervalTier("gestural"), inventory.utterances[1].gestural);
  fs::remove_all(root);
}

}  // namespace
}  // namespace facework
