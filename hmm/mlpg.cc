#include "hmm/mlpg.h"

#include <algorithm>
#include <cmath>
#include <exception>
#include <limits>
#include <vector>

#include "core/error.h"
#include "core/parallel.h"
#include "core/strings.h"
#include "hmm/mlpg_band.h"

namespace facework {
namespace mlpg_internal {
namespace {

// Names column w D + d of the feature layout for messages.
std::string ElementName(int64_t t, int64_t column, int64_t dims) {
  const int64_t w = column / dims;
  return StrCat("frame ", t, ", ", w == 0 ? std::string("static") : StrCat("window ", w), " of dimension ",
                column % dims, " (column ", column, ")");
}

}  // namespace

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

bool TryFactorBand(std::vector<double>* band_in, int64_t p, double singular_tolerance, BandPivot* failure) {
  std::vector<double>& band = *band_in;
  const int64_t stride = p + 1;
  const int64_t num_frames = static_cast<int64_t>(band.size()) / stride;
  for (int64_t t = 0; t < num_frames; ++t) {
    double* row = &band[t * stride];
    const double diagonal = row[0];
    for (int64_t i = 1; i <= p && i <= t; ++i) {
      const double* previous = &band[(t - i) * stride];
      row[0] -= previous[i] * previous[i] * previous[0];
    }
    if (!(row[0] > singular_tolerance * diagonal) || diagonal <= 0.0) {
      if (failure != nullptr) *failure = {t, row[0], diagonal};
      return false;
    }
    for (int64_t i = 1; i <= p; ++i) {
      for (int64_t j = 1; i + j <= p && j <= t; ++j) {
        const double* previous = &band[(t - j) * stride];
        row[i] -= previous[j] * previous[i + j] * previous[0];
      }
      row[i] /= row[0];
    }
  }
  return true;
}

void FactorBand(std::vector<double>* band, int64_t p, double singular_tolerance, int64_t d) {
  BandPivot f;
  if (TryFactorBand(band, p, singular_tolerance, &f)) return;
  throw Error(f.diagonal <= 0.0
                  ? StrCat("MLPG: dimension ", d, ": frame ", f.frame,
                           " is not constrained by any unmasked element (all its windows have infinite variance)")
                  : StrCat("MLPG: dimension ", d, ": W'U^-1 W is singular (pivot ", f.pivot, " at frame ", f.frame,
                           " against a diagonal of ", f.diagonal,
                           "); the unmasked elements do not determine the trajectory, e.g. no static element"));
}

void SolveFactoredBand(const std::vector<double>& band, int64_t p, std::vector<double>* x_in) {
  std::vector<double>& x = *x_in;
  const int64_t stride = p + 1;
  const int64_t num_frames = static_cast<int64_t>(x.size());
  // Forward substitution L g = b, then backward L' c = D^-1 g.
  for (int64_t t = 0; t < num_frames; ++t) {
    for (int64_t i = 1; i <= p && i <= t; ++i) x[t] -= band[(t - i) * stride + i] * x[t - i];
  }
  for (int64_t t = num_frames - 1; t >= 0; --t) {
    double c = x[t] / band[t * stride];
    for (int64_t i = 1; i <= p && t + i < num_frames; ++i) c -= band[t * stride + i] * x[t + i];
    x[t] = c;
  }
}

void MultiplyBand(const std::vector<double>& band, int64_t p, const std::vector<double>& x, std::vector<double>* y_out) {
  std::vector<double>& y = *y_out;
  const int64_t stride = p + 1;
  const int64_t num_frames = static_cast<int64_t>(x.size());
  y.assign(x.size(), 0.0);
  for (int64_t t = 0; t < num_frames; ++t) {
    const double* row = &band[t * stride];
    y[t] += row[0] * x[t];
    for (int64_t i = 1; i <= p && t + i < num_frames; ++i) {
      y[t] += row[i] * x[t + i];
      y[t + i] += row[i] * x[t];
    }
  }
}

}  // namespace mlpg_internal

void MlpgOptions::Check() const {
  if (!(singular_tolerance > 0.0 && singular_tolerance < 1.0)) {
    throw Error(StrCat("MLPG options: singular_tolerance must be in (0, 1), got ", singular_tolerance));
  }
}

FrameMatrix GenerateParameters(const FrameMatrix& means, const FrameMatrix& variances, const DeltaWindows& windows,
                               const MlpgOptions& options) {
  options.Check();
  mlpg_internal::CheckInputs(means, variances, windows);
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
    mlpg_internal::NormalEquations equations;
    for (int64_t d = chunk; d < dims; d += chunks) {
      try {
        mlpg_internal::Accumulate(means, variances, windows, options, dims, d, &equations);
        mlpg_internal::FactorBand(&equations.band, p, options.singular_tolerance, d);
        mlpg_internal::SolveFactoredBand(equations.band, p, &equations.rhs);
        for (int64_t t = 0; t < means.rows(); ++t) out(t, d) = equations.rhs[static_cast<size_t>(t)];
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
