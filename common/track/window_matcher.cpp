// Implementation of the attitude history and the windowed re-match against
// the map (a 1-D correlation over end position for a few trajectory shapes).
#include "track/window_matcher.hpp"

#include <algorithm>
#include <array>
#include <cmath>

namespace terraloc {

Status WindowMatchOptions::IsValid() const {
  auto fail = [](const std::string& m) { return Status(Error{m}); };
  if (!enabled) return Status::Ok();
  if (!(block_s > 0) || !(window_s >= 4 * block_s) || window_s > 60)
    return fail("window match: need block_s > 0 and 4·block_s <= window_s <= 60 s");
  if (!(period_s > 0) || !(calm_period_s >= period_s))
    return fail("window match: need 0 < period_s <= calm_period_s");
  if (!(step_m > 0) || !(search_m >= step_m) || search_m / step_m > 1000)
    return fail("window match: need 0 < step_m <= search_m <= 1000·step_m");
  if (!(min_gain > 0) || !(evidence_share >= 0))
    return fail("window match: need min_gain > 0, evidence_share >= 0");
  if (!(reseed_sigma_s_m > 0) || !(reseed_sigma_v_mps > 0))
    return fail("window match: re-seed σ must be > 0");
  return Status::Ok();
}

AttitudeHistory::AttitudeHistory(std::size_t capacity, std::size_t block_samples)
    : ring_(std::max<std::size_t>(capacity, 1)), per_block_(std::max<std::size_t>(block_samples, 1)) {}

void AttitudeHistory::clear() {
  head_ = count_ = 0;
  open_n_ = 0;
  open_sum_ = 0.0;
}

void AttitudeHistory::push(double t_s, double d_m, double pitch_deg) {
  if (ring_.empty()) return;
  if (open_n_ == 0) {
    // A block starts where the previous ended (or at this sample).
    const bool cont = count_ > 0;
    open_.t0_s = cont ? at(count_ - 1).t1_s : t_s;
    open_.d0_m = cont ? at(count_ - 1).d1_m : d_m;
  }
  open_sum_ += pitch_deg;
  ++open_n_;
  open_.t1_s = t_s;
  open_.d1_m = d_m;
  if (open_n_ < per_block_) return;
  open_.pitch_deg = open_sum_ / static_cast<double>(open_n_);
  open_.n = open_n_;
  ring_[head_] = open_;
  head_ = (head_ + 1) % ring_.size();
  count_ = std::min(count_ + 1, ring_.size());
  open_n_ = 0;
  open_sum_ = 0.0;
}

void AttitudeHistory::replace_profile(double t_now, double d_now, double scale, double speed_mps) {
  auto place = [&](double t, double d) {
    return speed_mps >= 0 ? d_now - speed_mps * (t_now - t) : d_now - scale * (d_now - d);
  };
  for (std::size_t i = 0; i < count_; ++i) {
    Block& b = ring_[(head_ + ring_.size() - count_ + i) % ring_.size()];
    b.d0_m = place(b.t0_s, b.d0_m);
    b.d1_m = place(b.t1_s, b.d1_m);
  }
  if (open_n_ > 0) {
    open_.d0_m = place(open_.t0_s, open_.d0_m);
    open_.d1_m = place(open_.t1_s, open_.d1_m);
  }
}

AttitudeHistory::State AttitudeHistory::state() const {
  State s;
  s.capacity = ring_.size();
  s.block_samples = per_block_;
  for (std::size_t i = 0; i < count_; ++i) s.blocks.push_back(at(i));
  s.open = open_;
  s.open_n = open_n_;
  s.open_sum = open_sum_;
  return s;
}

Result<AttitudeHistory> AttitudeHistory::from_state(const State& s) {
  auto fail = [](const char* m) { return Error{m}; };
  if (s.capacity < 1 || s.capacity > 100000 || s.block_samples < 1 || s.block_samples > 100000)
    return fail("attitude history: capacity or block size out of range");
  if (s.blocks.size() > s.capacity || s.open_n >= s.block_samples)
    return fail("attitude history: more blocks or samples than it holds");
  auto finite = [](const Block& b) {
    return std::isfinite(b.t0_s) && std::isfinite(b.t1_s) && std::isfinite(b.d0_m) && std::isfinite(b.d1_m) &&
           std::isfinite(b.pitch_deg);
  };
  for (const Block& b : s.blocks)
    if (!finite(b) || b.n < 1) return fail("attitude history: block not finite or empty");
  if (!std::isfinite(s.open_sum) ||
      (s.open_n > 0 && !finite(Block{s.open.t0_s, s.open.t1_s, s.open.d0_m, s.open.d1_m, 0.0, 1})))
    return fail("attitude history: open block not finite");
  AttitudeHistory h(s.capacity, s.block_samples);
  for (std::size_t i = 0; i < s.blocks.size(); ++i) h.ring_[i] = s.blocks[i];
  h.count_ = s.blocks.size();
  h.head_ = h.count_ % h.ring_.size();
  h.open_ = s.open;
  h.open_n_ = s.open_n;
  h.open_sum_ = s.open_sum;
  return h;
}

WindowMatch match_window(const RoutePath& path, double s_end, double v_now, double t_now, double d_now,
                         double near_m, double min_speed_mps, const AttitudeHistory& h,
                         const WindowMatchOptions& o, double white_var_deg2, double mismatch_var_deg2,
                         double mismatch_corr_m, double max_inflation) {
  WindowMatch best;
  const std::size_t nb = h.size();
  if (nb < 4) return best;
  const AttitudeHistory::Block& last = h.at(nb - 1);
  std::size_t first = 0;
  while (first + 4 < nb && last.t1_s - h.at(first).t0_s > o.window_s) ++first;
  const std::size_t m = nb - first;
  const double span_t = t_now - h.at(first).t0_s, span_d = d_now - h.at(first).d0_m;
  if (span_t < 0.75 * o.window_s) return best;

  // Trajectory members: the filter's speed profile scaled, and constant speeds.
  constexpr std::array<double, 5> kScales{1.0, 0.85, 0.925, 1.075, 1.15};
  constexpr int kSpeeds = 16;  // 0, 2, …, 30 m/s
  constexpr double kSpeedStep = 2.0;
  const double back_max = std::max(kScales.back() * span_d, kSpeedStep * (kSpeeds - 1) * span_t);
  // The map along the path on the offset grid, as running integrals so a
  // block mean is two look-ups: C[i] = ∫ pitch from lo to lo + i·step.
  const double step = o.step_m;
  const double lo = std::max(path.start_at(0), s_end - o.search_m - back_max);
  const double hi = std::min(path.end_distance(), s_end + o.search_m);
  if (!(hi - lo > 4 * step)) return best;
  const std::size_t ng = static_cast<std::size_t>((hi - lo) / step) + 1;
  std::vector<double> P(ng), C(ng);
  for (std::size_t i = 0; i < ng; ++i) P[i] = path.pitch(lo + static_cast<double>(i) * step);
  C[0] = 0.0;
  for (std::size_t i = 1; i < ng; ++i) C[i] = C[i - 1] + 0.5 * step * (P[i - 1] + P[i]);
  const double gmax = static_cast<double>(ng - 1);
  auto lerp = [](const std::vector<double>& a, long i, double f) {
    return a[static_cast<std::size_t>(i)] +
           f * (a[static_cast<std::size_t>(i) + 1] - a[static_cast<std::size_t>(i)]);
  };

  const long n_off = static_cast<long>(std::floor(o.search_m / step));
  std::vector<double> w(m), z(m);
  for (std::size_t j = 0; j < m; ++j) {
    const AttitudeHistory::Block& b = h.at(first + j);
    const double len = std::max(b.d1_m - b.d0_m, 1e-6);
    w[j] = 1.0 / (white_var_deg2 / static_cast<double>(b.n) +
                  mismatch_var_deg2 * std::min(mismatch_corr_m / len, max_inflation));
    z[j] = b.pitch_deg;
  }
  // Per member: each block's grid position at offset −n_off as integer + fraction;
  // an offset step moves every block by exactly one grid cell.
  struct Cell {
    long i0, i1;
    double f0, f1, len;
  };
  std::vector<Cell> cells(m);
  std::vector<double> sw(static_cast<std::size_t>(2 * n_off + 1)), swr(sw.size()), res(m * sw.size());
  constexpr double kBlockCap = 9.0;
  const double s_base = s_end - static_cast<double>(n_off) * step;
  double own_min = INFINITY;
  auto eval_member = [&](double scale, double speed) {
    // Positions of block ends at offset −n_off; only offsets that keep every
    // position on the grid are scored.
    double pmin = 1e300, pmax = -1e300;
    for (std::size_t j = 0; j < m; ++j) {
      const AttitudeHistory::Block& b = h.at(first + j);
      const double back0 = speed >= 0 ? speed * (t_now - b.t0_s) : scale * (d_now - b.d0_m);
      const double back1 = speed >= 0 ? speed * (t_now - b.t1_s) : scale * (d_now - b.d1_m);
      const double g0 = (s_base - back0 - lo) / step, g1 = (s_base - back1 - lo) / step;
      // A history that places a block far off the grid (a damaged snapshot's
      // times or distances) is no member: the integer casts below need it.
      if (!(std::abs(g0) < 1e9) || !(std::abs(g1) < 1e9)) return;
      // (min/max of both: a switch between hypotheses can make d run back.)
      pmin = std::min({pmin, g0, g1});
      pmax = std::max({pmax, g0, g1});
      Cell& c = cells[j];
      c.i0 = static_cast<long>(std::floor(g0));
      c.f0 = g0 - static_cast<double>(c.i0);
      c.i1 = static_cast<long>(std::floor(g1));
      c.f1 = g1 - static_cast<double>(c.i1);
      c.len = g1 - g0;
    }
    const long k_lo = pmin < 0 ? static_cast<long>(std::ceil(-pmin)) : 0;
    const long k_hi = std::min<long>(2 * n_off, static_cast<long>(std::floor(gmax - 1e-9 - pmax)));
    if (k_lo > k_hi) return;
    std::fill(sw.begin(), sw.end(), 0.0);
    std::fill(swr.begin(), swr.end(), 0.0);
    const std::size_t n_k = sw.size();
    for (std::size_t j = 0; j < m; ++j) {
      const Cell& c = cells[j];
      const double wj = w[j];
      for (long k = k_lo; k <= k_hi; ++k) {
        double mean;
        if (c.len > 1e-3) {
          mean = (lerp(C, c.i1 + k, c.f1) - lerp(C, c.i0 + k, c.f0)) / (c.len * step);
        } else {
          mean = lerp(P, c.i1 + k, c.f1);
        }
        const double r = z[j] - mean;
        const auto ku = static_cast<std::size_t>(k);
        res[j * n_k + ku] = r;
        sw[ku] += wj;
        swr[ku] += wj * r;
      }
    }
    for (long k = k_lo; k <= k_hi; ++k) {
      const auto ku = static_cast<std::size_t>(k);
      // Offset-fitted χ² (a constant attitude bias over the window is not
      // evidence), each block capped at kBlockCap: a pitch step where roads
      // join, misplaced by decimetres, must not outweigh the whole window.
      const double mean_r = swr[ku] / sw[ku];
      double chi2 = 0.0;
      for (std::size_t j = 0; j < m; ++j) {
        const double d = res[j * n_k + ku] - mean_r;
        chi2 += std::min(w[j] * d * d, kBlockCap);
      }
      const double off = static_cast<double>(k - n_off) * step;
      if (speed < 0 && scale == 1.0 && std::abs(off) <= near_m + 1e-9) {
        own_min = std::min(own_min, chi2);
        best.valid = best.valid || k == n_off;
      }
      // Through a stop only steady driving competes with the own profile.
      if (speed < 0 && min_speed_mps > 0) continue;
      if (best.blocks == 0 || chi2 < best.chi2) {
        best.chi2 = chi2;
        best.offset_m = off;
        best.scale = speed >= 0 ? 1.0 : scale;
        best.speed_mps = speed;
        best.blocks = m;
      }
    }
  };
  eval_member(1.0, -1.0);
  if (!best.valid) return WindowMatch{};  // the filter's own trajectory is not on the path
  best.own_chi2 = own_min;
  if (min_speed_mps > 0) {
    best.chi2 = own_min;
    best.blocks = m;
  }
  if (!(min_speed_mps > 0))
    for (std::size_t i = 1; i < kScales.size(); ++i) eval_member(kScales[i], -1.0);
  for (int k = 0; k < kSpeeds; ++k) {
    const double v = kSpeedStep * k;
    if (v < min_speed_mps) continue;
    if (std::abs(v - v_now) < 0.5 * kSpeedStep) continue;  // the own profile covers it
    eval_member(1.0, v);
  }
  return best;
}

}  // namespace terraloc
