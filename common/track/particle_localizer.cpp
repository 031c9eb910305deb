// Implementation of the network-wide particle filter used for initialization
// and for recovery after the tracker is lost.
#include "track/particle_localizer.hpp"

#include <algorithm>
#include <cmath>
#include <deque>
#include <numeric>

namespace terraloc {

bool ParticleOptions::IsValid(std::string* why) const {
  auto fail = [&](const char* m) { if (why) *why = m; return false; };
  if (count > 1000000) return fail("particle count must be <= 1000000 (0: automatic)");
  if (!(v_min_mps >= 0 && v_max_mps > v_min_mps)) return fail("need 0 <= v_min < v_max");
  if (!(window_s > 0)) return fail("window_s must be > 0");
  if (!(accel_noise_mps2 >= 0) || !(roughen_s_m >= 0) || !(roughen_v_mps >= 0)) return fail("noise terms must be >= 0");
  if (!(r_inflation >= 1)) return fail("r_inflation must be >= 1");
  if (!(converge_sigma_m > 0) || !(converge_sigma_v_mps > 0)) return fail("convergence sigmas must be > 0");
  if (!(converge_weight > 0 && converge_weight <= 1)) return fail("converge_weight must be in (0, 1]");
  return true;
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
  if (n == 0) n = static_cast<std::size_t>(std::clamp(2.0 * total, 5000.0, 100000.0));
  seg_.resize(n);
  s_.resize(n);
  v_.resize(n);
  logw_.assign(n, 0.0);
  // Stratified placement along the concatenated regions.
  std::size_t ri = 0;
  double acc = 0.0;
  for (std::size_t i = 0; i < n; ++i) {
    const double u = (static_cast<double>(i) + rng_.uniform()) / static_cast<double>(n) * total;
    while (ri + 1 < regions.size() && acc + (regions[ri].s_hi - regions[ri].s_lo) < u) {
      acc += regions[ri].s_hi - regions[ri].s_lo;
      ++ri;
    }
    seg_[i] = regions[ri].segment;
    s_[i] = std::clamp(regions[ri].s_lo + (u - acc), regions[ri].s_lo, regions[ri].s_hi);
    v_[i] = rng_.uniform(o_.v_min_mps, o_.v_max_mps);
  }
}

void ParticleLocalizer::step(double dt, double pitch_deg, double speed_mps) {
  win_t_ += dt;
  win_sum_ += pitch_deg;
  ++win_n_;
  if (std::isfinite(speed_mps)) {
    win_speed_ += speed_mps;
    ++win_speed_n_;
  }
  if (win_t_ + 1e-9 >= o_.window_s) update_window();
}

void ParticleLocalizer::move(std::size_t i, double ds) {
  double s = s_[i] + ds;
  SegmentId seg = seg_[i];
  for (int hops = 0; hops < 8; ++hops) {
    const auto& sg = map_->segment(seg);
    if (s <= sg.length_m) break;
    const auto& out = map_->outgoing(sg.end);
    // Choose uniformly among successors, avoiding a U-turn when possible.
    SegmentId cand[16];
    int nc = 0;
    for (SegmentId o : out)
      if (o != sg.reverse && nc < 16) cand[nc++] = o;
    if (nc == 0 && sg.reverse != kNoSegment) cand[nc++] = sg.reverse;
    if (nc == 0) {  // dead end
      s = sg.length_m;
      break;
    }
    s -= sg.length_m;
    seg = cand[std::min(nc - 1, static_cast<int>(rng_.uniform() * nc))];
  }
  seg_[i] = seg;
  s_[i] = s;
}

void ParticleLocalizer::update_window() {
  const double T = win_t_;
  const double zbar = win_sum_ / win_n_;
  const double R = o_.r_inflation * (err_.white_var_deg2 / win_n_ + err_.corr_std_deg * err_.corr_std_deg +
                                     o_.map_error_std_deg * o_.map_error_std_deg);
  const bool have_speed = win_speed_n_ > 0;
  const double speed = have_speed ? win_speed_ / win_speed_n_ : 0.0;
  const double Rv = o_.odometer_std_mps * o_.odometer_std_mps;
  const double qv = o_.accel_noise_mps2 * std::sqrt(T);
  for (std::size_t i = 0; i < seg_.size(); ++i) {
    v_[i] = std::max(0.0, v_[i] + qv * rng_.normal());
    const double ds = v_[i] * T;
    move(i, ds);
    const double lo = std::max(0.0, s_[i] - ds);
    const double h = map_->pitch_box_mean(seg_[i], 0.5 * (lo + s_[i]), s_[i] - lo);
    const double y = zbar - h;
    logw_[i] += -0.5 * y * y / R;
    if (have_speed) {
      const double yv = speed - v_[i];
      logw_[i] += -0.5 * yv * yv / Rv;
    }
  }
  double wsum = 0.0, vsum = 0.0;
  for (std::size_t i = 0; i < seg_.size(); ++i) {
    const double w = std::exp(logw_[i]);
    wsum += w;
    vsum += w * v_[i];
  }
  if (wsum > 0) travelled_m_ += vsum / wsum * T;
  win_t_ = win_sum_ = win_speed_ = 0.0;
  win_n_ = win_speed_n_ = 0;
  ++updates_;
  resample();
  check_convergence();
}

void ParticleLocalizer::resample() {
  const double mx = *std::max_element(logw_.begin(), logw_.end());
  double sum = 0.0, sum2 = 0.0;
  for (double& lw : logw_) {
    lw -= mx;
    const double w = std::exp(lw);
    sum += w;
    sum2 += w * w;
  }
  const double ess = sum * sum / sum2;
  const std::size_t n = seg_.size();
  if (ess >= 0.5 * static_cast<double>(n)) return;
  // Systematic resampling.
  std::vector<SegmentId> seg(n);
  std::vector<double> s(n), v(n);
  const double step = sum / static_cast<double>(n);
  double u = rng_.uniform() * step, c = std::exp(logw_[0]);
  std::size_t j = 0;
  for (std::size_t i = 0; i < n; ++i) {
    while (u > c && j + 1 < n) c += std::exp(logw_[++j]);
    seg[i] = seg_[j];
    s[i] = std::clamp(s_[j] + o_.roughen_s_m * rng_.normal(), 0.0, map_->segment(seg_[j]).length_m);
    v[i] = std::max(0.0, v_[j] + o_.roughen_v_mps * rng_.normal());
    u += step;
  }
  seg_.swap(seg);
  s_.swap(s);
  v_.swap(v);
  std::fill(logw_.begin(), logw_.end(), 0.0);
}

void ParticleLocalizer::check_convergence() {
  const std::size_t n = seg_.size();
  std::vector<double> w(n);
  double sum = 0.0;
  std::size_t best = 0;
  for (std::size_t i = 0; i < n; ++i) {
    w[i] = std::exp(logw_[i]);
    sum += w[i];
    if (w[i] > w[best]) best = i;
  }
  // Cluster: weighted mean of the particles on the best particle's segment
  // within a generous window, refined once around the cluster mean.
  const SegmentId cs = seg_[best];
  double centre = s_[best];
  double cw = 0, ms = 0, mv = 0, vs = 0, vv = 0;
  for (int pass = 0; pass < 2; ++pass) {
    const double half = pass == 0 ? 25.0 : 3.0 * o_.converge_sigma_m;
    cw = ms = mv = 0;
    for (std::size_t i = 0; i < n; ++i)
      if (seg_[i] == cs && std::abs(s_[i] - centre) <= half) {
        cw += w[i];
        ms += w[i] * s_[i];
        mv += w[i] * v_[i];
      }
    ms /= cw;
    mv /= cw;
    centre = ms;
  }
  vs = vv = 0;
  const double half = 3.0 * o_.converge_sigma_m;
  for (std::size_t i = 0; i < n; ++i)
    if (seg_[i] == cs && std::abs(s_[i] - centre) <= half) {
      vs += w[i] * (s_[i] - ms) * (s_[i] - ms);
      vv += w[i] * (v_[i] - mv) * (v_[i] - mv);
    }
  const double sig_s = std::sqrt(vs / cw), sig_v = std::sqrt(vv / cw);
  if (travelled_m_ < o_.converge_min_distance_m) return;
  if (cw / sum >= o_.converge_weight && sig_s <= o_.converge_sigma_m && sig_v <= o_.converge_sigma_v_mps)
    fix_ = ParticleFix{cs, ms, std::max(sig_s, 0.1), mv, std::max(sig_v, 0.05)};
}

}  // namespace terraloc
