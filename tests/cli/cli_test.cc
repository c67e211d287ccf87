// Runs the facework binary as a user would and checks what it prints and
// its exit status.
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <string>

#include "core/atomic_file.h"
#include "tests/cli/cli_test_util.h"

namespace facework {
namespace {

TEST(Cli, HelpListsTheSteps) {
  const RunResult r = RunFacework("--help");
  EXPECT_EQ(r.status, 0);
  for (const char* step : {"synth", "check", "run"}) EXPECT_NE(r.out.find(step), std::string::npos) << r.out;
  const RunResult synth = RunFacework("synth session --help");
  EXPECT_EQ(synth.status, 0);
  for (const char* option : {"--utterances", "--cameras", "--fps", "--size", "--seed", "--threads", "--quiet"}) {
    EXPECT_NE(synth.out.find(option), std::string::npos) << option;
  }
  EXPECT_EQ(RunFacework("check --help").status, 0);
  EXPECT_NE(RunFacework("check --help").out.find("--session"), std::string::npos);
}

TEST(Cli, Version) {
  const RunResult r = RunFacework("--version");
  EXPECT_EQ(r.status, 0);
  EXPECT_EQ(r.out.rfind("facework ", 0), 0u) << r.out;
}

TEST(Cli, UserErrorsExitOneWithOneLine) {
  const RunResult no_step = RunFacework("");
  EXPECT_EQ(no_step.status, 1);
  const RunResult unknown = RunFacework("check --session /tmp --bogus");
  EXPECT_EQ(unknown.status, 1);
  EXPECT_EQ(Lines(unknown.out), 1) << unknown.out;
  const RunResult missing = RunFacework("check --session /nonexistent/session");
  EXPECT_EQ(missing.status, 1);
  EXPECT_NE(missing.out.find("/nonexistent/session/session.json"), std::string::npos) << missing.out;
  EXPECT_EQ(Lines(missing.out), 1) << missing.out;
  const RunResult bad_size = RunFacework("synth session /tmp/facework_cli_never --size 640by480");
  EXPECT_EQ(bad_size.status, 1);
  EXPECT_NE(bad_size.out.find("--size"), std::string::npos) << bad_size.out;
  EXPECT_FALSE(std::filesystem::exists("/tmp/facework_cli_never/session.json"));
  const RunResult bad_rigid = RunFacework("synth session /tmp/facework_cli_never --rigid-beads 13");
  EXPECT_EQ(bad_rigid.status, 1);
  EXPECT_NE(bad_rigid.out.find("--rigid-beads must be in [3, 12], got 13"), std::string::npos) << bad_rigid.out;
  EXPECT_FALSE(std::filesystem::exists("/tmp/facework_cli_never/session.json"));
}

TEST(Cli, CheckNamesTheBadField) {
  const auto dir = std::filesystem::temp_directory_path() / ("facework_cli_" + std::to_string(::getpid()));
  WriteFileAtomically(dir / "session.json", R"({"format": "facework-session", "format_version": 1, "cameras": []})");
  const RunResult r = RunFacework("check --session " + dir.string());
  EXPECT_EQ(r.status, 1);
  EXPECT_NE(r.out.find("session.json: /cameras: expected at least one camera"), std::string::npos) << r.out;
  std::filesystem::remove_all(dir);
}

TEST(Cli, SynthCorpusThenQuiet) {
  const auto dir = std::filesystem::temp_directory_path() / ("facework_cli_corpus_" + std::to_string(::getpid()));
  const RunResult r = RunFacework("synth corpus " + dir.string() + " --utterances 3 --test 1 --no-beads");
  EXPECT_EQ(r.status, 0) << r.out;
  EXPECT_NE(r.out.find("3 utterances"), std::string::npos) << r.out;
  EXPECT_TRUE(std::filesystem::exists(dir / "corpus.json"));
  const RunResult quiet = RunFacework("synth corpus " + dir.string() + " --utterances 2 --test 1 --no-beads --quiet");
  EXPECT_EQ(quiet.status, 0);
  EXPECT_TRUE(quiet.out.empty()) << quiet.out;
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace facework

namespace facework {
namespace {

TEST(Cli, PhasingFileOverridesTheDefault) {
  const auto dir = std::filesystem::temp_directory_path() / ("facework_cli_phasing_" + std::to_string(::getpid()));
  const std::string lags = std::string(FACEWORK_SOURCE_DIR) + "/samples/data/phasing.json";
  const RunResult ok =
      RunFacework("synth corpus " + (dir / "a").string() + " --utterances 2 --test 1 --no-beads --phasing " + lags);
  EXPECT_EQ(ok.status, 0) << ok.out;
  WriteFileAtomically(dir / "bad.json", R"({"format": "facework-phasing-lags", "format_version": 1, "onset": {}})");
  const RunResult bad = RunFacework("synth corpus " + (dir / "b").string() + " --utterances 2 --test 1 --phasing " +
                                    (dir / "bad.json").string());
  EXPECT_EQ(bad.status, 1);
  EXPECT_NE(bad.out.find("bad.json: /onset: missing required field \"silence\""), std::string::npos) << bad.out;
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace facework
