#include "fitting/articulatory_model.h"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>

#include "core/error.h"
#include "core/random.h"
#include "tests/temp_path.h"

namespace fs = std::filesystem;

namespace facework {
namespace {

// Head-frame beads driven by two known components plus noise.
MarkerSet MakeBeads(int frames, Eigen::MatrixXd* truth_params) {
  const int m = 8;
  std::vector<std::string> ids;
  for (int b = 0; b < m; ++b) ids.push_back("b" + std::to_string(b));
  MarkerSet set = MakeMarkerSet(ids, TimeBase(100.0), frames);
  Rng rng(11);
  truth_params->resize(frames, 2);
  for (int f = 0; f < frames; ++f) {
    const double a = std::sin(0.1 * f), c = std::cos(0.037 * f);
    (*truth_params)(f, 0) = a, (*truth_params)(f, 1) = c;
    for (int b = 0; b < m; ++b) {
      const Eigen::Vector3d rest(0.01 * b, -0.02 * (b % 3), 0.05);
      const Eigen::Vector3d open(0, -0.003 * (b % 3), 0.0005 * b);
      const Eigen::Vector3d round(0.001 * (b - 3.5), 0, 0.002);
      const Eigen::Vector3d noise(rng.Normal(), rng.Normal(), rng.Normal());
      set.SetMeasured(f, b, rest + a * open + c * round + 1e-6 * noise, 0, 1);
    }
  }
  return set;
}

std::vector<GuidedPcaStep> Recipe() {
  GuidedPcaStep open;
  open.name = "open";
  open.markers = {0, 1, 2, 3, 4, 5, 6, 7};
  GuidedPcaStep round = open;
  round.name = "round";
  return {open, round};
}

TEST(ArticulatoryModelTest, LearnsAndReconstructs) {
  Eigen::MatrixXd truth;
  MarkerSet beads = MakeBeads(300, &truth);
  beads.SetGap(10, 3);  // an incomplete frame is left out of learning
  const ArticulatoryModel model = LearnArticulatoryModel(beads, Recipe());
  EXPECT_EQ(model.training_frames, 299);
  EXPECT_EQ(model.bead_ids, beads.labels);
  const Eigen::MatrixXd a = FitParametersToBeads(model, beads);
  // Frame 10 still gets parameters from its other beads.
  EXPECT_TRUE(a.row(10).allFinite());
  for (int64_t f = 0; f < beads.num_frames(); f += 37) {
    for (int b = 0; b < model.num_beads(); ++b) {
      if (!beads.IsValid(f, b)) continue;
      EXPECT_LT((model.BeadAt(b, a.row(f).transpose()) - beads.Position(f, b)).norm(), 1e-5);
    }
  }
  EXPECT_LE(model.parameter_min[0], a.col(0).minCoeff() + 1e-9);
  EXPECT_EQ(model.ParameterIndex("round"), 1);
  EXPECT_EQ(model.ParameterIndex("smile"), -1);
}

// A bead measured 100 times worse than the others (every camera sees it
// partly hidden, say) gets a low weight, and the parameters then follow the
// other beads: with the weight ignored its error moves them.
TEST(ArticulatoryModelTest, ABadlyMeasuredBeadWeighsLess) {
  Eigen::MatrixXd truth;
  MarkerSet beads = MakeBeads(300, &truth);
  Rng rng(4);
  for (int64_t f = 0; f < beads.num_frames(); ++f) {
    const Eigen::Vector3d noise(rng.Normal(), rng.Normal(), rng.Normal());
    beads.SetMeasured(f, 5, beads.Position(f, 5) + 1e-4 * noise, 0, 1);
  }
  const ArticulatoryModel model = LearnArticulatoryModel(beads, Recipe());
  ASSERT_EQ(model.bead_weight.size(), 8);
  EXPECT_LT(model.bead_weight[5], 0.05);
  for (int b = 0; b < 8; ++b) {
    if (b != 5) {
      EXPECT_GT(model.bead_weight[b], 0.2) << "bead " << b;
    }
  }
  EXPECT_EQ(model.bead_weight.maxCoeff(), 1.0);  // the median bead and those below it
  // The same beads with bead 5 off by 0.5 mm.
  MarkerSet off = beads;
  for (int64_t f = 0; f < off.num_frames(); ++f) {
    off.SetMeasured(f, 5, beads.Position(f, 5) + Eigen::Vector3d(5e-4, 0, 0), 0, 1);
  }
  ArticulatoryModel unweighted = model;
  unweighted.bead_weight.resize(0);
  const Eigen::MatrixXd clean = FitParametersToBeads(model, beads);
  const double moved = (FitParametersToBeads(model, off) - clean).cwiseAbs().maxCoeff();
  const double moved_unweighted =
      (FitParametersToBeads(unweighted, off) - FitParametersToBeads(unweighted, beads)).cwiseAbs().maxCoeff();
  EXPECT_LT(moved, 0.05 * moved_unweighted);
  EXPECT_GT(moved_unweighted, 0.01);
}

TEST(ArticulatoryModelTest, TooFewCompleteFramesIsAnError) {
  Eigen::MatrixXd truth;
  MarkerSet beads = MakeBeads(5, &truth);
  EXPECT_THROW(LearnArticulatoryModel(beads, Recipe()), Error);
}

TEST(ArticulatoryModelTest, FileRoundTripWithMesh) {
  Eigen::MatrixXd truth;
  ArticulatoryModel model = LearnArticulatoryModel(MakeBeads(100, &truth), Recipe());
  MeshModel mesh;
  mesh.mean = Eigen::MatrixXd::Random(4, 3);
  mesh.loadings = {Eigen::MatrixXd::Random(4, 3), Eigen::MatrixXd::Random(4, 3)};
  mesh.triangles = {{0, 1, 2}, {0, 2, 3}};
  model.mesh = mesh;
  const fs::path path = TempPath("model_roundtrip.json");
  WriteArticulatoryModel(model, path);
  const ArticulatoryModel back = ReadArticulatoryModel(path);
  EXPECT_EQ(back.bead_ids, model.bead_ids);
  EXPECT_EQ(back.pca.names, model.pca.names);
  EXPECT_EQ(back.pca.mean, model.pca.mean);
  EXPECT_EQ(back.pca.loadings, model.pca.loadings);
  EXPECT_EQ(back.parameter_max, model.parameter_max);
  EXPECT_EQ(back.bead_weight, model.bead_weight);
  ASSERT_TRUE(back.mesh.has_value());
  EXPECT_EQ(back.mesh->mean, mesh.mean);
  EXPECT_EQ(back.mesh->loadings[1], mesh.loadings[1]);
  EXPECT_EQ(back.mesh->triangles, mesh.triangles);
  const TriangleMesh at = back.mesh->At(Eigen::Vector2d(0.5, -1.0));
  EXPECT_TRUE(at.vertices[2].isApprox(
      Eigen::Vector3d((mesh.mean.row(2) + 0.5 * mesh.loadings[0].row(2) - mesh.loadings[1].row(2)).transpose())));
}

TEST(ArticulatoryModelTest, MalformedFilesNameThePlace) {
  const fs::path path = TempPath("model_bad.json");
  const auto expect_error = [&](const std::string& text, const std::string& fragment) {
    std::ofstream(path) << text;
    try {
      ReadArticulatoryModel(path);
      ADD_FAILURE() << "no error for " << text;
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find(fragment), std::string::npos) << e.what();
    }
  };
  expect_error("{\"format\": \"other\"}", "/format");
  expect_error(R"({"format": "facework-articulatory-model", "format_version": 1, "training_frames": 1,
    "beads": ["a"], "parameters": [], "mean": [0, 0], "loadings": []})",
               "/mean: expected 3 numbers");
  expect_error(R"({"format": "facework-articulatory-model", "format_version": 1, "training_frames": 1,
    "beads": ["a"], "parameters": [{"name": "p", "variance_explained": 0.5, "min": 0, "max": 1}],
    "mean": [0, 0, 0], "loadings": []})",
               "/loadings: expected 1 loadings");
  expect_error("{\"format\": ", "model_bad.json");
  const std::string one_bead = R"("training_frames": 1, "beads": ["a"],
    "parameters": [{"name": "p", "variance_explained": 0.5, "min": 0, "max": 1}], "mean": [0, 0, 0],
    "loadings": [[1, 0, 0]])";
  expect_error(R"({"format": "facework-articulatory-model", "format_version": 1, "bead_weights": [1], )" + one_bead +
                   "}",
               "/bead_weights: expected no bead weights in a version 1 model");
  expect_error(R"({"format": "facework-articulatory-model", "format_version": 2, "bead_weights": [0], )" + one_bead +
                   "}",
               "/bead_weights/0: expected a weight in (0, 1]");
  expect_error(R"({"format": "facework-articulatory-model", "format_version": 2, "bead_weights": [1, 1], )" +
                   one_bead + "}",
               "/bead_weights");
  expect_error(R"({"format": "facework-articulatory-model", "format_version": 3, )" + one_bead + "}",
               "/format_version");
  // A version 1 model (before the weights) reads, every bead weighing 1.
  std::ofstream(path) << R"({"format": "facework-articulatory-model", "format_version": 1, )" + one_bead + "}";
  const ArticulatoryModel v1 = ReadArticulatoryModel(path);
  EXPECT_EQ(v1.bead_weight.size(), 0);
  EXPECT_EQ(v1.BeadWeight(0), 1.0);
}

