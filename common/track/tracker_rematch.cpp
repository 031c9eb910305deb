// The terrain tracker's windowed re-match: the pitch history it records and
// the hypotheses a far better fit of it adds to the bank.
#include "track/terrain_tracker.hpp"

#include <algorithm>
#include <cmath>

namespace terraloc {

void TerrainTracker::record_history(const AttitudeSample& z, double dt) {
  if (!o_.window.enabled || !(dt > 0)) return;
  // Sized like the standstill windows: on the first interval, once more on
  // the second when that is shorter (a resume's first interval is the gap).
  const auto per_block = static_cast<std::size_t>(std::max(1.0, std::round(o_.window.block_s / dt)));
  if (!history_ready_ || (counters_.accepted == 2 && per_block < history_.block_samples())) {
    const auto blocks = static_cast<std::size_t>(std::ceil(o_.window.window_s / o_.window.block_s)) + 2;
    history_ = AttitudeHistory(blocks, per_block);
    history_ready_ = true;
  }
  const double v = std::max(best().ukf.state()(1), 0.0);
  if (v < o_.pullaway_end_speed_mps || pulling_away_) last_slow_t_ = z.t_s;
  // The own profile is the filter's position history (its corrections
  // included), not its speed integrated: through a pull-away the updates
  // move s by metres that the speed never showed.
  travelled_m_ = best().odo + best().ukf.state()(0);
  history_.push(z.t_s, travelled_m_, z.pitch_deg);
}

void TerrainTracker::rematch(double t) {
  if (!o_.window.enabled || !history_ready_ || hyps_.empty()) return;
  const Hypothesis& b = best();
  const double v = std::max(b.ukf.state()(1), 0.0);
  // Matched often while the filter is in doubt, rarely while it tracks.
  const bool doubt = sigma_s() > 1.0 || nis_ema_ > o_.uncertain_nis_level || hyps_.size() > 1 ||
                     v < o_.pullaway_end_speed_mps;
  if (t - last_match_t_ < (doubt ? o_.window.period_s : o_.window.calm_period_s)) return;
  // A window holding a stop, a pull-away or a slow stretch is matched only
  // against steady driving: standing samples fit any place of that pitch,
  // and through the speed ramps scaled profiles fitted better than the right
  // filter (seeds 1–10 with stops: tactical 10 → 5 runs < 1 m with them).
  // A bank that believes the vehicle stands while it drives on is found so.
  const double min_speed = t - last_slow_t_ < o_.window.window_s ? o_.pullaway_end_speed_mps : 0.0;
  last_match_t_ = t;
  const double mm = o_.map_error_std_deg * o_.map_error_std_deg;
  // The filter's own trajectory is credited with offsets up to its 3σ, at
  // most 3 m: a wide filter is not "already holding" a sharp match.
  auto near_of = [](const Hypothesis& h) {
    return std::min(3.0 * std::sqrt(std::max(h.ukf.covariance()(0, 0), 0.0)), 3.0) + 1.0;
  };
  auto match = [&](const Hypothesis& h, const RoutePath& path) {
    return match_window(path, h.ukf.state()(0), std::max(h.ukf.state()(1), 0.0), t, travelled_m_, near_of(h),
                        min_speed, history_, o_.window, o_.pitch_error.white_var_deg2, mm, o_.map_corr_length_m,
                        o_.max_inflation);
  };
  // The reference is the best hypothesis' own trajectory on its own path.
  const WindowMatch own = match(b, b.path);
  if (!own.valid) return;
  // Every hypothesis' path is matched, not only the best one's: a wrong
  // branch is only found from the right one.
  const std::size_t ib = static_cast<std::size_t>(&b - hyps_.data());
  std::size_t win_h = ib;
  WindowMatch win = own;
  for (std::size_t i = 0; i < hyps_.size(); ++i) {
    if (i == ib) continue;
    const WindowMatch m = match(hyps_[i], hyps_[i].path);
    if (m.valid && m.chi2 < win.chi2) {
      win = m;
      win_h = i;
    }
  }
  // Quasi-likelihood: when even the best member fits worse than its noise
  // model says (χ² per block > 1), the gain is scaled down by that factor.
  const double dof = static_cast<double>(std::max<std::size_t>(win.blocks, 2) - 1);
  const double gain = (own.own_chi2 - win.chi2) / std::max(1.0, win.chi2 / dof);
  // Through a stop the bar is 1.5 times as high.
  if (!(gain > (min_speed > 0 ? 1.5 : 1.0) * o_.window.min_gain)) return;
  const Hypothesis& h = hyps_[win_h];
  const double vh = std::max(h.ukf.state()(1), 0.0);
  const double sig_v = std::sqrt(std::max(h.ukf.covariance()(1, 1), 0.0));
  const double v_new = win.speed_mps >= 0 ? win.speed_mps : win.scale * vh;
  // Only a trajectory the bank does not already hold counts; one that another
  // hypothesis holds raises that hypothesis' weight instead.
  const bool distinct =
      std::abs(win.offset_m) > near_of(h) || std::abs(v_new - vh) > std::min(3.0 * sig_v, 1.0) + 0.5;
  const double logw = b.logw + o_.window.evidence_share * gain;
  if (!distinct) {
    if (win_h == ib) return;
    hyps_[win_h].logw = std::max(hyps_[win_h].logw, logw);
    counters_.rematches++;
    normalize_and_prune(t);
    return;
  }
  Hypothesis c = h;
  State x = h.ukf.state();
  Cov P = h.ukf.covariance();
  x(0) += win.offset_m;
  x(1) = v_new;
  x(3) = 0.0;
  P.row(0).setZero();
  P.col(0).setZero();
  P.row(1).setZero();
  P.col(1).setZero();
  P.row(3).setZero();
  P.col(3).setZero();
  P(0, 0) = o_.window.reseed_sigma_s_m * o_.window.reseed_sigma_s_m;
  P(1, 1) = o_.window.reseed_sigma_v_mps * o_.window.reseed_sigma_v_mps;
  P(3, 3) = o_.accel_std_mps2 * o_.accel_std_mps2;
  c.ukf.reset(x, P);
  c.logw = logw;
  // The history is re-placed along the new trajectory (not restarted: a
  // bank that stalls right after a re-seed must be found within seconds),
  // and the new hypothesis' odometer continues the driven distance.
  c.odo = travelled_m_ - x(0);
  history_.replace_profile(t, travelled_m_, win.scale, win.speed_mps);
  hyps_.push_back(std::move(c));
  counters_.rematches++;
  normalize_and_prune(t);
}

}  // namespace terraloc
