// Implementation of the terrain tracker: scale-space UKF updates, intersection
// hypotheses, divergence detection and particle-filter (re)initialization.
#include "track/terrain_tracker.hpp"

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

bool TrackerOptions::IsValid(std::string* why) const {
  auto fail = [&](const char* m) { if (why) *why = m; return false; };
  if (!(pitch_error.white_var_deg2 > 0) || !std::isfinite(pitch_error.white_var_deg2))
    return fail("pitch_error.white_var_deg2 must be finite and > 0");
  if (!(pitch_error.corr_std_deg >= 0) || !(pitch_error.corr_time_s > 0))
    return fail("pitch_error correlated part must have std >= 0 and time > 0");
  if (!(accel_noise_mps2 > 0)) return fail("accel_noise_mps2 must be > 0");
  if (!(accel_std_mps2 > 0) || !(accel_corr_time_s > 0))
    return fail("acceleration state: accel_std_mps2 and accel_corr_time_s must be > 0");
  if (!(odometer_std_mps > 0)) return fail("odometer_std_mps must be > 0");
  if (!(map_error_std_deg >= 0) || !(map_corr_length_m > 0)) return fail("map error model out of range");
  if (!(window_per_sigma > 0) || !(fine_window_m > 0) || !(max_window_m >= fine_window_m))
    return fail("scale-space windows: need window_per_sigma > 0, 0 < fine_window_m <= max_window_m");
  if (!(nis_gate >= 0)) return fail("nis_gate must be >= 0");
  if (max_hypotheses < 1 || max_hypotheses > 64) return fail("max_hypotheses must be in [1, 64]");
  if (!(prune_weight >= 0 && prune_weight < 0.5)) return fail("prune_weight must be in [0, 0.5)");
  if (!(tracking_sigma_m > 0)) return fail("tracking_sigma_m must be > 0");
  if (!(nis_average_updates >= 1)) return fail("nis_average_updates must be >= 1");
  if (!(lost_nis_level > uncertain_nis_level)) return fail("lost_nis_level must exceed uncertain_nis_level");
  if (!(lost_nis_cap > lost_nis_level)) return fail("lost_nis_cap must exceed lost_nis_level");
  if (!(probation_s >= 0) || !(probation_nis_level > 0))
    return fail("probation: need probation_s >= 0 and probation_nis_level > 0");
  if (!(relocate_radius_m >= 0)) return fail("relocate_radius_m must be >= 0");
  if (!(split_start_sigma_m >= 0)) return fail("split_start_sigma_m must be >= 0");
  if (!(gap_split_s > 0)) return fail("gap_split_s must be > 0");
  if (!(off_map_m > 0)) return fail("off_map_m must be > 0");
  if (!(odometer_std_mps > 0) || !(odometer_corr_std_mps >= 0) || !(odometer_corr_time_s > 0))
    return fail("odometer: odometer_std_mps > 0, odometer_corr_std_mps >= 0 and odometer_corr_time_s > 0");
  if (!(map_offset_std_deg >= 0 && map_offset_std_deg < 10) || !(map_offset_length_m > 0))
    return fail("map offset: map_offset_std_deg in [0, 10) and map_offset_length_m > 0");
  if (!(adapt_window_updates >= 1) || !(adapt_min_scale > 0) || !(adapt_max_scale >= adapt_min_scale))
    return fail("adaptive R: adapt_window_updates >= 1 and 0 < adapt_min_scale <= adapt_max_scale");
  if (!(odometer_scale_std >= 0 && odometer_scale_std < 0.5) || !(odometer_scale_time_s > 0))
    return fail("odometer scale: odometer_scale_std in [0, 0.5) and odometer_scale_time_s > 0");
  if (!(standstill_speed_mps >= 0) || !(standstill_window_s > 0) || !(standstill_exit_window_s > 0) ||
      !(standstill_exit_window_s <= standstill_window_s) || !(standstill_sigmas > 0) ||
      !(pullaway_accel_mps2 > 0))
    return fail("standstill model: need speed >= 0, 0 < exit window <= window, sigmas > 0, pull-away accel > 0");
  const char* wwhy = nullptr;
  if (!window.IsValid(&wwhy)) return fail(wwhy);
  if (!global_match.IsValid(&wwhy)) return fail(wwhy);
  if (!guard.IsValid(why)) return false;
  return particles.IsValid(why) && ukf.IsValid(why);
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
  const double sb = offset_state() ? std::max(std::sqrt(offset_variance()), 1e-6) : 1e-9;
  const double sa = o_.accel_std_mps2;
  State x0, p0;
  x0 << s, v, 0.0, 0.0, 0.0;
  p0 << sigma_s * sigma_s, sigma_v * sigma_v, sb * sb, sa * sa, scale_variance();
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

void TerrainTracker::start_guard(SegmentId seg, double s, double sigma_s, double v, double sigma_v) {
  guard_disagree_since_ = guard_confident_t_ = NAN;
  if (!o_.guard.enabled) return;
  // An independent stream per draw, deterministic in the tracker's seed.
  guard_ = std::make_unique<GuardFilter>(*map_, o_.guard, o_.pitch_error, o_.map_error_std_deg,
                                         o_.map_corr_length_m,
                                         seed_ * 0x9E3779B97F4A7C15ULL + 104729 * (counters_.guard_starts + 1));
  guard_->start(seg, s, sigma_s, v, sigma_v, route_.empty() ? nullptr : &route_);
  counters_.guard_starts++;
}

std::optional<ClusterStats> TerrainTracker::guard_cluster(bool* confident) const {
  if (!guard_) return std::nullopt;
  const ClusterStats k = guard_->cluster();
  if (confident) *confident = guard_confident(k);
  return k;
}

bool TerrainTracker::guard_confident(const ClusterStats& k) const {
  if (!guard_->confident(k)) return false;
  const GuardOptions& g = o_.guard;
  // A stopped cluster only while the measured pitch is constant too (the
  // standstill detector's constancy test without its speed condition): a
  // share of the cloud the stop proposal halted at a junction must not pass
  // for the vehicle while the pitch shows it moving.
  if (g.stops && g.stopped_needs_constant_pitch && k.v_mps < g.stopped_speed_mps && standstill_ready_)
    return standstill_.pitch_constant();
  return true;
}

void TerrainTracker::redraw_guard_around_best() {
  const Hypothesis& b = best();
  const double sb = std::sqrt(std::max(b.ukf.covariance()(0, 0), 0.0));
  const double svb = std::sqrt(std::max(b.ukf.covariance()(1, 1), 0.0));
  const auto [seg, s] = b.path.locate(b.ukf.state()(0));
  start_guard(seg, s, std::max(sb, 1.0), std::max(b.ukf.state()(1), 0.0), std::max(svb, 0.5));
  guard_corrected_t_ = -INFINITY;
}

namespace {
// The guard's calm count only with a tighter cluster than the confidence
// test's (weight ≥ 0.95, σ_s ≤ 1 m: with 0.8 / 2 m ADIS16367 seeds 31–90
// with stops lost 10 instead of 5), above 3 m/s and 5 s before its
// segment's end.
constexpr double kCalmWeight = 0.95, kCalmSigmaM = 1.0;
constexpr double kCalmSpeedMps = 3.0, kCalmAheadS = 5.0;
// A guard correction raises an agreeing hypothesis only when its speed is within this
// of the cluster's; a stopped cluster never replaces a bank that tracks above
// kSureSpeedMps with a NIS average below kSureNis (docs/SCIENCE.md).
constexpr double kRaiseSpeedMps = 2.0;
constexpr double kSureSpeedMps = 3.0, kSureNis = 1.0;
}  // namespace

void TerrainTracker::adapt_guard_count() {
  const GuardOptions& g = o_.guard;
  if (!guard_ || g.calm_particles() == g.count) return;
  // Calm: one tracking hypothesis, moving, and a tight confident cluster on
  // its segment chain within disagree_m/2 of it, not within 5 s of driving
  // of its segment's end (a junction's branches need the particles).
  auto calm = [&] {
    if (pf_ || hyps_.size() != 1 || pulling_away_ || estimate().status != TrackStatus::kTracking) return false;
    const ClusterStats k = guard_->cluster();
    const Hypothesis& b = best();
    const double v = b.ukf.state()(1);
    if (k.weight < kCalmWeight || k.sigma_s_m > kCalmSigmaM) return false;
    if (!guard_confident(k) || k.v_mps < kCalmSpeedMps || v < kCalmSpeedMps) return false;
    if (map_->segment(k.segment).length_m - k.s_m < kCalmAheadS * k.v_mps) return false;
    for (std::size_t i = 0; i < b.path.size(); ++i)
      if (b.path.at(i) == k.segment)
        return std::abs(b.path.start_at(i) + k.s_m - b.ukf.state()(0)) <= 0.5 * g.disagree_m;
    return false;
  };
  guard_->set_count(calm() ? g.calm_particles() : g.count);
}

void TerrainTracker::guard_check(double t) {
  // Not during an unknown start's search (the guard starts from its fix).
  if (!guard_ || hyps_.empty() || (pf_ && !lost_)) return;
  const ClusterStats k = guard_->cluster();
  const GuardOptions& g = o_.guard;
  // Where the cluster lies on a hypothesis' own segment chain (NaN: not on it).
  auto offset = [&](const Hypothesis& h) {
    for (std::size_t i = 0; i < h.path.size(); ++i)
      if (h.path.at(i) == k.segment) return h.path.start_at(i) + k.s_m - h.ukf.state()(0);
    return static_cast<double>(NAN);
  };
  // An unconfident block neither starts nor ends a disagreement; a guard
  // unconfident for long, far from a tracking bank, is re-drawn around it.
  if (!guard_confident(k)) {
    if (std::isnan(guard_confident_t_)) guard_confident_t_ = t;
    if (g.unconfident_s > 0 && !pf_ && t - guard_confident_t_ > g.unconfident_s &&
        !(std::abs(offset(best())) <= g.unconfident_far_m) && estimate().status == TrackStatus::kTracking) {
      counters_.guard_lost++;
      redraw_guard_around_best();
    }
    return;
  }
  guard_confident_t_ = t;
  const double ss = g.inject_sigma_scale * std::max(k.sigma_s_m, 0.25);
  const double sv = g.inject_sigma_scale * std::max(k.sigma_v_mps, 0.2);
  // A moving cluster ends a standstill the bank holds: frozen at v = 0 it
  // would hold the new hypothesis too.
  auto leave_standstill = [&] {
    pulling_away_ = false;
    if (k.v_mps > o_.standstill_speed_mps) standstill_.reset();
  };
  if (pf_) {
    // Relocating after a loss: a confident guard that is not where the lost
    // bank is ends the search at once.
    // Only on a drive that started from a known position: there the guard
    // descends from that prior, also when it was re-drawn around a tracking
    // bank since (ADIS16367 with stops, seeds 406, 519, 522: a bank lost at
    // a stop searched for the rest of the drive beside a guard that held the
    // vehicle). After an unknown start every guard descends from a particle
    // fix and is no independent witness (seed 9: a wrong fix, its guard ended
    // every search on it again).
    if (!guard_independent_ || std::abs(offset(best())) <= g.disagree_m) return;
    init_hypothesis(k.segment, k.s_m, ss, k.v_mps, sv);
    pf_.reset();
    lost_ = false;
    counters_.relocations++;
    counters_.guard_corrections++;
    guard_corrected_t_ = t;
    guard_disagree_since_ = NAN;
    leave_standstill();
    return;
  }
  const Hypothesis& b = best();
  if (std::abs(offset(b)) <= g.disagree_m) {
    guard_disagree_since_ = NAN;
    return;
  }
  if (std::isnan(guard_disagree_since_)) guard_disagree_since_ = t;
  if (t - guard_disagree_since_ < g.persist_s) return;
  guard_disagree_since_ = NAN;
  // A refused guard whose cluster is stopped (the stop proposal halted it
  // where the terrain fits) replaces the bank instead of being re-drawn: a
  // bank that keeps a moving hypothesis through a stop is what it corrects.
  bool replace = g.reset_bank;
  if (g.refused_s > 0 && t - guard_corrected_t_ < g.refused_s) {
    // Not over a bank that is sure of a moving vehicle: a stopped cluster
    // the stop proposal halted at a junction while the pitch looked constant
    // had replaced such a bank (Landmark10 seed 481 and Landmark30 seed 431;
    // the bank then never found the vehicle again).
    const bool override_bank = g.stops && g.stopped_override && k.v_mps < g.stopped_speed_mps &&
                               !(b.ukf.state()(1) > kSureSpeedMps && nis_ema_ < kSureNis &&
                                 estimate().status == TrackStatus::kTracking);
    // No refusal either when the bank has fallen behind on its own road: the
    // cluster ahead of the best on the best's segment chain, moving above
    // 3 m/s and faster than the best by more than 2 m/s, corrects it again.
    // Such a bank lost the vehicle's speed within seconds of a correction:
    // after a pull-away its speed decays towards 0 while the vehicle
    // accelerates (tactical seed 908 with stops: the right guard, 10 m ahead
    // at 14.2 against 9.7 m/s, was re-drawn around the bank, which ended the
    // drive 800 m off). A cluster on another branch is refused as before
    // (Landmark10 seed 1004 without stops: a wrong one at 18.7-20.5 m/s
    // beside a right bank at 10.5 m/s).
    const bool bank_behind =
        k.v_mps > kSureSpeedMps && k.v_mps - b.ukf.state()(1) > kRaiseSpeedMps && offset(b) > 0;
    if (override_bank) {
      replace = true;
      counters_.guard_stop_overrides++;
    } else if (!bank_behind) {
      counters_.guard_refused++;
      redraw_guard_around_best();
      return;
    }
  }
  guard_corrected_t_ = t;
  counters_.guard_corrections++;
  const double logw = b.logw + g.inject_log_odds;
  // A hypothesis that already agrees with the guard, in place and in speed,
  // is raised instead (one in place but slower by metres per second is the
  // lagging trajectory the guard corrects: raised, it lost again within a
  // second after pull-aways, ADIS16367 seed 582 with stops).
  if (!replace)
    for (auto& h : hyps_)
      if (std::abs(offset(h)) <= g.disagree_m && std::abs(h.ukf.state()(1) - k.v_mps) <= kRaiseSpeedMps) {
        h.logw = std::max(h.logw, logw);
        leave_standstill();
        normalize_and_prune(t);
        return;
      }
  const State xb = b.ukf.state();
  const Cov Pb = b.ukf.covariance();
  Hypothesis h{Ukf<kStates>(o_.ukf), RoutePath(map_, k.segment)};
  State x, pd;
  x << k.s_m, k.v_mps, xb(2), 0.0, xb(4);
  pd << ss * ss, sv * sv, Pb(2, 2), o_.accel_std_mps2 * o_.accel_std_mps2, Pb(4, 4);
  Cov P = pd.asDiagonal();
  h.ukf.reset(x, P);
  h.logw = logw;
  h.route_pos = 0;
  if (!route_.empty()) {
    auto it = std::find(route_.begin(), route_.end(), k.segment);
    h.route_pos = it == route_.end() ? route_.size() : static_cast<std::size_t>(it - route_.begin());
  }
  // The driven distance continues (the re-match history stays valid).
  h.odo = travelled_m_ - k.s_m;
  if (replace) hyps_.clear();
  hyps_.push_back(std::move(h));
  leave_standstill();
  normalize_and_prune(t);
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
  // x = [s, v, b, a]: constant acceleration over dt, a a Gauss–Markov
  // (Singer) process of std accel_std_mps2 and time constant accel_corr_time_s,
  // plus white acceleration noise; b Gauss–Markov with the sensor's Tc.
  // b: the sensor bias decays in time (its Tc), the map offset in distance
  // (map_offset_length_m at the hypothesis' speed); one Gauss–Markov process
  // of their summed variance.
  const double q = o_.accel_noise_mps2 * o_.accel_noise_mps2;
  const double phi_a = std::exp(-dt / o_.accel_corr_time_s);
  const double var_b = offset_state() ? offset_variance() : 0.0;
  Cov Q = Cov::Zero();
  Q(0, 0) = q * dt * dt * dt / 3.0;
  Q(0, 1) = Q(1, 0) = q * dt * dt / 2.0;
  Q(1, 1) = q * dt;
  Q(3, 3) = o_.accel_std_mps2 * o_.accel_std_mps2 * (1 - phi_a * phi_a);
  const double phi_k = o_.odometer_scale_std > 0 ? std::exp(-dt / o_.odometer_scale_time_s) : 1.0;
  Q(4, 4) = o_.odometer_scale_std * o_.odometer_scale_std * (1 - phi_k * phi_k);
  for (auto& h : hyps_) {
    double rate = o_.estimate_bias ? 1.0 / o_.pitch_error.corr_time_s : 0.0;
    if (o_.map_offset_std_deg > 0) rate += std::max(h.ukf.state()(1), 0.0) / o_.map_offset_length_m;
    const double phi = offset_state() ? std::exp(-dt * rate) : 1.0;
    Q(2, 2) = var_b * (1 - phi * phi);
    const auto f = [dt, phi, phi_a, phi_k](const State& x) -> State {
      State y;
      y << x(0) + x(1) * dt + 0.5 * x(3) * dt * dt, x(1) + x(3) * dt, phi * x(2), phi_a * x(3), phi_k * x(4);
      return y;
    };
    note_filter_status(h, h.ukf.predict(f, Q));
  }
  // The odometer's correlated error (scale, the path it measures vs the
  // map's) repeats over odometer_corr_time_s: its variance counts once per
  // that many samples.
  const double odo_var = o_.odometer_std_mps * o_.odometer_std_mps +
                         o_.odometer_corr_std_mps * o_.odometer_corr_std_mps *
                             std::clamp(o_.odometer_corr_time_s / dt, 1.0, 1e4);
  // Across a sampling gap the prior is split before the odometer's speed
  // narrows it: that update says little about where the vehicle is after a
  // gap of seconds.
  if (dt > o_.gap_split_s && hyps_.size() == 1 && o_.split_start_sigma_m > 0 && updates_since_start_ > 0 &&
      std::sqrt(std::max(hyps_.front().ukf.covariance()(0, 0), 0.0)) > o_.split_start_sigma_m)
    split_start();
  for (auto& h : hyps_) {
    if (std::isfinite(speed)) {
      note_filter_status(
          h, h.ukf.update<1>([](const State& x) { return Eigen::Matrix<double, 1, 1>(x(1) * (1.0 + x(4))); },
                             Eigen::Matrix<double, 1, 1>(speed), Eigen::Matrix<double, 1, 1>(odo_var)));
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
    for (int guard = 0; guard < 4; ++guard) {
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
                                  const Eigen::Matrix<double, NZ, NZ>& R) {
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
  if (o_.adapt_r && std::isfinite(min_nis)) adapt_measurement_noise(best_nu2, best_hph, R.trace(), white_unscaled_);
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
  const auto& pe = o_.pitch_error;
  const double map_white = o_.map_error_std_deg * o_.map_error_std_deg * per_corr;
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
  const double map_white_local = map_white + local_excess * per_corr;
  white_unscaled_ = pe.white_var_deg2 + map_white_local;
  double Rp = r_scale_ * (pe.white_var_deg2 + map_white_local) +
              (o_.estimate_bias ? 0.0 : pe.corr_std_deg * pe.corr_std_deg);
  if (w > 0) Rp += detail_variance(w) * per_corr;
  const bool roll = w == 0 && o_.use_roll && std::isfinite(z.roll_deg) && b.path.has_roll();
  if (roll) {
    const auto& re = o_.roll_error;
    const double Rr = r_scale_ * (re.white_var_deg2 + map_white) + re.corr_std_deg * re.corr_std_deg;
    white_unscaled_ += re.white_var_deg2 + map_white;
    apply_update<2>(
        [](const RoutePath& p, const State& x) {
          return Eigen::Vector2d(p.pitch(x(0)) + x(2), p.roll(x(0)));
        },
        Eigen::Vector2d(z.pitch_deg, z.roll_deg), Eigen::Vector2d(Rp, Rr).asDiagonal().toDenseMatrix());
  } else if (w > 0) {
    apply_update<1>(
        [w](const RoutePath& p, const State& x) {
          return Eigen::Matrix<double, 1, 1>(p.pitch_mean(x(0) - 0.5 * w, x(0) + 0.5 * w) + x(2));
        },
        Eigen::Matrix<double, 1, 1>(z.pitch_deg), Eigen::Matrix<double, 1, 1>(Rp));
  } else {
    apply_update<1>(
        [](const RoutePath& p, const State& x) {
          return Eigen::Matrix<double, 1, 1>(p.pitch(x(0)) + x(2));
        },
        Eigen::Matrix<double, 1, 1>(z.pitch_deg), Eigen::Matrix<double, 1, 1>(Rp));
  }
}

double TerrainTracker::scale_variance() const {
  return o_.odometer_scale_std > 0 ? o_.odometer_scale_std * o_.odometer_scale_std : 1e-18;
}

double TerrainTracker::offset_variance() const {
  const double sensor = o_.estimate_bias ? o_.pitch_error.corr_std_deg * o_.pitch_error.corr_std_deg : 0.0;
  return sensor + o_.map_offset_std_deg * o_.map_offset_std_deg;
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
    guard_check(z.t_s);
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
    matcher_ = std::make_unique<GlobalMatcher>(*map_, o_.global_match, mm.white_std_deg * mm.white_std_deg,
                                               mm.white_length_m);
}

void TerrainTracker::start_fix(const ParticleFix& f, double t) {
  if (lost_) counters_.relocations++;
  if (!std::isfinite(converged_at_)) converged_at_ = t;
  init_hypothesis(f.segment, f.s_m, 2.0 * f.sigma_s_m, f.v_mps, 2.0 * f.sigma_v_mps);
  start_guard(f.segment, f.s_m, 2.0 * f.sigma_s_m, f.v_mps, 2.0 * f.sigma_v_mps);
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

TrackerSnapshot TerrainTracker::snapshot(bool with_guard) const {
  TrackerSnapshot s;
  s.options = o_;
  s.route = route_;
  s.hypotheses.reserve(hyps_.size());
  for (const Hypothesis& h : hyps_) {
    HypothesisSnapshot x;
    for (int i = 0; i < kStates; ++i) x.x[static_cast<std::size_t>(i)] = h.ukf.state()(i);
    for (int i = 0; i < kStates; ++i)
      for (int j = 0; j < kStates; ++j)
        x.P[static_cast<std::size_t>(kStates * i + j)] = h.ukf.covariance()(i, j);
    for (std::size_t i = 0; i < h.path.size(); ++i) {
      x.path_segments.push_back(h.path.at(i));
      x.path_starts.push_back(h.path.start_at(i));
    }
    x.path_current = static_cast<std::uint32_t>(h.path.current_index());
    x.logw = h.logw;
    x.route_pos = h.route_pos;
    x.branched_at = h.branched_at;
    x.branch_node = h.branch_node;
    x.branch_candidates = h.branch_candidates;
    x.judged_from_junction = h.judged_from_junction;
    x.odo = h.odo;
    s.hypotheses.push_back(std::move(x));
  }
  s.search = !pf_ ? SearchPhase::kNone : lost_ ? SearchPhase::kRelocating : SearchPhase::kInitial;
  s.seed = seed_;
  s.t_s = t_;
  s.dt_s = dt_;
  s.converged_at_s = converged_at_;
  s.scale_m = scale_;
  s.last_nis = last_nis_;
  s.nis_ema = nis_ema_;
  s.updates_since_start = updates_since_start_;
  s.recent_updates = recent_updates_;
  s.recent_gated = recent_gated_;
  s.counters = counters_;
  const std::size_t skip = decisions_.size() > kSnapshotDecisions ? decisions_.size() - kSnapshotDecisions : 0;
  s.decisions.assign(decisions_.begin() + static_cast<std::ptrdiff_t>(skip), decisions_.end());
  s.standstill_ready = standstill_ready_;
  s.standstill = standstill_.state();
  s.pulling_away = pulling_away_;
  s.pullaway_since_s = pullaway_since_;
  s.history_ready = history_ready_;
  s.history = history_.state();
  s.travelled_m = travelled_m_;
  s.last_match_t_s = last_match_t_;
  s.last_slow_t_s = last_slow_t_;
  s.guard_ready = guard_ != nullptr && with_guard;
  if (s.guard_ready) s.guard = guard_->state();
  s.guard_disagree_since_s = guard_disagree_since_;
  s.guard_corrected_t_s = guard_corrected_t_;
  s.guard_independent = guard_independent_;
  s.guard_pending = guard_pending_;
  s.guard_confident_t_s = guard_confident_t_;
  s.map_segments = map_->segment_count();
  s.pitch_change_per_m = pitch_change_per_m_;
  s.detail_var = detail_var_;
  s.t_att_s = t_att_;
  s.adapt_nu2 = adapt_nu2_;
  s.adapt_hph = adapt_hph_;
  s.adapt_rest = adapt_rest_;
  s.adapt_white = adapt_white_;
  s.adapt_weight = adapt_weight_;
  s.r_scale = r_scale_;
  s.last_nis_dof = static_cast<std::uint32_t>(last_nis_dof_);
  return s;
}

Result<std::unique_ptr<TerrainTracker>> TerrainTracker::restore(const AttitudeMap& map, const TrackerSnapshot& s) {
  std::string why;
  if (!s.options.IsValid(&why)) return Error{"tracker snapshot: options: " + why};
  auto t = std::make_unique<TerrainTracker>(map, s.options);
  if (s.map_segments != map.segment_count() || s.pitch_change_per_m != t->pitch_change_per_m_ ||
      s.detail_var != t->detail_var_)
    return Error{"tracker snapshot was taken on another map (" + std::to_string(s.map_segments) +
                 " segments; this map has " + std::to_string(map.segment_count()) + " or other terrain)"};
  const auto n_seg = map.segment_count();
  for (SegmentId id : s.route)
    if (id >= n_seg) return Error{"tracker snapshot: route segment " + std::to_string(id) + " is not in the map"};
  // At most every hypothesis times the widest junction (8 branches).
  const std::size_t max_hyps = 8 * (s.options.max_hypotheses + 1);
  if (s.hypotheses.size() > max_hyps)
    return Error{"tracker snapshot: " + std::to_string(s.hypotheses.size()) + " hypotheses, more than " +
                 std::to_string(max_hyps) + " the options allow"};
  if (s.search == SearchPhase::kRelocating && s.hypotheses.empty())
    return Error{"tracker snapshot: relocating without a hypothesis"};
  for (std::size_t k = 0; k < s.hypotheses.size(); ++k) {
    const HypothesisSnapshot& h = s.hypotheses[k];
    const std::string which = "tracker snapshot: hypothesis " + std::to_string(k) + ": ";
    const std::size_t n = h.path_segments.size();
    if (n < 1 || n > RoutePath::kCapacity || h.path_starts.size() != n || h.path_current >= n)
      return Error{which + "segment chain out of range"};
    for (std::size_t i = 0; i < n; ++i) {
      if (h.path_segments[i] >= n_seg)
        return Error{which + "segment " + std::to_string(h.path_segments[i]) + " is not in the map"};
      if (!std::isfinite(h.path_starts[i])) return Error{which + "segment start not finite"};
    }
    for (double v : h.x)
      if (!std::isfinite(v)) return Error{which + "state not finite"};
    for (double v : h.P)
      if (!std::isfinite(v)) return Error{which + "covariance not finite"};
    if (std::isnan(h.logw) || h.logw == INFINITY) return Error{which + "weight is NaN or +Inf"};
    if (h.route_pos > s.route.size()) return Error{which + "route position past the route"};
    if (std::isinf(h.branched_at)) return Error{which + "branch time infinite"};
    if (h.branch_candidates > 8) return Error{which + "more than 8 branch candidates"};
    Hypothesis x{Ukf<kStates>(s.options.ukf),
                 RoutePath(&map, h.path_segments.data(), h.path_starts.data(), n, h.path_current)};
    x.ukf.reset(Eigen::Map<const State>(h.x.data()),
                Eigen::Matrix<double, kStates, kStates, Eigen::RowMajor>(h.P.data()));
    x.logw = h.logw;
    x.route_pos = h.route_pos;
    x.branched_at = h.branched_at;
    x.branch_node = h.branch_node;
    x.branch_candidates = h.branch_candidates;
    x.judged_from_junction = h.judged_from_junction;
    if (!std::isfinite(h.odo)) return Error{which + "odometer not finite"};
    x.odo = h.odo;
    t->hyps_.push_back(std::move(x));
  }
  if (std::isinf(s.t_s) || !(s.dt_s > 0) || !std::isfinite(s.dt_s) || std::isinf(s.converged_at_s) ||
      !std::isfinite(s.scale_m) || !std::isfinite(s.last_nis) || !std::isfinite(s.nis_ema) ||
      !std::isfinite(s.pullaway_since_s))
    return Error{"tracker snapshot: times or divergence monitor not finite"};
  if (!StandstillDetector::from_state(s.standstill, &t->standstill_, &why))
    return Error{"tracker snapshot: " + why};
  // The re-match clocks start at −∞ (never); NaN or +∞ is damage.
  if (!std::isfinite(s.travelled_m) || std::isnan(s.last_match_t_s) || s.last_match_t_s == INFINITY ||
      std::isnan(s.last_slow_t_s) || s.last_slow_t_s == INFINITY)
    return Error{"tracker snapshot: window match clocks not finite"};
  if (s.history_ready) {
    const char* hwhy = nullptr;
    if (!AttitudeHistory::from_state(s.history, &t->history_, &hwhy))
      return Error{std::string("tracker snapshot: ") + hwhy};
  }
  t->history_ready_ = s.history_ready;
  t->travelled_m_ = s.travelled_m;
  t->last_match_t_ = s.last_match_t_s;
  t->last_slow_t_ = s.last_slow_t_s;
  t->route_ = s.route;
  t->seed_ = s.seed;
  t->t_ = s.t_s;
  t->dt_ = s.dt_s;
  t->converged_at_ = s.converged_at_s;
  t->scale_ = s.scale_m;
  t->last_nis_ = s.last_nis;
  t->nis_ema_ = s.nis_ema;
  for (double v : {s.adapt_nu2, s.adapt_hph, s.adapt_rest, s.adapt_white, s.adapt_weight, s.r_scale})
    if (!std::isfinite(v)) return Error{"tracker snapshot: measurement noise adaptation not finite"};
  if (!(s.r_scale > 0) || (s.last_nis_dof != 1 && s.last_nis_dof != 2) || std::isinf(s.t_att_s))
    return Error{"tracker snapshot: noise scale <= 0, NIS dimension not 1 or 2, or attitude time infinite"};
  t->t_att_ = s.t_att_s;
  t->adapt_nu2_ = s.adapt_nu2;
  t->adapt_hph_ = s.adapt_hph;
  t->adapt_rest_ = s.adapt_rest;
  t->adapt_white_ = s.adapt_white;
  t->adapt_weight_ = s.adapt_weight;
  t->r_scale_ = s.r_scale;
  t->last_nis_dof_ = static_cast<int>(s.last_nis_dof);
  t->updates_since_start_ = s.updates_since_start;
  t->recent_updates_ = s.recent_updates;
  t->recent_gated_ = s.recent_gated;
  t->counters_ = s.counters;
  t->decisions_ = s.decisions;
  t->standstill_ready_ = s.standstill_ready;
  t->pulling_away_ = s.pulling_away;
  t->pullaway_since_ = s.pullaway_since_s;
  if (std::isinf(s.guard_disagree_since_s) || std::isinf(s.guard_confident_t_s) || std::isnan(s.guard_corrected_t_s) ||
      s.guard_corrected_t_s == INFINITY)
    return Error{"tracker snapshot: guard clocks not finite"};
  // Where the drive started, whether or not the particles came along (a
  // guard drawn anew around the best after a hand-over still descends from
  // a known start).
  t->guard_independent_ = s.guard_independent;
  if (s.guard_ready) {
    if (!s.options.guard.enabled) return Error{"tracker snapshot: guard particles with the guard off"};
    t->guard_ = std::make_unique<GuardFilter>(map, s.options.guard, s.options.pitch_error,
                                              s.options.map_error_std_deg, s.options.map_corr_length_m, 0);
    const char* gwhy = nullptr;
    if (!t->guard_->set_state(s.guard, &gwhy)) return Error{std::string("tracker snapshot: ") + gwhy};
    t->guard_disagree_since_ = s.guard_disagree_since_s;
    t->guard_corrected_t_ = s.guard_corrected_t_s;
    t->guard_confident_t_ = s.guard_confident_t_s;
  } else if (s.guard_pending) {
    t->guard_pending_ = s.options.guard.enabled;
  } else if (s.options.guard.enabled && s.search != SearchPhase::kInitial && !t->hyps_.empty()) {
    // Sent without its particles (a hand-over over 4096 bytes): drawn anew
    // around the best hypothesis, σ_s ≥ 1 m, σ_v ≥ 0.5 m/s.
    t->redraw_guard_around_best();
  }
  switch (s.search) {
    case SearchPhase::kNone:
      break;
    case SearchPhase::kInitial:
      t->pf_ = std::make_unique<ParticleLocalizer>(map, whole_network(map), t->o_.particles, t->o_.pitch_error,
                                                   t->seed_);
      t->start_matcher();
      break;
    case SearchPhase::kRelocating:
      t->relocate(t->t_, t->o_.relocate_radius_m <= 0);
      break;
  }
  return t;
}

}  // namespace terraloc
