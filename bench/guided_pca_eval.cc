// Evaluates the guided PCA (issue 5, part 4) on the virtual speaker's corpus,
// in one process, beside the baseline of a plain PCA
// (as many components as the recipe has steps): the correlation of each
// recovered parameter with its true counterpart, and
// the reconstruction RMS of the lower-face beads on the test utterances.
// Two bounds are printed beside them: the |r| of each true parameter read
// out of all bead coordinates by least squares fitted with the truth (what no
// linear method of the beads can exceed), and how far the generator's beads
// are from any linear model in its own parameters.
// The input is the corpus's bead positions in the head frame plus Gaussian
// noise of 0.1 mm per coordinate (about what triangulation leaves, see
// docs/RESULTS.md); the model is learnt on the training utterances and
// evaluated on the test ones.
//   bench_guided_pca_eval [--corpus DIR] [--noise-mm S] [--recipe FILE (default: DefaultGuidedPcaRecipe)]
//                         [--phone-set FILE (phone classes for the recipe's frame subsets;
//                          default samples/data/french_speaker.json)]
#include <Eigen/Eigenvalues>
#include <Eigen/QR>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <string>

#include "capture/session.h"
#include "core/error.h"
#include "core/json_reader.h"
#include "core/random.h"
#include "core/trajectory_io.h"
#include "core/strings.h"
#include "fitting/articulatory_model.h"
#include "fitting/guided_pca.h"
#include "segmentation/phone_classes.h"
#include "segmentation/tier_io.h"

namespace fs = std::filesystem;
using namespace facework;

namespace {

struct DataSet {
  Eigen::MatrixXd beads;   // frames x 3M, noisy
  Eigen::MatrixXd clean;   // frames x 3M
  Eigen::MatrixXd params;  // frames x the generator's parameters (FaceParamNames order: 6 speech + smile)
  std::vector<std::string> frame_class;  // per frame, from the acoustic labels ("" outside them)
  int64_t rows = 0;                      // frames held; the matrices grow by doubling until Trim
};

// Each frame's phone class from an utterance's acoustic phone tier.
void AppendClasses(DataSet* s, const Trajectory& beads, const IntervalTier& phones, const PhoneClassMap& classes) {
  for (int64_t f = 0; f < beads.num_frames(); ++f) {
    const double t = beads.time_base().SecondsAt(static_cast<double>(f));
    std::string c;
    for (const Interval& i : phones.intervals()) {
      if (t >= i.start_s && t < i.end_s) {
        const auto it = classes.find(i.label);
        if (it != classes.end()) c = it->second;
        break;
      }
    }
    s->frame_class.push_back(c);
  }
}

void Append(DataSet* s, const Trajectory& beads, const Trajectory& params, Rng* rng, double noise_m) {
  const int64_t start = s->rows;
  const int64_t n = beads.num_frames();
  if (start + n > s->beads.rows()) {
    const int64_t capacity = std::max<int64_t>(2 * s->beads.rows(), start + n);
    s->beads.conservativeResize(capacity, beads.num_channels());
    s->clean.conservativeResize(capacity, beads.num_channels());
    s->params.conservativeResize(capacity, params.num_channels());
  }
  s->rows += n;
  for (int64_t f = 0; f < n; ++f) {
    for (int c = 0; c < beads.num_channels(); ++c) {
      s->clean(start + f, c) = beads.value(f, c);
      s->beads(start + f, c) = beads.value(f, c) + noise_m * rng->Normal();
    }
    for (int p = 0; p < params.num_channels(); ++p) s->params(start + f, p) = params.value(f, p);
  }
}

void Trim(DataSet* s) {
  s->beads.conservativeResize(s->rows, Eigen::NoChange);
  s->clean.conservativeResize(s->rows, Eigen::NoChange);
  s->params.conservativeResize(s->rows, Eigen::NoChange);
}

double Correlation(const Eigen::VectorXd& a, const Eigen::VectorXd& b) {
  const Eigen::VectorXd x = a.array() - a.mean(), y = b.array() - b.mean();
  return x.dot(y) / std::sqrt(x.squaredNorm() * y.squaredNorm());
}

}  // namespace

