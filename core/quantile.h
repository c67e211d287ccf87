#ifndef FACEWORK_CORE_QUANTILE_H_
#define FACEWORK_CORE_QUANTILE_H_

#include <algorithm>
#include <cmath>
#include <vector>

namespace facework {

// The q-quantile of a sample (the element at rank floor(q n), clamped), or
// NaN for an empty sample.
inline double Quantile(std::vector<double> values, double q) {
  if (values.empty()) return NAN;
  std::sort(values.begin(), values.end());
  return values[std::min(values.size() - 1, static_cast<size_t>(q * values.size()))];
}

}  // namespace facework

#endif  // FACEWORK_CORE_QUANTILE_H_
