#include "samples/corpus_generator.h"

#include <filesystem>

#include <unistd.h>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "core/atomic_file.h"
#include "core/error.h"
#include "core/json_reader.h"
#include "core/trajectory_io.h"
#include "segmentation/htk_label_io.h"
#include "segmentation/textgrid_io.h"

namespace facework {
namespace {
namespace fs = std::filesystem;

fs::path Generate(const std::string& name, int threads, int utterances = 6) {
  const fs::path dir = fs::temp_directory_path() / ("facework_corpus_" + std::to_string(::getpid()) + "_" + name);
  fs::remove_all(dir);
  CorpusOptions options;
  options.num_utterances = utterances;
  options.num_test = 2;
  options.seed = 4;
  options.threads = threads;
  GenerateCorpus(dir, options, NullJob());
  return dir;
}

TEST(GenerateCorpus, LayoutAndConsistency) {
  const fs::path dir = Generate("layout", 2);
  const nlohmann::json corpus = JsonValue::ParseFile(dir / "corpus.json");
  ASSERT_EQ(corpus["utterances"].size(), 6u);
  EXPECT_EQ(corpus["utterances"][3]["set"], "train");
  EXPECT_EQ(corpus["utterances"][4]["set"], "test");
  for (const auto& u : corpus["utterances"]) {
    const std::string id = u["id"];
    const Trajectory params = ReadTrajectory(dir / u["params"].get<std::string>());
    EXPECT_EQ(params.num_channels(), 6);
    EXPECT_EQ(params.num_frames(), u["frames"].get<int64_t>());
    EXPECT_EQ(params.CountValid(), params.num_frames() * 6);
    const TierDocument labels = ReadTextGrid(dir / u["labels"].get<std::string>());
    const IntervalTier lab = ReadHtkLabel(dir / u["htk_labels"].get<std::string>(), "phones");
    EXPECT_EQ(lab.Labels(), labels.FindIntervalTier("phones")->Labels());
    EXPECT_NEAR(labels.end_s(), u["duration_s"].get<double>(), 1e-9);
    // Measured = true + small noise.
    const Trajectory truth = ReadTrajectory(dir / "ground_truth" / "params" / (id + ".ftraj"));
    EXPECT_EQ(truth.num_channels(), 7);
    double sq = 0;
    for (int64_t f = 0; f < params.num_frames(); ++f) {
      for (int c = 0; c < 6; ++c) sq += std::pow(params.value(f, c) - truth.value(f, c), 2);
    }
    EXPECT_NEAR(std::sqrt(sq / (6.0 * params.num_frames())), 0.01, 0.002);
    const Trajectory beads = ReadTrajectory(dir / "ground_truth" / "beads_head" / (id + ".ftraj"));
    EXPECT_EQ(beads.num_channels(), 131 * 3);
    EXPECT_EQ(beads.num_frames(), params.num_frames());
  }
  const std::string boundaries = ReadFile(dir / "ground_truth" / "boundaries.csv");
  EXPECT_EQ(boundaries.rfind("utterance,segment,left,phone,context", 0), 0u);
  fs::remove_all(dir);
}

TEST(GenerateCorpus, DeterministicForAnyThreadCount) {
  const fs::path a = Generate("t1", 1, 4), b = Generate("t2", 2, 4);
  for (const char* file : {"corpus.json", "labels/u0003.TextGrid", "params/u0004.ftraj",
                           "ground_truth/beads_world/u0002.ftraj", "ground_truth/boundaries.csv"}) {
    EXPECT_EQ(ReadFile(a / file), ReadFile(b / file)) << file;
  }
  fs::remove_all(a);
  fs::remove_all(b);
}

TEST(CorpusOptions, InvalidInput) {
  CorpusOptions o;
  o.num_test = o.num_utterances;
  EXPECT_THROW(o.Check(), Error);
  o = CorpusOptions();
  o.num_utterances = 0;
  EXPECT_THROW(o.Check(), Error);
}

}  // namespace
}  // namespace facework