int main(int argc, char** argv) {
  fs::path corpus = "build/demo/corpus";
  fs::path recipe_file;
  fs::path phone_set = "samples/data/french_speaker.json";
  double noise_mm = 0.1;
  for (int i = 1; i + 1 < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--corpus") corpus = argv[++i];
    if (a == "--noise-mm") noise_mm = std::stod(argv[++i]);
    if (a == "--recipe") recipe_file = argv[++i];
    if (a == "--phone-set") phone_set = argv[++i];
  }
  try {
    const nlohmann::json index = JsonValue::ParseFile(corpus / "corpus.json");
    const nlohmann::json layout = JsonValue::ParseFile(corpus / "ground_truth" / "beads.json");
    std::vector<BeadSpec> beads;
    for (const auto& b : layout["beads"]) {
      beads.push_back({b["id"], b["name"], b["colour"], b["region"], b["rigid"], std::nullopt});
    }
    const std::vector<GuidedPcaStep> recipe =
        recipe_file.empty() ? DefaultGuidedPcaRecipe(beads) : ReadGuidedPcaRecipe(recipe_file, beads);
    const PhoneClassMap classes = ReadPhoneClasses(phone_set);
    DataSet train, test;
    std::vector<std::string> true_names;
    Rng rng(7);
    for (const auto& u : index["utterances"]) {
      const std::string id = u["id"];
      const Trajectory b = ReadTrajectory(corpus / "ground_truth" / "beads_head" / (id + ".ftraj"));
      const Trajectory p = ReadTrajectory(corpus / "ground_truth" / "params" / (id + ".ftraj"));
      if (true_names.empty()) true_names = p.channel_names();
      if (p.channel_names() != true_names) throw Error(StrCat(id, ": the true parameters' channels differ"));
      DataSet* set = u["set"] == "train" ? &train : &test;
      Append(set, b, p, &rng, noise_mm * 1e-3);
      const TierDocument labels = ReadTiers(corpus / std::string(u["labels"]));
      const IntervalTier* phones = labels.FindIntervalTier("phones");
      if (phones == nullptr) throw Error(StrCat(std::string(u["labels"]), ": expected a tier \"phones\""));
      AppendClasses(set, b, *phones, classes);
    }
    Trim(&train);
    Trim(&test);
    const std::vector<std::string> names = {"jaw_open",  "jaw_advance", "lip_rounding",
                                            "upper_lip", "lower_lip",   "throat"};
    const auto model_index = [](const GuidedPcaModel& m, const std::string& name) {
      for (size_t k = 0; k < m.names.size(); ++k) {
        if (m.names[k] == name) return static_cast<int>(k);
      }
      throw Error("guided PCA eval: the recipe has no step " + name);
    };
    std::printf("guided PCA on %s: %lld train frames, %lld test frames, %zu beads, noise %.2f mm\n", corpus.c_str(),
                static_cast<long long>(train.beads.rows()), static_cast<long long>(test.beads.rows()), beads.size(),
                noise_mm);
    const GuidedPcaModel model = FitGuidedPca(train.beads, recipe, train.frame_class);
    std::printf("  recipe:");
    for (const std::string& n : model.names) std::printf(" %s", n.c_str());
    std::printf("\n");
    const Eigen::MatrixXd a = GuidedPcaParameters(model, test.beads);
    // Baseline: plain PCA, 6 components, matched to the parameters by best |r|.
    const Eigen::RowVectorXd mean = train.beads.colwise().mean();
    const Eigen::MatrixXd centred = train.beads.rowwise() - mean;
    const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(centred.transpose() * centred);
    const Eigen::MatrixXd pcs = eig.eigenvectors().rightCols(static_cast<Eigen::Index>(model.names.size()));
    const Eigen::MatrixXd pca_scores = (test.beads.rowwise() - mean) * pcs;
    // The ceiling of any linear method: each true parameter read out of all
    // the (noisy) bead coordinates by least squares fitted on the training
    // frames with the truth, applied to the test frames.
    const auto with_ones = [](const Eigen::MatrixXd& m) {
      Eigen::MatrixXd x(m.rows(), m.cols() + 1);
      x << m, Eigen::VectorXd::Ones(m.rows());
      return x;
    };
    const Eigen::MatrixXd train_x = with_ones(train.beads), test_x = with_ones(test.beads);
    const Eigen::LDLT<Eigen::MatrixXd> readout((train_x.transpose() * train_x).selfadjointView<Eigen::Lower>());
    const Eigen::MatrixXd readout_w = readout.solve(train_x.transpose() * train.params);
    const Eigen::MatrixXd read_out = test_x * readout_w;
    std::printf(
        "  parameter        variance   |r| guided PCA   |r| plain PCA (best component)   |r| guided vs the truth "
        "decorrelated from earlier steps   |r| linear read-out of the truth (ceiling)   target |r| >= 0.97\n");
    // The generator's channel of each recipe step (by name), -1 if none.
    std::vector<int> truth_of_step;
    for (const std::string& n : model.names) {
      const auto it = std::find(true_names.begin(), true_names.end(), n);
      truth_of_step.push_back(it == true_names.end() ? -1 : static_cast<int>(it - true_names.begin()));
    }
    for (int k = 0; k < 6; ++k) {
      const int truth =
          static_cast<int>(std::find(true_names.begin(), true_names.end(), names[k]) - true_names.begin());
      double best = 0.0;
      for (Eigen::Index j = 0; j < pca_scores.cols(); ++j) {
        best = std::max(best, std::abs(Correlation(pca_scores.col(j), test.params.col(truth))));
      }
      const int step = model_index(model, names[k]);
      // The true parameter with what the true parameters of the recipe's
      // earlier steps predict of it removed (least squares): what a
      // step-by-step method recovers when the true parameters are correlated.
      Eigen::VectorXd decorrelated = test.params.col(truth).array() - test.params.col(truth).mean();
      std::vector<int> earlier_truth;
      for (int j = 0; j < step; ++j) {
        if (truth_of_step[static_cast<size_t>(j)] >= 0) earlier_truth.push_back(truth_of_step[static_cast<size_t>(j)]);
      }
      if (!earlier_truth.empty()) {
        Eigen::MatrixXd earlier(test.params.rows(), static_cast<Eigen::Index>(earlier_truth.size()));
        for (size_t j = 0; j < earlier_truth.size(); ++j) {
          earlier.col(static_cast<Eigen::Index>(j)) = test.params.col(earlier_truth[j]);
        }
        earlier.rowwise() -= earlier.colwise().mean();
        decorrelated -= earlier * earlier.colPivHouseholderQr().solve(decorrelated);
      }
      std::printf("  %-14s %8.1f %%   %10.4f   %10.4f   %10.4f   %10.4f\n", names[k].c_str(),
                  100.0 * model.variance_explained[step], std::abs(Correlation(a.col(step), test.params.col(truth))),
                  best, std::abs(Correlation(a.col(step), decorrelated)),
                  std::abs(Correlation(read_out.col(truth), test.params.col(truth))));
    }
    // Reconstruction of the lower-face beads (not rigid, not forehead/nose/temple).
    const Eigen::MatrixXd rebuilt = (a * model.loadings).rowwise() + model.mean.transpose();
    const Eigen::MatrixXd rebuilt_pca = (pca_scores * pcs.transpose()).rowwise() + mean;
    // How far the generator is from linear: the clean test beads against a
    // linear model in the true parameters fitted on the training frames.
    std::vector<std::string> bead_ids;
    for (const BeadSpec& b : beads) bead_ids.push_back(b.id);
    const ArticulatoryModel in_truth = RegressArticulatoryModel(train.params, true_names, train.clean, bead_ids);
    const Eigen::MatrixXd linear = (test.params * in_truth.pca.loadings).rowwise() + in_truth.pca.mean.transpose();
    double sum = 0.0, sum_pca = 0.0, sum_linear = 0.0;
    int64_t count = 0;
    for (size_t m = 0; m < beads.size(); ++m) {
      if (beads[m].rigid || beads[m].region == "forehead" || beads[m].region == "nose" || beads[m].region == "temple") {
        continue;
      }
      for (int ax = 0; ax < 3; ++ax) {
        sum += (rebuilt.col(3 * m + ax) - test.clean.col(3 * m + ax)).squaredNorm();
        sum_pca += (rebuilt_pca.col(3 * m + ax) - test.clean.col(3 * m + ax)).squaredNorm();
        sum_linear += (linear.col(3 * m + ax) - test.clean.col(3 * m + ax)).squaredNorm();
      }
      count += test.beads.rows();
    }
    std::printf(
        "  lower-face reconstruction RMS vs the clean truth (per bead, 3-D): guided %.3f mm, plain PCA %.3f mm"
        "   (target < 0.5 mm)\n",
        1000.0 * std::sqrt(sum / count), 1000.0 * std::sqrt(sum_pca / count));
    std::printf("  the generator's departure from a linear model in its own parameters (same beads): %.3f mm\n",
                1000.0 * std::sqrt(sum_linear / count));
  } catch (const Error& e) {
    std::fprintf(stderr, "bench_guided_pca_eval: %s\n", e.what());
    return 1;
  }
  return 0;
}
