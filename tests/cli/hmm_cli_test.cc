// facework phase / evaluate / align / synthesize on a small generated corpus,
// and their errors on bad input.
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "core/atomic_file.h"
#include "core/trajectory.h"
#include "core/trajectory_io.h"
#include "fitting/articulatory_model.h"
#include "hmm/global_variance.h"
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
  for (const char* f : {"models.json", "cmp.mmf", "dur.mmf", "trees.inf", "dur.inf", "phasing_model.json", "gv.json"}) {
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
  const RunResult hsmm =
      RunFacework("align " + corpus + " --models " + models + " --hsmm --out " + (*dir_ / "aligned_hsmm").string());
  ASSERT_EQ(hsmm.status, 0) << hsmm.out;
  EXPECT_EQ(std::distance(fs::directory_iterator(*dir_ / "aligned"), fs::directory_iterator()),
            std::distance(fs::directory_iterator(*dir_ / "aligned_hsmm"), fs::directory_iterator()));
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
  // Tied triphones with their duration tree: the binary set restores the
  // tree's leaves as the duration MMF does, and evaluates the same.
  const fs::path cd_text = *dir_ / "models_cd_text", cd_binary = *dir_ / "models_cd_binary";
  ASSERT_EQ(RunFacework("train " + corpus + " --models " + cd_text.string()).status, 0);
  ASSERT_EQ(RunFacework("train " + corpus + " --binary --models " + cd_binary.string()).status, 0);
  EXPECT_TRUE(fs::exists(cd_binary / "dur.inf"));
  const RunResult ct = RunFacework("evaluate " + corpus + " --no-phasing --models " + cd_text.string());
  const RunResult cb = RunFacework("evaluate " + corpus + " --no-phasing --models " + cd_binary.string());
  ASSERT_EQ(ct.status, 0) << ct.out;
  EXPECT_EQ(ct.out, cb.out);
}

// --bead-model: the error also on the beads of an articulatory model, which
// scales with the model's loadings; a model of other parameters is refused.
TEST_F(HmmCli, EvaluatesOnTheBeadsOfAModel) {
  const std::string corpus = (*dir_ / "corpus").string();
  const fs::path models = *dir_ / "models_ci";
  ASSERT_EQ(RunFacework("train " + corpus + " --ci --models " + models.string()).status, 0);
  const std::vector<std::string> channels = {"jaw_open", "jaw_advance", "lip_rounding", "upper_lip", "lower_lip", "throat"};
  auto write_model = [&](double mm_per_unit, const std::vector<std::string>& names, const fs::path& path) {
    ArticulatoryModel model;
    model.bead_ids = {"p0"};
    model.pca.names = names;
    model.pca.mean = Eigen::VectorXd::Zero(3);
    model.pca.loadings = Eigen::MatrixXd::Zero(static_cast<Eigen::Index>(names.size()), 3);
    model.pca.loadings.col(0).setConstant(mm_per_unit / 1000);
    model.pca.variance_explained.assign(names.size(), 0.0);
    model.parameter_min = Eigen::VectorXd::Constant(static_cast<Eigen::Index>(names.size()), -1);
    model.parameter_max = Eigen::VectorXd::Constant(static_cast<Eigen::Index>(names.size()), 1);
    WriteArticulatoryModel(model, path);
  };
  write_model(1.0, channels, *dir_ / "one_mm.json");
  write_model(2.0, channels, *dir_ / "two_mm.json");
  auto bead_mm = [&](const fs::path& model) {
    const RunResult r =
        RunFacework("evaluate " + corpus + " --no-phasing --models " + models.string() + " --bead-model " + model.string());
    EXPECT_EQ(r.status, 0) << r.out;
    const size_t at = r.out.find("on the beads ");
    EXPECT_NE(at, std::string::npos) << r.out;
    return at == std::string::npos ? 0.0 : std::stod(r.out.substr(at + 13));
  };
  const double one = bead_mm(*dir_ / "one_mm.json"), two = bead_mm(*dir_ / "two_mm.json");
  EXPECT_GT(one, 0.0);
  EXPECT_NEAR(two, 2 * one, 1e-3 * one + 2e-4);
  std::vector<std::string> other = channels;
  other[5] = "tongue_tip";
  write_model(1.0, other, *dir_ / "other.json");
  const RunResult bad =
      RunFacework("evaluate " + corpus + " --models " + models.string() + " --bead-model " + (*dir_ / "other.json").string());
  EXPECT_EQ(bad.status, 1) << bad.out;
  EXPECT_NE(bad.out.find("other.json"), std::string::npos) << bad.out;
  EXPECT_NE(bad.out.find("tongue_tip"), std::string::npos) << bad.out;
}

