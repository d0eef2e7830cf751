#pragma once

// Small statistics for benchmarks and status reports.

#include <algorithm>
#include <cstddef>
#include <vector>

namespace tevir {

/// The p-th percentile (p in 0..100) of `v` (taken by value), by the nearest rank over
/// [0, n - 1]: p = 0 is the minimum, p = 100 the maximum. 0 when `v` is empty.
inline double Percentile(std::vector<double> v, double p) {
  if (v.empty()) return 0.0;
  const double clamped = std::clamp(p, 0.0, 100.0);
  const size_t k = std::min(
      v.size() - 1, static_cast<size_t>(clamped / 100.0 * static_cast<double>(v.size() - 1) + 0.5));
  std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(k), v.end());
  return v[k];
}

}  // namespace tevir
