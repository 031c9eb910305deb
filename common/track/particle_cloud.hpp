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

/// Particles over (segment, s, v) with log weights.
struct ParticleCloud {
  std::vector<SegmentId> seg;
  std::vector<double> s, v, logw;

  std::size_t size() const { return seg.size(); }
  void resize(std::size_t n) {
    seg.resize(n);
    s.resize(n);
    v.resize(n);
    logw.assign(n, 0.0);
  }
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
/// − ½ (speed − v)² / speed_var.
void predict_and_weigh(ParticleCloud& c, const AttitudeMap& map, Rng& rng, const PitchBlock& b, double R,
                         double accel_noise_mps2, double speed_var, const std::vector<SegmentId>* route);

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
