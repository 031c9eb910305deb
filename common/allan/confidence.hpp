// Confidence intervals of Allan variance estimates: equivalent degrees of
// freedom (NIST SP 1065 Table 5, after Stein 1985) and chi-squared quantiles.
#pragma once

#include <cstddef>

namespace terraloc::allan {

/// Power-law exponent α of the rate PSD S(f) ∝ f^α that dominates a point:
/// 0 = white rate (angle random walk, ADEV slope −½), −1 = flicker rate
/// (bias instability, slope 0), −2 = random-walk rate (slope +½).
/// Chosen from the local ADEV slope μ/2 by α = −2·slope − 1, rounded and
/// clamped to {0, −1, −2} (the relation AVAR ∝ τ^μ, μ = −α − 1, NIST SP 1065 §5.2).
int noise_alpha_from_slope(double adev_slope);

/// EDF of the overlapping Allan variance with `n_phase` phase points (samples
/// + 1) at averaging factor m, for dominant noise α ∈ {0, −1, −2}.
/// NIST SP 1065 Table 5 (Stein 1985 simple formulas); the flicker-FM m = 1
/// case uses 2(N−2)²/(2.3N−4.9) (the squared numerator of Stein's table).
/// Clamped to ≥ 1.
double edf_overlapping(std::size_t n_phase, std::size_t m, int alpha);

/// EDF of the non-overlapping Allan variance from `clusters` cluster
/// averages: the overlapping formula at m = 1 applied to the decimated series
/// (clusters + 1 phase points). For white rate this is ≈ 2K/3.
double edf_non_overlapping(std::size_t clusters, int alpha);

/// Quantile of the standard normal distribution (Acklam's rational
/// approximation refined by one Halley step; |error| < 1e-12).
double normal_quantile(double p);

/// Regularized lower incomplete gamma P(a, x) (Numerical Recipes §6.2:
/// series for x < a + 1, continued fraction otherwise).
double regularized_gamma_p(double a, double x);

/// Quantile of the chi-squared distribution with ν (> 0, non-integer allowed)
/// degrees of freedom: bisection on P(ν/2, x/2) for ν ≤ 2000, the
/// Wilson–Hilferty approximation above (relative error < 1e-5 there).
double chi2_quantile(double p, double nu);

/// Two-sided confidence interval of a deviation σ whose variance estimate has
/// `edf` degrees of freedom: σ²·ν/χ²_{1−q}(ν) ≤ σ² ≤ σ²·ν/χ²_{q}(ν),
/// q = (1 − level)/2 (NIST SP 1065, chi-squared intervals).
struct DeviationInterval {
  double lo = 0.0;
  double hi = 0.0;
};
DeviationInterval deviation_interval(double sigma, double edf, double level);

}  // namespace terraloc::allan
