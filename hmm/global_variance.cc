#include "hmm/global_variance.h"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <exception>
#include <nlohmann/json.hpp>

#include "core/atomic_file.h"
#include "core/error.h"
#include "core/json_reader.h"
#include "core/parallel.h"
#include "core/strings.h"
#include "hmm/mlpg_band.h"

namespace facework {
namespace {

constexpr const char* kFormat = "facework-global-variance";
constexpr int kFormatVersion = 1;

// The population mean and variance of x over its entries.
void MeanAndVariance(const std::vector<double>& x, double* mean, double* variance) {
  const double n = static_cast<double>(x.size());
  double sum = 0.0;
  for (const double v : x) sum += v;
  *mean = sum / n;
  double squares = 0.0;
  for (const double v : x) squares += (v - *mean) * (v - *mean);
  *variance = squares / n;
}

// One static dimension: its normal equations R, r (unfactored), and the GV
// objective's pieces.
class GvProblem {
 public:
  GvProblem(const mlpg_internal::NormalEquations& equations, int64_t p, double hmm_weight, double gv_mean,
            double gv_variance)
      : band_(equations.band),
        rhs_(equations.rhs),
        p_(p),
        omega_(hmm_weight),
        mu_(gv_mean),
        precision_(1.0 / gv_variance),
        n_(static_cast<double>(equations.rhs.size())) {}

  double Objective(const std::vector<double>& c) const {
    mlpg_internal::MultiplyBand(band_, p_, c, &rc_);
    double hmm = 0.0;
    for (size_t t = 0; t < c.size(); ++t) hmm += c[t] * (rhs_[t] - 0.5 * rc_[t]);
    const double v = Variance(c);
    return omega_ * hmm - 0.5 * precision_ * (v - mu_) * (v - mu_);
  }

  double Variance(const std::vector<double>& c) const {
    double mean = 0.0, variance = 0.0;
    MeanAndVariance(c, &mean, &variance);
    return variance;
  }

  // One safeguarded Newton step from c (see GenerateParametersWithGv()).
  // Returns false, c unchanged, when no step raises the objective; else
  // moves c and sets *gain to the objective's rise.
  bool Step(double singular_tolerance, int64_t d, std::vector<double>* c_in, double* objective, double* gain) {
    std::vector<double>& c = *c_in;
    const size_t T = c.size();
    double mean = 0.0, v = 0.0;
    MeanAndVariance(c, &mean, &v);
    e_.resize(T);
    for (size_t t = 0; t < T; ++t) e_[t] = c[t] - mean;
    mlpg_internal::MultiplyBand(band_, p_, c, &rc_);
    // The gradient ω (r - R c) - P (v - μ) (2 / n) e.
    const double alpha = precision_ * (v - mu_) * 2.0 / n_;
    gradient_.resize(T);
    for (size_t t = 0; t < T; ++t) gradient_[t] = omega_ * (rhs_[t] - rc_[t]) - alpha * e_[t];
    // -Hessian = ω R + α (I - 1 1' / n) + β e e', β = 4 P / n², taken as
    // B + U C U' with the band B = ω R + α I, U = [e, 1], C = diag(β, -α /
    // n). It is positive definite when B is; when B is not (α < 0 beyond
    // the smallest eigenvalue of ω R, far below the GV's mean) the α part is
    // left out: B = ω R, U = [e] (Gauss-Newton).
    const double beta = 4.0 * precision_ / (n_ * n_);
    const size_t stride = static_cast<size_t>(p_ + 1);
    const auto factor = [&](double shift) {
      factored_.resize(band_.size());
      for (size_t k = 0; k < band_.size(); ++k) factored_[k] = omega_ * band_[k];
      for (size_t t = 0; t < T; ++t) factored_[t * stride] += shift;
    };
    bool full = alpha != 0.0;
    if (full) {
      factor(alpha);
      full = mlpg_internal::TryFactorBand(&factored_, p_, singular_tolerance);
    }
    if (!full) {
      factor(0.0);
      mlpg_internal::FactorBand(&factored_, p_, singular_tolerance, d);
    }
    // Woodbury: (B + U C U')^-1 g.
    const int k = full ? 2 : 1;
    Eigen::Matrix2d capacitance = Eigen::Matrix2d::Zero();
    capacitance(0, 0) = 1.0 / beta;               // C^-1
    if (k == 2) capacitance(1, 1) = -n_ / alpha;  // C^-1
    step_ = gradient_;
    mlpg_internal::SolveFactoredBand(factored_, p_, &step_);
    z_[0] = e_;
    mlpg_internal::SolveFactoredBand(factored_, p_, &z_[0]);
    if (k == 2) {
      z_[1].assign(T, 1.0);
      mlpg_internal::SolveFactoredBand(factored_, p_, &z_[1]);
    }
    Eigen::Vector2d uy = Eigen::Vector2d::Zero();
    for (int i = 0; i < k; ++i) {
      for (int j = 0; j < k; ++j) {
        double s = 0.0;
        for (size_t t = 0; t < T; ++t) s += (i == 0 ? e_[t] : 1.0) * z_[j][t];
        capacitance(i, j) += s;
      }
      for (size_t t = 0; t < T; ++t) uy(i) += (i == 0 ? e_[t] : 1.0) * step_[t];
    }
    const Eigen::Vector2d w =
        k == 2 ? Eigen::Vector2d(capacitance.inverse() * uy) : Eigen::Vector2d(uy(0) / capacitance(0, 0), 0.0);
    for (int j = 0; j < k; ++j) {
      for (size_t t = 0; t < T; ++t) step_[t] -= z_[j][t] * w(j);
    }
    double slope = 0.0;
    for (size_t t = 0; t < T; ++t) slope += gradient_[t] * step_[t];
    if (!(slope > 0.0) || !std::isfinite(slope)) return false;
    // Backtracking (Armijo) from the full Newton step.
    trial_.resize(T);
    for (double s = 1.0; s > 1e-12; s *= 0.5) {
      for (size_t t = 0; t < T; ++t) trial_[t] = c[t] + s * step_[t];
      const double f = Objective(trial_);
      if (f >= *objective + 1e-4 * s * slope) {
        *gain = f - *objective;
        *objective = f;
        c.swap(trial_);
        return true;
      }
    }
    return false;
  }

