// facework phase / evaluate / align / synthesize on a small generated corpus,
// and their errors on bad input.
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <string>

#include "hmm/hmm_binary_io.h"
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

// --binary stores the same models in one exact file; they load and
// evaluate as the text MMFs do.
TEST_F(HmmCli, BinaryModelsMatchText) {
  const std::string corpus = (*dir_ / "corpus").string();
  const fs::path text = *dir_ / "models_text", binary = *dir_ / "models_binary";
  const RunResult a = RunFacework("train " + corpus + " --ci --models " + text.string());
  ASSERT_EQ(a.status, 0) << a.out;
  const RunResult b = RunFacework("train " + corpus + " --ci --binary --models " + binary.string());
  ASSERT_EQ(b.status, 0) << b.out;
  EXPECT_TRUE(fs::exists(binary / "models.fwhmm"));
  EXPECT_FALSE(fs::exists(binary / "cmp.mmf"));
  HmmModelSet from_text = ReadHtkMmf(text / "cmp.mmf");
  ReadHtkDurationMmf(text / "dur.mmf", &from_text);
  EXPECT_EQ(ReadHmmModelSetBinary(binary / "models.fwhmm"), from_text);
  const RunResult ea = RunFacework("evaluate " + corpus + " --no-phasing --models " + text.string());
  const RunResult eb = RunFacework("evaluate " + corpus + " --no-phasing --models " + binary.string());
  ASSERT_EQ(ea.status, 0) << ea.out;
  ASSERT_EQ(eb.status, 0) << eb.out;
  EXPECT_EQ(ea.out, eb.out);
  // Retrained as text into the same folder: the binary file goes.
  ASSERT_EQ(RunFacework("train " + corpus + " --ci --models " + binary.string()).status, 0);
  EXPECT_FALSE(fs::exists(binary / "models.fwhmm"));
  EXPECT_TRUE(fs::exists(binary / "cmp.mmf"));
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
