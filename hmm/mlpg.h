#ifndef FACEWORK_HMM_MLPG_H_
#define FACEWORK_HMM_MLPG_H_

#include "hmm/delta_windows.h"

namespace facework {

struct MlpgOptions {
  // Give zero precision to every dynamic window element whose window reaches
  // outside the utterance, as HTS_engine (HTS_PStreamSet_create) and SPTK
  // `mlpg` do. Off by default: then the edge windows are applied with the
  // replicated-frame convention of ComputeDynamicFeatures (see DeltaWindows),
  // the model that features computed by this library were trained under.
  bool ignore_truncated_windows = false;
  // A pivot d_t of the LDL' factorisation counts as zero (the system is
  // singular) when d_t <= singular_tolerance * (W'U^-1 W)_tt. In (0, 1).
  double singular_tolerance = 1e-11;
  // Threads over the static dimensions (<= 0: all cores). Results are
  // identical for any count: each dimension is solved on its own.
  int num_threads = 1;

  // Throws facework::Error naming the bad field.
  void Check() const;
};

// Maximum-likelihood parameter generation (Tokuda et al. 2000, "Speech
// parameter generation algorithms for HMM-based speech synthesis", eq. (19)-
// (20), the case without global variance): given per-frame Gaussian means μ
// and diagonal covariances U of the static and dynamic features o = W c, the
// static trajectory maximising N(W c; μ, U) solves
//   (W' U^-1 W) c = W' U^-1 μ
// exactly, independently for each static dimension d (U is diagonal). W is
// the (T W) x T matrix of the windows with the boundary convention of
// ForEachWindowTap(), so W c == ComputeDynamicFeatures(c) column by column.
// W'U^-1 W is symmetric, positive definite when c is determined, and banded
// with half-width p = 2 max_w L_w; we factor it as L D L' in the band and
// substitute forwards and backwards: O(T p^2) time and O(T p) memory per
// dimension, exact up to rounding (no truncated recursion as in SPTK's
// `mlpg -s`).
//
// Inputs: means and variances T x D W in the layout of
// ComputeDynamicFeatures ([static | window 1 | window 2 ...], column
// w D + d). A variance of +infinity masks its element: it contributes
// nothing, and its mean is ignored (it may even be NaN). Returns the static
// parameters, T x D (0 x D for T = 0).
//
// Throws facework::Error when: windows are invalid; the shapes differ or the
// column count is not a multiple of W; a variance is NaN, <= 0 or -infinity,
// or a mean of an unmasked element is not finite (naming the frame, window,
// dimension and column); or a dimension is not determined by its unmasked
// elements (W'U^-1 W singular, e.g. every static and dynamic element of the
// dimension masked, or only Δ left so that a constant offset is free),
// naming the dimension and the frame where the factorisation broke down.
FrameMatrix GenerateParameters(const FrameMatrix& means, const FrameMatrix& variances, const DeltaWindows& windows,
                               const MlpgOptions& options = {});

}  // namespace facework

#endif  // FACEWORK_HMM_MLPG_H_
