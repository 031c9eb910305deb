// Implementation of the network-wide particle filter used for initialization
// and for recovery after the tracker is lost.
#include "track/particle_localizer.hpp"

#include <algorithm>
#include <cmath>
#include <deque>
#include <numeric>

namespace terraloc {

Status ParticleOptions::IsValid() const {
  auto fail = [](const std::string& m) { return Status(Error{m}); };
  if (count > 1000000) return fail("particle count must be <= 1000000 (0: automatic)");
  if (!(v_min_mps >= 0 && v_max_mps > v_min_mps)) return fail("need 0 <= v_min < v_max");
  if (!(window_s > 0)) return fail("window_s must be > 0");
  if (!(accel_noise_mps2 >= 0) || !(roughen_s_m >= 0) || !(roughen_v_mps >= 0)) return fail("noise terms must be >= 0");
  if (!(r_inflation >= 1)) return fail("r_inflation must be >= 1");
  if (!(map_corr_length_m >= 0 && map_corr_length_m < 1e6)) return fail("map_corr_length_m must be in [0, 1e6)");
  if (!(converge_sigma_m > 0) || !(converge_sigma_v_mps > 0)) return fail("convergence sigmas must be > 0");
  if (!(converge_weight > 0 && converge_weight <= 1)) return fail("converge_weight must be in (0, 1]");
  return Status::Ok();
}

std::vector<SearchRegion> whole_network(const AttitudeMap& map) {
  std::vector<SearchRegion> r;
  r.reserve(map.segment_count());
  for (SegmentId i = 0; i < map.segment_count(); ++i) r.push_back({i, 0.0, map.segment(i).length_m});
  return r;
}

std::vector<SearchRegion> neighbourhood(const AttitudeMap& map, SegmentId seg, double s, double radius_m) {
  // Breadth-first search forward and backward along the directed graph; the
  // reverse direction of every reached road is included (a lost filter may
  // even have the wrong heading).
  std::vector<double> reach(map.segment_count(), -1.0);  // remaining radius at segment entry
  std::vector<SearchRegion> out;
  std::deque<std::pair<SegmentId, double>> q;
  auto push = [&](SegmentId id, double rem) {
    if (id == kNoSegment || rem <= reach[id]) return;
    reach[id] = rem;
    q.emplace_back(id, rem);
  };
  const double len0 = map.segment(seg).length_m;
  out.push_back({seg, std::max(0.0, s - radius_m), std::min(len0, s + radius_m)});
  reach[seg] = radius_m;
  for (SegmentId n : map.outgoing(map.segment(seg).end)) push(n, radius_m - (len0 - s));
  for (SegmentId id = 0; id < map.segment_count(); ++id)
    if (map.segment(id).end == map.segment(seg).start && id != seg) push(id, radius_m - s);
  if (map.segment(seg).reverse != kNoSegment) push(map.segment(seg).reverse, radius_m);
  while (!q.empty()) {
    auto [id, rem] = q.front();
    q.pop_front();
    if (rem <= 0) continue;
    const double len = map.segment(id).length_m;
    if (id != seg) out.push_back({id, 0.0, std::min(len, rem)});
    for (SegmentId n : map.outgoing(map.segment(id).end)) push(n, rem - len);
    if (map.segment(id).reverse != kNoSegment) push(map.segment(id).reverse, rem);
  }
  return out;
}

ParticleLocalizer::ParticleLocalizer(const AttitudeMap& map, const std::vector<SearchRegion>& regions,
                                     const ParticleOptions& opts, const AttitudeErrorModel& pitch_error,
                                     std::uint64_t seed)
    : map_(&map), o_(opts), err_(pitch_error), rng_(seed) {
  double total = 0.0;
  for (const auto& r : regions) total += std::max(0.0, r.s_hi - r.s_lo);
  std::size_t n = o_.count;
  // 6 per metre: with 2 the search's right (s, v) cell often held too few
  // particles and the cloud converged elsewhere (unknown start, held-out
  // seeds 751-810: 37 instead of 18 of 600 drives lost, docs/SCIENCE.md).
  if (n == 0) n = static_cast<std::size_t>(std::clamp(kParticlesPerMetre * total, 5000.0, 100000.0));
  cloud_.resize(n);
  // Stratified placement along the concatenated regions.
  std::size_t ri = 0;
  double acc = 0.0;
  for (std::size_t i = 0; i < n; ++i) {
    const double u = (static_cast<double>(i) + rng_.uniform()) / static_cast<double>(n) * total;
    while (ri + 1 < regions.size() && acc + (regions[ri].s_hi - regions[ri].s_lo) < u) {
      acc += regions[ri].s_hi - regions[ri].s_lo;
      ++ri;
    }
    cloud_.seg[i] = regions[ri].segment;
    cloud_.s[i] = std::clamp(regions[ri].s_lo + (u - acc), regions[ri].s_lo, regions[ri].s_hi);
    cloud_.v[i] = rng_.uniform(o_.v_min_mps, o_.v_max_mps);
  }
}

void ParticleLocalizer::step(double dt, double pitch_deg, double speed_mps) {
  block_.add(dt, pitch_deg, speed_mps);
  if (block_.full(o_.window_s)) update_window();
}

void ParticleLocalizer::update_window() {
  // The block's length at the cloud's mean speed (before this block's motion).
  double w0 = 0.0, v0 = 0.0;
  if (o_.map_corr_length_m > 0)
    for (std::size_t i = 0; i < cloud_.size(); ++i) {
      const double w = std::exp(cloud_.logw[i]);
      w0 += w;
      v0 += w * cloud_.v[i];
    }
  const double block_m = std::max((w0 > 0 ? v0 / w0 : 0.0) * block_.t_s, 0.1);
  const double per_corr = o_.map_corr_length_m > 0 ? std::clamp(o_.map_corr_length_m / block_m, 1.0, 1e4) : 1.0;
  const double R = o_.r_inflation * (err_.white_var_deg2 / static_cast<double>(block_.n) +
                                     err_.corr_std_deg * err_.corr_std_deg +
                                     o_.map_error_std_deg * o_.map_error_std_deg * per_corr);
  predict_and_weigh(cloud_, *map_, rng_, block_, R, o_.accel_noise_mps2,
                    o_.odometer_std_mps * o_.odometer_std_mps, nullptr);
  double wsum = 0.0, vsum = 0.0;
  for (std::size_t i = 0; i < cloud_.size(); ++i) {
    const double w = std::exp(cloud_.logw[i]);
    wsum += w;
    vsum += w * cloud_.v[i];
  }
  if (wsum > 0) travelled_m_ += vsum / wsum * block_.t_s;
  block_ = PitchBlock{};
  ++updates_;
  normalize_weights(cloud_, weights_);
  resample_if_degenerate(cloud_, weights_, rng_, *map_, 0.5, o_.roughen_s_m, o_.roughen_v_mps, cloud_.size());
  check_convergence();
}

void ParticleLocalizer::check_convergence() {
  const ClusterStats k = heaviest_cluster(cloud_, weights_.w, weights_.sum, 3.0 * o_.converge_sigma_m);
  if (travelled_m_ < o_.converge_min_distance_m) return;
  if (k.weight >= o_.converge_weight && k.sigma_s_m <= o_.converge_sigma_m &&
      k.sigma_v_mps <= o_.converge_sigma_v_mps)
    // The cluster's spread understates the fix's error: the fix is drawn twice as wide.
    fix_ = ParticleFix{k.segment, k.s_m, 2.0 * std::max(k.sigma_s_m, 0.1), k.v_mps, 2.0 * std::max(k.sigma_v_mps, 0.05)};
}

}  // namespace terraloc