// train writes the training utterances' global variance; --gv generates with
// it (a different RMSE than plain MLPG) and says so; a folder without gv.json
// is named.
TEST_F(HmmCli, GenerationWithGlobalVariance) {
  const std::string corpus = (*dir_ / "corpus").string();
  const fs::path models = *dir_ / "models_gv";
  ASSERT_EQ(RunFacework("train " + corpus + " --ci --models " + models.string()).status, 0);
  ASSERT_TRUE(fs::exists(models / "gv.json"));
  const GlobalVariance gv = GlobalVariance::Load(models / "gv.json");
  EXPECT_EQ(gv.num_utterances, 35);
  const RunResult plain = RunFacework("evaluate " + corpus + " --no-phasing --models " + models.string());
  const RunResult with_gv = RunFacework("evaluate " + corpus + " --no-phasing --gv --models " + models.string());
  ASSERT_EQ(plain.status, 0) << plain.out;
  ASSERT_EQ(with_gv.status, 0) << with_gv.out;
  EXPECT_NE(with_gv.out.find("acoustic with global variance"), std::string::npos) << with_gv.out;
  const auto rmse = [](const std::string& out) {
    const size_t at = out.find("RMSE ");
    return at == std::string::npos ? 0.0 : std::stod(out.substr(at + 5));
  };
  EXPECT_GT(rmse(plain.out), 0.0);
  EXPECT_NE(rmse(plain.out), rmse(with_gv.out));
  const RunResult synth = RunFacework("synthesize " + corpus + " --gv --models " + models.string() + " --out " +
                                      (*dir_ / "synth_gv").string());
  ASSERT_EQ(synth.status, 0) << synth.out;
  EXPECT_NE(synth.out.find("with global variance"), std::string::npos) << synth.out;
  fs::remove(models / "gv.json");
  const RunResult missing = RunFacework("evaluate " + corpus + " --gv --models " + models.string());
  EXPECT_EQ(missing.status, 1) << missing.out;
  EXPECT_NE(missing.out.find("gv.json: not found"), std::string::npos) << missing.out;
}

// train prints every training iteration's log-likelihood (HInit, HRest,
// HERest), and reports the variances that a channel without variation
// drives to the floor.
TEST_F(HmmCli, TrainingPrintsItsIterationsAndReportsFlooredVariances) {
  const fs::path corpus = *dir_ / "corpus_flat";
  fs::remove_all(corpus);
  fs::copy(*dir_ / "corpus", corpus, fs::copy_options::recursive);
  for (const fs::directory_entry& e : fs::directory_iterator(corpus / "params")) {
    Trajectory t = ReadTrajectoryBinary(e.path());
    const int throat = t.ChannelIndex("throat");
    ASSERT_GE(throat, 0);
    for (int64_t f = 0; f < t.num_frames(); ++f) t.Set(f, throat, 0.25);
    WriteTrajectoryBinary(t, e.path());
  }
  const RunResult plain = RunFacework("train " + (*dir_ / "corpus").string() + " --ci --models " +
                                      (*dir_ / "models_iterations").string());
  ASSERT_EQ(plain.status, 0) << plain.out;
  for (const char* line : {"HInit iteration 1: log-likelihood/frame ", "HRest iteration 5: log-likelihood/frame ",
                           "HERest iteration 3: log-likelihood/frame "}) {
    EXPECT_NE(plain.out.find(line), std::string::npos) << line << " in " << plain.out;
  }
  const RunResult flat =
      RunFacework("train " + corpus.string() + " --ci --models " + (*dir_ / "models_flat").string());
  ASSERT_EQ(flat.status, 0) << flat.out;
  // The floored count of the last HERest iteration (0 when not said): the
  // flat channel's static, delta and acceleration variances reach the floor
  // in most states.
  const auto floored = [](const std::string& out) {
    const size_t line = out.find("HERest iteration 3:");
    const size_t end = out.find('\n', line);
    const size_t at = out.rfind(", ", out.find(" variance element(s) floored", line));
    if (line == std::string::npos || at == std::string::npos || at < line || at > end) return 0;
    return std::stoi(out.substr(at + 2));
  };
  EXPECT_GE(floored(flat.out), floored(plain.out) + 100) << plain.out << flat.out;
  // No GV can be learnt from a constant channel: said, and the models saved.
  EXPECT_NE(flat.out.find("warning: no global variance saved"), std::string::npos) << flat.out;
  EXPECT_FALSE(fs::exists(*dir_ / "models_flat" / "gv.json"));
  EXPECT_TRUE(fs::exists(*dir_ / "models_flat" / "models.json"));
}

