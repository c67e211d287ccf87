#ifndef FACEWORK_HMM_DELTA_WINDOWS_H_
#define FACEWORK_HMM_DELTA_WINDOWS_H_

#include <algorithm>
#include <cstdint>
#include <string>
#include <vector>

#include <Eigen/Core>

namespace facework {

// Frames are rows: a T x N matrix holds N values per frame, a row is
// contiguous (the layout of Trajectory::Matrix).
using FrameMatrix = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

// The windows that define the dynamic features of a trajectory HMM (Tokuda et
// al. 2000, eq. (2)-(4)): window w maps the static parameters c_t of one
// dimension to
//   o_t^(w) = sum_{k=-L_w..L_w} w_w(k) c_{t+k},
// window 0 being the static parameter itself (w_0 = {1}). Windows are
// centred on the frame and have an odd number 2 L_w + 1 of coefficients.
//
// The defaults are those of the HTS demo (win/mgc.win2, mgc.win3):
//   Δ  = {-0.5, 0, 0.5},   ΔΔ = {1, -2, 1}.
//
// Boundary convention. At the edges of an utterance a window reaches frames
// outside [0, T). We replicate the first and last frame, c_{t+k} with t+k
// clamped to [0, T-1], as HTK does by default (The HTK Book, section 5.6
// "Delta and Acceleration Coefficients": "replicate the first or last vector
// as needed to fill the regression window") and as SPTK 3.9 `delta -d/-r`
// does (delta.c clamps tj to [0, total-1]). ForEachWindowTap() implements this
// once; ComputeDynamicFeatures() and the W matrix of GenerateParameters() (see
// mlpg.h) both use it, so generation inverts exactly the features it was
// trained on.
//
// HTS_engine (HTS_pstream.c, HTS_PStreamSet_create) and SPTK `mlpg` instead
// give zero precision to a dynamic window whose support leaves the utterance
// (SPTK: doupdate() returns 0 when a frame of the window is not yet or no
// longer there). MlpgOptions::ignore_truncated_windows reproduces that: since
// the ignored elements contribute nothing, the result does not depend on the
// padding and equals HTS/SPTK exactly.
class DeltaWindows {
 public:
  // Static, Δ = {-0.5, 0, 0.5} and ΔΔ = {1, -2, 1} (HTS defaults).
  DeltaWindows();

  // The static window plus the given dynamic windows, each a centred list of
  // 2 L + 1 coefficients w(-L) .. w(L). Throws facework::Error (see Check()).
  static DeltaWindows FromCoefficients(const std::vector<std::vector<double>>& dynamic_windows);

  // HTK-style regression windows (The HTK Book, eq. (5.16)):
  //   Δ:  d_t = sum_{k=1..θ} k (c_{t+k} - c_{t-k}) / (2 sum_{k=1..θ} k^2),
  // so w_Δ(k) = k / (2 sum k^2) with θ = delta_width; and ΔΔ the same
  // regression, with θ = acceleration_width, applied to Δ: w_ΔΔ = w_reg(θ_A)
  // convolved with w_Δ, 2 (θ_D + θ_A) + 1 coefficients. delta_width = 0 gives
  // the static window only; acceleration_width = 0 gives no ΔΔ. Note that
  // HTK replicates the edge Δ vectors when it computes ΔΔ, while we replicate
  // edge static frames under the combined window: the two agree on every
  // frame at least θ_D + θ_A frames from the edges. Throws facework::Error on
  // negative widths or acceleration without delta.
  static DeltaWindows FromRegressionWidths(int delta_width, int acceleration_width);

  // Number of windows W, static included (>= 1).
  int num_windows() const { return static_cast<int>(windows_.size()); }
  // Coefficients of window w: w_w(-L_w) .. w_w(L_w).
  const std::vector<double>& coefficients(int w) const { return windows_.at(w); }
  // Half width L_w of window w (0 for the static window).
  int half_width(int w) const { return static_cast<int>(windows_.at(w).size() / 2); }
  // max_w L_w: the band half-width of W'U^-1 W is 2 max_half_width().
  int max_half_width() const;

  // Throws facework::Error naming the window when: there are no windows;
  // window 0 is not {1}; a window has an even number of coefficients; a
  // coefficient is not finite; a window has only zero coefficients.
  void Check() const;

  // "static {1}, window 1 {-0.5, 0, 0.5}, ..." for messages and logs.
  std::string ToString() const;

 private:
  explicit DeltaWindows(std::vector<std::vector<double>> windows);
  std::vector<std::vector<double>> windows_;
};

// The one place where the boundary convention lives (see DeltaWindows):
// calls fn(frame, coefficient) for each tap k = -L_w..L_w of window w at
// frame t of an utterance of num_frames frames, with frame = clamp(t + k, 0,
// num_frames - 1). Taps with a zero coefficient are skipped. A clamped frame
// may be reported more than once; callers sum. Requires 0 <= t < num_frames.
template <typename Fn>
inline void ForEachWindowTap(const DeltaWindows& windows, int w, int64_t t, int64_t num_frames, Fn&& fn) {
  const std::vector<double>& coefficients = windows.coefficients(w);
  const int64_t half = static_cast<int64_t>(coefficients.size() / 2);
  for (int64_t k = -half; k <= half; ++k) {
    const double a = coefficients[static_cast<size_t>(k + half)];
    if (a == 0.0) continue;
    fn(std::clamp<int64_t>(t + k, 0, num_frames - 1), a);
  }
}

// True when window w at frame t lies inside [0, num_frames), so that no
// padding is involved: HTS_engine and SPTK `mlpg` use a dynamic window at t
// only then.
inline bool WindowInside(const DeltaWindows& windows, int w, int64_t t, int64_t num_frames) {
  const int64_t half = windows.half_width(w);
  return t - half >= 0 && t + half < num_frames;
}

// Static features (T x D, one row per frame) -> static and dynamic features
// (T x D W), each row laid out [static dims | window 1 dims | window 2 dims
// ...]: column w D + d holds o_t^(w) of dimension d, computed with
// ForEachWindowTap. T = 0 gives a 0 x D W matrix. Throws facework::Error
// naming the frame and dimension of a non-finite static value (fill gaps
// before computing features), and on invalid windows.
FrameMatrix ComputeDynamicFeatures(const FrameMatrix& statics, const DeltaWindows& windows);

}  // namespace facework

#endif  // FACEWORK_HMM_DELTA_WINDOWS_H_