 private:
  const std::vector<double>& band_;
  const std::vector<double>& rhs_;
  int64_t p_;
  double omega_, mu_, precision_, n_;
  mutable std::vector<double> rc_;
  std::vector<double> e_, gradient_, factored_, step_, trial_;
  std::vector<double> z_[2];
};

void CheckGvShape(const GlobalVariance& gv, int64_t dims) {
  gv.Check();
  if (gv.num_dimensions() != dims) {
    throw Error(StrCat("generation with global variance: the GV has ", gv.num_dimensions(),
                       " dimensions but the means have ", dims, " static dimensions"));
  }
}

double HmmWeight(const GvGenerationOptions& options, const DeltaWindows& windows, int64_t num_frames) {
  return options.hmm_weight > 0.0 ? options.hmm_weight
                                  : 1.0 / (static_cast<double>(windows.num_windows()) *
                                           static_cast<double>(std::max<int64_t>(num_frames, 1)));
}

}  // namespace

void GlobalVariance::Check() const {
  const int dims = num_dimensions();
  if (variance.size() != dims || static_cast<int>(channels.size()) != dims) {
    throw Error(StrCat("global variance: ", dims, " means, ", variance.size(), " variances and ", channels.size(),
                       " channel names; expected one of each per dimension"));
  }
  for (int d = 0; d < dims; ++d) {
    if (!(std::isfinite(mean(d)) && mean(d) >= 0.0)) {
      throw Error(StrCat("global variance: dimension ", d, " (", channels[d], "): mean ", mean(d),
                         ", expected finite and >= 0"));
    }
    if (!(std::isfinite(variance(d)) && variance(d) > 0.0)) {
      throw Error(StrCat("global variance: dimension ", d, " (", channels[d], "): variance ", variance(d),
                         ", expected finite and > 0"));
    }
  }
}

std::string GlobalVariance::ToJson() const {
  Check();
  nlohmann::json json;
  json["format"] = kFormat;
  json["format_version"] = kFormatVersion;
  json["num_utterances"] = num_utterances;
  nlohmann::json rows = nlohmann::json::array();
  for (int d = 0; d < num_dimensions(); ++d) {
    rows.push_back({{"channel", channels[d]}, {"mean", mean(d)}, {"variance", variance(d)}});
  }
  json["dimensions"] = rows;
  return json.dump(1) + "\n";
}

GlobalVariance GlobalVariance::FromJson(std::string_view text, const std::string& name_for_errors) {
  const nlohmann::json json = JsonValue::ParseText(text, name_for_errors);
  const JsonValue root(json, name_for_errors, "");
  if (root.Member("format").String() != kFormat) {
    throw Error(StrCat(name_for_errors, ": expected \"format\": \"", kFormat, "\""));
  }
  root.Member("format_version").IntegerInRange(kFormatVersion, kFormatVersion);
  root.ExpectOnlyKeys({"format", "format_version", "num_utterances", "dimensions"});
  GlobalVariance gv;
  gv.num_utterances = root.Member("num_utterances").IntegerInRange(0, int64_t{1} << 52);
  const JsonValue rows = root.Member("dimensions");
  const size_t n = rows.ArraySize();
  if (n == 0) rows.Fail("expected at least one dimension");
  gv.mean.resize(static_cast<Eigen::Index>(n));
  gv.variance.resize(static_cast<Eigen::Index>(n));
  for (size_t i = 0; i < n; ++i) {
    const JsonValue row = rows.Element(i);
    row.ExpectOnlyKeys({"channel", "mean", "variance"});
    gv.channels.push_back(row.Member("channel").String());
    gv.mean(static_cast<Eigen::Index>(i)) = row.Member("mean").NumberInRange(0, 1e300);
    gv.variance(static_cast<Eigen::Index>(i)) = row.Member("variance").PositiveNumber();
  }
  return gv;
}

void GlobalVariance::Save(const std::filesystem::path& path) const { WriteFileAtomically(path, ToJson()); }

GlobalVariance GlobalVariance::Load(const std::filesystem::path& path) {
  return FromJson(ReadFile(path), path.string());
}

void GlobalVarianceEstimationOptions::Check() const {
  if (!(std::isfinite(relative_floor) && relative_floor > 0.0)) {
    throw Error(StrCat("GV estimation options: relative_floor must be finite and > 0, got ", relative_floor));
  }
  if (min_frames < 2) throw Error(StrCat("GV estimation options: min_frames must be >= 2, got ", min_frames));
}

GlobalVariance EstimateGlobalVariance(const std::vector<TrainingUtterance>& utterances,
                                      const std::vector<std::string>& channels,
                                      const GlobalVarianceEstimationOptions& options) {
  options.Check();
  const size_t dims = channels.size();
  if (dims == 0) throw Error("GV estimation: no channels");
  std::vector<std::vector<double>> per_dimension(dims);
  std::vector<double> column;
  for (const TrainingUtterance& u : utterances) {
    if (u.features.cols() < static_cast<Eigen::Index>(dims)) {
      throw Error(StrCat("GV estimation: utterance ", Quote(u.id), " has ", u.features.cols(),
                         " feature columns, expected at least the ", dims, " static channels"));
    }
    if (u.NumValidFrames() < options.min_frames) continue;
    for (size_t d = 0; d < dims; ++d) {
      column.clear();
      for (int64_t t = 0; t < u.num_frames(); ++t) {
        if (u.valid.empty() || u.valid[static_cast<size_t>(t)])
          column.push_back(u.features(t, static_cast<Eigen::Index>(d)));
      }
      double mean = 0.0, variance = 0.0;
      MeanAndVariance(column, &mean, &variance);
      per_dimension[d].push_back(variance);
    }
  }
  const size_t n = per_dimension[0].size();
  if (n < 2) {
    throw Error(StrCat("GV estimation: ", n, " of ", utterances.size(), " utterances have >= ", options.min_frames,
                       " valid frames; expected at least 2"));
  }
  GlobalVariance gv;
  gv.channels = channels;
  gv.num_utterances = static_cast<int64_t>(n);
  gv.mean.resize(static_cast<Eigen::Index>(dims));
  gv.variance.resize(static_cast<Eigen::Index>(dims));
  for (size_t d = 0; d < dims; ++d) {
    double mean = 0.0, variance = 0.0;
    MeanAndVariance(per_dimension[d], &mean, &variance);
    if (!(mean > 0.0)) {
      throw Error(StrCat("GV estimation: channel ", Quote(channels[d]), " is constant in every utterance"));
    }
    gv.mean(static_cast<Eigen::Index>(d)) = mean;
    gv.variance(static_cast<Eigen::Index>(d)) = std::max(variance, options.relative_floor * mean * mean);
  }
  return gv;
}

void GvGenerationOptions::Check() const {
  if (!std::isfinite(hmm_weight)) throw Error(StrCat("GV options: hmm_weight must be finite, got ", hmm_weight));
  if (max_iterations < 0) throw Error(StrCat("GV options: max_iterations must be >= 0, got ", max_iterations));
  if (!(tolerance >= 0.0)) throw Error(StrCat("GV options: tolerance must be >= 0, got ", tolerance));
}

Eigen::VectorXd TrajectoryVariance(const FrameMatrix& statics) {
  Eigen::VectorXd v = Eigen::VectorXd::Zero(statics.cols());
  if (statics.rows() < 1) return v;
  const Eigen::RowVectorXd mean = statics.colwise().mean();
  for (Eigen::Index d = 0; d < statics.cols(); ++d) {
    v(d) = (statics.col(d).array() - mean(d)).square().sum() / static_cast<double>(statics.rows());
  }
  return v;
}

double GvObjective(const FrameMatrix& statics, int d, const FrameMatrix& means, const FrameMatrix& variances,
                   const DeltaWindows& windows, const GlobalVariance& gv, const GvGenerationOptions& options,
                   const MlpgOptions& mlpg) {
  options.Check();
  mlpg_internal::CheckInputs(means, variances, windows);
  const int64_t dims = means.cols() / windows.num_windows();
  CheckGvShape(gv, dims);
  FACEWORK_CHECK(d >= 0 && d < dims && statics.rows() == means.rows() && statics.cols() == dims);
  mlpg_internal::NormalEquations equations;
  mlpg_internal::Accumulate(means, variances, windows, mlpg, dims, d, &equations);
  const GvProblem problem(equations, 2 * windows.max_half_width(), HmmWeight(options, windows, means.rows()),
                          gv.mean(d), gv.variance(d));
  std::vector<double> c(static_cast<size_t>(statics.rows()));
  for (int64_t t = 0; t < statics.rows(); ++t) c[static_cast<size_t>(t)] = statics(t, d);
  return problem.Objective(c);
}

FrameMatrix GenerateParametersWithGv(const FrameMatrix& means, const FrameMatrix& variances,
                                     const DeltaWindows& windows, const GlobalVariance& gv,
                                     const GvGenerationOptions& options, const MlpgOptions& mlpg,
                                     GvGenerationReport* report) {
  options.Check();
  mlpg.Check();
  mlpg_internal::CheckInputs(means, variances, windows);
  const int64_t dims = means.cols() / windows.num_windows();
  CheckGvShape(gv, dims);
  const int64_t num_frames = means.rows();
  FrameMatrix out = FrameMatrix::Zero(num_frames, dims);
  GvGenerationReport r;
  r.iterations.assign(static_cast<size_t>(dims), 0);
  r.mlpg_variance.assign(static_cast<size_t>(dims), 0.0);
  r.final_variance.assign(static_cast<size_t>(dims), 0.0);
  r.initial_objective.assign(static_cast<size_t>(dims), 0.0);
  r.final_objective.assign(static_cast<size_t>(dims), 0.0);
  if (num_frames > 0) {
    const int64_t p = 2 * windows.max_half_width();
    const double omega = HmmWeight(options, windows, num_frames);
    const int64_t chunks = std::min<int64_t>(ResolveNumThreads(mlpg.num_threads), dims);
    std::vector<std::exception_ptr> errors(static_cast<size_t>(dims));
    // Each dimension writes only column d of out, slot d of the report and
    // of errors: the same results and errors on any thread count.
    ParallelFor(0, chunks, static_cast<int>(chunks), [&](int64_t chunk) {
      mlpg_internal::NormalEquations equations;
      std::vector<double> factored, c, start;
      for (int64_t d = chunk; d < dims; d += chunks) {
        try {
          const size_t k = static_cast<size_t>(d);
          mlpg_internal::Accumulate(means, variances, windows, mlpg, dims, d, &equations);
          factored = equations.band;
          mlpg_internal::FactorBand(&factored, p, mlpg.singular_tolerance, d);
          c = equations.rhs;
          mlpg_internal::SolveFactoredBand(factored, p, &c);
          GvProblem problem(equations, p, omega, gv.mean(d), gv.variance(d));
          double objective = problem.Objective(c);
          const double v = problem.Variance(c);
          r.mlpg_variance[k] = v;
          r.initial_objective[k] = objective;
          if (num_frames >= 2 && v > 0.0) {
            // HTS's start: the MLPG trajectory scaled about its mean to the
            // GV's mean variance, unless MLPG's own objective is higher.
            double mean = 0.0, unused = 0.0;
            MeanAndVariance(c, &mean, &unused);
            const double ratio = std::sqrt(gv.mean(d) / v);
            start.resize(c.size());
            for (size_t t = 0; t < c.size(); ++t) start[t] = ratio * (c[t] - mean) + mean;
            const double start_objective = problem.Objective(start);
            if (start_objective > objective) {
              c.swap(start);
              objective = start_objective;
            }
            for (int iteration = 0; iteration < options.max_iterations; ++iteration) {
              double gain = 0.0;
              if (!problem.Step(mlpg.singular_tolerance, d, &c, &objective, &gain)) break;
              r.iterations[k] = iteration + 1;
              if (gain <= options.tolerance * std::max(1.0, std::abs(objective))) break;
            }
          }
          r.final_variance[k] = problem.Variance(c);
          r.final_objective[k] = objective;
          for (int64_t t = 0; t < num_frames; ++t) out(t, d) = c[static_cast<size_t>(t)];
        } catch (...) {
          errors[static_cast<size_t>(d)] = std::current_exception();
        }
      }
    });
    for (const std::exception_ptr& error : errors) {
      if (error) std::rethrow_exception(error);
    }
  }
  if (report != nullptr) *report = std::move(r);
  return out;
}

}  // namespace facework