// The other meaning of "gestural boundaries" (issue 6, part 6): retraining
// on the unconstrained alignment itself; an unknown mode is named.
TEST_F(HmmCli, PhaseOnTheAlignmentItself) {
  const std::string corpus = (*dir_ / "corpus").string(), models = (*dir_ / "models_alignment").string();
  const RunResult phase =
      RunFacework("phase " + corpus + " --ci --boundaries alignment --iterations 1 --models " + models);
  ASSERT_EQ(phase.status, 0) << phase.out;
  EXPECT_NE(phase.out.find("phase: iteration 1"), std::string::npos) << phase.out;
  EXPECT_TRUE(fs::exists(fs::path(models) / "phasing_model.json"));
  const RunResult evaluate = RunFacework("evaluate " + corpus + " --models " + models);
  ASSERT_EQ(evaluate.status, 0) << evaluate.out;
  EXPECT_NE(evaluate.out.find("evaluate: phased"), std::string::npos) << evaluate.out;
  const RunResult bad = RunFacework("phase " + corpus + " --boundaries guess --models " + models);
  EXPECT_EQ(bad.status, 1);
  EXPECT_NE(bad.out.find("--boundaries: expected lags or alignment, got \"guess\""), std::string::npos) << bad.out;
}

// --states and HTK regression windows: saved with the models, so evaluate
// and synthesize build the same features and generate with the same W;
// --mlpg-edges hts changes the result a little.
TEST_F(HmmCli, StatesAndWindowsAreConfigurable) {
  const std::string corpus = (*dir_ / "corpus").string();
  const fs::path models = *dir_ / "models_windows";
  const RunResult train = RunFacework("train " + corpus + " --ci --states 5 --delta-width 2 --acceleration-width 1 "
                                      "--models " + models.string());
  ASSERT_EQ(train.status, 0) << train.out;
  const HmmModelSet set = ReadHtkMmf(models / "cmp.mmf");
  ASSERT_FALSE(set.models.empty());
  EXPECT_EQ(set.models[0].num_states(), 5);
  // 6 channels x (static + delta + acceleration).
  EXPECT_EQ(set.vector_size, 18);
  const std::string index = ReadFile(models / "models.json");
  EXPECT_NE(index.find("\"format_version\": 3"), std::string::npos) << index;
  EXPECT_NE(index.find("\"windows\""), std::string::npos) << index;
  const RunResult replicate = RunFacework("evaluate " + corpus + " --no-phasing --models " + models.string());
  const RunResult hts = RunFacework("evaluate " + corpus + " --no-phasing --mlpg-edges hts --models " + models.string());
  ASSERT_EQ(replicate.status, 0) << replicate.out;
  ASSERT_EQ(hts.status, 0) << hts.out;
  EXPECT_NE(replicate.out, hts.out);
  const RunResult bad = RunFacework("evaluate " + corpus + " --mlpg-edges zero --models " + models.string());
  EXPECT_EQ(bad.status, 1);
  EXPECT_NE(bad.out.find("--mlpg-edges: expected replicate or hts, got \"zero\""), std::string::npos) << bad.out;
  const RunResult accel_only = RunFacework("train " + corpus + " --ci --acceleration-width 1 --models " +
                                           (*dir_ / "models_bad").string());
  EXPECT_EQ(accel_only.status, 1);
  EXPECT_NE(accel_only.out.find("--acceleration-width needs --delta-width >= 1"), std::string::npos)
      << accel_only.out;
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
  const RunResult bad_aligner = RunFacework("phase " + (*dir_ / "corpus").string() + " --models " +
                                            (*dir_ / "m3").string() + " --align-with tribones");
  EXPECT_EQ(bad_aligner.status, 1) << bad_aligner.out;
  EXPECT_NE(bad_aligner.out.find("--align-with: expected static-phones, phones or triphones, got \"tribones\""),
            std::string::npos)
      << bad_aligner.out;
}

}  // namespace
}  // namespace facework
