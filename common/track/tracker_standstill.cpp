// The terrain tracker at a standstill: holding every hypothesis while the
// vehicle stands, and the pull-away prior when it leaves.
#include "track/terrain_tracker.hpp"

#include <algorithm>
#include <cmath>

namespace terraloc {

bool TerrainTracker::standstill_step(const AttitudeSample& z, double dt, bool* left) {
  *left = false;
  // With an odometer the speed is measured: the constant-speed model sees the stop.
  if (!o_.standstill_model || std::isfinite(z.speed_mps)) return false;
  if (dt > 0) {
    const auto n = [dt](double s) { return static_cast<std::size_t>(std::max(1.0, std::round(s / dt))); };
    // Sized on the first interval; rebuilt once on the second when that is
    // shorter: the first runs from the start time, which after a resume from
    // a peer's status is seconds earlier (windows of 2 samples then froze a
    // moving vehicle again and again).
    const bool resize = standstill_ready_ && counters_.accepted == 2 &&
                        std::max<std::size_t>(n(o_.standstill_window_s), 2) > standstill_.window();
    if (!standstill_ready_ || resize) {
      standstill_ = StandstillDetector(n(o_.standstill_window_s), n(o_.standstill_exit_window_s),
                                       o_.pitch_error.white_var_deg2, o_.standstill_sigmas, 1e-3);
      standstill_ready_ = true;
    }
  }
  if (!standstill_ready_) return false;
  // No new standstill while pulling away: the speed estimate lags the ramp.
  const bool low = !hyps_.empty() && !pulling_away_ && best().ukf.state()(1) < o_.standstill_speed_mps;
  const bool stopped = standstill_.push(z.pitch_deg, low);
  *left = standstill_.take_left();
  return stopped;
}

bool TerrainTracker::apply_pullaway() {
  if (standstill_.samples_stopped() < standstill_.window()) {
    // Shorter than the entry window: a creeping vehicle, not a stop. Its
    // speed is anywhere below the entry gate: v ~ U(0, standstill_speed).
    const double g = o_.standstill_speed_mps;
    for (auto& h : hyps_) {
      State x = h.ukf.state();
      Cov P = h.ukf.covariance();
      x(1) = 0.5 * g;
      P.row(1).setZero();
      P.col(1).setZero();
      P(1, 1) = g * g / 12.0 + 1e-6;
      h.ukf.reset(x, P);
    }
    return false;
  }
  // The vehicle started at an unknown τ ∈ [0, T] before the leave test fired,
  // accelerating at a ± 50 %: v = aτ, s = s_stop + aτ²/2. T is the time the
  // pull-away needs to move the attitude by the test threshold (twice that
  // for a flat stretch) plus the exit window, at most the stop's length.
  const double a = o_.pullaway_accel_mps2, sa2 = 0.25 * a * a;
  const double d = standstill_.exit_threshold_deg() / pitch_change_per_m_;
  const double T = std::min(static_cast<double>(standstill_.samples_stopped()) * dt_,
                            static_cast<double>(standstill_.exit_window()) * dt_ + 2.0 * std::sqrt(2.0 * d / a));
  // Moments of τ ~ U(0, T): E τ^k = T^k / (k + 1).
  const double T2 = T * T, T3 = T2 * T, T4 = T3 * T;
  const double mean_v = 0.5 * a * T, mean_s = a * T2 / 6.0;
  const double var_v = a * a * T2 / 12.0 + sa2 * T2 / 3.0;
  const double var_s = a * a * T4 / 45.0 + sa2 * T4 / 20.0;
  const double cov_sv = a * a * T3 / 24.0 + sa2 * T3 / 8.0;
  for (auto& h : hyps_) {
    State x = h.ukf.state();
    Cov P = h.ukf.covariance();
    x(0) += mean_s;
    x(1) = mean_v;
    x(3) = a;
    P(0, 0) += var_s;
    P(1, 1) = var_v;
    P(0, 1) = P(1, 0) = cov_sv;
    P(1, 2) = P(2, 1) = 0.0;
    P.row(3).setZero();
    P.col(3).setZero();
    P(3, 3) = sa2;
    h.ukf.reset(x, P);
  }
  return true;
}

}  // namespace terraloc
