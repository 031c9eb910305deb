// The particle set shared by the network-wide ParticleLocalizer and the
// tracker's local GuardFilter: motion along the road graph, systematic
// resampling with roughening, and the heaviest-cluster statistics.
#pragma once

#include <cmath>
#include <cstdint>
#include <vector>

#include "core/random.hpp"
#include "map/attitude_map.hpp"

namespace terraloc {

/// A particle's motion phase under the stop proposal (StopProposal).
enum class StopPhase : std::uint8_t { kFree = 0, kBraking = 1, kDwelling = 2, kPulling = 3 };

/// Particles over (segment, s, v) with log weights; with a stop proposal
/// also each particle's phase and braking deceleration (empty without one:
/// every particle free).
struct ParticleCloud {
  std::vector<SegmentId> seg;
  std::vector<double> s, v, logw;
  std::vector<StopPhase> phase;
  std::vector<double> decel;  ///< [m/s²] deceleration while braking, acceleration while pulling away

  std::size_t size() const { return seg.size(); }
  bool has_phases() const { return !phase.empty(); }
  void resize(std::size_t n) {
    seg.resize(n);
    s.resize(n);
    v.resize(n);
    logw.assign(n, 0.0);
    if (has_phases()) enable_phases();
  }
  /// Every particle free, from now on carried through resampling.
  void enable_phases() {
    phase.assign(seg.size(), StopPhase::kFree);
    decel.assign(seg.size(), 0.0);
  }
};

/// The stop proposal, a mixture motion model for vehicles that halt at
/// junctions (docs/SCIENCE.md, "Stop proposal"). A free particle whose
/// deceleration needed to halt at its segment's end, a = v²/2d, lies in
/// [decel_min, decel_max] starts braking with a hazard that makes
/// `fraction` of the particles crossing that window brake; it halts
/// U(0, halt_max_m) before the end at constant deceleration, dwells with
/// v = 0 for an exponential time of mean dwell_mean_s, then pulls away at
/// a constant acceleration U(pull_min, pull_max) for an exponential time of
/// mean pull_mean_s (pull_mean_s = 0: free at once, the speed random walk
/// takes it away from 0), then is free again. The rest keep the random walk.
struct StopProposal {
  double fraction = 0.3;
  double decel_min_mps2 = 1.0;
  double decel_max_mps2 = 4.0;
  double halt_max_m = 2.0;
  double dwell_mean_s = 4.0;
  double pull_min_mps2 = 0.5;
  double pull_max_mps2 = 3.0;
  double pull_mean_s = 5.0;
};

/// Running sums of the samples of one measurement block.
struct PitchBlock {
  double t_s = 0.0, pitch_sum = 0.0, speed_sum = 0.0;
  std::uint64_t n = 0, speed_n = 0;
  void add(double dt, double pitch_deg, double speed_mps) {
    t_s += dt;
    pitch_sum += pitch_deg;
    ++n;
    if (std::isfinite(speed_mps)) {
      speed_sum += speed_mps;
      ++speed_n;
    }
  }
  bool full(double block_s) const { return t_s + 1e-9 >= block_s; }
};

/// One block's prediction and weighing of every particle: v += N(0, q²T)
/// clamped at 0, moved v·T along the graph, log weight − ½ (z̄ − map box
/// mean over the distance driven)² / R, and with an odometer
/// − ½ (speed − v)² / speed_var. With `stops` (the cloud has phases) the
/// motion is the stop proposal's mixture; returns the particles that began
/// braking in this block.
std::size_t predict_and_weigh(ParticleCloud& c, const AttitudeMap& map, Rng& rng, const PitchBlock& b, double R,
                              double accel_noise_mps2, double speed_var, const std::vector<SegmentId>* route,
                              const StopProposal* stops = nullptr);

/// Moves (seg, s) by ds ≥ 0 along the graph. At a segment's end the successor
/// is the one after `seg` in `route` when the route continues there, else one
/// drawn uniformly among the outgoing segments other than the U-turn (the
/// U-turn only at a dead end; a dead end without one holds s at the end).
void move_along_graph(const AttitudeMap& map, Rng& rng, SegmentId& seg, double& s, double ds,
                      const std::vector<SegmentId>* route = nullptr);

/// A cloud's weights exp(logw) computed once per block and reused by the
/// mean, the resampling and the cluster (the same doubles as computing them
/// in each), and the resampling's reused target arrays.
struct CloudWeights {
  std::vector<double> w;
  double sum = 0.0;  ///< Σ w in particle order
  double ess = 0.0;  ///< effective sample size after normalize_weights
  ParticleCloud scratch;
};
/// Subtracts the largest log weight from c.logw; the weights, their sum and
/// the effective sample size go into cw.
void normalize_weights(ParticleCloud& c, CloudWeights& cw);
/// cw.w = exp(c.logw) and cw.sum without normalizing (after a restore).
void compute_weights(const ParticleCloud& c, CloudWeights& cw);

/// On weights from normalize_weights: systematic resampling to `count`
/// particles when ESS < ess_fraction·N (another count than the cloud's
/// resamples even when not degenerate), then roughening: s by
/// N(0, roughen_s_m²) clamped to the segment, v by N(0, roughen_v_mps²)
/// clamped at 0; the weights become equal (cw holds them). Returns true if
/// it resampled.
bool resample_if_degenerate(ParticleCloud& c, CloudWeights& cw, Rng& rng, const AttitudeMap& map,
                            double ess_fraction, double roughen_s_m, double roughen_v_mps, std::size_t count);

/// The heaviest cluster: the particles on the best particle's segment within
/// 25 m of it, refined once to those within `half_m` of their weighted mean.
struct ClusterStats {
  SegmentId segment = kNoSegment;
  double weight = 0.0;  ///< share of the total weight
  double s_m = 0.0, sigma_s_m = 0.0, v_mps = 0.0, sigma_v_mps = 0.0;
};
/// w = exp(c.logw) and sum = Σ w as in CloudWeights.
ClusterStats heaviest_cluster(const ParticleCloud& c, const std::vector<double>& w, double sum, double half_m);

}  // namespace terraloc
