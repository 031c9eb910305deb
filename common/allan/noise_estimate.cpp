// Reading N, B, K and Tc off an Allan deviation curve (IEEE Std 952 rules).
#include "allan/noise_estimate.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "allan/correlation_time.hpp"

namespace terraloc::allan {

Status Options::IsValid() const {
  auto fail = [](const std::string& m) { return Status(Error{m}); };
  if (Status st = allan.IsValid(); !st) return st;
  if (!(slope_tolerance > 0 && slope_tolerance < 0.5)) return fail("slope_tolerance must be in (0, 0.5)");
  if (!(hump_margin >= 0 && hump_margin < 1)) return fail("hump_margin must be in [0, 1)");
  if (!(lowpass_window_s > 0) || !std::isfinite(lowpass_window_s)) return fail("lowpass_window_s must be > 0");
  if (tc_segments < 0 || tc_segments > 1000) return fail("tc_segments must be in [0, 1000]");
  return Status::Ok();
}

namespace {

struct Run {
  std::size_t begin = 0, end = 0;  // [begin, end)
  std::size_t size() const { return end - begin; }
};

// Longest run of consecutive indices in [from, n) satisfying `in`; ties keep the first.
template <typename Pred>
Run longest_run(std::size_t from, std::size_t n, Pred in) {
  Run best, cur{from, from};
  for (std::size_t i = from; i < n; ++i) {
    if (in(i)) {
      if (cur.size() == 0) cur.begin = i;
      cur.end = i + 1;
      if (cur.size() > best.size()) best = cur;
    } else {
      cur = {i + 1, i + 1};
    }
  }
  return best;
}

// Fixed-slope line log σ = log c + s·log(τ/τ_ref) fitted with weights edf
// (var log σ̂ ≈ 1/(2·edf)); interval from the point of largest edf, moved
// along the line (conservative: correlated points are not combined).
Estimate fixed_slope_fit(const AllanCurve& c, Run r, double slope, double tau_ref) {
  Estimate e;
  double sw = 0, swy = 0;
  std::size_t best = r.begin;
  for (std::size_t i = r.begin; i < r.end; ++i) {
    const auto& p = c.points[i];
    const double w = p.edf;
    sw += w;
    swy += w * (std::log(p.adev) - slope * std::log(p.tau_s / tau_ref));
    if (p.edf > c.points[best].edf) best = i;
  }
  e.present = true;
  e.value = std::exp(swy / sw);
  const auto& b = c.points[best];
  e.lo = e.value * b.lo / b.adev;
  e.hi = e.value * b.hi / b.adev;
  e.tau_s = tau_ref;
  e.tau_from_s = c.points[r.begin].tau_s;
  e.tau_to_s = c.points[r.end - 1].tau_s;
  return e;
}

// Vertex of a quadratic least-squares fit of log σ against log τ over the
// points within a factor 2.5 of point j; falls back to point j itself.
void refine_peak(const AllanCurve& c, std::size_t j, double* tau, double* sigma) {
  *tau = c.points[j].tau_s;
  *sigma = c.points[j].adev;
  double S[5] = {0, 0, 0, 0, 0}, T[3] = {0, 0, 0};
  int n = 0;
  const double x0 = std::log(c.points[j].tau_s);
  for (const auto& p : c.points) {
    if (p.tau_s < *tau / 2.5 || p.tau_s > *tau * 2.5) continue;
    const double x = std::log(p.tau_s) - x0, y = std::log(p.adev);
    double xp = 1;
    for (int k = 0; k < 5; ++k) {
      S[k] += xp;
      if (k < 3) T[k] += xp * y;
      xp *= x;
    }
    ++n;
  }
  if (n < 3) return;
  // Normal equations for y = a + b x + q x².
  const double M[3][3] = {{S[0], S[1], S[2]}, {S[1], S[2], S[3]}, {S[2], S[3], S[4]}};
  const double det = M[0][0] * (M[1][1] * M[2][2] - M[1][2] * M[2][1]) -
                     M[0][1] * (M[1][0] * M[2][2] - M[1][2] * M[2][0]) +
                     M[0][2] * (M[1][0] * M[2][1] - M[1][1] * M[2][0]);
  if (std::fabs(det) < 1e-300) return;
  auto solve = [&](int col) {
    double A[3][3];
    for (int r = 0; r < 3; ++r)
      for (int k = 0; k < 3; ++k) A[r][k] = (k == col) ? T[r] : M[r][k];
    return (A[0][0] * (A[1][1] * A[2][2] - A[1][2] * A[2][1]) - A[0][1] * (A[1][0] * A[2][2] - A[1][2] * A[2][0]) +
            A[0][2] * (A[1][0] * A[2][1] - A[1][1] * A[2][0])) /
           det;
  };
  const double a = solve(0), b = solve(1), q = solve(2);
  if (!(q < 0)) return;
  const double xv = -b / (2 * q);
  if (std::fabs(xv) > std::log(2.5)) return;
  *tau = std::exp(x0 + xv);
  *sigma = std::exp(a + b * xv + q * xv * xv);
}

}  // namespace

Result<NoiseEstimate> extract_parameters(const AllanCurve& curve, const Options& opt) {
  if (const Status st = opt.IsValid(); !st) return Error{"characterize options: " + st.error()};
  const auto& pts = curve.points;
  const std::size_t n = pts.size();
  if (n < 3) return Error{"log too short: only " + std::to_string(n) + " tau values (need >= 3)"};
  NoiseEstimate est;
  est.curve = curve;
  const std::vector<double> slope = local_slopes(curve);
  const double tol = opt.slope_tolerance;

  // N: −½ region, read at τ = 1 s (IEEE Std 952 Annex C: σ(τ) = N/√τ).
  const Run rn = longest_run(0, n, [&](std::size_t i) { return std::fabs(slope[i] + 0.5) <= tol; });
  std::size_t after = 0;
  if (rn.size() > 0) {
    est.N = fixed_slope_fit(curve, rn, -0.5, 1.0);
    after = rn.end;
  }

  // B: hump (local maximum) beyond the N region, else the minimum.
  std::size_t j = after;
  for (std::size_t i = after; i < n; ++i)
    if (pts[i].adev > pts[j].adev) j = i;
  bool rise_before = false, fall_after = false;
  for (std::size_t i = (after > 0 ? after - 1 : 0); i < j; ++i)
    rise_before = rise_before || pts[i].adev * (1 + opt.hump_margin) < pts[j].adev;
  for (std::size_t i = j + 1; i < n; ++i) fall_after = fall_after || pts[i].adev * (1 + opt.hump_margin) < pts[j].adev;
  std::size_t b_index = 0;
  double tau_b = 0;
  if (j < n && rise_before && fall_after) {
    est.B_kind = BiasKind::kHump;
    b_index = j;
    refine_peak(curve, j, &tau_b, &est.sigma_flat);
    est.Tc_allan_peak.present = true;
    est.Tc_allan_peak.value = tau_b / kGaussMarkovPeakFactor;
    est.Tc_allan_peak.tau_s = tau_b;
    // Rough interval: the τ grid spacing around the peak.
    const double lo_tau = j > 0 ? pts[j - 1].tau_s : pts[j].tau_s;
    const double hi_tau = j + 1 < n ? pts[j + 1].tau_s : pts[j].tau_s;
    est.Tc_allan_peak.lo = std::min(lo_tau, tau_b) / kGaussMarkovPeakFactor;
    est.Tc_allan_peak.hi = std::max(hi_tau, tau_b) / kGaussMarkovPeakFactor;
  } else {
    std::size_t k = (after < n) ? after : n - 1;
    for (std::size_t i = k; i < n; ++i)
      if (pts[i].adev < pts[k].adev) k = i;
    bool rises = false;
    for (std::size_t i = k + 1; i < n; ++i) rises = rises || pts[i].adev > pts[k].adev * (1 + opt.hump_margin);
    est.B_kind = rises ? BiasKind::kFloor : BiasKind::kUpperBound;
    b_index = k;
    tau_b = pts[k].tau_s;
    est.sigma_flat = pts[k].adev;
  }
  const auto& pb = pts[b_index];
  est.B.present = true;
  est.B.value = est.sigma_flat / kFlickerFloorFactor;
  est.B.lo = est.B.value * pb.lo / pb.adev;
  est.B.hi = est.B.value * pb.hi / pb.adev;
  est.B.tau_s = tau_b;

  // K: +½ region beyond the B point, read at τ = 3 s (σ(τ) = K·√(τ/3)).
  const Run rk = longest_run(b_index + 1, n, [&](std::size_t i) { return std::fabs(slope[i] - 0.5) <= tol; });
  if (rk.size() >= 2) est.K = fixed_slope_fit(curve, rk, 0.5, 3.0);
  return est;
}

namespace {

/// The first result that is not a finite number, or "": a NaN must not
/// reach a report as if it were a measurement.
std::string first_non_finite(const NoiseEstimate& e) {
  auto bad = [](const Estimate& x) {
    return x.present && !(std::isfinite(x.value) && std::isfinite(x.lo) && std::isfinite(x.hi) &&
                          std::isfinite(x.tau_s) && std::isfinite(x.tau_from_s) && std::isfinite(x.tau_to_s));
  };
  for (auto [name, x] : {std::pair{"N", &e.N}, std::pair{"B", &e.B}, std::pair{"K", &e.K}, std::pair{"Tc", &e.Tc},
                         std::pair{"Tc (Allan peak)", &e.Tc_allan_peak}})
    if (bad(*x)) return name;
  if (!std::isfinite(e.sigma_flat)) return "sigma_flat";
  for (const auto& p : e.curve.points)
    if (!(std::isfinite(p.tau_s) && std::isfinite(p.adev) && std::isfinite(p.lo) && std::isfinite(p.hi)))
      return fmt::format("the Allan deviation at tau = {:.6g} s", p.tau_s);
  return "";
}

}  // namespace

Result<NoiseEstimate> characterize(const std::vector<double>& rate, double dt_s, const Options& opt) {
  if (const Status st = opt.IsValid(); !st) return Error{"characterize options: " + st.error()};
  auto curve = overlapping_adev(rate, dt_s, opt.allan);
  if (!curve) return Error{curve.error()};
  auto est = extract_parameters(*curve, opt);
  if (!est) return est;
  auto tc = correlation_time(rate, dt_s, opt.lowpass_window_s, opt.tc_segments, opt.allan.confidence_level);
  if (tc) {
    est->Tc.present = true;
    est->Tc.value = tc->Tc_s;
    est->Tc.lo = tc->lo_s;
    est->Tc.hi = tc->hi_s;
    est->Tc.tau_s = tc->window_s;
  } else {
    est->Tc_note = tc.error();
  }
  if (const std::string what = first_non_finite(*est); !what.empty())
    return Error{"the analysis gave a non-finite " + what +
                 " (values too large or degenerate for double precision); no estimate"};
  return est;
}

std::string NoiseEstimate::BriefReport() const {
  char buf[512];
  std::string s;
  auto line = [&](const char* name, const Estimate& e, const char* unit, const char* where) {
    if (!e.present) {
      std::snprintf(buf, sizeof buf, "%-3s absent\n", name);
    } else {
      std::snprintf(buf, sizeof buf, "%-3s %.4g %s  [%.4g, %.4g]  %s\n", name, e.value, unit, e.lo, e.hi, where);
    }
    s += buf;
  };
  line("N", N, "deg/sqrt(s)", "(-1/2 line at tau = 1 s)");
  line("B", B, "deg/s", B_kind == BiasKind::kHump ? "(hump)" : B_kind == BiasKind::kFloor ? "(floor)" : "(upper bound)");
  line("K", K, "deg/s/sqrt(s)", "(+1/2 line at tau = 3 s)");
  line("Tc", Tc, "s", "(autocorrelation 1/e)");
  return s;
}

}  // namespace terraloc::allan
