// facework phase / evaluate / align / synthesize on a small generated corpus,
// and their errors on bad input.
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <string>

#include "hmm/htk_mmf_io.h"
#include "tests/cli/cli_test_util.h"

namespace fs = std::filesystem;

namespace facework {
namespace {

class HmmCli : public testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new fs::path(fs::temp_directory_path() / ("facework_hmm_cli_" + std::to_string(::getpid())));
    fs::remove_all(*dir_);
    const RunResult synth =
        RunFacework("synth corpus " + (*dir_ / "corpus").string() + " --utterances 40 --test 5 --no-beads --quiet");
    ASSERT_EQ(synth.status, 0) << synth.out;
  }
  static void TearDownTestSuite() {
    fs::remove_all(*dir_);
    delete dir_;
  }
  static fs::path* dir_;
};
fs::path* HmmCli::dir_ = nullptr;

TEST_F(HmmCli, PhaseThenEvaluateAlignAndSynthesize) {
  const std::string corpus = (*dir_ / "corpus").string(), models = (*dir_ / "models").string();
  const RunResult phase = RunFacework("phase " + corpus + " --models " + models + " --iterations 2");
  ASSERT_EQ(phase.status, 0) << phase.out;
  EXPECT_NE(phase.out.find("iteration 1"), std::string::npos) << phase.out;
  for (const char* f : {"models.json", "cmp.mmf", "dur.mmf", "trees.inf", "phasing_model.json"}) {
    EXPECT_TRUE(fs::exists(*dir_ / "models" / f)) << f;
  }
  // The model file is an HTK MMF that reads back.
  EXPECT_GT(ReadHtkMmf(*dir_ / "models" / "cmp.mmf").models.size(), 10u);
  const RunResult evaluate = RunFacework("evaluate " + corpus + " --models " + models);
  ASSERT_EQ(evaluate.status, 0) << evaluate.out;
  EXPECT_NE(evaluate.out.find("RMSE"), std::string::npos) << evaluate.out;
  const RunResult align = RunFacework("align " + corpus + " --models " + models + " --out " + (*dir_ / "aligned").string());
  ASSERT_EQ(align.status, 0) << align.out;
  EXPECT_FALSE(fs::is_empty(*dir_ / "aligned"));
  const RunResult synth =
      RunFacework("synthesize " + corpus + " --models " + models + " --out " + (*dir_ / "synth").string());
  ASSERT_EQ(synth.status, 0) << synth.out;
  EXPECT_FALSE(fs::is_empty(*dir_ / "synth"));
}

TEST_F(HmmCli, BadInputIsOneLine) {
  const RunResult missing = RunFacework("evaluate " + (*dir_ / "corpus").string() + " --models " +
                                        (*dir_ / "no_models").string());
  EXPECT_EQ(missing.status, 1) << missing.out;
  EXPECT_NE(missing.out.find("no_models"), std::string::npos) << missing.out;
  const RunResult no_corpus = RunFacework("phase " + (*dir_ / "nowhere").string() + " --models " +
                                          (*dir_ / "m2").string());
  EXPECT_EQ(no_corpus.status, 1) << no_corpus.out;
  EXPECT_NE(no_corpus.out.find("corpus.json"), std::string::npos) << no_corpus.out;
}

}  // namespace
}  // namespace facework
