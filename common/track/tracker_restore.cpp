// The terrain tracker's snapshot and restore: everything to resume a tracker
// exactly (the format is track/tracker_snapshot.*).
#include "track/terrain_tracker.hpp"

#include "track/tracker_snapshot.hpp"

#include <algorithm>
#include <cmath>

namespace terraloc {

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
  if (const Status st = s.options.IsValid(); !st) return Error{"tracker snapshot: options: " + st.error()};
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
  auto standstill = StandstillDetector::from_state(s.standstill);
  if (!standstill) return Error{"tracker snapshot: " + standstill.error()};
  t->standstill_ = std::move(standstill).value();
  // The re-match clocks start at −∞ (never); NaN or +∞ is damage.
  if (!std::isfinite(s.travelled_m) || std::isnan(s.last_match_t_s) || s.last_match_t_s == INFINITY ||
      std::isnan(s.last_slow_t_s) || s.last_slow_t_s == INFINITY)
    return Error{"tracker snapshot: window match clocks not finite"};
  if (s.history_ready) {
    auto history = AttitudeHistory::from_state(s.history);
    if (!history) return Error{"tracker snapshot: " + history.error()};
    t->history_ = std::move(history).value();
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
    if (const Status st = t->guard_->set_state(s.guard); !st) return Error{"tracker snapshot: " + st.error()};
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
