// Allan deviation of a uniformly sampled rate signal: overlapping and
// non-overlapping estimators in O(L) per τ from the cumulative angle, with
// chi-squared confidence intervals.
#pragma once

#include <cstddef>
#include <string>
#include <vector>

#include "core/status.hpp"

namespace terraloc::allan {

/// How the averaging factors m (τ = m·Δt) are chosen.
enum class TauGrid {
  kOctave,  ///< m = 1, 2, 4, 8, …
  kDense,   ///< m = round(10^(i/K)), K points per decade (duplicates removed)
};

/// Options of one Allan deviation computation.
struct AllanOptions {
  TauGrid grid = TauGrid::kOctave;
  int points_per_decade = 10;  ///< only for kDense
  /// Largest m keeps at least this many non-overlapping clusters:
  /// m ≤ floor(L / min_clusters) (and m ≤ (L−1)/2, which min_clusters ≥ 3 implies).
  std::size_t min_clusters = 5;
  double max_tau_s = 0.0;           ///< 0 = no limit beyond min_clusters
  double confidence_level = 0.95;   ///< two-sided level of [lo, hi]

  /// True when the options can be used; otherwise `why` names the bad field.
  Status IsValid() const;
};

/// One point of an Allan deviation curve.
struct AllanPoint {
  double tau_s = 0.0;
  std::size_t m = 0;          ///< averaging factor, τ = m·Δt
  double adev = 0.0;          ///< Allan deviation, units of the rate
  std::size_t clusters = 0;   ///< non-overlapping clusters floor(L/m)
  std::size_t terms = 0;      ///< number of squared differences summed
  int alpha = 0;              ///< noise type used for the EDF (see confidence.hpp)
  double edf = 0.0;           ///< equivalent degrees of freedom
  double lo = 0.0;            ///< lower confidence bound of adev
  double hi = 0.0;            ///< upper confidence bound of adev
};

/// An Allan deviation curve, points in increasing τ.
struct AllanCurve {
  double dt_s = 0.0;
  bool overlapping = true;
  double confidence_level = 0.95;
  std::vector<AllanPoint> points;
};

/// The averaging factors for a log of `n_samples` samples at interval dt.
std::vector<std::size_t> tau_grid(std::size_t n_samples, double dt_s, const AllanOptions& opt);

/// Cumulative angle θ[0] = 0, θ[i] = Σ_{j<i} (rate[j] − mean)·Δt, i = 0..L.
/// The mean is removed first (it cancels in every second difference) and the
/// sum runs in long double, so 10⁷-sample logs keep ~1e-13 relative precision.
std::vector<double> cumulative_angle(const std::vector<double>& rate, double dt_s);

/// Overlapping Allan deviation (NIST SP 1065, overlapping AVAR from phase data):
/// AVAR(τ=mΔt) = Σ_{k=0}^{L−2m} (θ[k+2m] − 2θ[k+m] + θ[k])² / (2τ²(L+1−2m)),
/// with L rate samples (L+1 angle points). O(L) per τ.
Result<AllanCurve> overlapping_adev(const std::vector<double>& rate, double dt_s, const AllanOptions& opt);

/// Non-overlapping Allan deviation from K = floor(L/m) cluster means ȳ_j:
/// AVAR = Σ_{j=0}^{K−2} (ȳ_{j+1} − ȳ_j)² / (2(K−1))  (IEEE Std 952-1997 Annex C).
Result<AllanCurve> non_overlapping_adev(const std::vector<double>& rate, double dt_s,
                                        const AllanOptions& opt);

/// Local log-log slope at each point: least-squares slope of log σ against
/// log τ over the points with τ within a factor 2 of the point's τ.
std::vector<double> local_slopes(const AllanCurve& curve);

}  // namespace terraloc::allan
