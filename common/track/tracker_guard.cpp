// The terrain tracker's guard arbitration: drawing the guard particle filter,
// its calm particle count, and when its confident cluster corrects the bank.
#include "track/terrain_tracker.hpp"

#include <algorithm>
#include <cmath>

namespace terraloc {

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

void TerrainTracker::arbitrate_guard(double t) {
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

}  // namespace terraloc
