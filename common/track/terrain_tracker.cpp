// The terrain tracker's hypothesis bank: starts, prediction, scale-space UKF
// updates with the adaptive measurement noise, intersection branching,
// pruning, divergence and particle-filter (re)initialization, the step.
// Guard arbitration, standstill, re-match and snapshot live in tracker_*.cpp.
#include "track/terrain_tracker.hpp"
#include "track/tracker_models.hpp"

#include "track/road_model.hpp"
#include "track/tracker_snapshot.hpp"

#include <Eigen/LU>
#include <algorithm>
#include <array>
#include <cmath>

namespace terraloc {

std::string_view to_string(TrackStatus s) {
  switch (s) {
    case TrackStatus::kInitializing: return "initializing";
    case TrackStatus::kTracking: return "tracking";
    case TrackStatus::kUncertain: return "uncertain";
    case TrackStatus::kLost: return "lost";
  }
  return "?";
}

std::string_view to_string(SampleVerdict v) {
  switch (v) {
    case SampleVerdict::kAccepted: return "accepted";
    case SampleVerdict::kGated: return "gated";
    case SampleVerdict::kRejectedInput: return "rejected_input";
    case SampleVerdict::kRejectedTime: return "rejected_time";
  }
  return "?";
}

Status TrackerOptions::IsValid() const {
  auto fail = [](const std::string& m) { return Status(Error{m}); };
  // Every number finite: an infinite noise or radius passes a plain "> 0".
  auto pos = [](double x) { return x > 0 && std::isfinite(x); };
  auto nonneg = [](double x) { return x >= 0 && std::isfinite(x); };
  if (!pos(pitch_error.white_var_deg2) || !std::isfinite(pitch_error.white_var_deg2))
    return fail("pitch_error.white_var_deg2 must be finite and > 0");
  if (!nonneg(pitch_error.corr_std_deg) || !pos(pitch_error.corr_time_s))
    return fail("pitch_error correlated part must have std >= 0 and time > 0");
  if (!pos(accel_noise_mps2)) return fail("accel_noise_mps2 must be > 0");
  if (!pos(accel_std_mps2) || !pos(accel_corr_time_s))
    return fail("acceleration state: accel_std_mps2 and accel_corr_time_s must be > 0");
  if (!pos(odometer_std_mps)) return fail("odometer_std_mps must be > 0");
  if (!nonneg(map_error_std_deg) || !pos(map_corr_length_m)) return fail("map error model out of range");
  if (!pos(window_per_sigma) || !pos(fine_window_m) || !(max_window_m >= fine_window_m) || !std::isfinite(max_window_m))
    return fail("scale-space windows: need window_per_sigma > 0, 0 < fine_window_m <= max_window_m");
  if (!nonneg(nis_gate)) return fail("nis_gate must be >= 0");
  if (max_hypotheses < 1 || max_hypotheses > 64) return fail("max_hypotheses must be in [1, 64]");
  if (!(prune_weight >= 0 && prune_weight < 0.5)) return fail("prune_weight must be in [0, 0.5)");
  if (!pos(tracking_sigma_m)) return fail("tracking_sigma_m must be > 0");
  if (!(nis_average_updates >= 1)) return fail("nis_average_updates must be >= 1");
  if (!(lost_nis_level > uncertain_nis_level) || !std::isfinite(lost_nis_level)) return fail("lost_nis_level must exceed uncertain_nis_level");
  if (!(lost_nis_cap > lost_nis_level) || !std::isfinite(lost_nis_cap)) return fail("lost_nis_cap must exceed lost_nis_level");
  if (!nonneg(probation_s) || !pos(probation_nis_level))
    return fail("probation: need probation_s >= 0 and probation_nis_level > 0");
  if (!nonneg(relocate_radius_m)) return fail("relocate_radius_m must be >= 0");
  if (!nonneg(split_start_sigma_m)) return fail("split_start_sigma_m must be >= 0");
  if (!pos(gap_split_s)) return fail("gap_split_s must be > 0");
  if (!pos(off_map_m)) return fail("off_map_m must be > 0");
  if (!pos(odometer_std_mps) || !nonneg(odometer_corr_std_mps) || !pos(odometer_corr_time_s))
    return fail("odometer: odometer_std_mps > 0, odometer_corr_std_mps >= 0 and odometer_corr_time_s > 0");
  if (!(map_offset_std_deg >= 0 && map_offset_std_deg < 10) || !pos(map_offset_length_m))
    return fail("map offset: map_offset_std_deg in [0, 10) and map_offset_length_m > 0");
  if (!(adapt_window_updates >= 1) || !pos(adapt_min_scale) || !(adapt_max_scale >= adapt_min_scale) || !std::isfinite(adapt_max_scale))
    return fail("adaptive R: adapt_window_updates >= 1 and 0 < adapt_min_scale <= adapt_max_scale");
  if (!(odometer_scale_std >= 0 && odometer_scale_std < 0.5) || !pos(odometer_scale_time_s))
    return fail("odometer scale: odometer_scale_std in [0, 0.5) and odometer_scale_time_s > 0");
  if (!nonneg(standstill_speed_mps) || !pos(standstill_window_s) || !pos(standstill_exit_window_s) ||
      !(standstill_exit_window_s <= standstill_window_s) || !pos(standstill_sigmas) ||
      !pos(pullaway_accel_mps2))
    return fail("standstill model: need speed >= 0, 0 < exit window <= window, sigmas > 0, pull-away accel > 0");
  if (Status st = window.IsValid(); !st) return st;
  if (Status st = global_match.IsValid(); !st) return st;
  if (Status st = guard.IsValid(); !st) return st;
  if (Status st = particles.IsValid(); !st) return st;
  return ukf.IsValid();
}

TerrainTracker::TerrainTracker(const AttitudeMap& map, const TrackerOptions& opts)
    : map_(&map), o_(apply_road_model(opts, map.mismatch())) {
  // Hypotheses grow on the first junction (and stay at their peak): an idle
  // session holds one. Reserving for every branch up front cost ~31 kB per
  // session (bench BM_IdleSessionHeap).
  hyps_.reserve(1);
  // Map detail variance per box width (the extra measurement noise of
  // comparing raw attitude with the coarse map) and the pitch change per
  // metre: properties of the map, computed once when it was built.
  const AttitudeMap::DetailStats& st = map.detail_stats();
  detail_scales_.assign(st.width_m.begin(), st.width_m.end());
  detail_var_.assign(st.variance_deg2.begin(), st.variance_deg2.end());
  pitch_change_per_m_ = st.pitch_change_per_m;
}

void TerrainTracker::init_hypothesis(SegmentId seg, double s, double sigma_s, double v, double sigma_v) {
  Hypothesis h{Ukf<kStates>(o_.ukf), RoutePath(map_, seg)};
  const ProcessModel process(o_);
  const double sb = process.has_offset() ? std::max(std::sqrt(process.offset_variance()), 1e-6) : 1e-9;
  const double sa = o_.accel_std_mps2;
  State x0, p0;
  x0 << s, v, 0.0, 0.0, 0.0;
  p0 << sigma_s * sigma_s, sigma_v * sigma_v, sb * sb, sa * sa, process.scale_variance();
  h.ukf.reset(x0, p0.asDiagonal());
  h.route_pos = 0;
  if (!route_.empty()) {
    auto it = std::find(route_.begin(), route_.end(), seg);
    h.route_pos = it == route_.end() ? route_.size() : static_cast<std::size_t>(it - route_.begin());
  }
  hyps_.clear();
  hyps_.push_back(std::move(h));
  nis_ema_ = 1.0;
  updates_since_start_ = recent_updates_ = recent_gated_ = 0;
  pulling_away_ = false;
  history_.clear();
}

void TerrainTracker::start_known(SegmentId segment, double s_m, double sigma_s_m, double v_mps,
                                 double sigma_v_mps, double t0_s) {
  pf_.reset();
  lost_ = false;
  t_ = t0_s;
  init_hypothesis(segment, s_m, sigma_s_m, v_mps, sigma_v_mps);
  // A start too wide for one Gaussian (split_start_sigma_m) is too wide for
  // a thousand particles: the guard is drawn once the bank tracks (resumes of
  // a killed peer's vehicles, σ_s 12–25 m: its early clusters sat on wrong
  // stretches and pulled the bank there).
  guard_.reset();
  guard_independent_ = true;
  guard_pending_ = o_.guard.enabled && o_.split_start_sigma_m > 0 && sigma_s_m > o_.split_start_sigma_m;
  if (guard_pending_) return;
  start_guard(segment, s_m, sigma_s_m, v_mps, sigma_v_mps);
}

void TerrainTracker::start_unknown(double t0_s, std::uint64_t seed) {
  hyps_.clear();
  guard_.reset();
  guard_pending_ = false;
  guard_independent_ = false;
  lost_ = false;
  t_ = t0_s;
  seed_ = seed;
  pf_ = std::make_unique<ParticleLocalizer>(*map_, whole_network(*map_), o_.particles, o_.pitch_error, seed);
  start_matcher();
}

void TerrainTracker::relocate(double t, bool global) {
  // The first fix of an unknown start that outlived its probation counts
  // like a known start from here on: its guard (drawn from it or re-drawn
  // around the bank since) may end this local search (tactical seed 424
  // with stops: lost at a stop 30 s after a right fix, it searched for the
  // rest of the drive beside a guard within 1 m). A wrong fix that outlived
  // it then holds too (tactical seed 417 without stops); seeds 391-450 with
  // an unknown start lost 27 instead of 41 of 600 drives (docs/SCIENCE.md).
  if (!global && first_fix_age(t) >= o_.probation_s) guard_independent_ = true;
  const Hypothesis& b = best();
  const auto regions = global ? whole_network(*map_)
                              : neighbourhood(*map_, b.path.current(), std::max(0.0, b.ukf.state()(0)),
                                              o_.relocate_radius_m);
  ParticleOptions po = o_.particles;
  // A bank lost at low speed may have settled at v ≈ 0 behind a vehicle that
  // pulled away: then every speed is searched, not v ± 5 m/s.
  const double v = b.ukf.state()(1);
  const bool slow = v < o_.pullaway_end_speed_mps;
  po.v_min_mps = slow ? 0.0 : std::max(0.0, v - 5.0);
  po.v_max_mps = slow ? std::max(v + 5.0, o_.particles.v_max_mps) : v + 5.0;
  pf_ = std::make_unique<ParticleLocalizer>(*map_, regions, po, o_.pitch_error,
                                            seed_ + 7919 * (counters_.relocations + 1));
  lost_ = true;
  // A network-wide search discredits the fix the guard was drawn from.
  if (global) {
    guard_.reset();
    start_matcher();
  }
  // The bank keeps predicting while the particles search: a pull-away's
  // control input must not keep accelerating it (it reached 100 m/s).
  pulling_away_ = false;
}

void TerrainTracker::split_start() {
  // Gaussian split along s (conditioning the other states on s): component k
  // at u_k σ_s with covariance P − (1 − λ²) P e₀ e₀ᵀ P / P₀₀, λ = 0.5, prior
  // weight −u_k²/2 (Alspach & Sorenson 1972, a mixture for a wide prior).
  const Hypothesis h0 = hyps_.front();
  const State x = h0.ukf.state();
  const Cov P = h0.ukf.covariance();
  const double p00 = P(0, 0), sd = std::sqrt(p00), lambda = 0.5;
  const auto gain = P.col(0) / p00;
  const Cov Pk = P - (1.0 - lambda * lambda) * (P.col(0) * P.row(0)) / p00;
  const std::size_t n = o_.max_hypotheses;
  hyps_.clear();
  for (std::size_t k = 0; k < n; ++k) {
    const double u = n == 1 ? 0.0 : -1.75 + 3.5 * static_cast<double>(k) / static_cast<double>(n - 1);
    Hypothesis c = h0;
    State xk = x + gain * (u * sd);
    xk(1) = std::max(xk(1), 0.0);
    c.ukf.reset(xk, 0.5 * (Pk + Pk.transpose()));
    c.logw = h0.logw - 0.5 * u * u;
    hyps_.push_back(std::move(c));
  }
}

const TerrainTracker::Hypothesis& TerrainTracker::best() const {
  return *std::max_element(hyps_.begin(), hyps_.end(),
                           [](const Hypothesis& a, const Hypothesis& b) { return a.logw < b.logw; });
}

double TerrainTracker::sigma_s() const { return std::sqrt(std::max(0.0, best().ukf.covariance()(0, 0))); }

void TerrainTracker::predict(double dt, double speed) {
  // The process model (track/tracker_models.hpp) per hypothesis: b's map
  // offset decays with the distance driven, so its φb depends on the speed.
  const ProcessModel process(o_);
  for (auto& h : hyps_) {
    const ProcessModel::Step st = process.step(dt, h.ukf.state()(1));
    note_filter_status(h, h.ukf.predict([&st](const State& x) { return st.f(x); }, process.noise(st)));
  }
  const double odo_var = OdometerModel(o_).variance(dt);
  // Across a sampling gap the prior is split before the odometer's speed
  // narrows it: that update says little about where the vehicle is after a
  // gap of seconds.
  if (dt > o_.gap_split_s && hyps_.size() == 1 && o_.split_start_sigma_m > 0 && updates_since_start_ > 0 &&
      std::sqrt(std::max(hyps_.front().ukf.covariance()(0, 0), 0.0)) > o_.split_start_sigma_m)
    split_start();
  for (auto& h : hyps_) {
    if (std::isfinite(speed)) {
      note_filter_status(h, h.ukf.update<1>(&OdometerModel::h, Eigen::Matrix<double, 1, 1>(speed),
                                            Eigen::Matrix<double, 1, 1>(odo_var)));
    }
    project_speed(h);
    // Move the origin to the next segment once the estimate has passed the end.
    while (h.path.current_index() + 1 < h.path.size() && h.ukf.state()(0) >= h.path.current_length()) {
      const double shift = h.path.advance();
      h.ukf.mutable_state()(0) -= shift;
      h.odo += shift;
    }
  }
}

void TerrainTracker::note_filter_status(Hypothesis& h, UkfStatus st) {
  // A step the UKF refused (Cholesky not repairable, a non-finite model
  // output) left the hypothesis as it was: it is counted and the hypothesis
  // discredited, so that the bank's others (or a search) take over.
  if (st == UkfStatus::kOk || st == UkfStatus::kCovarianceRepaired || st == UkfStatus::kGated) return;
  counters_.filter_failures++;
  h.logw -= 50.0;
}

void TerrainTracker::project_speed(Hypothesis& h) {
  // Vehicles do not reverse: v >= 0, and a stopped vehicle does not brake.
  State& x = h.ukf.mutable_state();
  if (x(1) < 0) {
    x(1) = 0.0;
    x(3) = std::max(x(3), 0.0);
  }
}

void TerrainTracker::extend_and_branch(double t) {
  const std::size_t n = hyps_.size();
  for (std::size_t i = 0; i < n; ++i) {
    for (int extension = 0; extension < 4; ++extension) {
      Hypothesis& h = hyps_[i];
      const double reach = h.ukf.state()(0) + 3.0 * std::sqrt(h.ukf.covariance()(0, 0)) + 10.0;
      if (h.path.end_distance() >= reach || h.path.full()) break;
      const SegmentId last = h.path.last();
      if (!route_.empty() && h.route_pos + 1 < route_.size()) {
        h.route_pos++;
        h.path.append(route_[h.route_pos]);
        continue;
      }
      const Segment& sg = map_->segment(last);
      std::array<SegmentId, 8> next{};
      std::size_t nn = 0;
      for (SegmentId o : map_->outgoing(sg.end))
        if (o != sg.reverse && nn < next.size()) next[nn++] = o;
      if (nn == 0 && sg.reverse != kNoSegment) next[nn++] = sg.reverse;
      if (nn == 0) break;  // dead end
      if (nn > 1) {
        counters_.branch_points++;
        const double split = std::log(static_cast<double>(nn));
        for (std::size_t k = 1; k < nn; ++k) {
          Hypothesis c = hyps_[i];
          c.path.append(next[k]);
          c.logw -= split;
          c.branched_at = t;
          c.branch_node = sg.end;
          c.branch_candidates = nn;
          hyps_.push_back(std::move(c));
        }
        Hypothesis& h0 = hyps_[i];
        h0.logw -= split;
        h0.branched_at = t;
        h0.branch_node = sg.end;
        h0.branch_candidates = nn;
        h0.path.append(next[0]);
      } else {
        h.path.append(next[0]);
      }
    }
  }
}

template <int NZ, typename H>
void TerrainTracker::apply_update(H&& hfun, const Eigen::Matrix<double, NZ, 1>& z,
                                  const Eigen::Matrix<double, NZ, NZ>& R, double white) {
  // The divergence monitor follows the best-fitting hypothesis (smallest
  // NIS): before a branch is decided the heaviest one may be a wrong turn
  // whose innovations grow, which is not a loss of the vehicle.
  bool all_gated = true;
  double min_nis = INFINITY;
  double best_nu2 = 0.0, best_hph = 0.0;
  for (auto& h : hyps_) {
    typename Ukf<kStates>::template Innovation<NZ> inn;
    const RoutePath& path = h.path;
    const UkfStatus st = h.ukf.template update<NZ>([&](const State& x) { return hfun(path, x); }, z, R,
                                                   o_.nis_gate, &inn);
    if (st == UkfStatus::kOk || st == UkfStatus::kCovarianceRepaired || st == UkfStatus::kGated) {
      const double logdet = std::log(std::max(inn.S.determinant(), 1e-300));
      h.logw += -0.5 * (std::min(inn.nis, 400.0) + logdet);
    } else {
      note_filter_status(h, st);
    }
    project_speed(h);
    all_gated = all_gated && st == UkfStatus::kGated;
    if (inn.nis < min_nis) {
      min_nis = inn.nis;
      best_nu2 = inn.y.squaredNorm();
      best_hph = (inn.S - R).trace();
    }
  }
  if (o_.adapt_r && std::isfinite(min_nis)) adapt_measurement_noise(best_nu2, best_hph, R.trace(), white);
  const bool best_gated = all_gated;
  const double best_nis = std::isfinite(min_nis) ? min_nis : 0.0;
  counters_.updates++;
  updates_since_start_++;
  last_nis_ = best_nis;
  last_nis_dof_ = NZ;
  const double a = 1.0 / o_.nis_average_updates;
  nis_ema_ = (1 - a) * nis_ema_ + a * std::min(best_nis / NZ, o_.lost_nis_cap);
  recent_updates_++;
  if (best_gated) {
    recent_gated_++;
    counters_.gated++;
  }
}

void TerrainTracker::update_fine(const AttitudeSample& z, double w) {
  const Hypothesis& b = best();
  const double v = std::max(b.ukf.state()(1), 0.0);
  // Samples per correlation length: the map mismatch (and the map detail a
  // coarse scale leaves out) repeats over that many samples, so its variance
  // is inflated by that count to keep the filter honest.
  const double per_corr = std::clamp(o_.map_corr_length_m / std::max(v * dt_, 1e-3), 1.0, o_.max_inflation);
  // The white part (sensor white noise + short-wave map mismatch) carries the
  // covariance-matching scale; a correlated sensor bias not in b and the
  // coarse map's removed detail are modelled, not adapted.
  // Where a several-pass map's passes disagree more than its model says,
  // the excess counts too (the map's own variance at this place).
  double local_excess = 0.0;
  if (o_.use_map_mismatch && map_->mismatch().known) {
    const auto [seg, s_seg] = b.path.locate(b.ukf.state()(0));
    const double var = map_->pitch_variance(seg, s_seg);
    const MismatchModel& mm = map_->mismatch();
    if (std::isfinite(var))
      local_excess = std::max(0.0, var - mm.offset_std_deg * mm.offset_std_deg - mm.white_std_deg * mm.white_std_deg);
  }
  const bool roll = w == 0 && o_.use_roll && std::isfinite(z.roll_deg) && b.path.has_roll();
  const AttitudeNoise r =
      attitude_noise(o_, r_scale_, per_corr, local_excess, w > 0 ? detail_variance(w) : 0.0, roll);
  if (roll) {
    apply_update<2>(&AttitudeMeasurement::pitch_roll, Eigen::Vector2d(z.pitch_deg, z.roll_deg),
                    Eigen::Vector2d(r.pitch, r.roll).asDiagonal().toDenseMatrix(), r.white);
  } else if (w > 0) {
    apply_update<1>([w](const RoutePath& p, const State& x) { return AttitudeMeasurement::pitch_mean(p, x, w); },
                    Eigen::Matrix<double, 1, 1>(z.pitch_deg), Eigen::Matrix<double, 1, 1>(r.pitch), r.white);
  } else {
    apply_update<1>(&AttitudeMeasurement::pitch, Eigen::Matrix<double, 1, 1>(z.pitch_deg),
                    Eigen::Matrix<double, 1, 1>(r.pitch), r.white);
  }
}

void TerrainTracker::adapt_measurement_noise(double nu2, double hph, double r_total, double white) {
  // Covariance matching on the white part: E[ν²] = E[H P Hᵀ] + E[R], R = the
  // scaled white part + the modelled rest, so the scale the innovations show
  // is (E[ν²] − E[H P Hᵀ] − E[rest]) / E[white]. The window is an EMA; the
  // estimate is used once a tenth of a window has been seen.
  const double a = 1.0 / o_.adapt_window_updates;
  adapt_weight_ = adapt_weight_ * (1 - a) + a;
  adapt_nu2_ = adapt_nu2_ * (1 - a) + a * nu2;
  adapt_hph_ = adapt_hph_ * (1 - a) + a * hph;
  adapt_rest_ = adapt_rest_ * (1 - a) + a * (r_total - r_scale_ * white);
  adapt_white_ = adapt_white_ * (1 - a) + a * white;
  if (adapt_weight_ < 0.1 || !(adapt_white_ > 0)) return;
  const double est = (adapt_nu2_ - adapt_hph_ - adapt_rest_) / adapt_white_;
  r_scale_ = std::clamp(std::isfinite(est) ? est : 1.0, o_.adapt_min_scale, o_.adapt_max_scale);
}

double TerrainTracker::detail_variance(double w) const {
  // Interpolate log-linearly in the table of map detail variance per scale.
  if (w <= detail_scales_.front()) return detail_var_.front() * w / detail_scales_.front();
  for (std::size_t i = 1; i < detail_scales_.size(); ++i)
    if (w <= detail_scales_[i]) {
      const double f = std::log(w / detail_scales_[i - 1]) / std::log(detail_scales_[i] / detail_scales_[i - 1]);
      return detail_var_[i - 1] + f * (detail_var_[i] - detail_var_[i - 1]);
    }
  return detail_var_.back();
}

void TerrainTracker::normalize_and_prune(double t) {
  double mx = -1e300;
  for (const auto& h : hyps_) mx = std::max(mx, h.logw);
  double sum = 0.0;
  for (auto& h : hyps_) {
    h.logw -= mx;
    sum += std::exp(h.logw);
  }
  // Branch children are created while the 3σ reach crosses the junction, so
  // until the mean is past it their weights differ only through what the
  // overshooting sigma points saw. Once every child of a split is past the
  // junction, the split's weight is shared out equally again: the turn is
  // judged on samples taken after the junction only.
  for (std::size_t i = 0; i < hyps_.size(); ++i) {
    Hypothesis& h = hyps_[i];
    if (!std::isfinite(h.branched_at) || h.judged_from_junction) continue;
    double lse_max = -1e300;
    std::size_t k = 0;
    bool all_past = true;
    for (const auto& g : hyps_)
      if (g.branched_at == h.branched_at && g.branch_node == h.branch_node) {
        all_past = all_past && g.path.past_node(g.branch_node, g.ukf.state()(0)) >= 0.0;
        lse_max = std::max(lse_max, g.logw);
        ++k;
      }
    if (!all_past) continue;
    double acc = 0.0;
    for (const auto& g : hyps_)
      if (g.branched_at == h.branched_at && g.branch_node == h.branch_node) acc += std::exp(g.logw - lse_max);
    const double share = lse_max + std::log(acc / static_cast<double>(k));
    for (auto& g : hyps_)
      if (g.branched_at == h.branched_at && g.branch_node == h.branch_node) {
        g.logw = share;
        g.judged_from_junction = true;
      }
  }
  // The bank never exceeds max_hypotheses, whatever else waits: a vehicle
  // standing before a junction must not let branches multiply at the next.
  if (hyps_.size() > o_.max_hypotheses) {
    std::sort(hyps_.begin(), hyps_.end(), [](const Hypothesis& a, const Hypothesis& b) { return a.logw > b.logw; });
    hyps_.resize(o_.max_hypotheses);
  }
  // A branch is only judged once the vehicle is clearly past its junction:
  // before that the hypotheses differ only in where the sigma points that
  // overshoot the junction look, which says nothing about the turn. The
  // heaviest hypothesis decides: one that lags far behind at v ≈ 0 must not
  // hold every pruning back (the bank then grew to max_hypotheses and a
  // session never had the single hypothesis a hand-over needs).
  const Hypothesis& heaviest = best();
  if (std::isfinite(heaviest.branched_at)) {
    const double past = heaviest.path.past_node(heaviest.branch_node, heaviest.ukf.state()(0));
    const double sig = std::sqrt(std::max(heaviest.ukf.covariance()(0, 0), 0.0));
    if (!(past > o_.branch_min_distance_m + 3.0 * sig)) return;
  }
  const double floor = std::log(o_.prune_weight * sum);
  std::erase_if(hyps_, [&](const Hypothesis& h) { return h.logw < floor; });
  if (hyps_.size() == 1 && std::isfinite(hyps_[0].branched_at)) {
    Hypothesis& h = hyps_[0];
    // The chosen branch is the segment that follows the branch node on its path.
    SegmentId chosen = kNoSegment;
    for (std::size_t i = 0; i < h.path.size(); ++i)
      if (map_->segment(h.path.at(i)).start == h.branch_node) chosen = h.path.at(i);
    decisions_.push_back({t, h.branch_node, chosen, h.branch_candidates, t - h.branched_at});
    h.branched_at = NAN;
  }
}

void TerrainTracker::check_divergence(double t) {
  // Off the map: past a dead end's end while moving. The estimate is not
  // held there; the vehicle is searched for over the whole network.
  {
    const Hypothesis& b = best();
    const double past = b.ukf.state()(0) - b.path.end_distance();
    const Segment& last = map_->segment(b.path.last());
    const bool dead_end = map_->outgoing(last.end).empty() ||
                          (map_->outgoing(last.end).size() == 1 && map_->outgoing(last.end)[0] == last.reverse);
    if (dead_end && past > std::max(o_.off_map_m, 3.0 * sigma_s()) && b.ukf.state()(1) > 1.0) {
      counters_.off_map++;
      relocate(t, true);
      return;
    }
  }
  if (recent_updates_ >= 50) {
    const bool gating_storm = recent_gated_ * 2 > recent_updates_;
    recent_updates_ = recent_gated_ = 0;
    if (gating_storm && updates_since_start_ >= o_.min_updates_before_lost) {
      relocate(t, o_.relocate_radius_m <= 0);
      return;
    }
  }
  if (updates_since_start_ >= o_.min_updates_before_lost &&
      (nis_ema_ > o_.lost_nis_level || sigma_s() > o_.lost_sigma_m)) {
    relocate(t, o_.relocate_radius_m <= 0);
    return;
  }
  // Probation of the first fix of an unknown start: the particle cloud can
  // collapse onto a wrong place that fits the first 50 m; there the NIS
  // average climbs within seconds. Such a fix starts the search again.
  if (first_fix_age(t) < o_.probation_s &&
      updates_since_start_ >= o_.min_updates_before_lost && nis_ema_ > o_.probation_nis_level)
    relocate(t, true);
}

SampleVerdict TerrainTracker::step(const AttitudeSample& z) {
  // An odometer reading without attitude (NaN pitch, a speed): the bank
  // dead-reckons on it; the particle filters see the attitude gap as one.
  const bool odometer_only = std::isnan(z.pitch_deg) && std::isnan(z.roll_deg) && std::isfinite(z.speed_mps);
  if (!std::isfinite(z.t_s) || (!std::isfinite(z.pitch_deg) && !odometer_only) || std::isinf(z.roll_deg) ||
      std::isinf(z.speed_mps) || (std::isfinite(z.speed_mps) && z.speed_mps < 0)) {
    counters_.rejected_input++;
    return SampleVerdict::kRejectedInput;
  }
  if (std::isfinite(t_) && !(z.t_s > t_)) {
    counters_.rejected_time++;
    return SampleVerdict::kRejectedTime;
  }
  if (odometer_only) {
    const double dto = std::isfinite(t_) ? z.t_s - t_ : 0.0;
    t_ = z.t_s;
    counters_.accepted++;
    counters_.odometer_only++;
    if (!pf_ && !hyps_.empty() && dto > 0) {
      predict(dto, z.speed_mps);
      extend_and_branch(z.t_s);
    }
    if (pf_ && matcher_) {
      matcher_->step(z.t_s, dto, NAN, z.speed_mps);
      if (matcher_->fix()) start_fix(*matcher_->fix(), z.t_s);
    }
    return SampleVerdict::kAccepted;
  }
  // Intervals between attitude samples (the particle filters' and the
  // detectors' clocks) and since the last sample of any kind (the bank's).
  const double dt = std::isfinite(t_att_) ? z.t_s - t_att_ : (std::isfinite(t_) ? z.t_s - t_ : 0.0);
  const double dt_bank = std::isfinite(t_) ? z.t_s - t_ : 0.0;
  t_ = z.t_s;
  t_att_ = z.t_s;
  if (dt > 0) dt_ = dt;
  counters_.accepted++;
  // The guard sees the pitch corrected by the bank's map-offset estimate and
  // the bank's adapted noise (the same road model as the bank).
  double guard_pitch = z.pitch_deg;
  if (guard_ && !hyps_.empty()) {
    const Hypothesis& b = best();
    const bool off = o_.map_offset_std_deg > 0;
    guard_pitch -= off ? b.ukf.state()(2) : 0.0;
    guard_->set_noise(r_scale_, off ? std::max(b.ukf.covariance()(2, 2), 0.0) : 0.0);
  }
  const bool guard_updated =
      guard_ && dt > 0 && guard_->step(dt, guard_pitch, z.speed_mps, route_.empty() ? nullptr : &route_);
  if (guard_updated) counters_.guard_stop_proposals += guard_->block_stop_proposals();
  const SampleVerdict verdict = step_bank(z, dt, dt_bank);
  if (guard_updated) {
    arbitrate_guard(z.t_s);
    adapt_guard_count();
  }
  if (guard_pending_ && !pf_ && !hyps_.empty() && estimate().status == TrackStatus::kTracking) {
    guard_pending_ = false;
    redraw_guard_around_best();
  }
  return verdict;
}

void TerrainTracker::start_matcher() {
  const MismatchModel& mm = map_->mismatch();
  matcher_.reset();
  if (mm.known && o_.use_map_mismatch)
    matcher_ = std::make_unique<GlobalMatcher>(*map_, o_.global_match, mm);
}

void TerrainTracker::start_fix(const ParticleFix& f, double t) {
  if (lost_) counters_.relocations++;
  if (!std::isfinite(converged_at_)) converged_at_ = t;
  init_hypothesis(f.segment, f.s_m, f.sigma_s_m, f.v_mps, f.sigma_v_mps);
  start_guard(f.segment, f.s_m, f.sigma_s_m, f.v_mps, f.sigma_v_mps);
  pf_.reset();
  matcher_.reset();
  lost_ = false;
}

SampleVerdict TerrainTracker::step_bank(const AttitudeSample& z, double dt, double dt_bank) {
  bool left_standstill = false;
  const bool stopped = standstill_step(z, dt, &left_standstill);

  if (pf_) {
    if (dt > 0) pf_->step(dt, z.pitch_deg, z.speed_mps);
    if (matcher_) matcher_->step(z.t_s, dt_bank, z.pitch_deg, z.speed_mps);
    if (!hyps_.empty() && dt_bank > 0) predict(dt_bank, z.speed_mps);
    // With an odometer on a surveyed map the matcher decides: the particle
    // cloud's early collapse onto a wrong stretch is what it replaces.
    if (matcher_ && matcher_->fix()) start_fix(*matcher_->fix(), z.t_s);
    else if (pf_->fix() && !(matcher_ && std::isfinite(z.speed_mps))) start_fix(*pf_->fix(), z.t_s);
    return SampleVerdict::kAccepted;
  }
  if (hyps_.empty()) return SampleVerdict::kAccepted;
  if (stopped) {
    pulling_away_ = false;
    // Standstill: s held, v = 0 exactly, no attitude update.
    for (auto& h : hyps_) {
      State x = h.ukf.state();
      Cov P = h.ukf.covariance();
      x(1) = x(3) = 0.0;
      P(0, 1) = P(1, 0) = P(1, 2) = P(2, 1) = 0.0;
      P.row(3).setZero();
      P.col(3).setZero();
      P(3, 3) = o_.accel_std_mps2 * o_.accel_std_mps2;
      h.ukf.reset(x, P);
    }
    record_history(z, dt);
    return SampleVerdict::kAccepted;
  }
  if (left_standstill) {
    pulling_away_ = apply_pullaway();
    pullaway_since_ = z.t_s;
  }
  if (pulling_away_ && (best().ukf.state()(1) >= o_.pullaway_end_speed_mps ||
                        z.t_s - pullaway_since_ >= o_.pullaway_max_s))
    pulling_away_ = false;

  if (dt_bank > 0) predict(dt_bank, z.speed_mps);
  if (updates_since_start_ == 0 && hyps_.size() == 1 && o_.split_start_sigma_m > 0 &&
      std::sqrt(std::max(hyps_.front().ukf.covariance()(0, 0), 0.0)) > o_.split_start_sigma_m)
    split_start();
  extend_and_branch(z.t_s);

  const std::size_t gated_before = counters_.gated;
  double w = std::min(o_.window_per_sigma * sigma_s(), o_.max_window_m);
  if (w < o_.fine_window_m) w = 0.0;
  scale_ = w;
  if (dt > 0) update_fine(z, w);
  normalize_and_prune(z.t_s);
  record_history(z, dt);
  rematch(z.t_s);
  check_divergence(z.t_s);
  return counters_.gated > gated_before ? SampleVerdict::kGated : SampleVerdict::kAccepted;
}

TrackEstimate TerrainTracker::estimate() const {
  TrackEstimate e;
  e.t_s = t_;
  e.nis = last_nis_;
  e.nis_dof = last_nis_dof_;
  e.r_scale = r_scale_;
  e.model_fits = !o_.adapt_r || (r_scale_ > o_.adapt_min_scale && r_scale_ < o_.adapt_max_scale);
  e.nis_average = nis_ema_;
  e.hypotheses = hyps_.size();
  if (hyps_.empty()) {
    e.status = TrackStatus::kInitializing;
    return e;
  }
  const Hypothesis& b = best();
  const auto& x = b.ukf.state();
  const auto& P = b.ukf.covariance();
  e.segment = b.path.current();
  e.s_m = std::clamp(x(0), 0.0, b.path.current_length());
  e.sigma_s_m = std::sqrt(std::max(P(0, 0), 0.0));
  e.v_mps = x(1);
  e.sigma_v_mps = std::sqrt(std::max(P(1, 1), 0.0));
  e.bias_deg = x(2);
  e.odometer_scale = x(4);
  e.cov_sv = P.topLeftCorner<2, 2>();
  e.scale_m = scale_;
  double sum = 0.0;
  for (const auto& h : hyps_) sum += std::exp(h.logw);
  const double wbest = std::exp(b.logw) / sum;
  if (pf_) e.status = lost_ ? TrackStatus::kLost : TrackStatus::kInitializing;
  else if (wbest >= 0.95 && e.sigma_s_m <= o_.tracking_sigma_m && nis_ema_ <= o_.uncertain_nis_level)
    e.status = TrackStatus::kTracking;
  else e.status = TrackStatus::kUncertain;
  return e;
}

}  // namespace terraloc
