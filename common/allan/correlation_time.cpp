// 1/e autocorrelation lag of block-averaged rate data.
#include "allan/correlation_time.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>

#include "allan/confidence.hpp"

namespace terraloc::allan {
namespace {

// Tc from block means z (mean removed inside); NaN when there is no crossing.
double tc_from_blocks(const double* z_in, std::size_t n, double window_s) {
  if (n < 16) return NAN;
  long double mean = 0;
  for (std::size_t i = 0; i < n; ++i) mean += z_in[i];
  mean /= static_cast<long double>(n);
  std::vector<double> z(n);
  for (std::size_t i = 0; i < n; ++i) z[i] = static_cast<double>(z_in[i] - mean);
  auto acov = [&](std::size_t k) {
    long double s = 0;
    for (std::size_t i = 0; i + k < n; ++i) s += static_cast<long double>(z[i]) * z[i + k];
    return static_cast<double>(s / static_cast<long double>(n));  // biased (standard) estimator
  };
  const double c0 = acov(0);
  const double c1 = acov(1);
  // No correlated component: lag-1 correlation within ~4 standard errors of 0.
  if (!(c0 > 0) || !(c1 / c0 > 4.0 / std::sqrt(static_cast<double>(n)))) return NAN;
  const double target = c1 / std::numbers::e;
  double prev = c1;
  for (std::size_t k = 2; k <= n / 4; ++k) {
    const double ck = acov(k);
    if (ck <= target) {
      const double frac = (prev - target) / (prev - ck);  // linear interpolation between k−1 and k
      return (static_cast<double>(k) - 1.0 + frac - 1.0) * window_s;
    }
    prev = ck;
  }
  return NAN;
}

}  // namespace

Result<CorrelationTime> correlation_time(const std::vector<double>& rate, double dt_s, double window_s,
                                         int segments, double level) {
  if (!(dt_s > 0) || !(window_s > 0)) return Error{"correlation time: dt and window must be > 0"};
  const auto w = std::max<std::size_t>(1, static_cast<std::size_t>(std::llround(window_s / dt_s)));
  const std::size_t nb = rate.size() / w;
  std::vector<double> blocks(nb);
  for (std::size_t b = 0; b < nb; ++b) {
    long double s = 0;
    for (std::size_t i = b * w; i < (b + 1) * w; ++i) s += rate[i];
    blocks[b] = static_cast<double>(s / static_cast<long double>(w));
  }
  CorrelationTime out;
  out.window_s = static_cast<double>(w) * dt_s;
  out.Tc_s = tc_from_blocks(blocks.data(), nb, out.window_s);
  if (!std::isfinite(out.Tc_s))
    return Error{"correlation time: the autocorrelation never drops below 1/e of its lag-1 value "
                 "within a quarter of the log (no Gauss-Markov bias, or log too short)"};
  std::vector<double> seg;
  if (segments >= 2) {
    const std::size_t len = nb / static_cast<std::size_t>(segments);
    for (int s = 0; s < segments; ++s) {
      const double t = tc_from_blocks(blocks.data() + static_cast<std::size_t>(s) * len, len, out.window_s);
      if (std::isfinite(t)) seg.push_back(t);
    }
  }
  out.lo_s = out.hi_s = out.Tc_s;
  if (seg.size() >= 2) {
    double mean = 0, var = 0;
    for (double t : seg) mean += t;
    mean /= static_cast<double>(seg.size());
    for (double t : seg) var += (t - mean) * (t - mean);
    var /= static_cast<double>(seg.size() - 1);
    const double half = normal_quantile(0.5 + level / 2.0) * std::sqrt(var / static_cast<double>(seg.size()));
    out.lo_s = std::max(out.Tc_s - half, 0.0);
    out.hi_s = out.Tc_s + half;
    out.segments = seg.size();
  }
  return out;
}

}  // namespace terraloc::allan
