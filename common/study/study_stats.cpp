// Implementation of the study statistics.
#include "study/study_stats.hpp"

#include <algorithm>
#include <cmath>
#include <numeric>

#include "allan/confidence.hpp"

namespace terraloc {

double student_t_quantile(double confidence, int dof) {
  const double z = allan::normal_quantile(0.5 + 0.5 * confidence);
  const double v = std::max(dof, 1);
  const double z3 = z * z * z, z5 = z3 * z * z, z7 = z5 * z * z;
  return z + (z3 + z) / (4 * v) + (5 * z5 + 16 * z3 + 3 * z) / (96 * v * v) +
         (3 * z7 + 19 * z5 + 17 * z3 - 15 * z) / (384 * v * v * v);
}

MeanCI mean_ci(const std::vector<double>& x, double confidence) {
  MeanCI m;
  m.n = static_cast<int>(x.size());
  if (x.empty()) return m;
  m.mean = std::accumulate(x.begin(), x.end(), 0.0) / m.n;
  if (m.n < 2) {
    m.lo = m.hi = m.mean;
    return m;
  }
  double ss = 0;
  for (double v : x) ss += (v - m.mean) * (v - m.mean);
  m.sd = std::sqrt(ss / (m.n - 1));
  const double half = student_t_quantile(confidence, m.n - 1) * m.sd / std::sqrt(static_cast<double>(m.n));
  m.lo = m.mean - half;
  m.hi = m.mean + half;
  return m;
}

std::vector<PointSummary> summarize(const StudyPlan& plan, const std::vector<RunRecord>& runs, double confidence) {
  std::vector<std::vector<const RunRecord*>> by(plan.points.size());
  for (const auto& r : runs)
    if (r.point < by.size()) by[r.point].push_back(&r);
  std::vector<PointSummary> out;
  for (std::size_t i = 0; i < by.size(); ++i) {
    if (by[i].empty()) continue;
    std::vector<double> me, var, tme, tvar;
    double pcrb = 0;
    int lost = 0;
    for (const RunRecord* r : by[i]) {
      me.push_back(r->mean_abs_error_m);
      var.push_back(r->error_variance_m2);
      pcrb += r->pcrb_rms_m;
      const bool is_lost = r->final_abs_error_m > kLostFinalErrorM;
      lost += is_lost ? 1 : 0;
      if (!is_lost) {
        tme.push_back(r->mean_abs_error_m);
        tvar.push_back(r->error_variance_m2);
      }
    }
    PointSummary s;
    s.point = i;
    s.mean_abs_error_m = mean_ci(me, confidence);
    s.error_variance_m2 = mean_ci(var, confidence);
    s.tracked_mean_abs_error_m = mean_ci(tme, confidence);
    s.tracked_error_variance_m2 = mean_ci(tvar, confidence);
    s.pcrb_rms_m = pcrb / static_cast<double>(by[i].size());
    s.lost_fraction = static_cast<double>(lost) / static_cast<double>(by[i].size());
    out.push_back(s);
  }
  return out;
}

Result<PowerLaw> fit_power_law(const std::vector<double>& cost, const std::vector<double>& variance) {
  if (cost.size() != variance.size()) return Error{"power law: cost and variance differ in length"};
  std::vector<double> lx, ly;
  for (std::size_t i = 0; i < cost.size(); ++i)
    if (cost[i] > 0 && variance[i] > 0) {
      lx.push_back(std::log(cost[i]));
      ly.push_back(std::log(variance[i]));
    }
  if (lx.size() < 2) return Error{"power law: need at least two points with positive cost and variance"};
  const double n = static_cast<double>(lx.size());
  const double mx = std::accumulate(lx.begin(), lx.end(), 0.0) / n;
  const double my = std::accumulate(ly.begin(), ly.end(), 0.0) / n;
  double sxx = 0, sxy = 0, syy = 0;
  for (std::size_t i = 0; i < lx.size(); ++i) {
    sxx += (lx[i] - mx) * (lx[i] - mx);
    sxy += (lx[i] - mx) * (ly[i] - my);
    syy += (ly[i] - my) * (ly[i] - my);
  }
  if (sxx <= 0) return Error{"power law: all costs are equal"};
  const double slope = sxy / sxx;
  PowerLaw p;
  p.B = -slope;
  p.A = std::exp(my - slope * mx);
  p.r = syy > 0 ? sxy / std::sqrt(sxx * syy) : 0.0;
  p.n = lx.size();
  return p;
}

namespace {

std::vector<double> ranks(const std::vector<double>& v) {
  std::vector<std::size_t> idx(v.size());
  std::iota(idx.begin(), idx.end(), 0);
  std::sort(idx.begin(), idx.end(), [&](std::size_t a, std::size_t b) { return v[a] < v[b]; });
  std::vector<double> r(v.size());
  for (std::size_t i = 0; i < idx.size();) {
    std::size_t j = i;
    while (j + 1 < idx.size() && v[idx[j + 1]] == v[idx[i]]) ++j;
    for (std::size_t k = i; k <= j; ++k) r[idx[k]] = 0.5 * static_cast<double>(i + j);
    i = j + 1;
  }
  return r;
}

double pearson(const std::vector<double>& a, const std::vector<double>& b) {
  const double n = static_cast<double>(a.size());
  const double ma = std::accumulate(a.begin(), a.end(), 0.0) / n, mb = std::accumulate(b.begin(), b.end(), 0.0) / n;
  double sab = 0, saa = 0, sbb = 0;
  for (std::size_t i = 0; i < a.size(); ++i) {
    sab += (a[i] - ma) * (b[i] - mb);
    saa += (a[i] - ma) * (a[i] - ma);
    sbb += (b[i] - mb) * (b[i] - mb);
  }
  return saa > 0 && sbb > 0 ? sab / std::sqrt(saa * sbb) : 0.0;
}

}  // namespace

TrendTest trend_test(const std::vector<double>& x, const std::vector<std::vector<double>>& paired) {
  TrendTest t;
  if (x.size() < 2 || paired.size() != x.size()) return t;
  std::vector<double> means;
  for (const auto& lv : paired) {
    double acc = 0;
    int n = 0;
    for (double v : lv)
      if (!std::isnan(v)) acc += v, ++n;
    means.push_back(n > 0 ? acc / n : NAN);
  }
  std::vector<double> rx, rm;
  for (std::size_t i = 0; i < x.size(); ++i)
    if (!std::isnan(means[i])) rx.push_back(x[i]), rm.push_back(means[i]);
  t.spearman_rho = rx.size() >= 2 ? pearson(ranks(rx), ranks(rm)) : 0.0;
  const auto& lo = paired.front();
  const auto& hi = paired.back();
  const std::size_t n = std::min(lo.size(), hi.size());
  int k = 0, m = 0;
  for (std::size_t i = 0; i < n; ++i) {
    if (std::isnan(hi[i]) || std::isnan(lo[i]) || hi[i] == lo[i]) continue;
    ++m;
    if (hi[i] > lo[i]) ++k;
  }
  t.pairs = m;
  t.increases = k;
  // Exact one-sided binomial tail P(X >= k | m, 1/2).
  double p = 0;
  for (int j = k; j <= m; ++j) p += std::exp(std::lgamma(m + 1.0) - std::lgamma(j + 1.0) - std::lgamma(m - j + 1.0) -
                                             m * std::log(2.0));
  t.sign_test_p = m > 0 ? std::min(1.0, p) : 1.0;
  if (means.front() > 0 && !std::isnan(means.back())) t.relative_change = means.back() / means.front() - 1;
  std::vector<double> lx, ly;
  for (std::size_t i = 0; i < x.size(); ++i)
    if (x[i] > 0 && means[i] > 0) {
      lx.push_back(std::log(x[i]));
      ly.push_back(std::log(means[i]));
    }
  if (lx.size() >= 2) {
    const double mx = std::accumulate(lx.begin(), lx.end(), 0.0) / static_cast<double>(lx.size());
    const double my = std::accumulate(ly.begin(), ly.end(), 0.0) / static_cast<double>(ly.size());
    double sxx = 0, sxy = 0;
    for (std::size_t i = 0; i < lx.size(); ++i) {
      sxx += (lx[i] - mx) * (lx[i] - mx);
      sxy += (lx[i] - mx) * (ly[i] - my);
    }
    t.loglog_slope = sxx > 0 ? sxy / sxx : 0.0;
  }
  return t;
}

Recommendation recommend(const StudyPlan& plan, const std::vector<PointSummary>& summaries, double target_m) {
  Recommendation rec;
  for (const auto& s : summaries) {
    const StudyPoint& p = plan.points[s.point];
    if (p.kind != "sensor" || p.price_usd <= 0) continue;
    if (s.mean_abs_error_m.hi > target_m) continue;
    if (!rec.found || p.price_usd < rec.price_usd) {
      rec.found = true;
      rec.sensor = p.label;
      rec.price_usd = p.price_usd;
      rec.mean_error_upper_m = s.mean_abs_error_m.hi;
    }
  }
  for (double b : plan.options.B_values) {
    double best_n = NAN;
    for (const auto& s : summaries) {
      const StudyPoint& p = plan.points[s.point];
      if (p.kind != "grid" || p.gyro.B_deg_per_s != b) continue;
      if (s.mean_abs_error_m.hi <= target_m && !(p.gyro.N_deg_per_sqrt_s <= best_n))
        best_n = p.gyro.N_deg_per_sqrt_s;
    }
    rec.envelope_B_maxN.emplace_back(b, best_n);
  }
  return rec;
}

}  // namespace terraloc
