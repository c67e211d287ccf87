// Random per-frame pdfs for the parameter generation tests.
#ifndef FACEWORK_TESTS_HMM_RANDOM_PDFS_H_
#define FACEWORK_TESTS_HMM_RANDOM_PDFS_H_

#include <cmath>
#include <cstdint>
#include <limits>

#include "core/random.h"
#include "hmm/delta_windows.h"

namespace facework {

struct Pdfs {
  FrameMatrix means;
  FrameMatrix variances;
};

// A state sequence as an HMM gives it: segments of 2-8 frames, each with its
// own mean and variance per feature element (variances log-uniform over
// [1e-3, 1e1]); a fraction `mask` of the elements gets an infinite variance
// and a NaN mean, which must not leak into the result.
inline Pdfs RandomPdfs(int64_t num_frames, int64_t dims, int num_windows, double mask, uint64_t seed) {
  Rng rng(seed);
  Pdfs pdfs{FrameMatrix(num_frames, dims * num_windows), FrameMatrix(num_frames, dims * num_windows)};
  Eigen::RowVectorXd mean(dims * num_windows), variance(dims * num_windows);
  int64_t left = 0;
  for (int64_t t = 0; t < num_frames; ++t) {
    if (left-- == 0) {
      left = 1 + static_cast<int64_t>(rng.UniformInt(7));
      for (int64_t i = 0; i < mean.size(); ++i) {
        mean(i) = rng.Normal(0.0, i < dims ? 2.0 : 0.3);
        variance(i) = std::pow(10.0, rng.Uniform(-3.0, 1.0));
      }
    }
    pdfs.means.row(t) = mean;
    pdfs.variances.row(t) = variance;
    for (int64_t i = 0; i < mean.size(); ++i) {
      if (rng.Bernoulli(mask)) {
        pdfs.means(t, i) = std::numeric_limits<double>::quiet_NaN();
        pdfs.variances(t, i) = std::numeric_limits<double>::infinity();
      }
    }
  }
  return pdfs;
}

}  // namespace facework

#endif  // FACEWORK_TESTS_HMM_RANDOM_PDFS_H_
