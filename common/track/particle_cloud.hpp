// The particle set shared by the network-wide ParticleLocalizer and the
// tracker's local GuardFilter: motion along the road graph, systematic
// resampling with roughening, and the heaviest-cluster statistics.
#pragma once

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

/// Moves (seg, s) by ds ≥ 0 along the graph. At a segment's end the successor
/// is the one after `seg` in `route` when the route continues there, else one
/// drawn uniformly among the outgoing segments other than the U-turn (the
/// U-turn only at a dead end; a dead end without one holds s at the end).
void move_along_graph(const AttitudeMap& map, Rng& rng, SegmentId& seg, double& s, double ds,
                      const std::vector<SegmentId>* route = nullptr);

/// Subtracts the largest log weight; returns the effective sample size and
/// the sum of the (then ≤ 1) weights in *sum.
double normalize_log_weights(std::vector<double>& logw, double* sum);

/// Systematic resampling when ESS < ess_fraction·N, then roughening: s by
/// N(0, roughen_s_m²) clamped to the segment, v by N(0, roughen_v_mps²)
/// clamped at 0; the weights become equal. Returns true if it resampled.
bool resample_if_degenerate(ParticleCloud& c, Rng& rng, const AttitudeMap& map, double ess_fraction,
                            double roughen_s_m, double roughen_v_mps);

/// The heaviest cluster: the particles on the best particle's segment within
/// 25 m of it, refined once to those within `half_m` of their weighted mean.
struct ClusterStats {
  SegmentId segment = kNoSegment;
  double weight = 0.0;  ///< share of the total weight
  double s_m = 0.0, sigma_s_m = 0.0, v_mps = 0.0, sigma_v_mps = 0.0;
};
ClusterStats heaviest_cluster(const ParticleCloud& c, double half_m);

}  // namespace terraloc
