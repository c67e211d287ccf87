#include "fitting/guided_pca.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>

#include "core/atomic_file.h"
#include "core/error.h"
#include "core/random.h"
#include "tests/hmm/test_util.h"

namespace facework {
namespace {
namespace fs = std::filesystem;

// Four markers: "jaw" moves markers 0-1, then "lip" moves marker 2 (and, less,
// marker 1); marker 3 only carries noise.
struct Synthetic {
  Eigen::MatrixXd data;
  Eigen::MatrixXd truth;  // frames x 2
};

Synthetic MakeData(int frames, double noise, uint64_t seed) {
  Rng rng(seed);
  Synthetic s;
  s.data.resize(frames, 12);
  s.truth.resize(frames, 2);
  Eigen::VectorXd base = Eigen::VectorXd::LinSpaced(12, 0.0, 0.011);
  Eigen::VectorXd jaw = Eigen::VectorXd::Zero(12), lip = Eigen::VectorXd::Zero(12);
  jaw.segment<6>(0) << 0.0, -0.004, 0.001, 0.0, -0.003, 0.0005;
  lip.segment<3>(3) << 0.0, 0.0005, 0.0002;
  lip.segment<3>(6) << 0.0, 0.002, 0.001;
  for (int f = 0; f < frames; ++f) {
    const double a = std::sin(0.05 * f) + 0.3 * rng.Normal();
    const double b = 0.4 * a + std::cos(0.13 * f) + 0.3 * rng.Normal();  // correlated with the jaw
    s.truth.row(f) << a, b;
    for (int c = 0; c < 12; ++c) s.data(f, c) = base(c) + a * jaw(c) + b * lip(c) + noise * rng.Normal();
  }
  return s;
}

std::vector<GuidedPcaStep> Recipe() {
  GuidedPcaStep jaw, lip;
  jaw.name = "jaw";
  jaw.markers = {0};
  lip.name = "lip";
  lip.markers = {2};
  return {jaw, lip};
}

double Correlation(const Eigen::VectorXd& a, const Eigen::VectorXd& b) {
  const Eigen::VectorXd x = a.array() - a.mean(), y = b.array() - b.mean();
  return x.dot(y) / std::sqrt(x.squaredNorm() * y.squaredNorm());
}

TEST(GuidedPcaTest, RecoversCorrelatedComponentsStepByStep) {
  const Synthetic s = MakeData(2000, 0.0, 1);
  const GuidedPcaModel model = FitGuidedPca(s.data, Recipe());
  ASSERT_EQ(model.names, (std::vector<std::string>{"jaw", "lip"}));
  const Eigen::MatrixXd a = GuidedPcaParameters(model, s.data);
  // The jaw from marker 0 alone; the lip after the jaw is regressed out. The
  // two true parameters are correlated, so the second step recovers the part
  // of the lip that the jaw does not predict (Badin et al.'s decorrelated
  // parameters): the residual of the true lip regressed on the true jaw.
  EXPECT_GT(std::abs(Correlation(a.col(0), s.truth.col(0))), 0.9999);
  const Eigen::VectorXd jaw = s.truth.col(0).array() - s.truth.col(0).mean();
  const Eigen::VectorXd lip = s.truth.col(1).array() - s.truth.col(1).mean();
  const Eigen::VectorXd lip_alone = lip - (jaw.dot(lip) / jaw.squaredNorm()) * jaw;
  EXPECT_GT(std::abs(Correlation(a.col(1), lip_alone)), 0.9999);
  // Noise-free data of two components are reconstructed exactly.
  const Eigen::MatrixXd rebuilt = (a * model.loadings).rowwise() + model.mean.transpose();
  EXPECT_LT((rebuilt - s.data).cwiseAbs().maxCoeff(), 1e-12);
  EXPECT_NEAR(model.variance_explained[0] + model.variance_explained[1], 1.0, 1e-9);
  // Loadings: marker 3 never moves.
  EXPECT_LT(model.loadings.block(0, 9, 2, 3).cwiseAbs().maxCoeff(), 1e-12);
  // Deterministic signs: the largest coordinate of each PC is positive, so the
  // same data give the same model.
  const GuidedPcaModel again = FitGuidedPca(s.data, Recipe());
  EXPECT_EQ(again.loadings, model.loadings);
}

TEST(GuidedPcaTest, FrameSubsetsAndCombinations) {
  const Synthetic s = MakeData(400, 0.00002, 2);
  std::vector<GuidedPcaStep> steps = Recipe();
  steps[0].frames.kind = FrameSelector::Kind::kClasses;
  steps[0].frames.classes = {"open"};
  steps[1].predictor = GuidedPcaStep::Predictor::kCombination;
  steps[1].combination = {{7, 1.0}};  // marker 2's y
  std::vector<std::string> classes(400, "closed");
  for (int f = 0; f < 400; f += 3) classes[f] = "open";
  const GuidedPcaModel model = FitGuidedPca(s.data, steps, classes);
  const Eigen::MatrixXd a = GuidedPcaParameters(model, s.data);
  EXPECT_GT(std::abs(Correlation(a.col(0), s.truth.col(0))), 0.999);
  EXPECT_GT(std::abs(Correlation(a.col(1), s.truth.col(1))), 0.9);
  // Errors: an empty subset, a missing class vector, a subset that does not vary.
  steps[0].frames.classes = {"nowhere"};
  EXPECT_ERROR_CONTAINS(FitGuidedPca(s.data, steps, classes), "selects 0 frames; expected at least 2");
  EXPECT_ERROR_CONTAINS(FitGuidedPca(s.data, steps, {}),  // classes needed, none given
                        "selects frames by phone class, but 0 classes were given for 400 frames");
  steps[0].frames.kind = FrameSelector::Kind::kList;
  steps[0].frames.frames = {3, 400};
  EXPECT_ERROR_CONTAINS(FitGuidedPca(s.data, steps, classes), ": frame 400 is outside [0, 400)");
  EXPECT_NO_THROW(FitGuidedPca(s.data, Recipe(), {}));   // none needed
}

TEST(GuidedPcaTest, RankDeficientSubsetIsAnError) {
  Synthetic s = MakeData(100, 0.0, 3);
  std::vector<GuidedPcaStep> steps = Recipe();
  steps[1].markers = {3};  // never moves
  try {
    FitGuidedPca(s.data, steps);
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("\"lip\""), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("rank-deficient"), std::string::npos) << e.what();
  }
  s.data(5, 2) = NAN;
  EXPECT_THROW(FitGuidedPca(s.data, Recipe()), Error);
}

TEST(GuidedPcaTest, RecipeFile) {
  std::vector<BeadSpec> beads = {{"b000", "chin_1", "blue", "chin", false, std::nullopt},
                                 {"b001", "jaw_1", "green", "jaw", false, std::nullopt},
                                 {"b002", "lip_1", "yellow", "upper_lip", false, std::nullopt},
                                 {"b003", "throat_1", "blue", "throat", false, std::nullopt}};
  const fs::path dir = fs::temp_directory_path() / ("facework_recipe_" + std::to_string(::getpid()));
  CreateFolders(dir);
  WriteFileAtomically(dir / "ok.json", R"({"steps": [
      {"name": "jaw_open", "beads": {"regions": ["chin", "jaw"]}},
      {"name": "lip", "beads": ["b002"], "frames": {"classes": ["rounded_vowel"]}},
      {"name": "throat", "predictor": {"combination": {"b003.y": 1.0}}, "frames": {"list": [1, 2, 3]}}]})");
  const std::vector<GuidedPcaStep> steps = ReadGuidedPcaRecipe(dir / "ok.json", beads);
  ASSERT_EQ(steps.size(), 3u);
  EXPECT_EQ(steps[0].markers, (std::vector<int>{0, 1}));
  EXPECT_EQ(steps[1].frames.kind, FrameSelector::Kind::kClasses);
  EXPECT_EQ(steps[2].combination, (std::vector<std::pair<int, double>>{{10, 1.0}}));
  EXPECT_EQ(steps[2].frames.frames, (std::vector<int64_t>{1, 2, 3}));
  const auto message = [&](const std::string& text) {
    WriteFileAtomically(dir / "bad.json", text);
    try {
      ReadGuidedPcaRecipe(dir / "bad.json", beads);
    } catch (const Error& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  EXPECT_NE(message(R"({"steps": [{"name": "x", "beads": ["b999"]}]})").find("/steps/0/beads/0"), std::string::npos);
  EXPECT_NE(message(R"({"steps": [{"name": "x", "beads": {"regions": ["elbow"]}}]})").find("face region"),
            std::string::npos);
  EXPECT_NE(message(R"({"steps": [{"name": "x"}]})").find("selects no bead"), std::string::npos);
  EXPECT_NE(message(R"({"steps": [{"name": "x", "beads": ["b000"], "frames": {"list": []}}]})").find("at least one"),
            std::string::npos);
  EXPECT_NE(message(R"({"steps": []})").find("at least one step"), std::string::npos);
  EXPECT_NE(message(R"({"steps": [{"name": "x", "predictor": {"combination": {"b000.w": 1}}}]})").find("b000.w"),
            std::string::npos);
  fs::remove_all(dir);
}

}  // namespace
}  // namespace facework
