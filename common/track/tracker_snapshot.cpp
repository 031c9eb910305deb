// Binary encoding of TrackerSnapshot: one frame "TLTK" (core/byte_codec.hpp)
// whose payload lists every field in a fixed order (docs/FORMATS.md).
#include "track/tracker_snapshot.hpp"

#include <cmath>

#include "core/byte_codec.hpp"

namespace terraloc {
namespace {

constexpr char kMagic[5] = "TLTK";
// Decoding limits: far above anything a tracker holds, low enough that a
// damaged count cannot make the decoder allocate much.
constexpr std::size_t kMaxRoute = 1 << 16;
constexpr std::size_t kMaxHypotheses = 1024;
constexpr std::size_t kMaxRing = 1 << 20;
constexpr std::size_t kMaxDetail = 64;
constexpr std::size_t kMaxHistory = 100000;
constexpr std::size_t kMaxGuardParticles = 100000;

void put(ByteWriter& w, const AttitudeErrorModel& e) {
  w.f64(e.white_var_deg2);
  w.f64(e.corr_std_deg);
  w.f64(e.corr_time_s);
}
/// An option value: finite, or the snapshot is refused.
double fin(ByteReader& r, const char* what) {
  const double v = r.f64(what);
  if (!std::isfinite(v)) r.fail(std::string(what) + ": not finite");
  return v;
}

AttitudeErrorModel get_error(ByteReader& r) {
  AttitudeErrorModel e;
  e.white_var_deg2 = fin(r, "options.error_model");
  e.corr_std_deg = fin(r, "options.error_model");
  e.corr_time_s = fin(r, "options.error_model");
  return e;
}

void put(ByteWriter& w, const TrackerOptions& o) {
  put(w, o.pitch_error);
  put(w, o.roll_error);
  w.boolean(o.use_roll);
  w.boolean(o.estimate_bias);
  for (double v : {o.accel_std_mps2, o.accel_corr_time_s, o.accel_noise_mps2, o.odometer_std_mps,
                   o.map_error_std_deg, o.map_corr_length_m, o.max_inflation, o.window_per_sigma,
                   o.fine_window_m, o.max_window_m, o.nis_gate})
    w.f64(v);
  w.u64(o.max_hypotheses);
  for (double v :
       {o.branch_min_distance_m, o.prune_weight, o.tracking_sigma_m, o.nis_average_updates, o.lost_nis_level,
        o.uncertain_nis_level, o.lost_nis_cap, o.probation_s, o.probation_nis_level, o.split_start_sigma_m})
    w.f64(v);
  w.u64(o.min_updates_before_lost);
  w.f64(o.lost_sigma_m);
  w.f64(o.relocate_radius_m);
  w.boolean(o.standstill_model);
  for (double v : {o.standstill_speed_mps, o.standstill_window_s, o.standstill_exit_window_s,
                   o.standstill_sigmas, o.pullaway_accel_mps2, o.pullaway_end_speed_mps, o.pullaway_max_s})
    w.f64(v);
  const ParticleOptions& p = o.particles;
  w.u64(p.count);
  for (double v : {p.v_min_mps, p.v_max_mps, p.window_s, p.accel_noise_mps2, p.roughen_s_m, p.roughen_v_mps,
                   p.r_inflation, p.map_error_std_deg, p.odometer_std_mps, p.converge_sigma_m,
                   p.converge_sigma_v_mps, p.converge_weight, p.converge_min_distance_m})
    w.f64(v);
  for (double v : {o.ukf.alpha, o.ukf.beta, o.ukf.kappa, o.ukf.jitter}) w.f64(v);
  const WindowMatchOptions& wm = o.window;
  w.boolean(wm.enabled);
  for (double v : {wm.block_s, wm.window_s, wm.period_s, wm.calm_period_s, wm.search_m, wm.step_m, wm.min_gain,
                   wm.evidence_share, wm.reseed_sigma_s_m, wm.reseed_sigma_v_mps})
    w.f64(v);
  const GuardOptions& g = o.guard;
  w.boolean(g.enabled);
  w.u64(g.count);
  for (double v : {g.block_s, g.accel_noise_mps2, g.roughen_s_m, g.roughen_v_mps, g.ess_fraction, g.r_inflation,
                   g.start_sigma_min_m, g.start_sigma_min_mps, g.confident_weight, g.confident_sigma_m,
                   g.min_segment_m, g.disagree_m, g.persist_s, g.inject_log_odds, g.inject_sigma_scale,
                   g.refused_s, g.unconfident_s, g.unconfident_far_m})
    w.f64(v);
  w.boolean(g.reset_bank);
  w.u64(g.calm_count);
  w.boolean(g.stops);
  for (double v : {g.stop.fraction, g.stop.decel_min_mps2, g.stop.decel_max_mps2, g.stop.halt_max_m,
                   g.stop.dwell_mean_s, g.stop.pull_min_mps2, g.stop.pull_max_mps2, g.stop.pull_mean_s})
    w.f64(v);
  w.boolean(g.stopped_override);
  w.f64(g.stopped_speed_mps);
  w.boolean(g.stopped_needs_constant_pitch);
  // Version 7: the road model of real surveys.
  for (double v : {o.map_offset_std_deg, o.map_offset_length_m, o.odometer_corr_std_mps, o.odometer_corr_time_s,
                   o.odometer_scale_std, o.odometer_scale_time_s, o.gap_split_s, o.adapt_window_updates,
                   o.adapt_min_scale, o.adapt_max_scale, o.off_map_m, o.particles.map_corr_length_m})
    w.f64(v);
  w.boolean(o.adapt_r);
  w.boolean(o.use_map_mismatch);
}

TrackerOptions get_options(ByteReader& r, std::uint16_t version) {
  TrackerOptions o;
  o.pitch_error = get_error(r);
  o.roll_error = get_error(r);
  o.use_roll = r.boolean("options.use_roll");
  o.estimate_bias = r.boolean("options.estimate_bias");
  for (double* v : {&o.accel_std_mps2, &o.accel_corr_time_s, &o.accel_noise_mps2, &o.odometer_std_mps,
                    &o.map_error_std_deg, &o.map_corr_length_m, &o.max_inflation, &o.window_per_sigma,
                    &o.fine_window_m, &o.max_window_m, &o.nis_gate})
    *v = fin(r, "options");
  o.max_hypotheses = r.u64("options.max_hypotheses");
  for (double* v :
       {&o.branch_min_distance_m, &o.prune_weight, &o.tracking_sigma_m, &o.nis_average_updates,
        &o.lost_nis_level, &o.uncertain_nis_level, &o.lost_nis_cap, &o.probation_s, &o.probation_nis_level,
        &o.split_start_sigma_m})
    *v = fin(r, "options");
  o.min_updates_before_lost = r.u64("options.min_updates_before_lost");
  o.lost_sigma_m = fin(r, "options.lost_sigma_m");
  o.relocate_radius_m = fin(r, "options.relocate_radius_m");
  o.standstill_model = r.boolean("options.standstill_model");
  for (double* v :
       {&o.standstill_speed_mps, &o.standstill_window_s, &o.standstill_exit_window_s, &o.standstill_sigmas,
        &o.pullaway_accel_mps2, &o.pullaway_end_speed_mps, &o.pullaway_max_s})
    *v = fin(r, "options.standstill");
  ParticleOptions& p = o.particles;
  p.count = r.u64("options.particles.count");
  for (double* v :
       {&p.v_min_mps, &p.v_max_mps, &p.window_s, &p.accel_noise_mps2, &p.roughen_s_m, &p.roughen_v_mps,
        &p.r_inflation, &p.map_error_std_deg, &p.odometer_std_mps, &p.converge_sigma_m,
        &p.converge_sigma_v_mps, &p.converge_weight, &p.converge_min_distance_m})
    *v = fin(r, "options.particles");
  for (double* v : {&o.ukf.alpha, &o.ukf.beta, &o.ukf.kappa, &o.ukf.jitter}) *v = fin(r, "options.ukf");
  if (version < 3) {  // version 2 had no window match: defaults; and no guard: off
    o.guard.enabled = false;
    return o;
  }
  WindowMatchOptions& wm = o.window;
  wm.enabled = r.boolean("options.window.enabled");
  for (double* v : {&wm.block_s, &wm.window_s, &wm.period_s, &wm.calm_period_s, &wm.search_m, &wm.step_m,
                    &wm.min_gain, &wm.evidence_share, &wm.reseed_sigma_s_m, &wm.reseed_sigma_v_mps})
    *v = fin(r, "options.window");
  GuardOptions& g = o.guard;
  if (version < 4) {  // version 3 had no guard: a resumed tracker continues without one
    g.enabled = false;
    return o;
  }
  g.enabled = r.boolean("options.guard.enabled");
  g.count = r.u64("options.guard.count");
  for (double* v : {&g.block_s, &g.accel_noise_mps2, &g.roughen_s_m, &g.roughen_v_mps, &g.ess_fraction,
                    &g.r_inflation, &g.start_sigma_min_m, &g.start_sigma_min_mps, &g.confident_weight,
                    &g.confident_sigma_m, &g.min_segment_m, &g.disagree_m, &g.persist_s, &g.inject_log_odds,
                    &g.inject_sigma_scale, &g.refused_s, &g.unconfident_s, &g.unconfident_far_m})
    *v = fin(r, "options.guard");
  g.reset_bank = r.boolean("options.guard.reset_bank");
  // Version 4 had no calm count: its guard keeps the full count.
  g.calm_count = version >= 5 ? r.u64("options.guard.calm_count") : 0;
  // Version 5 had no stop proposal: its guard keeps the random walk alone.
  if (version < 6) {
    g.stops = false;
    return o;
  }
  g.stops = r.boolean("options.guard.stops");
  for (double* v : {&g.stop.fraction, &g.stop.decel_min_mps2, &g.stop.decel_max_mps2, &g.stop.halt_max_m,
                    &g.stop.dwell_mean_s, &g.stop.pull_min_mps2, &g.stop.pull_max_mps2, &g.stop.pull_mean_s})
    *v = fin(r, "options.guard.stop");
  g.stopped_override = r.boolean("options.guard.stopped_override");
  g.stopped_speed_mps = fin(r, "options.guard.stopped_speed_mps");
  g.stopped_needs_constant_pitch = r.boolean("options.guard.stopped_needs_constant_pitch");
  if (version < 7) return o;  // no real-road model: the defaults
  for (double* v : {&o.map_offset_std_deg, &o.map_offset_length_m, &o.odometer_corr_std_mps, &o.odometer_corr_time_s,
                    &o.odometer_scale_std, &o.odometer_scale_time_s, &o.gap_split_s, &o.adapt_window_updates,
                    &o.adapt_min_scale, &o.adapt_max_scale, &o.off_map_m, &o.particles.map_corr_length_m})
    *v = fin(r, "options.road_model");
  o.adapt_r = r.boolean("options.adapt_r");
  o.use_map_mismatch = r.boolean("options.use_map_mismatch");
  return o;
}

}  // namespace

std::vector<std::uint8_t> encode_tracker_snapshot(const TrackerSnapshot& s) {
  ByteWriter w;
  w.buffer().reserve(2048 + 8 * s.standstill.ring.size());
  begin_frame(w, kMagic, kTrackerSnapshotVersion);
  put(w, s.options);
  w.u32(static_cast<std::uint32_t>(s.route.size()));
  for (SegmentId id : s.route) w.u32(id);
  w.u32(static_cast<std::uint32_t>(s.hypotheses.size()));
  for (const HypothesisSnapshot& h : s.hypotheses) {
    for (double v : h.x) w.f64(v);
    for (double v : h.P) w.f64(v);
    w.u32(static_cast<std::uint32_t>(h.path_segments.size()));
    for (std::size_t i = 0; i < h.path_segments.size(); ++i) {
      w.u32(h.path_segments[i]);
      w.f64(i < h.path_starts.size() ? h.path_starts[i] : NAN);
    }
    w.u32(h.path_current);
    w.f64(h.logw);
    w.u64(h.route_pos);
    w.f64(h.branched_at);
    w.u32(h.branch_node);
    w.u64(h.branch_candidates);
    w.boolean(h.judged_from_junction);
    w.f64(h.odo);
  }
  w.u8(static_cast<std::uint8_t>(s.search));
  w.u64(s.seed);
  for (double v : {s.t_s, s.dt_s, s.converged_at_s, s.scale_m, s.last_nis, s.nis_ema}) w.f64(v);
  w.u64(s.updates_since_start);
  w.u64(s.recent_updates);
  w.u64(s.recent_gated);
  const TrackerCounters& c = s.counters;
  for (std::size_t v :
       {c.accepted, c.gated, c.rejected_input, c.rejected_time, c.updates, c.relocations, c.branch_points,
        c.rematches, c.guard_corrections, c.guard_starts, c.guard_refused, c.guard_lost, c.guard_stop_proposals,
        c.guard_stop_overrides, c.odometer_only, c.off_map, c.filter_failures})
    w.u64(v);
  w.u32(static_cast<std::uint32_t>(s.decisions.size()));
  for (const BranchDecision& d : s.decisions) {
    w.f64(d.t_s);
    w.u32(d.node);
    w.u32(d.chosen);
    w.u64(d.candidates);
    w.f64(d.decided_after_s);
  }
  w.boolean(s.standstill_ready);
  const StandstillDetector::State& st = s.standstill;
  w.u64(st.window);
  w.u64(st.exit_window);
  w.f64(st.var);
  w.f64(st.k);
  w.f64(st.floor2);
  w.u32(static_cast<std::uint32_t>(st.ring.size()));
  for (double v : st.ring) w.f64(v);
  w.u64(st.head);
  w.u64(st.count);
  w.u64(st.samples_stopped);
  w.boolean(st.stopped);
  w.boolean(st.just_left);
  w.f64(st.ref_sum);
  w.f64(st.ref_n);
  w.boolean(s.pulling_away);
  w.f64(s.pullaway_since_s);
  w.boolean(s.history_ready);
  const AttitudeHistory::State& hs = s.history;
  w.u64(hs.capacity);
  w.u64(hs.block_samples);
  w.u32(static_cast<std::uint32_t>(hs.blocks.size()));
  for (const AttitudeHistory::Block& b : hs.blocks) {
    for (double v : {b.t0_s, b.t1_s, b.d0_m, b.d1_m, b.pitch_deg}) w.f64(v);
    w.u64(b.n);
  }
  for (double v : {hs.open.t0_s, hs.open.t1_s, hs.open.d0_m, hs.open.d1_m}) w.f64(v);
  w.u64(hs.open_n);
  w.f64(hs.open_sum);
  for (double v : {s.travelled_m, s.last_match_t_s, s.last_slow_t_s}) w.f64(v);
  w.boolean(s.guard_ready);
  if (s.guard_ready) {
    const GuardFilter::State& g = s.guard;
    w.u32(static_cast<std::uint32_t>(g.cloud.size()));
    for (std::size_t i = 0; i < g.cloud.size(); ++i) {
      w.u32(g.cloud.seg[i]);
      w.f64(g.cloud.s[i]);
      w.f64(g.cloud.v[i]);
      w.f64(g.cloud.logw[i]);
    }
    // Version 6: the stop proposal's phases (a flag, then phase and
    // deceleration per particle when the guard has them).
    w.boolean(g.cloud.has_phases());
    if (g.cloud.has_phases())
      for (std::size_t i = 0; i < g.cloud.size(); ++i) {
        w.u8(static_cast<std::uint8_t>(g.cloud.phase[i]));
        w.f64(g.cloud.decel[i]);
      }
    for (std::uint64_t x : g.rng.s) w.u64(x);
    w.f64(g.rng.spare);
    w.boolean(g.rng.have_spare);
    for (double v : {g.win_t, g.win_sum, g.win_speed, g.mean_v}) w.f64(v);
    for (std::uint64_t v : {g.win_n, g.win_speed_n, g.updates}) w.u64(v);
  }
  w.f64(s.guard_disagree_since_s);
  w.f64(s.guard_corrected_t_s);
  w.f64(s.guard_confident_t_s);
  w.boolean(s.guard_independent);
  w.boolean(s.guard_pending);
  w.u64(s.map_segments);
  w.f64(s.pitch_change_per_m);
  w.u32(static_cast<std::uint32_t>(s.detail_var.size()));
  for (double v : s.detail_var) w.f64(v);
  for (double v : {s.t_att_s, s.adapt_nu2, s.adapt_hph, s.adapt_rest, s.adapt_white, s.adapt_weight, s.r_scale})
    w.f64(v);
  w.u32(s.last_nis_dof);
  end_frame(w);
  return std::move(w.buffer());
}

Result<TrackerSnapshot> decode_tracker_snapshot(const std::uint8_t* data, std::size_t size) {
  auto frame =
      open_frame(data, size, kMagic, 2, kTrackerSnapshotVersion, "tracker snapshot");
  if (!frame) return Error{frame.error()};
  ByteReader r(frame->data, frame->size);
  TrackerSnapshot s;
  const std::uint16_t version = frame->version;
  s.options = get_options(r, version);
  s.route.resize(r.count("route length", kMaxRoute, 4));
  for (SegmentId& id : s.route) id = r.u32("route");
  s.hypotheses.resize(r.count("hypothesis count", kMaxHypotheses, 12 * 8));
  for (HypothesisSnapshot& h : s.hypotheses) {
    if (version >= 7) {
      for (double& v : h.x) v = r.f64("hypothesis state");
      for (double& v : h.P) v = r.f64("hypothesis covariance");
    } else {  // [s, v, b, a]: k = 0 with the prior of the options (tiny when off)
      for (std::size_t i = 0; i < 4; ++i) h.x[i] = r.f64("hypothesis state");
      for (std::size_t i = 0; i < 4; ++i)
        for (std::size_t j = 0; j < 4; ++j) h.P[5 * i + j] = r.f64("hypothesis covariance");
      const double ks = s.options.odometer_scale_std;
      h.P[24] = ks > 0 ? ks * ks : 1e-18;
    }
    const std::size_t n = r.count("hypothesis path length", RoutePath::kCapacity, 12);
    for (std::size_t i = 0; i < n; ++i) {
      h.path_segments.push_back(r.u32("hypothesis path segment"));
      h.path_starts.push_back(r.f64("hypothesis path start"));
    }
    h.path_current = r.u32("hypothesis path index");
    h.logw = r.f64("hypothesis weight");
    h.route_pos = r.u64("hypothesis route position");
    h.branched_at = r.f64("hypothesis branch time");
    h.branch_node = r.u32("hypothesis branch node");
    h.branch_candidates = r.u64("hypothesis branch candidates");
    h.judged_from_junction = r.boolean("hypothesis judged_from_junction");
    if (version >= 3) h.odo = r.f64("hypothesis odometer");
  }
  const std::uint8_t phase = r.u8("search phase");
  if (phase > 2) r.fail("search phase " + std::to_string(phase) + " is not 0, 1 or 2");
  s.search = static_cast<SearchPhase>(phase);
  s.seed = r.u64("seed");
  for (double* v : {&s.t_s, &s.dt_s, &s.converged_at_s, &s.scale_m, &s.last_nis, &s.nis_ema})
    *v = r.f64("times");
  s.updates_since_start = r.u64("updates_since_start");
  s.recent_updates = r.u64("recent_updates");
  s.recent_gated = r.u64("recent_gated");
  TrackerCounters& c = s.counters;
  for (std::size_t* v : {&c.accepted, &c.gated, &c.rejected_input, &c.rejected_time, &c.updates,
                         &c.relocations, &c.branch_points})
    *v = r.u64("counters");
  if (version >= 3) c.rematches = r.u64("counters");
  if (version >= 4)
    for (std::size_t* v : {&c.guard_corrections, &c.guard_starts, &c.guard_refused, &c.guard_lost}) *v = r.u64("counters");
  if (version >= 6)
    for (std::size_t* v : {&c.guard_stop_proposals, &c.guard_stop_overrides}) *v = r.u64("counters");
  if (version >= 7)
    for (std::size_t* v : {&c.odometer_only, &c.off_map, &c.filter_failures}) *v = r.u64("counters");
  s.decisions.resize(r.count("decision count", kSnapshotDecisions, 28));
  for (BranchDecision& d : s.decisions) {
    d.t_s = r.f64("decision");
    d.node = r.u32("decision");
    d.chosen = r.u32("decision");
    d.candidates = r.u64("decision");
    d.decided_after_s = r.f64("decision");
  }
  s.standstill_ready = r.boolean("standstill_ready");
  StandstillDetector::State& st = s.standstill;
  st.window = r.u64("standstill window");
  st.exit_window = r.u64("standstill exit window");
  st.var = r.f64("standstill var");
  st.k = r.f64("standstill k");
  st.floor2 = r.f64("standstill floor");
  st.ring.resize(r.count("standstill ring length", kMaxRing, 8));
  for (double& v : st.ring) v = r.f64("standstill ring");
  st.head = r.u64("standstill head");
  st.count = r.u64("standstill count");
  st.samples_stopped = r.u64("standstill samples_stopped");
  st.stopped = r.boolean("standstill stopped");
  st.just_left = r.boolean("standstill just_left");
  st.ref_sum = r.f64("standstill ref_sum");
  st.ref_n = r.f64("standstill ref_n");
  s.pulling_away = r.boolean("pulling_away");
  s.pullaway_since_s = r.f64("pullaway_since");
  if (version >= 3) {
    s.history_ready = r.boolean("history_ready");
    AttitudeHistory::State& hs = s.history;
    hs.capacity = r.u64("history capacity");
    hs.block_samples = r.u64("history block size");
    hs.blocks.resize(r.count("history length", kMaxHistory, 48));
    for (AttitudeHistory::Block& b : hs.blocks) {
      for (double* v : {&b.t0_s, &b.t1_s, &b.d0_m, &b.d1_m, &b.pitch_deg}) *v = r.f64("history block");
      b.n = r.u64("history block");
    }
    for (double* v : {&hs.open.t0_s, &hs.open.t1_s, &hs.open.d0_m, &hs.open.d1_m})
      *v = r.f64("history open block");
    hs.open_n = r.u64("history open block");
    hs.open_sum = r.f64("history open block");
    for (double* v : {&s.travelled_m, &s.last_match_t_s, &s.last_slow_t_s}) *v = r.f64("window match clocks");
  }
  if (version >= 4) {
    s.guard_ready = r.boolean("guard_ready");
    if (s.guard_ready) {
      GuardFilter::State& g = s.guard;
      g.cloud.resize(r.count("guard particle count", kMaxGuardParticles, 28));
      for (std::size_t i = 0; i < g.cloud.size(); ++i) {
        g.cloud.seg[i] = r.u32("guard particle");
        g.cloud.s[i] = r.f64("guard particle");
        g.cloud.v[i] = r.f64("guard particle");
        g.cloud.logw[i] = r.f64("guard particle");
      }
      if (version >= 6 && r.boolean("guard particle phases")) {
        g.cloud.enable_phases();
        for (std::size_t i = 0; i < g.cloud.size(); ++i) {
          const std::uint8_t ph = r.u8("guard particle phase");
          g.cloud.phase[i] = static_cast<StopPhase>(ph);
          g.cloud.decel[i] = r.f64("guard particle deceleration");
        }
      }
      for (std::uint64_t& x : g.rng.s) x = r.u64("guard random state");
      g.rng.spare = r.f64("guard random state");
      g.rng.have_spare = r.boolean("guard random state");
      for (double* v : {&g.win_t, &g.win_sum, &g.win_speed, &g.mean_v}) *v = r.f64("guard block");
      for (std::uint64_t* v : {&g.win_n, &g.win_speed_n, &g.updates}) *v = r.u64("guard block");
    }
    s.guard_disagree_since_s = r.f64("guard clocks");
    s.guard_corrected_t_s = r.f64("guard clocks");
    s.guard_confident_t_s = r.f64("guard clocks");
    s.guard_independent = r.boolean("guard_independent");
    s.guard_pending = r.boolean("guard_pending");
  }
  s.map_segments = r.u64("map segments");
  s.pitch_change_per_m = r.f64("map pitch change");
  s.detail_var.resize(r.count("map detail table length", kMaxDetail, 8));
  for (double& v : s.detail_var) v = r.f64("map detail table");
  if (version >= 7) {
    for (double* v : {&s.t_att_s, &s.adapt_nu2, &s.adapt_hph, &s.adapt_rest, &s.adapt_white, &s.adapt_weight,
                      &s.r_scale})
      *v = r.f64("measurement noise adaptation");
    s.last_nis_dof = r.u32("last NIS dimension");
  } else {
    s.t_att_s = s.t_s;
  }
  if (!r.ok()) return Error{"tracker snapshot: " + r.error()};
  if (r.remaining() != 0)
    return Error{"tracker snapshot: " + std::to_string(r.remaining()) + " unread bytes after the last field"};
  return s;
}

}  // namespace terraloc
