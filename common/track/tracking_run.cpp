// Implementation of the offline tracking experiment and its scoring (error
// statistics, NEES/NIS consistency, posterior Cramér–Rao bound).
#include "track/tracking_run.hpp"

#include <Eigen/LU>
#include <algorithm>
#include <cmath>
#include <optional>

#include "core/random.hpp"
#include "track/road_model.hpp"

namespace terraloc {

double along_road_error(const AttitudeMap& map, const Drive& drive, std::size_t k, SegmentId est_seg,
                        double est_s, bool* wrong_branch) {
  const TruthSample& t = drive.samples[k];
  *wrong_branch = false;
  const std::size_t idx = t.route_index;
  const std::size_t lo = idx >= 12 ? idx - 12 : 0;
  const std::size_t hi = std::min(drive.route.size() - 1, idx + 3);
  // On the driven route: difference of path distances (prefer the nearest occurrence).
  double best = INFINITY;
  for (std::size_t j = lo; j <= hi; ++j)
    if (drive.route[j] == est_seg) {
      const double e = t.distance_m - (drive.route_start[j] + est_s);
      if (std::abs(e) < std::abs(best)) best = e;
    }
  // A wrong branch: distance from the vehicle back to the junction where the
  // estimate left the route, plus the estimate's distance beyond it. The
  // nearest such junction among the recent route segments is taken (a grid
  // route revisits nodes; a future segment never explains the estimate).
  // Both readings are taken and the nearer one counts: an estimate just past
  // a junction on a segment the route also drove a kilometre earlier is a
  // wrong branch metres away, not the kilometre.
  const std::size_t last = std::min(drive.route.size() - 1, idx + 1);
  double wrong_best = INFINITY;
  for (std::size_t j = lo; j <= last; ++j) {
    const Segment& rs = map.segment(drive.route[j]);
    const NodeId est_start = map.segment(est_seg).start;
    double junction = NAN;
    if (rs.end == est_start) junction = drive.route_start[j] + rs.length_m;
    else if (rs.start == est_start) junction = drive.route_start[j];
    if (std::isnan(junction)) continue;
    wrong_best = std::min(wrong_best, std::abs(t.distance_m - junction) + est_s);
  }
  if (std::isfinite(best) && !(wrong_best < std::abs(best))) return best;
  if (std::isfinite(wrong_best)) {
    *wrong_branch = true;
    return wrong_best;
  }
  *wrong_branch = true;
  // Off the route entirely: straight-line distance.
  return (map.xy(t.segment, t.s_m) - map.xy(est_seg, est_s)).norm();
}

Result<AttitudeMap> realise_road(const AttitudeMap& map, const RunOptions& o) {
  auto road = perturbed_map(map, o.road, Rng::stream(o.seed, 1).next_u64());
  if (!road) return Error{"road realisation: " + road.error()};
  return road;
}

Result<RunResult> run_tracking(const AttitudeMap& map, const RunOptions& o) {
  if (const Status st = o.sensor.IsValid(); !st) return Error{"sensor: " + st.error()};
  if (const Status st = o.road.IsValid(); !st) return Error{"road perturbation: " + st.error()};
  const double dt = 1.0 / o.drive.rate_hz;
  TrackerOptions topt = tracker_options_for(o.sensor, o.drive.rate_hz, o.tracker);
  // A road perturbed by a known mismatch model tells the tracker that model,
  // as a surveyed map does (the map's own model, if it has one, wins: the
  // tracker applies it itself).
  if (!map.mismatch().known) topt = apply_road_model(topt, o.road.mismatch_model());
  if (const Status st = topt.IsValid(); !st) return Error{"tracker: " + st.error()};

  std::optional<AttitudeMap> own_road;
  if (o.true_road == nullptr) {
    auto road = realise_road(map, o);
    if (!road) return Error{road.error()};
    own_road = std::move(road).value();
  }
  const AttitudeMap& road = o.true_road != nullptr ? *o.true_road : *own_road;
  auto drive = simulate_drive(road, o.drive, Rng::stream(o.seed, 2).next_u64());
  if (!drive) return Error{drive.error()};
  const Drive& dr = *drive;

  AttitudeSensor pitch_sensor(o.sensor, dt, Rng::stream(o.seed, 3).next_u64());
  AttitudeSensor roll_sensor(o.sensor, dt, Rng::stream(o.seed, 4).next_u64());
  Rng odo_rng = Rng::stream(o.seed, 5);

  TerrainTracker tracker(map, topt);
  if (o.route_hint) tracker.set_route(dr.route);
  const TruthSample& t0 = dr.samples.front();
  if (o.unknown_start) {
    tracker.start_unknown(0.0, Rng::stream(o.seed, 6).next_u64());
  } else {
    Rng init = Rng::stream(o.seed, 7);
    // The start hint is itself uncertain: draw it from the stated σ.
    const double s0 = std::clamp(t0.s_m + o.init_sigma_s_m * init.normal(), 0.0, map.segment(t0.segment).length_m);
    const double v0 = std::max(0.0, t0.v_mps + o.init_sigma_v_mps * init.normal());
    tracker.start_known(t0.segment, s0, o.init_sigma_s_m, v0, o.init_sigma_v_mps, 0.0);
  }

  // Posterior Cramér–Rao bound on [s, v] (Tichavský et al. 1998, linear
  // dynamics): J⁺ = (Q + F J⁻¹ Fᵀ)⁻¹ + Hᵀ R⁻¹ H with H = [dθ_map/ds, 0]
  // evaluated on the true trajectory, R the sensor's per-sample variance.
  const double Rpcrb = AttitudeSensor(o.sensor, dt, 0).error_variance(true);
  Eigen::Matrix2d J = Eigen::Vector2d(1.0 / (o.init_sigma_s_m * o.init_sigma_s_m),
                                      1.0 / (o.init_sigma_v_mps * o.init_sigma_v_mps)).asDiagonal();
  if (o.unknown_start) J = Eigen::Vector2d(1e-8, 1.0 / 100.0).asDiagonal();
  Eigen::Matrix2d F;
  F << 1, dt, 0, 1;
  const double q = topt.accel_noise_mps2 * topt.accel_noise_mps2;
  Eigen::Matrix2d Q;
  Q << q * dt * dt * dt / 3, q * dt * dt / 2, q * dt * dt / 2, q * dt;

  RunResult r;
  r.samples = dr.samples.size();
  r.distance_m = dr.samples.back().distance_m - dr.samples.front().distance_m;
  double sum_abs = 0, sum_e = 0, sum_e2 = 0, sum_pcrb = 0, sum_nees = 0, sum_nis = 0;
  std::size_t n_nees = 0, n_tracking = 0;
  for (std::size_t k = 0; k < dr.samples.size(); ++k) {
    const TruthSample& ts = dr.samples[k];
    AttitudeSample z;
    z.t_s = ts.t_s;
    z.pitch_deg = pitch_sensor.measure(ts.pitch_deg, ts.pitch_rate_dps);
    if (std::isfinite(ts.roll_deg)) z.roll_deg = roll_sensor.measure(ts.roll_deg, ts.roll_rate_dps);
    if (o.odometer) z.speed_mps = std::max(0.0, ts.v_mps + o.odometer_noise_mps * odo_rng.normal());
    tracker.step(z);

    const double slope = map.pitch(ts.segment, ts.s_m).slope_deg_per_m;
    Eigen::Matrix2d Jz = Eigen::Matrix2d::Zero();
    Jz(0, 0) = slope * slope / Rpcrb;
    if (o.odometer) Jz(1, 1) = 1.0 / (o.odometer_noise_mps * o.odometer_noise_mps);
    J = (Q + F * J.inverse() * F.transpose()).inverse() + Jz;
    const double pcrb_s = J.inverse()(0, 0);

    const TrackEstimate est = tracker.estimate();
    if (est.segment == kNoSegment) continue;
    if (!r.converged) {
      r.converged = true;
      r.converged_after_s = o.unknown_start ? ts.t_s : 0.0;
      r.converged_after_m = o.unknown_start ? ts.distance_m - dr.samples.front().distance_m : 0.0;
    }
    bool wrong = false;
    const double e = along_road_error(map, dr, k, est.segment, est.s_m, &wrong);
    r.scored_samples++;
    sum_abs += std::abs(e);
    sum_e += e;
    sum_e2 += e * e;
    sum_pcrb += pcrb_s;
    r.max_abs_error_m = std::max(r.max_abs_error_m, std::abs(e));
    r.final_abs_error_m = std::abs(e);
    if (wrong) r.wrong_branch_samples++;
    if (est.status == TrackStatus::kTracking) n_tracking++;
    sum_nis += est.nis;
    if (!wrong && est.hypotheses > 0) {
      const Eigen::Vector2d ev(e, ts.v_mps - est.v_mps);
      const double nees = ev.dot(est.cov_sv.ldlt().solve(ev));
      if (std::isfinite(nees)) {
        sum_nees += nees;
        n_nees++;
      }
    }
    if (o.keep_series) {
      r.series.push_back({ts.t_s, e, est.sigma_s_m, std::sqrt(pcrb_s), est.status, ts.v_mps, est.v_mps,
                          est.nis_average, est.hypotheses, ts.segment, est.segment, wrong});
      bool confident = false;
      if (const auto g = tracker.guard_cluster(&confident)) {
        bool gw = false;
        r.series.back().guard_error_m = along_road_error(map, dr, k, g->segment, g->s_m, &gw);
        r.series.back().guard_confident = confident;
      }
    }
  }
  if (r.scored_samples > 0) {
    const double n = static_cast<double>(r.scored_samples);
    r.mean_abs_error_m = sum_abs / n;
    r.mean_error_m = sum_e / n;
    r.rms_error_m = std::sqrt(sum_e2 / n);
    r.error_variance_m2 = std::max(0.0, sum_e2 / n - r.mean_error_m * r.mean_error_m);
    r.pcrb_rms_m = std::sqrt(sum_pcrb / n);
    r.nis_mean = sum_nis / n;
    r.tracking_fraction = static_cast<double>(n_tracking) / n;
  }
  if (n_nees > 0) {
    r.nees_mean = sum_nees / static_cast<double>(n_nees);
    // Mean of K χ²(2) values: 2 ± 1.96·√(4/K) (normal approximation).
    const double half = 1.96 * std::sqrt(4.0 / static_cast<double>(n_nees));
    r.nees_lo = std::max(0.0, 2.0 - half);
    r.nees_hi = 2.0 + half;
  }
  r.counters = tracker.counters();
  // Branch decisions: the chosen segment must be on the driven route.
  for (const auto& d : tracker.decisions()) {
    r.branch_decisions++;
    if (std::find(dr.route.begin(), dr.route.end(), d.chosen) != dr.route.end()) r.branch_decisions_correct++;
  }
  return r;
}

}  // namespace terraloc
