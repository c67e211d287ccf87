#ifndef FACEWORK_HMM_MLPG_BAND_H_
#define FACEWORK_HMM_MLPG_BAND_H_

// The banded normal equations of parameter generation, shared by MLPG
// (mlpg.cc) and generation with global variance (global_variance.cc).
// Internal to hmm/.

#include <cstdint>
#include <vector>

#include "hmm/delta_windows.h"
#include "hmm/mlpg.h"

namespace facework::mlpg_internal {

// The normal equations of one static dimension: R = W'U^-1 W in the band,
// R(t, t + j) at band[t (p + 1) + j] for j = 0..p (p = 2 max_w L_w), and
// rhs = W'U^-1 μ. Reused from one dimension to the next (fresh pages are
// costly).
struct NormalEquations {
  std::vector<double> band;
  std::vector<double> rhs;
  std::vector<int64_t> tap_frames;
  std::vector<double> tap_coefficients;
};

// Throws facework::Error unless the MLPG inputs are valid (see
// GenerateParameters()).
void CheckInputs(const FrameMatrix& means, const FrameMatrix& variances, const DeltaWindows& windows);

// Accumulates the normal equations of dimension d of the T x D W inputs
// (checked by the caller): the row of W for window w at frame t adds
// prec a a' to R and prec μ a to rhs, where a holds the window's taps
// (ForEachWindowTap); elements of infinite variance add nothing.
void Accumulate(const FrameMatrix& means, const FrameMatrix& variances, const DeltaWindows& windows,
                const MlpgOptions& options, int64_t dims, int64_t d, NormalEquations* e);

// Factors a band as L D L' in place: d_t at j = 0 and L(t + j, t) at j > 0
// (the scheme of HTS_engine's HTS_PStream_ldl_factorization). Throws
// facework::Error naming dimension d and the frame when a pivot is not above
// singular_tolerance times its diagonal.
void FactorBand(std::vector<double>* band, int64_t p, double singular_tolerance, int64_t d);

// Where a factorisation broke down: the frame, its pivot and the diagonal
// it started from.
struct BandPivot {
  int64_t frame = 0;
  double pivot = 0.0;
  double diagonal = 0.0;
};

// FactorBand() without the error: false (the band half factored, *failure
// set when given) when a pivot is not above singular_tolerance times its
// diagonal, i.e. the band is not (numerically) positive definite.
bool TryFactorBand(std::vector<double>* band, int64_t p, double singular_tolerance, BandPivot* failure = nullptr);

// Solves R x = b in place with the band factored by FactorBand().
void SolveFactoredBand(const std::vector<double>& factored_band, int64_t p, std::vector<double>* x);

// y = R x with the (unfactored) symmetric band.
void MultiplyBand(const std::vector<double>& band, int64_t p, const std::vector<double>& x, std::vector<double>* y);

}  // namespace facework::mlpg_internal

#endif  // FACEWORK_HMM_MLPG_BAND_H_
