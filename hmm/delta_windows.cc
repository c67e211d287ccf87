#include "hmm/delta_windows.h"

#include <cmath>
#include <utility>

#include "core/error.h"
#include "core/strings.h"

namespace facework {
namespace {

// w_reg(k) = k / (2 sum_{j=1..θ} j^2), k = -θ..θ (The HTK Book, eq. (5.16)).
std::vector<double> RegressionWindow(int width) {
  double denominator = 0.0;
  for (int j = 1; j <= width; ++j) denominator += 2.0 * j * j;
  std::vector<double> window(2 * width + 1);
  for (int k = -width; k <= width; ++k) window[k + width] = k / denominator;
  return window;
}

// Full convolution of two centred windows: applying b then a equals applying
// (a * b) once, since both are linear and shift-invariant away from the edges.
std::vector<double> Convolve(const std::vector<double>& a, const std::vector<double>& b) {
  std::vector<double> out(a.size() + b.size() - 1, 0.0);
  for (size_t i = 0; i < a.size(); ++i) {
    for (size_t j = 0; j < b.size(); ++j) out[i + j] += a[i] * b[j];
  }
  return out;
}

}  // namespace

DeltaWindows::DeltaWindows() : windows_{{1.0}, {-0.5, 0.0, 0.5}, {1.0, -2.0, 1.0}} {}

DeltaWindows::DeltaWindows(std::vector<std::vector<double>> windows) : windows_(std::move(windows)) {}

DeltaWindows DeltaWindows::FromCoefficients(const std::vector<std::vector<double>>& dynamic_windows) {
  std::vector<std::vector<double>> windows{{1.0}};
  windows.insert(windows.end(), dynamic_windows.begin(), dynamic_windows.end());
  DeltaWindows result(std::move(windows));
  result.Check();
  return result;
}

DeltaWindows DeltaWindows::FromRegressionWidths(int delta_width, int acceleration_width) {
  if (delta_width < 0 || acceleration_width < 0) {
    throw Error(StrCat("delta windows: regression widths must be >= 0, got delta ", delta_width,
                       " and acceleration ", acceleration_width));
  }
  if (delta_width == 0 && acceleration_width > 0) {
    throw Error(StrCat("delta windows: an acceleration window (width ", acceleration_width,
                       ") needs a delta window, got delta width 0"));
  }
  std::vector<std::vector<double>> windows{{1.0}};
  if (delta_width > 0) windows.push_back(RegressionWindow(delta_width));
  if (acceleration_width > 0) windows.push_back(Convolve(RegressionWindow(acceleration_width), windows[1]));
  DeltaWindows result(std::move(windows));
  result.Check();
  return result;
}

int DeltaWindows::max_half_width() const {
  int width = 0;
  for (int w = 0; w < num_windows(); ++w) width = std::max(width, half_width(w));
  return width;
}

void DeltaWindows::Check() const {
  if (windows_.empty()) throw Error("delta windows: expected at least the static window, got none");
  if (windows_[0] != std::vector<double>{1.0}) {
    throw Error(StrCat("delta windows: window 0 must be the static window {1}, got {", Join(windows_[0], ", "), "}"));
  }
  for (int w = 1; w < num_windows(); ++w) {
    const std::vector<double>& coefficients = windows_[w];
    if (coefficients.size() % 2 == 0) {
      throw Error(StrCat("delta windows: window ", w,
                         ": expected an odd number of coefficients (centred on the frame), got ",
                         coefficients.size()));
    }
    bool any_nonzero = false;
    for (size_t i = 0; i < coefficients.size(); ++i) {
      if (!std::isfinite(coefficients[i])) {
        throw Error(StrCat("delta windows: window ", w, ": coefficient ", i, " is not finite"));
      }
      any_nonzero = any_nonzero || coefficients[i] != 0.0;
    }
    if (!any_nonzero) throw Error(StrCat("delta windows: window ", w, ": all coefficients are 0"));
  }
}

std::string DeltaWindows::ToString() const {
  std::vector<std::string> parts;
  for (int w = 0; w < num_windows(); ++w) {
    std::vector<std::string> values;
    for (const double a : windows_[w]) values.push_back(FormatDouble(a));
    parts.push_back(StrCat(w == 0 ? std::string("static") : StrCat("window ", w), " {", Join(values, ", "), "}"));
  }
  return Join(parts, ", ");
}

FrameMatrix ComputeDynamicFeatures(const FrameMatrix& statics, const DeltaWindows& windows) {
  windows.Check();
  const int64_t num_frames = statics.rows();
  const int64_t dims = statics.cols();
  for (int64_t t = 0; t < num_frames; ++t) {
    for (int64_t d = 0; d < dims; ++d) {
      if (!std::isfinite(statics(t, d))) {
        throw Error(StrCat("dynamic features: static frame ", t, ", dimension ", d, ": expected a finite value, got ",
                           statics(t, d), " (fill gaps before computing features)"));
      }
    }
  }
  FrameMatrix features(num_frames, dims * windows.num_windows());
  for (int w = 0; w < windows.num_windows(); ++w) {
    for (int64_t t = 0; t < num_frames; ++t) {
      auto out = features.row(t).segment(w * dims, dims);
      out.setZero();
      ForEachWindowTap(windows, w, t, num_frames, [&](int64_t frame, double a) { out += a * statics.row(frame); });
    }
  }
  return features;
}

}  // namespace facework
