// Chi-squared confidence intervals and EDF formulas for Allan deviations.
#include "allan/confidence.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>

namespace terraloc::allan {

int noise_alpha_from_slope(double adev_slope) {
  if (!std::isfinite(adev_slope)) return 0;  // no slope (a degenerate curve): white noise's EDF
  const double a = std::round(-2.0 * adev_slope - 1.0);
  return static_cast<int>(std::clamp(a, -2.0, 0.0));
}

double edf_overlapping(std::size_t n_phase, std::size_t m_in, int alpha) {
  const double N = static_cast<double>(n_phase);
  const double m = static_cast<double>(m_in);
  double edf = N - 1.0;
  if (alpha == 0) {
    edf = (3.0 * (N - 1.0) / (2.0 * m) - 2.0 * (N - 2.0) / N) * (4.0 * m * m / (4.0 * m * m + 5.0));
  } else if (alpha == -1) {
    edf = (m_in == 1) ? 2.0 * (N - 2.0) * (N - 2.0) / (2.3 * N - 4.9) : 5.0 * N * N / (4.0 * m * (N + 3.0 * m));
  } else if (alpha == -2) {
    edf = (N - 2.0) / (m * (N - 3.0) * (N - 3.0)) *
          ((N - 1.0) * (N - 1.0) - 3.0 * m * (N - 1.0) + 4.0 * m * m);
  }
  if (!std::isfinite(edf)) edf = 1.0;
  return std::max(edf, 1.0);
}

double edf_non_overlapping(std::size_t clusters, int alpha) {
  return edf_overlapping(clusters + 1, 1, alpha);
}

double normal_quantile(double p) {
  if (p <= 0.0) return -INFINITY;
  if (p >= 1.0) return INFINITY;
  // Acklam (2003) coefficients.
  static const double a[] = {-3.969683028665376e+01, 2.209460984245205e+02, -2.759285104469687e+02,
                             1.383577518672690e+02,  -3.066479806614716e+01, 2.506628277459239e+00};
  static const double b[] = {-5.447609879822406e+01, 1.615858368580409e+02, -1.556989798598866e+02,
                             6.680131188771972e+01,  -1.328068155288572e+01};
  static const double c[] = {-7.784894002430293e-03, -3.223964580411365e-01, -2.400758277161838e+00,
                             -2.549732539343734e+00, 4.374664141464968e+00,  2.938163982698783e+00};
  static const double d[] = {7.784695709041462e-03, 3.224671290700398e-01, 2.445134137142996e+00,
                             3.754408661907416e+00};
  const double plow = 0.02425;
  double x = 0.0;
  if (p < plow) {
    const double q = std::sqrt(-2.0 * std::log(p));
    x = (((((c[0] * q + c[1]) * q + c[2]) * q + c[3]) * q + c[4]) * q + c[5]) /
        ((((d[0] * q + d[1]) * q + d[2]) * q + d[3]) * q + 1.0);
  } else if (p <= 1.0 - plow) {
    const double q = p - 0.5;
    const double r = q * q;
    x = (((((a[0] * r + a[1]) * r + a[2]) * r + a[3]) * r + a[4]) * r + a[5]) * q /
        (((((b[0] * r + b[1]) * r + b[2]) * r + b[3]) * r + b[4]) * r + 1.0);
  } else {
    const double q = std::sqrt(-2.0 * std::log(1.0 - p));
    x = -(((((c[0] * q + c[1]) * q + c[2]) * q + c[3]) * q + c[4]) * q + c[5]) /
        ((((d[0] * q + d[1]) * q + d[2]) * q + d[3]) * q + 1.0);
  }
  // One Halley refinement step with erfc.
  const double e = 0.5 * std::erfc(-x / std::sqrt(2.0)) - p;
  const double u = e * std::sqrt(2.0 * std::numbers::pi) * std::exp(x * x / 2.0);
  return x - u / (1.0 + x * u / 2.0);
}

double regularized_gamma_p(double a, double x) {
  if (x <= 0.0) return 0.0;
  const double gln = std::lgamma(a);
  if (x < a + 1.0) {
    double ap = a, sum = 1.0 / a, del = sum;
    for (int n = 0; n < 100000; ++n) {
      ap += 1.0;
      del *= x / ap;
      sum += del;
      if (std::fabs(del) < std::fabs(sum) * 1e-15) break;
    }
    return sum * std::exp(-x + a * std::log(x) - gln);
  }
  // Modified Lentz continued fraction for Q(a, x).
  const double tiny = 1e-300;
  double b = x + 1.0 - a, c = 1.0 / tiny, d = 1.0 / b, h = d;
  for (int i = 1; i < 100000; ++i) {
    const double an = -i * (i - a);
    b += 2.0;
    d = an * d + b;
    if (std::fabs(d) < tiny) d = tiny;
    c = b + an / c;
    if (std::fabs(c) < tiny) c = tiny;
    d = 1.0 / d;
    const double del = d * c;
    h *= del;
    if (std::fabs(del - 1.0) < 1e-15) break;
  }
  return 1.0 - std::exp(-x + a * std::log(x) - gln) * h;
}

double chi2_quantile(double p, double nu) {
  if (!(nu > 0.0) || !(p > 0.0) || !(p < 1.0)) return NAN;
  const double z = normal_quantile(p);
  const double k = 2.0 / (9.0 * nu);
  const double wh = nu * std::pow(std::max(1.0 - k + z * std::sqrt(k), 0.0), 3.0);
  if (nu > 2000.0) return wh;
  double lo = 0.0, hi = std::max(wh, nu) * 2.0 + 10.0;
  while (regularized_gamma_p(nu / 2.0, hi / 2.0) < p) hi *= 2.0;
  for (int i = 0; i < 200 && hi - lo > 1e-14 * hi; ++i) {
    const double mid = 0.5 * (lo + hi);
    if (regularized_gamma_p(nu / 2.0, mid / 2.0) < p) lo = mid; else hi = mid;
  }
  return 0.5 * (lo + hi);
}

DeviationInterval deviation_interval(double sigma, double edf, double level) {
  const double q = (1.0 - level) / 2.0;
  const double var = sigma * sigma;
  return {std::sqrt(var * edf / chi2_quantile(1.0 - q, edf)), std::sqrt(var * edf / chi2_quantile(q, edf))};
}

}  // namespace terraloc::allan
