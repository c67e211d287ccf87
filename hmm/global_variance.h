#ifndef FACEWORK_HMM_GLOBAL_VARIANCE_H_
#define FACEWORK_HMM_GLOBAL_VARIANCE_H_

#include <Eigen/Core>
#include <cstdint>
#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

#include "hmm/delta_windows.h"
#include "hmm/mlpg.h"
#include "hmm/training_data.h"

namespace facework {

// Global variance (Toda & Tokuda 2007, "A speech parameter generation
// algorithm considering global variance for HMM-based speech synthesis";
// HTS's GV): the variance of a static dimension over an utterance,
//   v_d(c) = (1 / n) Σ_t (c_td - m_d)²,  m_d = (1 / n) Σ_t c_td,
// is modelled by one Gaussian per dimension, learnt over the training
// utterances. MLPG's trajectories are smoother than the data (their v is
// too small: the means of a state's frames are averages); generation with GV
// trades likelihood for the data's variance.
struct GlobalVariance {
  std::vector<std::string> channels;  // one per static dimension
  Eigen::VectorXd mean;               // E[v_d] over utterances, >= 0
  Eigen::VectorXd variance;           // Var[v_d] over utterances, > 0
  int64_t num_utterances = 0;         // the utterances it was learnt from

  int num_dimensions() const { return static_cast<int>(mean.size()); }
  // Throws facework::Error naming the bad field or dimension.
  void Check() const;

  // JSON ("format": "facework-global-variance"), saved atomically.
  std::string ToJson() const;
  static GlobalVariance FromJson(std::string_view text, const std::string& name_for_errors);
  void Save(const std::filesystem::path& path) const;
  static GlobalVariance Load(const std::filesystem::path& path);
};

struct GlobalVarianceEstimationOptions {
  // Var[v_d] is floored at relative_floor * E[v_d]² (a handful of
  // utterances of equal variance must not give a GV that forbids any other).
  double relative_floor = 1e-2;
  // Utterances with fewer valid frames are left out (their variance says
  // little).
  int min_frames = 10;
  // Throws facework::Error naming the bad field.
  void Check() const;
};

// The GV of the static features (the first `channels.size()` columns of
// each utterance's features) over the valid frames of each utterance (the
// TrainingUtterance::valid mask: masked frames count nowhere). Throws
// facework::Error when fewer than two utterances have min_frames valid
// frames, when the features have fewer columns than channels, or when a
// channel has no variance in any utterance (naming it).
GlobalVariance EstimateGlobalVariance(const std::vector<TrainingUtterance>& utterances,
                                      const std::vector<std::string>& channels,
                                      const GlobalVarianceEstimationOptions& options = {});

struct GvGenerationOptions {
  // ω, the weight of the HMM log-likelihood against the GV log-likelihood
  // (weight 1). <= 0: HTS's 1 / (W T) (HTS_engine's HTS_PStream_calc_derivative),
  // which balances a term of W T elements against one of a single variance.
  double hmm_weight = 0.0;
  // The Newton iterations stop after this many, or when the objective rises
  // by less than tolerance * max(1, |objective|).
  int max_iterations = 50;
  double tolerance = 1e-12;
  // Throws facework::Error naming the bad field.
  void Check() const;
};

// How generation with GV went, per static dimension.
struct GvGenerationReport {
  std::vector<int> iterations;
  std::vector<double> mlpg_variance;      // v_d of the MLPG trajectory
  std::vector<double> final_variance;     // v_d of the result
  std::vector<double> initial_objective;  // of the MLPG trajectory
  std::vector<double> final_objective;    // of the result (>= initial_objective)
};

// The GV objective of one static dimension d of trajectory c (T x D):
//   ω (c'W'U^-1 μ - ½ c'W'U^-1 W c) - ½ (v_d(c) - E[v_d])² / Var[v_d]
// (the log-likelihoods up to terms free of c), ω as in GvGenerationOptions.
// For tests and for comparing optimisers.
double GvObjective(const FrameMatrix& statics, int d, const FrameMatrix& means, const FrameMatrix& variances,
                   const DeltaWindows& windows, const GlobalVariance& gv, const GvGenerationOptions& options = {},
                   const MlpgOptions& mlpg = {});

// Parameter generation with global variance: for each static dimension on
// its own, the trajectory c that maximises GvObjective(). It starts, as HTS
// does, from the MLPG solution scaled about its mean to the GV's mean
// variance (HTS_PStream_conv_gv) and then takes Newton steps with a
// backtracking line search, where HTS takes five gradient steps with a
// diagonal Hessian: the Hessian ω W'U^-1 W + (terms of v) is banded plus
// rank two, solved exactly by banded L D L' and the Woodbury identity; where
// v is so far below E[v] that its band ω W'U^-1 W + α I (α = 2 (v - E[v]) /
// (n Var[v])) is not positive definite, the α part is left out (a
// Gauss-Newton step, still an ascent direction). Every step raises the
// objective, so the result is a local maximum near the scaled start.
//
// Inputs as GenerateParameters() (means and variances T x D W, +infinity
// masks an element). A dimension with fewer than two frames, or whose MLPG
// trajectory is constant, is left as MLPG gives it. Threads over dimensions
// (mlpg.num_threads): identical results for any count. Throws as
// GenerateParameters(), and facework::Error when gv has another number of
// dimensions than the means.
FrameMatrix GenerateParametersWithGv(const FrameMatrix& means, const FrameMatrix& variances,
                                     const DeltaWindows& windows, const GlobalVariance& gv,
                                     const GvGenerationOptions& options = {}, const MlpgOptions& mlpg = {},
                                     GvGenerationReport* report = nullptr);

// v_d of each column of a T x D trajectory over its rows (0 when T < 1).
Eigen::VectorXd TrajectoryVariance(const FrameMatrix& statics);

}  // namespace facework

#endif  // FACEWORK_HMM_GLOBAL_VARIANCE_H_
