#include "fitting/articulatory_model.h"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <limits>
#include <nlohmann/json.hpp>

#include "core/atomic_file.h"
#include "core/error.h"
#include "core/json_reader.h"
#include "core/strings.h"

namespace fs = std::filesystem;

namespace facework {
namespace {

constexpr const char* kFormatTag = "facework-articulatory-model";

// No bead weighs less (a residual 1000 times the typical one).
constexpr double kMinBeadWeight = 1e-6;

// The weights of ArticulatoryModel::bead_weight from the residuals of the
// unweighted fit of each training frame; the median is the upper one for an
// even number of beads.
Eigen::VectorXd BeadWeights(const GuidedPcaModel& pca, const Eigen::MatrixXd& data) {
  const Eigen::Index m = data.cols() / 3;
  if (m == 0) return Eigen::VectorXd();
  const Eigen::MatrixXd a = GuidedPcaParameters(pca, data);
  const Eigen::MatrixXd residual = (data.rowwise() - pca.mean.transpose()) - a * pca.loadings;
  Eigen::VectorXd rms(m);
  for (Eigen::Index b = 0; b < m; ++b) {
    rms[b] = std::sqrt(residual.middleCols<3>(3 * b).squaredNorm() / (3.0 * static_cast<double>(data.rows())));
  }
  std::vector<double> sorted(rms.data(), rms.data() + m);
  std::nth_element(sorted.begin(), sorted.begin() + m / 2, sorted.end());
  const double typical = sorted[static_cast<size_t>(m / 2)];
  Eigen::VectorXd weight = Eigen::VectorXd::Ones(m);
  if (!(typical > 0.0)) return weight;  // the model explains most beads exactly
  for (Eigen::Index b = 0; b < m; ++b) {
    if (rms[b] > typical) weight[b] = std::max(std::pow(typical / rms[b], 2), kMinBeadWeight);
  }
  return weight;
}

nlohmann::json ToJson(const Eigen::VectorXd& v) {
  nlohmann::json a = nlohmann::json::array();
  for (Eigen::Index i = 0; i < v.size(); ++i) a.push_back(v[i]);
  return a;
}

Eigen::VectorXd ReadVector(const JsonValue& value, Eigen::Index expected_size) {
  const size_t n = value.ArraySize();
  if (expected_size >= 0 && static_cast<Eigen::Index>(n) != expected_size) {
    value.Fail(StrCat("expected ", expected_size, " numbers, got ", n));
  }
  Eigen::VectorXd v(static_cast<Eigen::Index>(n));
  for (size_t i = 0; i < n; ++i) v[static_cast<Eigen::Index>(i)] = value.Element(i).Number();
  return v;
}

}  // namespace

TriangleMesh MeshModel::At(const Eigen::VectorXd& params) const {
  FACEWORK_CHECK_EQ(static_cast<size_t>(params.size()), loadings.size());
  Eigen::MatrixXd v = mean;
  for (size_t k = 0; k < loadings.size(); ++k) v += params[static_cast<Eigen::Index>(k)] * loadings[k];
  TriangleMesh mesh;
  mesh.vertices.resize(static_cast<size_t>(v.rows()));
  for (Eigen::Index i = 0; i < v.rows(); ++i) mesh.vertices[static_cast<size_t>(i)] = v.row(i).transpose();
  mesh.triangles = triangles;
  return mesh;
}

Eigen::Vector3d ArticulatoryModel::BeadAt(int m, const Eigen::VectorXd& params) const {
  Eigen::Vector3d x = pca.mean.segment<3>(3 * m);
  x += pca.loadings.middleCols<3>(3 * m).transpose() * params;
  return x;
}

int ArticulatoryModel::ParameterIndex(const std::string& name) const {
  for (size_t k = 0; k < pca.names.size(); ++k) {
    if (pca.names[k] == name) return static_cast<int>(k);
  }
  return -1;
}

void ArticulatoryModel::Check() const {
  const Eigen::Index m3 = 3 * static_cast<Eigen::Index>(bead_ids.size());
  FACEWORK_CHECK_EQ(pca.mean.size(), m3);
  FACEWORK_CHECK_EQ(pca.loadings.cols(), m3);
  FACEWORK_CHECK_EQ(pca.loadings.rows(), static_cast<Eigen::Index>(pca.names.size()));
  FACEWORK_CHECK_EQ(parameter_min.size(), pca.loadings.rows());
  FACEWORK_CHECK_EQ(parameter_max.size(), pca.loadings.rows());
  if (bead_weight.size() != 0) {
    FACEWORK_CHECK_EQ(bead_weight.size(), static_cast<Eigen::Index>(bead_ids.size()));
    FACEWORK_CHECK((bead_weight.array() > 0.0).all() && (bead_weight.array() <= 1.0).all());
  }
  if (mesh) {
    FACEWORK_CHECK_EQ(mesh->loadings.size(), pca.names.size());
    for (const Eigen::MatrixXd& l : mesh->loadings) FACEWORK_CHECK_EQ(l.rows(), mesh->mean.rows());
  }
}

Eigen::MatrixXd CompleteFrames(const MarkerSet& beads, std::vector<int64_t>* frames) {
  frames->clear();
  for (int64_t f = 0; f < beads.num_frames(); ++f) {
    bool complete = true;
    for (int m = 0; m < beads.num_markers() && complete; ++m) complete = beads.IsValid(f, m);
    if (complete) frames->push_back(f);
  }
  Eigen::MatrixXd data(static_cast<Eigen::Index>(frames->size()), 3 * beads.num_markers());
  for (size_t i = 0; i < frames->size(); ++i) {
    for (int m = 0; m < beads.num_markers(); ++m) {
      data.block<1, 3>(static_cast<Eigen::Index>(i), 3 * m) = beads.Position((*frames)[i], m).transpose();
    }
  }
  return data;
}

ArticulatoryModel LearnArticulatoryModel(const MarkerSet& beads, const std::vector<GuidedPcaStep>& recipe,
                                         const std::vector<std::string>& frame_class) {
  std::vector<int64_t> frames;
  const Eigen::MatrixXd data = CompleteFrames(beads, &frames);
  const size_t min_frames = 2 * (recipe.size() + 1);
  if (frames.size() < min_frames) {
    throw Error(StrCat("articulatory model: ", frames.size(), " frames have every bead; expected at least ",
                       min_frames, " for ", recipe.size(), " parameters (fill the gaps first: `facework fill`)"));
  }
  std::vector<std::string> classes;
  if (!frame_class.empty()) {
    FACEWORK_CHECK_EQ(static_cast<int64_t>(frame_class.size()), beads.num_frames());
    for (int64_t f : frames) classes.push_back(frame_class[static_cast<size_t>(f)]);
  }
  ArticulatoryModel model;
  model.bead_ids = beads.labels;
  model.pca = FitGuidedPca(data, recipe, classes);
  model.training_frames = static_cast<int64_t>(frames.size());
  model.bead_weight = BeadWeights(model.pca, data);
  const Eigen::MatrixXd all = FitParametersToBeads(model, beads);
  Eigen::MatrixXd a(static_cast<Eigen::Index>(frames.size()), all.cols());
  for (size_t i = 0; i < frames.size(); ++i) a.row(static_cast<Eigen::Index>(i)) = all.row(frames[i]);
  model.parameter_min = a.colwise().minCoeff().transpose();
  model.parameter_max = a.colwise().maxCoeff().transpose();
  model.Check();
  return model;
}

ArticulatoryModel RegressArticulatoryModel(const Eigen::MatrixXd& params, const std::vector<std::string>& names,
                                           const Eigen::MatrixXd& beads, const std::vector<std::string>& bead_ids) {
  const int64_t n = params.rows();
  const int k = static_cast<int>(params.cols());
  FACEWORK_CHECK_EQ(static_cast<int64_t>(names.size()), static_cast<int64_t>(k));
  FACEWORK_CHECK_EQ(beads.rows(), n);
  FACEWORK_CHECK_EQ(beads.cols(), 3 * static_cast<int64_t>(bead_ids.size()));
  if (n < 2 * (k + 1)) {
    throw Error(StrCat("bead regression: ", n, " frames; expected at least ", 2 * (k + 1), " for ", k, " parameters"));
  }
  if (!params.allFinite() || !beads.allFinite()) throw Error("bead regression: expected finite parameters and beads");
  const Eigen::RowVectorXd mean_a = params.colwise().mean();
  const Eigen::RowVectorXd mean_x = beads.colwise().mean();
  const Eigen::MatrixXd a = params.rowwise() - mean_a;
  const Eigen::MatrixXd x = beads.rowwise() - mean_x;
  const Eigen::ColPivHouseholderQR<Eigen::MatrixXd> qr(a);
  if (qr.rank() < k) {
    throw Error(StrCat("bead regression: the parameters ", Join(names, ", "), " are collinear (rank ", qr.rank(),
                       " of ", k, ")"));
  }
  ArticulatoryModel model;
  model.bead_ids = bead_ids;
  model.pca.names = names;
  model.pca.loadings = qr.solve(x);  // K x 3M
  model.pca.mean = (mean_x - mean_a * model.pca.loadings).transpose();
  const double total = x.squaredNorm();
  for (int j = 0; j < k; ++j) {
    const Eigen::VectorXd aj = a.col(j);
    const double share = (aj.transpose() * x).squaredNorm() / std::max(aj.squaredNorm(), 1e-300);
    model.pca.variance_explained.push_back(total > 0 ? share / total : 0.0);
  }
  model.parameter_min = params.colwise().minCoeff().transpose();
  model.parameter_max = params.colwise().maxCoeff().transpose();
  model.training_frames = n;
  model.Check();
  return model;
}

std::vector<int> ParameterColumns(const ArticulatoryModel& model, const std::vector<std::string>& channels) {
  std::vector<int> columns;
  std::vector<std::string> missing;
  for (const std::string& name : model.pca.names) {
    const auto it = std::find(channels.begin(), channels.end(), name);
    if (it == channels.end()) missing.push_back(name);
    columns.push_back(static_cast<int>(it - channels.begin()));
  }
  if (!missing.empty()) {
    throw Error(StrCat("the articulatory model's parameters ", Join(missing, ", "), " are not among the channels ",
                       Join(channels, ", ")));
  }
  return columns;
}

double BeadDistanceRms(const ArticulatoryModel& model, const Eigen::MatrixXd& a, const Eigen::MatrixXd& b) {
  FACEWORK_CHECK_EQ(a.rows(), b.rows());
  FACEWORK_CHECK_EQ(a.cols(), static_cast<int64_t>(model.num_parameters()));
  FACEWORK_CHECK_EQ(b.cols(), a.cols());
  if (a.rows() == 0 || model.num_beads() == 0) return 0.0;
  const Eigen::MatrixXd moved = (a - b) * model.pca.loadings;  // frames x 3M
  return std::sqrt(moved.squaredNorm() / static_cast<double>(a.rows() * model.num_beads()));
}

Eigen::MatrixXd FitParametersToBeads(const ArticulatoryModel& model, const MarkerSet& beads) {
  FACEWORK_CHECK_EQ(beads.num_markers(), model.num_beads());
  const int k = model.num_parameters();
  Eigen::MatrixXd out(beads.num_frames(), k);
  for (int64_t f = 0; f < beads.num_frames(); ++f) {
    Eigen::MatrixXd ata = Eigen::MatrixXd::Zero(k, k);
    Eigen::VectorXd atb = Eigen::VectorXd::Zero(k);
    int used = 0;
    for (int m = 0; m < beads.num_markers(); ++m) {
      if (!beads.IsValid(f, m)) continue;
      const Eigen::MatrixXd l = model.pca.loadings.middleCols<3>(3 * m);  // K x 3
      const double w = model.BeadWeight(m);
      ata += w * l * l.transpose();
      atb += w * l * (beads.Position(f, m) - model.pca.mean.segment<3>(3 * m));
      ++used;
    }
    if (used < k + 1) {
      out.row(f).setConstant(std::numeric_limits<double>::quiet_NaN());
      continue;
    }
    out.row(f) = ata.ldlt().solve(atb).transpose();
  }
  return out;
}

void WriteArticulatoryModel(const ArticulatoryModel& model, const fs::path& path) {
  model.Check();
  nlohmann::json j = {{"format", kFormatTag}, {"format_version", 2}, {"training_frames", model.training_frames}};
  j["beads"] = model.bead_ids;
  j["parameters"] = nlohmann::json::array();
  for (int k = 0; k < model.num_parameters(); ++k) {
    j["parameters"].push_back({{"name", model.pca.names[k]},
                               {"variance_explained", model.pca.variance_explained[k]},
                               {"min", model.parameter_min[k]},
                               {"max", model.parameter_max[k]}});
  }
  j["mean"] = ToJson(model.pca.mean);
  j["loadings"] = nlohmann::json::array();
  for (int k = 0; k < model.num_parameters(); ++k) j["loadings"].push_back(ToJson(model.pca.loadings.row(k)));
  if (model.bead_weight.size() != 0) j["bead_weights"] = ToJson(model.bead_weight);
  if (model.mesh) {
    nlohmann::json mesh;
    mesh["triangles"] = nlohmann::json::array();
    for (const auto& t : model.mesh->triangles) mesh["triangles"].push_back({t[0], t[1], t[2]});
    const auto flat = [](const Eigen::MatrixXd& m) {
      const Eigen::MatrixXd t = m.transpose();
      return ToJson(Eigen::Map<const Eigen::VectorXd>(t.data(), t.size()));
    };
    mesh["mean"] = flat(model.mesh->mean);
    mesh["loadings"] = nlohmann::json::array();
    for (const Eigen::MatrixXd& l : model.mesh->loadings) mesh["loadings"].push_back(flat(l));
    j["mesh"] = mesh;
  }
  WriteFileAtomically(path, j.dump(1) + "\n");
}

ArticulatoryModel ReadArticulatoryModel(const fs::path& path) {
  const nlohmann::json doc = JsonValue::ParseFile(path);
  const JsonValue root(doc, path.string(), "");
  root.ExpectOnlyKeys({"format", "format_version", "training_frames", "beads", "parameters", "mean", "loadings",
                       "bead_weights", "mesh"});
  if (root.Member("format").String() != kFormatTag) {
    root.Member("format").Fail(StrCat("expected \"", kFormatTag, "\", got ", root.Member("format").Got()));
  }
  const int64_t version = root.Member("format_version").IntegerInRange(1, 2);
  ArticulatoryModel model;
  model.training_frames = root.Member("training_frames").IntegerInRange(0, std::numeric_limits<int64_t>::max());
  const JsonValue beads = root.Member("beads");
  for (size_t i = 0; i < beads.ArraySize(); ++i) model.bead_ids.push_back(beads.Element(i).Identifier());
  if (model.bead_ids.empty()) beads.Fail("expected at least one bead");
  const Eigen::Index m3 = 3 * static_cast<Eigen::Index>(model.bead_ids.size());
  const JsonValue params = root.Member("parameters");
  const size_t k = params.ArraySize();
  model.parameter_min.resize(static_cast<Eigen::Index>(k));
  model.parameter_max.resize(static_cast<Eigen::Index>(k));
  for (size_t i = 0; i < k; ++i) {
    const JsonValue p = params.Element(i);
    p.ExpectOnlyKeys({"name", "variance_explained", "min", "max"});
    model.pca.names.push_back(p.Member("name").Identifier());
    model.pca.variance_explained.push_back(p.Member("variance_explained").NumberInRange(0.0, 1.0));
    model.parameter_min[static_cast<Eigen::Index>(i)] = p.Member("min").Number();
    model.parameter_max[static_cast<Eigen::Index>(i)] = p.Member("max").Number();
  }
  model.pca.mean = ReadVector(root.Member("mean"), m3);
  const JsonValue loadings = root.Member("loadings");
  if (loadings.ArraySize() != k) loadings.Fail(StrCat("expected ", k, " loadings (one per parameter)"));
  model.pca.loadings.resize(static_cast<Eigen::Index>(k), m3);
  for (size_t i = 0; i < k; ++i) {
    model.pca.loadings.row(static_cast<Eigen::Index>(i)) = ReadVector(loadings.Element(i), m3).transpose();
  }
  if (const auto weights = root.FindMember("bead_weights")) {
    if (version < 2) weights->Fail("expected no bead weights in a version 1 model");
    model.bead_weight = ReadVector(*weights, m3 / 3);
    for (Eigen::Index b = 0; b < model.bead_weight.size(); ++b) {
      if (!(model.bead_weight[b] > 0.0 && model.bead_weight[b] <= 1.0)) {
        weights->Element(static_cast<size_t>(b)).Fail("expected a weight in (0, 1]");
      }
    }
  }
  if (const auto mesh = root.FindMember("mesh")) {
    mesh->ExpectOnlyKeys({"triangles", "mean", "loadings"});
    MeshModel out;
    const Eigen::VectorXd mean = ReadVector(mesh->Member("mean"), -1);
    if (mean.size() % 3 != 0 || mean.size() == 0) mesh->Member("mean").Fail("expected 3 numbers per vertex");
    const Eigen::Index v = mean.size() / 3;
    out.mean = Eigen::Map<const Eigen::Matrix<double, Eigen::Dynamic, 3, Eigen::RowMajor>>(mean.data(), v, 3);
    const JsonValue tris = mesh->Member("triangles");
    for (size_t i = 0; i < tris.ArraySize(); ++i) {
      const JsonValue t = tris.Element(i);
      if (t.ArraySize() != 3) t.Fail("expected 3 vertex indices");
      out.triangles.push_back({static_cast<int>(t.Element(0).IntegerInRange(0, v - 1)),
                               static_cast<int>(t.Element(1).IntegerInRange(0, v - 1)),
                               static_cast<int>(t.Element(2).IntegerInRange(0, v - 1))});
    }
    const JsonValue ml = mesh->Member("loadings");
    if (ml.ArraySize() != k) ml.Fail(StrCat("expected ", k, " loadings (one per parameter)"));
    for (size_t i = 0; i < k; ++i) {
      const Eigen::VectorXd l = ReadVector(ml.Element(i), 3 * v);
      out.loadings.push_back(Eigen::Map<const Eigen::Matrix<double, Eigen::Dynamic, 3, Eigen::RowMajor>>(l.data(), v, 3));
    }
    model.mesh = std::move(out);
  }
  model.Check();
  return model;
}

}  // namespace facework
