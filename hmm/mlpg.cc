#include "hmm/mlpg.h"

#include <algorithm>
#include <cmath>
#include <exception>
#include <limits>
#include <vector>

#include "core/error.h"
#include "core/parallel.h"
#include "core/strings.h"

namespace facework {
namespace {

// Names column w D + d of the feature layout for messages.
std::string ElementName(int64_t t, int64_t column, int64_t dims) {
  const int64_t w = column / dims;
  return StrCat("frame ", t, ", ", w == 0 ? std::string("static") : StrCat("window ", w), " of dimension ",
                column % dims, " (column ", column, ")");
}

void CheckInputs(const FrameMatrix& means, const FrameMatrix& variances, const DeltaWindows& windows) {
  windows.Check();
  if (means.rows() != variances.rows() || means.cols() != variances.cols()) {
    throw Error(StrCat("MLPG: means are ", means.rows(), " x ", means.cols(), " but variances are ", variances.rows(),
                       " x ", variances.cols(), "; expected the same shape"));
  }
  const int num_windows = windows.num_windows();
  if (means.cols() % num_windows != 0) {
    throw Error(StrCat("MLPG: expected a multiple of ", num_windows, " columns (", num_windows,
                       " windows x static dimensions), got ", means.cols()));
  }
  const int64_t dims = means.cols() / num_windows;
  for (int64_t t = 0; t < means.rows(); ++t) {
    for (int64_t column = 0; column < means.cols(); ++column) {
      const double variance = variances(t, column);
      if (std::isnan(variance) || variance <= 0.0) {
        throw Error(StrCat("MLPG: ", ElementName(t, column, dims), ": variance must be > 0 (or +inf to mask), got ",
                           variance));
      }
      if (variance == std::numeric_limits<double>::infinity()) continue;
      if (!std::isfinite(means(t, column))) {
        throw Error(StrCat("MLPG: ", ElementName(t, column, dims), ": mean must be finite, got ", means(t, column),
                           " (give the element an infinite variance to mask it)"));
      }
    }
  }
}

// The normal equations of one static dimension: R = W'U^-1 W in the band,
// R(t, t + j) at band[t (p + 1) + j] for j = 0..p, and rhs = W'U^-1 μ.
// Reused from one dimension to the next (fresh pages are costly).
struct NormalEquations {
  std::vector<double> band;
  std::vector<double> rhs;
  std::vector<int64_t> tap_frames;
  std::vector<double> tap_coefficients;
};

// Accumulates the normal equations of dimension d: the row of W for window w
// at frame t adds prec a a' to R and prec μ a to rhs, where a holds the
// window's taps (ForEachWindowTap).
void Accumulate(const FrameMatrix& means, const FrameMatrix& variances, const DeltaWindows& windows,
                const MlpgOptions& options, int64_t dims, int64_t d, NormalEquations* e) {
  const int64_t num_frames = means.rows();
  const int64_t stride = 2 * windows.max_half_width() + 1;
  e->band.assign(static_cast<size_t>(num_frames * stride), 0.0);
  e->rhs.assign(static_cast<size_t>(num_frames), 0.0);
  double* band = e->band.data();
  double* rhs = e->rhs.data();
  for (int w = 0; w < windows.num_windows(); ++w) {
    const int64_t column = w * dims + d;
    for (int64_t t = 0; t < num_frames; ++t) {
      const double variance = variances(t, column);
      if (variance == std::numeric_limits<double>::infinity()) continue;
      if (options.ignore_truncated_windows && w > 0 && !WindowInside(windows, w, t, num_frames)) continue;
      const double precision = 1.0 / variance;
      const double weighted_mean = precision * means(t, column);
      e->tap_frames.clear();
      e->tap_coefficients.clear();
      ForEachWindowTap(windows, w, t, num_frames, [&](int64_t frame, double a) {
        e->tap_frames.push_back(frame);
        e->tap_coefficients.push_back(a);
      });
      const size_t num_taps = e->tap_frames.size();
      const int64_t* frames = e->tap_frames.data();
      const double* a = e->tap_coefficients.data();
      for (size_t i = 0; i < num_taps; ++i) {
        rhs[frames[i]] += a[i] * weighted_mean;
        const double pa = precision * a[i];
        for (size_t j = 0; j < num_taps; ++j) {
          const int64_t offset = frames[j] - frames[i];
          if (offset >= 0) band[frames[i] * stride + offset] += pa * a[j];
        }
      }
    }
  }
}

// Solves R c = rhs for dimension d by L D L' in the band, overwriting the
// band with d_t at j = 0 and L(t + j, t) at j > 0 (the scheme of HTS_engine's
// HTS_PStream_ldl_factorization), then substituting forwards and backwards.
// Writes column d of *out.
void FactorAndSolve(NormalEquations* equations, int64_t p, const MlpgOptions& options, int64_t d, FrameMatrix* out) {
  const int64_t num_frames = out->rows();
  const int64_t stride = p + 1;
  std::vector<double>& band = equations->band;
  std::vector<double>& rhs = equations->rhs;

  // LDL' in the band.
  for (int64_t t = 0; t < num_frames; ++t) {
    double* row = &band[t * stride];
    const double diagonal = row[0];
    for (int64_t i = 1; i <= p && i <= t; ++i) {
      const double* previous = &band[(t - i) * stride];
      row[0] -= previous[i] * previous[i] * previous[0];
    }
    if (!(row[0] > options.singular_tolerance * diagonal) || diagonal <= 0.0) {
      throw Error(diagonal <= 0.0
                      ? StrCat("MLPG: dimension ", d, ": frame ", t,
                               " is not constrained by any unmasked element (all its windows have infinite variance)")
                      : StrCat("MLPG: dimension ", d, ": W'U^-1 W is singular (pivot ", row[0], " at frame ", t,
                               " against a diagonal of ", diagonal,
                               "); the unmasked elements do not determine the trajectory, e.g. no static element"));
    }
    for (int64_t i = 1; i <= p; ++i) {
      for (int64_t j = 1; i + j <= p && j <= t; ++j) {
        const double* previous = &band[(t - j) * stride];
        row[i] -= previous[j] * previous[i + j] * previous[0];
      }
      row[i] /= row[0];
    }
  }
  // Forward substitution L g = b, then backward L' c = D^-1 g.
  for (int64_t t = 0; t < num_frames; ++t) {
    for (int64_t i = 1; i <= p && i <= t; ++i) rhs[t] -= band[(t - i) * stride + i] * rhs[t - i];
  }
  for (int64_t t = num_frames - 1; t >= 0; --t) {
    double c = rhs[t] / band[t * stride];
    for (int64_t i = 1; i <= p && t + i < num_frames; ++i) c -= band[t * stride + i] * (*out)(t + i, d);
    (*out)(t, d) = c;
  }
}

}  // namespace

void MlpgOptions::Check() const {
  if (!(singular_tolerance > 0.0 && singular_tolerance < 1.0)) {
    throw Error(StrCat("MLPG options: singular_tolerance must be in (0, 1), got ", singular_tolerance));
  }
}

FrameMatrix GenerateParameters(const FrameMatrix& means, const FrameMatrix& variances, const DeltaWindows& windows,
                               const MlpgOptions& options) {
  options.Check();
  CheckInputs(means, variances, windows);
  const int64_t dims = means.cols() / windows.num_windows();
  FrameMatrix out = FrameMatrix::Zero(means.rows(), dims);
  if (means.rows() == 0) return out;
  // Each call writes only column d of out: identical results on any thread count.
  const int64_t p = 2 * windows.max_half_width();
  // Dimensions d = chunk, chunk + chunks, ... share one workspace. Each
  // dimension writes only column d of out and its own error slot, and the
  // error of the lowest dimension is rethrown: results and errors are the
  // same on any thread count.
  const int64_t chunks = std::min<int64_t>(ResolveNumThreads(options.num_threads), dims);
  std::vector<std::exception_ptr> errors(static_cast<size_t>(dims));
  ParallelFor(0, chunks, static_cast<int>(chunks), [&](int64_t chunk) {
    NormalEquations equations;
    for (int64_t d = chunk; d < dims; d += chunks) {
      try {
        Accumulate(means, variances, windows, options, dims, d, &equations);
        FactorAndSolve(&equations, p, options, d, &out);
      } catch (...) {
        errors[d] = std::current_exception();
      }
    }
  });
  for (const std::exception_ptr& error : errors) {
    if (error) std::rethrow_exception(error);
  }
  return out;
}

}  // namespace facework
