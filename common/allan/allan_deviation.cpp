// Overlapping and non-overlapping Allan deviation from the cumulative angle.
#include "allan/allan_deviation.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "allan/confidence.hpp"

namespace terraloc::allan {

Status AllanOptions::IsValid() const {
  auto fail = [](const std::string& m) { return Status(Error{m}); };
  if (grid == TauGrid::kDense && (points_per_decade < 1 || points_per_decade > 100))
    return fail("points_per_decade must be in [1, 100]");
  if (min_clusters < 3) return fail("min_clusters must be >= 3");
  if (!std::isfinite(max_tau_s) || max_tau_s < 0) return fail("max_tau_s must be finite and >= 0");
  if (!(confidence_level > 0.0 && confidence_level < 1.0)) return fail("confidence_level must be in (0, 1)");
  return Status::Ok();
}

std::vector<std::size_t> tau_grid(std::size_t n, double dt_s, const AllanOptions& opt) {
  std::vector<std::size_t> ms;
  if (n < 2 * opt.min_clusters) return ms;
  std::size_t m_max = std::min(n / opt.min_clusters, (n - 1) / 2);
  if (opt.max_tau_s > 0) m_max = std::min(m_max, static_cast<std::size_t>(std::floor(opt.max_tau_s / dt_s + 1e-9)));
  if (opt.grid == TauGrid::kOctave) {
    for (std::size_t m = 1; m <= m_max; m *= 2) ms.push_back(m);
  } else {
    const double k = opt.points_per_decade;
    for (int i = 0;; ++i) {
      const auto m = static_cast<std::size_t>(std::llround(std::pow(10.0, i / k)));
      if (m > m_max) break;
      if (ms.empty() || m != ms.back()) ms.push_back(m);
    }
  }
  return ms;
}

std::vector<double> cumulative_angle(const std::vector<double>& rate, double dt_s) {
  long double mean = 0.0L;
  for (double r : rate) mean += r;
  mean /= static_cast<long double>(std::max<std::size_t>(rate.size(), 1));
  std::vector<double> theta(rate.size() + 1);
  long double acc = 0.0L;
  theta[0] = 0.0;
  for (std::size_t i = 0; i < rate.size(); ++i) {
    acc += (static_cast<long double>(rate[i]) - mean) * dt_s;
    theta[i + 1] = static_cast<double>(acc);
  }
  return theta;
}

namespace {

std::string fmt_g(double v) {
  char b[32];
  std::snprintf(b, sizeof b, "%g", v);
  return b;
}

Status check_input(const std::vector<double>& rate, double dt_s, const AllanOptions& opt) {
  if (const Status st = opt.IsValid(); !st) return Error{"allan options: " + st.error()};
  if (!(dt_s > 0) || !std::isfinite(dt_s)) return Error{"sample interval must be finite and > 0"};
  for (std::size_t i = 0; i < rate.size(); ++i)
    if (!std::isfinite(rate[i])) return Error{"rate sample " + std::to_string(i) + " is not finite"};
  if (rate.size() < 2 * opt.min_clusters)
    return Error{"log too short: " + std::to_string(rate.size()) + " samples, need at least " +
                 std::to_string(2 * opt.min_clusters)};
  if (opt.max_tau_s > 0 && opt.max_tau_s > dt_s * static_cast<double>(rate.size() / opt.min_clusters))
    return Error{"log too short for tau = " + fmt_g(opt.max_tau_s) + " s: needs " +
                 std::to_string(opt.min_clusters) + " clusters, i.e. at least " +
                 std::to_string(static_cast<long long>(std::ceil(opt.max_tau_s / dt_s)) *
                                static_cast<long long>(opt.min_clusters)) +
                 " samples, have " + std::to_string(rate.size())};
  return Status::Ok();
}

// Σ_k (θ[k+2m] − 2θ[k+m] + θ[k])² for k = 0..terms−1, with four independent
// double accumulators per block of 4096 and a long double total.
long double sum_second_differences(const double* th, std::size_t m, std::size_t terms) {
  long double total = 0.0L;
  constexpr std::size_t kBlock = 4096;
  for (std::size_t b0 = 0; b0 < terms; b0 += kBlock) {
    const std::size_t b1 = std::min(terms, b0 + kBlock);
    double s0 = 0, s1 = 0, s2 = 0, s3 = 0;
    std::size_t k = b0;
    for (; k + 4 <= b1; k += 4) {
      const double d0 = th[k + 2 * m] - 2.0 * th[k + m] + th[k];
      const double d1 = th[k + 1 + 2 * m] - 2.0 * th[k + 1 + m] + th[k + 1];
      const double d2 = th[k + 2 + 2 * m] - 2.0 * th[k + 2 + m] + th[k + 2];
      const double d3 = th[k + 3 + 2 * m] - 2.0 * th[k + 3 + m] + th[k + 3];
      s0 += d0 * d0;
      s1 += d1 * d1;
      s2 += d2 * d2;
      s3 += d3 * d3;
    }
    for (; k < b1; ++k) {
      const double d = th[k + 2 * m] - 2.0 * th[k + m] + th[k];
      s0 += d * d;
    }
    total += static_cast<long double>((s0 + s1) + (s2 + s3));
  }
  return total;
}

// Fills alpha, edf and the confidence bounds once every adev is known.
void attach_intervals(AllanCurve& c, std::size_t n_samples) {
  const std::vector<double> slopes = local_slopes(c);
  for (std::size_t i = 0; i < c.points.size(); ++i) {
    AllanPoint& p = c.points[i];
    p.alpha = noise_alpha_from_slope(slopes[i]);
    p.edf = c.overlapping ? edf_overlapping(n_samples + 1, p.m, p.alpha) : edf_non_overlapping(p.clusters, p.alpha);
    const DeviationInterval ci = deviation_interval(p.adev, p.edf, c.confidence_level);
    p.lo = ci.lo;
    p.hi = ci.hi;
  }
}

}  // namespace

namespace {

/// The shared frame of both estimators: validate, cumulate the angle, walk
/// the τ grid; `fill(theta, m, point)` sets the point's terms and returns the
/// sum of squared second differences, AVAR = sum / (2 τ² terms).
template <typename Fill>
Result<AllanCurve> allan_curve(const std::vector<double>& rate, double dt_s, const AllanOptions& opt,
                               bool overlapping, Fill&& fill) {
  if (const Status st = check_input(rate, dt_s, opt); !st) return Error{st.error()};
  const std::vector<double> theta = cumulative_angle(rate, dt_s);
  const std::size_t L = rate.size();
  AllanCurve c;
  c.dt_s = dt_s;
  c.overlapping = overlapping;
  c.confidence_level = opt.confidence_level;
  for (std::size_t m : tau_grid(L, dt_s, opt)) {
    AllanPoint p;
    p.m = m;
    p.tau_s = static_cast<double>(m) * dt_s;
    p.clusters = L / m;
    const long double s = fill(theta, m, p);
    const long double tau = p.tau_s;
    p.adev = static_cast<double>(std::sqrt(s / (2.0L * tau * tau * static_cast<long double>(p.terms))));
    c.points.push_back(p);
  }
  attach_intervals(c, L);
  return c;
}

}  // namespace

Result<AllanCurve> overlapping_adev(const std::vector<double>& rate, double dt_s, const AllanOptions& opt) {
  const std::size_t L = rate.size();
  return allan_curve(rate, dt_s, opt, true, [L](const std::vector<double>& theta, std::size_t m, AllanPoint& p) {
    p.terms = L + 1 - 2 * m;
    return sum_second_differences(theta.data(), m, p.terms);
  });
}

Result<AllanCurve> non_overlapping_adev(const std::vector<double>& rate, double dt_s,
                                        const AllanOptions& opt) {
  return allan_curve(rate, dt_s, opt, false, [](const std::vector<double>& theta, std::size_t m, AllanPoint& p) {
    p.terms = p.clusters - 1;
    long double s = 0.0L;
    for (std::size_t j = 0; j + 1 < p.clusters; ++j) {
      const double d = theta[(j + 2) * m] - 2.0 * theta[(j + 1) * m] + theta[j * m];
      s += static_cast<long double>(d) * d;
    }
    return s;
  });
}

std::vector<double> local_slopes(const AllanCurve& curve) {
  const auto& pts = curve.points;
  std::vector<double> out(pts.size(), -0.5);
  for (std::size_t i = 0; i < pts.size(); ++i) {
    double sx = 0, sy = 0, sxx = 0, sxy = 0;
    int n = 0;
    for (const auto& q : pts) {
      if (q.tau_s < pts[i].tau_s / 2.0 * (1 - 1e-9) || q.tau_s > pts[i].tau_s * 2.0 * (1 + 1e-9)) continue;
      if (!(q.adev > 0)) continue;
      const double x = std::log(q.tau_s), y = std::log(q.adev);
      sx += x;
      sy += y;
      sxx += x * x;
      sxy += x * y;
      ++n;
    }
    const double den = n * sxx - sx * sx;
    if (n >= 2 && den > 0) out[i] = (n * sxy - sx * sy) / den;
  }
  return out;
}

}  // namespace terraloc::allan