// Beads that are an exact linear function of given parameters: the
// regression recovers mean and loadings, and the distance between the beads
// at two parameter sets is the direct one.
TEST(ArticulatoryModelTest, RegressesBeadsOnGivenParameters) {
  Rng rng(12);
  const int k = 3, m = 4, n = 60;
  Eigen::MatrixXd loadings(k, 3 * m), params(n, k);
  Eigen::RowVectorXd mean(3 * m);
  for (int i = 0; i < 3 * m; ++i) {
    mean[i] = rng.Normal(0, 0.05);
    for (int j = 0; j < k; ++j) loadings(j, i) = rng.Normal(0, 0.002);
  }
  for (int t = 0; t < n; ++t) {
    for (int j = 0; j < k; ++j) params(t, j) = rng.Normal(j, 1.0 + j);
  }
  const Eigen::MatrixXd beads = (params * loadings).rowwise() + mean;
  const std::vector<std::string> names = {"a", "b", "c"}, ids = {"p0", "p1", "p2", "p3"};
  const ArticulatoryModel model = RegressArticulatoryModel(params, names, beads, ids);
  EXPECT_LT((model.pca.loadings - loadings).cwiseAbs().maxCoeff(), 1e-12);
  EXPECT_LT((model.pca.mean - mean.transpose()).cwiseAbs().maxCoeff(), 1e-12);
  EXPECT_EQ(model.bead_ids, ids);
  EXPECT_DOUBLE_EQ(model.parameter_min[1], params.col(1).minCoeff());
  // Distance: one frame moved by 1 in parameter a, the other unchanged.
  Eigen::MatrixXd moved = params.topRows(2);
  moved(0, 0) += 1.0;
  double direct = 0;
  for (int b = 0; b < m; ++b) direct += loadings.block(0, 3 * b, 1, 3).squaredNorm();
  EXPECT_NEAR(BeadDistanceRms(model, moved, params.topRows(2)), std::sqrt(direct / (2.0 * m)), 1e-12);
  EXPECT_EQ(BeadDistanceRms(model, params, params), 0.0);
  // Collinear parameters, too few frames, NaN: errors.
  Eigen::MatrixXd collinear = params;
  collinear.col(2) = 2.0 * collinear.col(0);
  EXPECT_THROW(RegressArticulatoryModel(collinear, names, beads, ids), Error);
  EXPECT_THROW(RegressArticulatoryModel(params.topRows(5), names, beads.topRows(5), ids), Error);
  Eigen::MatrixXd nan = params;
  nan(3, 1) = std::nan("");
  EXPECT_THROW(RegressArticulatoryModel(nan, names, beads, ids), Error);
}

}  // namespace
}  // namespace facework
