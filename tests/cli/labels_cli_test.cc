// Runs `facework labels convert|compare` and `facework export units` as a
// user would and checks their files, output and exit status.
#include <gtest/gtest.h>

#include <filesystem>
#include <string>

#include "core/atomic_file.h"
#include "core/json_reader.h"
#include "core/trajectory_io.h"
#include "segmentation/eaf_io.h"
#include "segmentation/mlf_io.h"
#include "segmentation/textgrid_io.h"
#include "segmentation/tier_io.h"
#include "tests/cli/cli_test_util.h"
#include "tests/segmentation/test_util.h"

namespace facework {
namespace {

namespace fs = std::filesystem;

// An utterance as the virtual speaker writes its truth: acoustic and
// gestural tiers in one TextGrid, the gestures 20 ms ahead.
TierDocument Truth(double start_s) {
  TierDocument doc(start_s, start_s + 0.6);
  const auto at = [&](std::vector<double> b) {
    for (double& x : b) x += start_s;
    return b;
  };
  doc.AddTier(IntervalTier::FromBoundaries("acoustic", at({0.0, 0.2, 0.3, 0.45, 0.6}), {"_", "b", "a", "_"}));
  doc.AddTier(IntervalTier::FromBoundaries("gestural", at({0.0, 0.18, 0.28, 0.43, 0.6}), {"_", "b", "a", "_"}));
  return doc;
}

TEST(LabelsCli, Help) {
  const RunResult r = RunFacework("--help");
  EXPECT_NE(r.out.find("labels"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("export"), std::string::npos) << r.out;
  const RunResult convert = RunFacework("labels convert --help");
  EXPECT_EQ(convert.status, 0);
  for (const char* option : {"--from", "--to", "--htk-levels", "--utterance"}) {
    EXPECT_NE(convert.out.find(option), std::string::npos) << option;
  }
  const RunResult compare = RunFacework("labels compare --help");
  for (const char* option : {"--tier", "--classes", "--csv", "--stats-csv"}) {
    EXPECT_NE(compare.out.find(option), std::string::npos) << option;
  }
  const RunResult units = RunFacework("export units --help");
  for (const char* option : {"--list", "--gestural", "--acoustic", "--trajectories", "--out", "--skip"}) {
    EXPECT_NE(units.out.find(option), std::string::npos) << option;
  }
}

TEST(LabelsCli, ConvertAnyToAny) {
  const fs::path dir = TestDir("labels_cli");
  TierDocument doc(0.0, 0.6);
  doc.AddTier(Truth(0.0).interval_tier(0));
  WriteTextGrid(doc, dir / "a.TextGrid");
  std::string previous = (dir / "a.TextGrid").string();
  for (const char* name : {"b.eaf", "c.json", "d.csv", "e.lab", "f.mlf", "g.TextGrid"}) {
    const std::string next = (dir / name).string();
    const RunResult r = RunFacework("labels convert " + previous + " " + next + " --htk-levels acoustic");
    ASSERT_EQ(r.status, 0) << r.out;
    EXPECT_NE(r.out.find("labels convert: "), std::string::npos);
    previous = next;
  }
  EXPECT_EQ(ReadTextGrid(dir / "g.TextGrid"), doc);
  // An explicit format and a short TextGrid.
  const RunResult shortgrid = RunFacework("labels convert " + (dir / "c.json").string() + " " +
                                          (dir / "h.txt").string() + " --to textgrid-short -q");
  ASSERT_EQ(shortgrid.status, 0) << shortgrid.out;
  EXPECT_TRUE(shortgrid.out.empty());
  EXPECT_EQ(ReadTiers(dir / "h.txt", TierFormat::kTextGridShort), doc);
}

TEST(LabelsCli, ConvertErrorsAreOneLine) {
  const fs::path dir = TestDir("labels_cli");
  WriteFileAtomically(dir / "bad.lab", "0 100 a\n50 200 b\n");
  const RunResult r =
      RunFacework("labels convert " + (dir / "bad.lab").string() + " " + (dir / "out.TextGrid").string());
  EXPECT_EQ(r.status, 1);
  EXPECT_EQ(Lines(r.out), 1) << r.out;
  EXPECT_NE(r.out.find("bad.lab:2: expected a start time"), std::string::npos) << r.out;
  EXPECT_FALSE(fs::exists(dir / "out.TextGrid"));
  // A point tier cannot go to EAF: nothing is written.
  TierDocument points(0, 1);
  points.AddTier(PointTier("p", {{0.5, "x"}}));
  WriteTextGrid(points, dir / "p.TextGrid");
  const RunResult eaf = RunFacework("labels convert " + (dir / "p.TextGrid").string() + " " + (dir / "p.eaf").string());
  EXPECT_EQ(eaf.status, 1);
  EXPECT_NE(eaf.out.find("point"), std::string::npos) << eaf.out;
  EXPECT_FALSE(fs::exists(dir / "p.eaf"));
  const RunResult format = RunFacework("labels convert " + (dir / "p.TextGrid").string() + " x.out");
  EXPECT_EQ(format.status, 1);
  EXPECT_NE(format.out.find("expected a label file extension"), std::string::npos) << format.out;
}

TEST(LabelsCli, Compare) {
  const fs::path dir = TestDir("labels_cli");
  WriteTextGrid(Truth(0.0), dir / "truth.TextGrid");
  WriteFileAtomically(dir / "classes.json",
                      R"({"phones": [{"symbol": "_", "class": "silence"}, {"symbol": "b", "class": "bilabial"},
                                     {"symbol": "a", "class": "vowel"}]})");
  const std::string truth = (dir / "truth.TextGrid").string();
  const RunResult r =
      RunFacework("labels compare " + truth + " " + truth + " --classes " + (dir / "classes.json").string() +
                  " --csv " + (dir / "seg.csv").string() + " --stats-csv " + (dir / "stats.csv").string());
  ASSERT_EQ(r.status, 0) << r.out;
  EXPECT_NE(r.out.find("labels compare: 4 segments, 5 boundaries"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("bilabial"), std::string::npos) << r.out;
  const std::string seg = ReadFile(dir / "seg.csv");
  EXPECT_NE(seg.find("\n1,b,bilabial,initial,0.2,0.3,0.18,0.28,"), std::string::npos) << seg;
  EXPECT_NE(ReadFile(dir / "stats.csv").find("class,bilabial,start_offset,1,"), std::string::npos);
  // Different label sequences: one line naming the first mismatch.
  TierDocument other(0.0, 0.6);
  other.AddTier(IntervalTier::FromBoundaries("gestural", {0.0, 0.18, 0.28, 0.43, 0.6}, {"_", "b", "e", "_"}));
  WriteTextGrid(other, dir / "other.TextGrid");
  const RunResult mismatch = RunFacework("labels compare " + truth + " " + (dir / "other.TextGrid").string());
  EXPECT_EQ(mismatch.status, 1);
  EXPECT_EQ(Lines(mismatch.out), 1) << mismatch.out;
  EXPECT_NE(mismatch.out.find("segment 3: acoustic \"a\""), std::string::npos) << mismatch.out;
  const RunResult no_tier = RunFacework("labels compare " + truth + " " + truth + " --tier nope");
  EXPECT_EQ(no_tier.status, 1);
  EXPECT_NE(no_tier.out.find("\"nope\""), std::string::npos) << no_tier.out;
}

TEST(LabelsCli, ExportUnits) {
  const fs::path dir = TestDir("labels_cli");
  fs::create_directories(dir / "gestural");
  Trajectory params(TimeBase(100.0, 0.0), {"jaw_open", "lip_rounding"}, 300);
  for (int64_t f = 0; f < 300; ++f) params.SetFrame(f, Eigen::Vector2d(0.01 * static_cast<double>(f), 0.5));
  WriteTrajectoryBinary(params, dir / "params.ftraj");
  WriteTextGrid(Truth(0.5), dir / "gestural" / "u1.TextGrid");
  WriteTextGrid(Truth(1.5), dir / "gestural" / "u2.TextGrid");
  const fs::path out = dir / "inventory";
  const RunResult r = RunFacework("export units --gestural " + (dir / "gestural").string() + " --trajectory " +
                                  (dir / "params.ftraj").string() + " --out " + out.string() + " --unit-files");
  ASSERT_EQ(r.status, 0) << r.out;
  EXPECT_NE(r.out.find("export units: 8 units from 2 utterances"), std::string::npos) << r.out;
  const nlohmann::json json = JsonValue::ParseFile(out / "units.json");
  ASSERT_EQ(json["units"].size(), 8u);
  EXPECT_EQ(json["units"][1]["label"], "b");
  EXPECT_EQ(json["units"][1]["gestural"]["start_frame"], 18);
  EXPECT_TRUE(fs::exists(out / "units.csv"));
  EXPECT_TRUE(fs::exists(out / "trajectories" / "u2.ftraj"));
  EXPECT_TRUE(fs::exists(out / "units" / "u2_0003.ftraj"));
  EXPECT_EQ(ReadMlf(out / "gestural.mlf").size(), 2u);
  EXPECT_TRUE(fs::exists(out / "textgrids" / "u1.TextGrid"));
  // The same through a list file, leaving out pauses.
  WriteFileAtomically(dir / "list.csv",
                      "utterance,gestural,acoustic,trajectory\nu1,gestural/u1.TextGrid,gestural/u1.TextGrid,"
                      "params.ftraj\n");
  const RunResult list = RunFacework("export units --list " + (dir / "list.csv").string() + " --skip _ --out " +
                                     (dir / "inv2").string() + " -q");
  ASSERT_EQ(list.status, 0) << list.out;
  EXPECT_EQ(JsonValue::ParseFile(dir / "inv2" / "units.json")["units"].size(), 2u);
  // Neither inputs nor a bad list line: one line, exit 1.
  const RunResult none = RunFacework("export units --out " + (dir / "inv3").string());
  EXPECT_EQ(none.status, 1);
  EXPECT_EQ(Lines(none.out), 1) << none.out;
  WriteFileAtomically(dir / "bad.csv", "u1,gestural/u1.TextGrid\n");
  const RunResult bad =
      RunFacework("export units --list " + (dir / "bad.csv").string() + " --out " + (dir / "inv3").string());
  EXPECT_EQ(bad.status, 1);
  EXPECT_NE(bad.out.find("bad.csv:1: expected utterance,gestural,acoustic,trajectory"), std::string::npos) << bad.out;
  EXPECT_FALSE(fs::exists(dir / "inv3" / "units.json"));
}

}  // namespace
}  // namespace facework
