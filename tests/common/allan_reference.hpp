// Naive O(L·m) Allan deviation from explicit cluster means: the test oracle
// for the cumulative-sum estimators (never used by the library).
#pragma once

#include <cmath>
#include <cstddef>
#include <vector>

namespace terraloc::allan::reference {

inline double cluster_mean(const std::vector<double>& r, std::size_t start, std::size_t m) {
  double s = 0;
  for (std::size_t i = start; i < start + m; ++i) s += r[i];
  return s / static_cast<double>(m);
}

/// AVAR = Σ_{k=0}^{L−2m} (ȳ_{k+m} − ȳ_k)² / (2(L−2m+1)), ȳ_k the mean of r[k..k+m−1].
inline double overlapping_adev(const std::vector<double>& r, std::size_t m) {
  const std::size_t L = r.size();
  double s = 0;
  for (std::size_t k = 0; k + 2 * m <= L; ++k) {
    const double d = cluster_mean(r, k + m, m) - cluster_mean(r, k, m);
    s += d * d;
  }
  return std::sqrt(s / (2.0 * static_cast<double>(L - 2 * m + 1)));
}

/// AVAR = Σ_{j=0}^{K−2} (ȳ_{j+1} − ȳ_j)² / (2(K−1)), K = floor(L/m) disjoint clusters.
inline double non_overlapping_adev(const std::vector<double>& r, std::size_t m) {
  const std::size_t K = r.size() / m;
  double s = 0;
  for (std::size_t j = 0; j + 1 < K; ++j) {
    const double d = cluster_mean(r, (j + 1) * m, m) - cluster_mean(r, j * m, m);
    s += d * d;
  }
  return std::sqrt(s / (2.0 * static_cast<double>(K - 1)));
}

}  // namespace terraloc::allan::reference
