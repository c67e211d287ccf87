#include "fitting/guided_pca.h"

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <set>

#include "core/error.h"
#include "core/json_reader.h"
#include "core/strings.h"

namespace facework {
namespace {

std::vector<int64_t> SelectedFrames(const GuidedPcaStep& step, int64_t num_frames,
                                    const std::vector<std::string>& frame_class) {
  std::vector<int64_t> rows;
  switch (step.frames.kind) {
    case FrameSelector::Kind::kAll:
      for (int64_t f = 0; f < num_frames; ++f) rows.push_back(f);
      break;
    case FrameSelector::Kind::kClasses: {
      if (static_cast<int64_t>(frame_class.size()) != num_frames) {
        throw Error(StrCat("guided PCA: step ", Quote(step.name), " selects frames by phone class, but ",
                           frame_class.size(), " classes were given for ", num_frames, " frames"));
      }
      const std::set<std::string> wanted(step.frames.classes.begin(), step.frames.classes.end());
      for (int64_t f = 0; f < num_frames; ++f) {
        if (wanted.count(frame_class[f])) rows.push_back(f);
      }
      break;
    }
    case FrameSelector::Kind::kList:
      for (int64_t f : step.frames.frames) {
        if (f < 0 || f >= num_frames) {
          throw Error(
              StrCat("guided PCA: step ", Quote(step.name), ": frame ", f, " is outside [0, ", num_frames, ")"));
        }
        rows.push_back(f);
      }
      break;
  }
  return rows;
}

}  // namespace

GuidedPcaModel FitGuidedPca(const Eigen::MatrixXd& data, const std::vector<GuidedPcaStep>& steps,
                            const std::vector<std::string>& frame_class) {
  const int64_t n = data.rows();
  const int64_t d = data.cols();
  if (n < 2) throw Error(StrCat("guided PCA: needs at least 2 frames, got ", n));
  if (!data.allFinite()) throw Error("guided PCA: the data hold non-finite values; expected complete frames");
  GuidedPcaModel model;
  model.mean = data.colwise().mean().transpose();
  Eigen::MatrixXd residual = data.rowwise() - model.mean.transpose();
  const double total = residual.squaredNorm();
  if (!(total > 0)) throw Error("guided PCA: the data do not vary");
  model.loadings.resize(static_cast<Eigen::Index>(steps.size()), d);
  for (size_t k = 0; k < steps.size(); ++k) {
    const GuidedPcaStep& step = steps[k];
    const std::vector<int64_t> rows = SelectedFrames(step, n, frame_class);
    if (rows.size() < 2) {
      throw Error(
          StrCat("guided PCA: step ", Quote(step.name), " selects ", rows.size(), " frames; expected at least 2"));
    }
    Eigen::VectorXd predictor(n);
    if (step.predictor == GuidedPcaStep::Predictor::kFirstComponent) {
      if (step.markers.empty()) throw Error(StrCat("guided PCA: step ", Quote(step.name), " names no bead"));
      std::vector<int64_t> cols;
      for (int m : step.markers) {
        FACEWORK_CHECK(m >= 0 && 3 * m + 2 < d);
        for (int a = 0; a < 3; ++a) cols.push_back(3 * m + a);
      }
      Eigen::MatrixXd sub(rows.size(), cols.size());
      for (size_t i = 0; i < rows.size(); ++i) {
        for (size_t j = 0; j < cols.size(); ++j) sub(i, j) = residual(rows[i], cols[j]);
      }
      const Eigen::RowVectorXd sub_mean = sub.colwise().mean();
      sub.rowwise() -= sub_mean;
      const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(sub.transpose() * sub / (rows.size() - 1.0));
      const Eigen::Index top = eig.eigenvalues().size() - 1;
      const double leading = eig.eigenvalues()(top);
      if (!(leading > 1e-14 * std::max(1.0, eig.eigenvalues().cwiseAbs().maxCoeff())) || !(leading > 1e-18)) {
        throw Error(StrCat("guided PCA: step ", Quote(step.name),
                           ": its beads do not vary on its frames "
                           "(rank-deficient subset); expected a subset with motion"));
      }
      Eigen::VectorXd direction = eig.eigenvectors().col(top);
      Eigen::Index largest;
      direction.cwiseAbs().maxCoeff(&largest);
      if (direction(largest) < 0) direction = -direction;
      for (int64_t f = 0; f < n; ++f) {
        double score = 0.0;
        for (size_t j = 0; j < cols.size(); ++j) score += (residual(f, cols[j]) - sub_mean(j)) * direction(j);
        predictor(f) = score;
      }
    } else {
      if (step.combination.empty()) throw Error(StrCat("guided PCA: step ", Quote(step.name), " has no combination"));
      predictor.setZero();
      for (const auto& [col, weight] : step.combination) {
        FACEWORK_CHECK(col >= 0 && col < d);
        predictor += weight * residual.col(col);
      }
    }
    // Unit variance over the step's frames, zero mean over all frames.
    predictor.array() -= predictor.mean();
    double var = 0.0, mean = 0.0;
    for (int64_t f : rows) mean += predictor(f) / rows.size();
    for (int64_t f : rows) var += (predictor(f) - mean) * (predictor(f) - mean) / (rows.size() - 1.0);
    if (!(var > 1e-24)) {
      throw Error(StrCat("guided PCA: step ", Quote(step.name),
                         ": its predictor does not vary on its frames "
                         "(rank-deficient); expected one with motion"));
    }
    predictor /= std::sqrt(var);
    const Eigen::RowVectorXd loading = predictor.transpose() * residual / predictor.squaredNorm();
    const double before = residual.squaredNorm();
    residual -= predictor * loading;
    model.loadings.row(static_cast<Eigen::Index>(k)) = loading;
    model.variance_explained.push_back((before - residual.squaredNorm()) / total);
    model.names.push_back(step.name);
  }
  return model;
}

Eigen::MatrixXd GuidedPcaParameters(const GuidedPcaModel& model, const Eigen::MatrixXd& data) {
  FACEWORK_CHECK_EQ(data.cols(), model.mean.size());
  const Eigen::MatrixXd centred = data.rowwise() - model.mean.transpose();
  const Eigen::MatrixXd gram = model.loadings * model.loadings.transpose();
  const Eigen::LDLT<Eigen::MatrixXd> ldlt(gram);
  if (ldlt.info() != Eigen::Success) throw Error("guided PCA: the loadings are linearly dependent");
  return ldlt.solve(model.loadings * centred.transpose()).transpose();
}

std::vector<GuidedPcaStep> DefaultGuidedPcaRecipe(const std::vector<BeadSpec>& beads) {
  const auto of = [&](std::initializer_list<const char*> regions, const char* step) {
    std::vector<int> markers;
    for (size_t b = 0; b < beads.size(); ++b) {
      for (const char* r : regions) {
        if (beads[b].region == r) markers.push_back(static_cast<int>(b));
      }
    }
    if (markers.empty()) {
      throw Error(StrCat("guided PCA: the default recipe's step ", Quote(step), " finds no bead in regions ",
                         Join(std::vector<std::string>(regions.begin(), regions.end()), ", ")));
    }
    return markers;
  };
  std::vector<GuidedPcaStep> steps;
  const auto add = [&](const char* name, std::vector<int> markers) {
    GuidedPcaStep s;
    s.name = name;
    s.markers = std::move(markers);
    steps.push_back(s);
  };
  add("jaw_open", of({"chin", "jaw"}, "jaw_open"));
  add("lip_rounding", of({"upper_lip", "lower_lip", "lip_corner"}, "lip_rounding"));
  add("jaw_advance", of({"chin", "jaw"}, "jaw_advance"));
  if (std::any_of(beads.begin(), beads.end(), [](const BeadSpec& b) { return b.region == "cheek"; })) {
    add("smile", of({"cheek"}, "smile"));
  }
  add("upper_lip", of({"upper_lip"}, "upper_lip"));
  add("lower_lip", of({"lower_lip"}, "lower_lip"));
  add("throat", of({"throat"}, "throat"));
  return steps;
}

std::vector<GuidedPcaStep> ReadGuidedPcaRecipe(const std::filesystem::path& path, const std::vector<BeadSpec>& beads) {
  const auto index_of = [&](const std::string& id) {
    for (size_t m = 0; m < beads.size(); ++m) {
      if (beads[m].id == id) return static_cast<int>(m);
    }
    return -1;
  };
  const nlohmann::json json = JsonValue::ParseFile(path);
  const JsonValue root(json, path.string(), "");
  root.ExpectOnlyKeys({"steps"});
  const JsonValue list = root.Member("steps");
  if (list.ArraySize() == 0) list.Fail("expected at least one step");
  std::vector<GuidedPcaStep> steps;
  for (size_t i = 0; i < list.ArraySize(); ++i) {
    const JsonValue s = list.Element(i);
    s.ExpectOnlyKeys({"name", "beads", "frames", "predictor"});
    GuidedPcaStep step;
    step.name = s.Member("name").Identifier();
    if (const std::optional<JsonValue> b = s.FindMember("beads")) {
      if (b->raw().is_array()) {
        for (size_t k = 0; k < b->ArraySize(); ++k) {
          const JsonValue id = b->Element(k);
          const int index = index_of(id.String());
          if (index < 0) id.Fail(StrCat("expected a bead id of the session, got ", Quote(id.String())));
          step.markers.push_back(index);
        }
      } else {
        b->ExpectOnlyKeys({"regions"});
        const JsonValue regions = b->Member("regions");
        for (size_t k = 0; k < regions.ArraySize(); ++k) {
          const std::string region = regions.Element(k).String();
          const std::vector<std::string>& known = BeadRegions();
          if (std::find(known.begin(), known.end(), region) == known.end()) {
            regions.Element(k).Fail(StrCat("expected a face region (", Join(known, ", "), "), got ", Quote(region)));
          }
          for (size_t m = 0; m < beads.size(); ++m) {
            if (beads[m].region == region) step.markers.push_back(static_cast<int>(m));
          }
        }
      }
    }
    if (const std::optional<JsonValue> f = s.FindMember("frames")) {
      if (f->raw().is_string()) {
        if (f->String() != "all") f->Fail(StrCat("expected \"all\", {\"classes\": [...]} or {\"list\": [...]}"));
      } else {
        f->ExpectOnlyKeys({"classes", "list"});
        if (const std::optional<JsonValue> c = f->FindMember("classes")) {
          step.frames.kind = FrameSelector::Kind::kClasses;
          for (size_t k = 0; k < c->ArraySize(); ++k) step.frames.classes.push_back(c->Element(k).String());
          if (step.frames.classes.empty()) c->Fail("expected at least one phone class");
        } else if (const std::optional<JsonValue> l = f->FindMember("list")) {
          step.frames.kind = FrameSelector::Kind::kList;
          for (size_t k = 0; k < l->ArraySize(); ++k) {
            step.frames.frames.push_back(l->Element(k).IntegerInRange(0, int64_t{1} << 40));
          }
          if (step.frames.frames.empty()) l->Fail("expected at least one frame");
        } else {
          f->Fail("expected \"classes\" or \"list\"");
        }
      }
    }
    if (const std::optional<JsonValue> p = s.FindMember("predictor")) {
      if (p->raw().is_string()) {
        if (p->String() != "first_component") p->Fail("expected \"first_component\" or {\"combination\": {...}}");
      } else {
        p->ExpectOnlyKeys({"combination"});
        const JsonValue c = p->Member("combination");
        step.predictor = GuidedPcaStep::Predictor::kCombination;
        for (const std::string& key : c.Keys()) {
          const size_t dot = key.rfind('.');
          const std::string id = dot == std::string::npos ? key : key.substr(0, dot);
          const std::string axis = dot == std::string::npos ? "" : key.substr(dot + 1);
          const int index = index_of(id);
          if (index < 0 || (axis != "x" && axis != "y" && axis != "z")) {
            c.Fail(StrCat("expected keys <bead id>.x|y|z of the session, got ", Quote(key)));
          }
          step.combination.emplace_back(3 * index + (axis[0] - 'x'), c.Member(key).Number());
        }
        if (step.combination.empty()) c.Fail("expected at least one weighted coordinate");
      }
    }
    if (step.predictor == GuidedPcaStep::Predictor::kFirstComponent && step.markers.empty()) {
      s.Fail(StrCat("step ", Quote(step.name), " selects no bead; expected \"beads\" with ids or regions"));
    }
    steps.push_back(std::move(step));
  }
  return steps;
}

}  // namespace facework
