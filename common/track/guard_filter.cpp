// Implementation of the guard particle filter (track/guard_filter.hpp).
#include "track/guard_filter.hpp"

#include <algorithm>
#include <cmath>

namespace terraloc {

Status GuardOptions::IsValid() const {
  auto fail = [](const std::string& m) { return Status(Error{m}); };
  if (count < 16 || count > 100000) return fail("guard.count must be in [16, 100000]");
  if (calm_count != 0 && (calm_count < 16 || calm_count > 100000))
    return fail("guard.calm_count must be 0 (off) or in [16, 100000]");
  if (!(block_s >= 0) || !(block_s <= 2)) return fail("guard.block_s must be in [0, 2] s (0: every sample)");
  if (!(accel_noise_mps2 > 0) || !(roughen_s_m >= 0) || !(roughen_v_mps >= 0))
    return fail("guard: accel_noise_mps2 must be > 0, roughening >= 0");
  if (!(ess_fraction > 0 && ess_fraction <= 1)) return fail("guard.ess_fraction must be in (0, 1]");
  if (!(r_inflation >= 1)) return fail("guard.r_inflation must be >= 1");
  if (!(start_sigma_min_m > 0) || !(start_sigma_min_mps > 0)) return fail("guard start sigmas must be > 0");
  if (!(confident_weight > 0 && confident_weight <= 1) || !(confident_sigma_m > 0))
    return fail("guard confidence test: need weight in (0, 1] and sigma > 0");
  if (!(unconfident_s >= 0) || !(unconfident_far_m > 0))
    return fail("guard: need unconfident_s >= 0 and unconfident_far_m > 0");
  if (!(min_segment_m >= 0) || !(refused_s >= 0)) return fail("guard: need min_segment_m >= 0 and refused_s >= 0");
  if (!(disagree_m > 0) || !(persist_s >= 0)) return fail("guard: need disagree_m > 0 and persist_s >= 0");
  if (!std::isfinite(inject_log_odds) || !(inject_sigma_scale >= 1))
    return fail("guard: inject_log_odds must be finite and inject_sigma_scale >= 1");
  const StopProposal& sp = stop;
  if (!(sp.fraction >= 0 && sp.fraction < 1)) return fail("guard.stop.fraction must be in [0, 1)");
  if (!(sp.decel_min_mps2 > 0) || !(sp.decel_max_mps2 > sp.decel_min_mps2) || !(sp.decel_max_mps2 <= 20))
    return fail("guard.stop: need 0 < decel_min_mps2 < decel_max_mps2 <= 20");
  if (!(sp.halt_max_m >= 0 && sp.halt_max_m <= 50) || !(sp.dwell_mean_s > 0 && sp.dwell_mean_s <= 600))
    return fail("guard.stop: need halt_max_m in [0, 50] and dwell_mean_s in (0, 600]");
  if (!(sp.pull_min_mps2 > 0) || !(sp.pull_max_mps2 >= sp.pull_min_mps2) || !(sp.pull_max_mps2 <= 10) ||
      !(sp.pull_mean_s >= 0 && sp.pull_mean_s <= 600))
    return fail("guard.stop: need 0 < pull_min_mps2 <= pull_max_mps2 <= 10 and pull_mean_s in [0, 600]");
  if (!(stopped_speed_mps > 0 && stopped_speed_mps <= 5)) return fail("guard.stopped_speed_mps must be in (0, 5]");
  return Status::Ok();
}

GuardFilter::GuardFilter(const AttitudeMap& map, const GuardOptions& opts, const AttitudeErrorModel& pitch_error,
                         double map_error_std_deg, double map_corr_length_m, std::uint64_t seed)
    : map_(&map),
      o_(opts),
      err_(pitch_error),
      map_var_(map_error_std_deg * map_error_std_deg),
      map_corr_m_(map_corr_length_m),
      rng_(seed) {}

void GuardFilter::start(SegmentId segment, double s_m, double sigma_s_m, double v_mps, double sigma_v_mps,
                        const std::vector<SegmentId>* route) {
  const double ss = std::max(sigma_s_m, o_.start_sigma_min_m), sv = std::max(sigma_v_mps, o_.start_sigma_min_mps);
  cloud_.resize(o_.count);
  if (o_.stops) cloud_.enable_phases();
  for (std::size_t i = 0; i < o_.count; ++i) {
    SegmentId seg = segment;
    double s = std::max(0.0, s_m + ss * rng_.normal());
    move_along_graph(*map_, rng_, seg, s, 0.0, route);
    cloud_.seg[i] = seg;
    cloud_.s[i] = s;
    cloud_.v[i] = std::max(0.0, v_mps + sv * rng_.normal());
  }
  block_ = PitchBlock{};
  mean_v_ = std::max(v_mps, 0.0);
  compute_weights(cloud_, weights_);
  cluster_.reset();
}

ClusterStats GuardFilter::cluster() const {
  if (!cluster_) cluster_ = heaviest_cluster(cloud_, weights_.w, weights_.sum, 3.0 * o_.confident_sigma_m);
  return *cluster_;
}

void GuardFilter::set_count(std::size_t n) {
  if (n == cloud_.size() || cloud_.size() == 0) return;
  normalize_weights(cloud_, weights_);
  resample_if_degenerate(cloud_, weights_, rng_, *map_, o_.ess_fraction, o_.roughen_s_m, o_.roughen_v_mps, n);
  cluster_.reset();
}

bool GuardFilter::step(double dt, double pitch_deg, double speed_mps, const std::vector<SegmentId>* route) {
  if (!(dt > 0) || cloud_.size() == 0) return false;
  block_.add(dt, pitch_deg, speed_mps);
  if (!block_.full(o_.block_s)) return false;
  update_block(route);
  return true;
}

void GuardFilter::update_block(const std::vector<SegmentId>* route) {
  // The map mismatch repeats over a correlation length: blocks shorter than
  // that see the same error, so its variance counts that many times.
  const double per_corr = std::clamp(map_corr_m_ / std::max(mean_v_ * block_.t_s, 1e-3), 1.0, 30.0);
  const double R = o_.r_inflation * (white_scale_ * (err_.white_var_deg2 / static_cast<double>(block_.n) +
                                                    map_var_ * per_corr) +
                                     err_.corr_std_deg * err_.corr_std_deg + offset_var_);
  block_stop_proposals_ = predict_and_weigh(cloud_, *map_, rng_, block_, R, o_.accel_noise_mps2, 0.2 * 0.2, route,
                                             o_.stops ? &o_.stop : nullptr);
  normalize_weights(cloud_, weights_);
  double vsum = 0.0;
  for (std::size_t i = 0; i < cloud_.size(); ++i) vsum += weights_.w[i] * cloud_.v[i];
  mean_v_ = vsum / weights_.sum;
  block_ = PitchBlock{};
  ++updates_;
  resample_if_degenerate(cloud_, weights_, rng_, *map_, o_.ess_fraction, o_.roughen_s_m, o_.roughen_v_mps,
                         cloud_.size());
  cluster_.reset();
}

GuardFilter::State GuardFilter::state() const {
  State s;
  s.cloud = cloud_;
  s.rng = rng_.state();
  s.win_t = block_.t_s;
  s.win_sum = block_.pitch_sum;
  s.win_speed = block_.speed_sum;
  s.mean_v = mean_v_;
  s.win_n = block_.n;
  s.win_speed_n = block_.speed_n;
  s.updates = updates_;
  return s;
}

Status GuardFilter::set_state(const State& s) {
  auto fail = [](const char* m) { return Error{m}; };
  const ParticleCloud& c = s.cloud;
  const bool calm_size = c.size() == o_.calm_particles();
  if ((c.size() != o_.count && !calm_size) || c.s.size() != c.size() || c.v.size() != c.size() ||
      c.logw.size() != c.size())
    return fail("guard particle count is neither guard.count nor guard.calm_count");
  if (c.has_phases() != o_.stops || (c.has_phases() && (c.phase.size() != c.size() || c.decel.size() != c.size())))
    return fail("guard particle phases do not match guard.stops");
  for (std::size_t i = 0; i < c.size(); ++i) {
    if (c.seg[i] >= map_->segment_count()) return fail("guard particle on a segment not in the map");
    if (!std::isfinite(c.s[i]) || !(c.v[i] >= 0) || !std::isfinite(c.v[i]) || std::isnan(c.logw[i]) ||
        c.logw[i] > 0)
      return fail("guard particle state out of range");
    if (c.has_phases()) {
      const auto ph = static_cast<std::uint8_t>(c.phase[i]);
      if (ph > 3 || (c.phase[i] != StopPhase::kFree && !(c.decel[i] >= 0 && std::isfinite(c.decel[i]))))
        return fail("guard particle stop phase out of range");
    }
  }
  if (!std::isfinite(s.win_t) || !std::isfinite(s.win_sum) || !std::isfinite(s.win_speed) ||
      !std::isfinite(s.mean_v))
    return fail("guard block accumulators not finite");
  if (!rng_.set_state(s.rng)) return fail("guard random state invalid");
  cloud_ = c;
  compute_weights(cloud_, weights_);
  cluster_.reset();
  block_ = PitchBlock{s.win_t, s.win_sum, s.win_speed, s.win_n, s.win_speed_n};
  mean_v_ = s.mean_v;
  updates_ = s.updates;
  return Status::Ok();
}

}  // namespace terraloc
