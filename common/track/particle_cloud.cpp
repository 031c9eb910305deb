// Implementation of the shared particle-set operations (track/particle_cloud.hpp).
#include "track/particle_cloud.hpp"

#include <algorithm>
#include <cmath>

namespace terraloc {

void move_along_graph(const AttitudeMap& map, Rng& rng, SegmentId& seg_io, double& s_io, double ds,
                      const std::vector<SegmentId>* route) {
  double s = s_io + ds;
  SegmentId seg = seg_io;
  for (int hops = 0; hops < 8; ++hops) {
    const auto& sg = map.segment(seg);
    if (s <= sg.length_m) break;
    if (route != nullptr) {
      const auto it = std::find(route->begin(), route->end(), seg);
      if (it != route->end() && it + 1 != route->end()) {
        s -= sg.length_m;
        seg = *(it + 1);
        continue;
      }
    }
    const auto& out = map.outgoing(sg.end);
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
    seg = cand[std::min(nc - 1, static_cast<int>(rng.uniform() * nc))];
  }
  seg_io = seg;
  s_io = s;
}

namespace {

// One block of the stop proposal's motion for particle i: its new speed and
// the distance driven; true when it began braking.
bool stop_motion(ParticleCloud& c, std::size_t i, const AttitudeMap& map, Rng& rng, double T, double qv,
                 const StopProposal& p, double& ds) {
  StopPhase& ph = c.phase[i];
  double& v = c.v[i];
  if (ph == StopPhase::kDwelling) {
    v = 0.0;
    ds = 0.0;
    if (rng.uniform() < 1.0 - std::exp(-T / p.dwell_mean_s)) {
      ph = p.pull_mean_s > 0 ? StopPhase::kPulling : StopPhase::kFree;
      c.decel[i] = p.pull_min_mps2 + (p.pull_max_mps2 - p.pull_min_mps2) * rng.uniform();
    }
    return false;
  }
  if (ph == StopPhase::kPulling) {
    const double a = c.decel[i];
    ds = v * T + 0.5 * a * T * T;
    v += a * T;
    if (rng.uniform() < 1.0 - std::exp(-T / p.pull_mean_s)) ph = StopPhase::kFree;
    return false;
  }
  if (ph == StopPhase::kBraking) {
    const double a = c.decel[i];
    const double v1 = std::max(0.0, v - a * T);
    ds = (v * v - v1 * v1) / (2.0 * a);  // exact under constant deceleration
    v = v1;
    if (v1 == 0.0) ph = StopPhase::kDwelling;
    return false;
  }
  const double d = map.segment(c.seg[i]).length_m - c.s[i];
  if (v > 0 && d > 0) {
    const double need = v * v / (2.0 * d);
    if (need >= p.decel_min_mps2 && need <= p.decel_max_mps2) {
      // Hazard per block so that `fraction` of the particles crossing the
      // window at speed v (for v/2 · (1/a_min − 1/a_max) seconds) brake.
      const double window_s = 0.5 * v * (1.0 / p.decel_min_mps2 - 1.0 / p.decel_max_mps2);
      const double q = 1.0 - std::pow(1.0 - p.fraction, T / window_s);
      if (rng.uniform() < q) {
        const double to_halt = d - std::min(p.halt_max_m, 0.5 * d) * rng.uniform();
        if (to_halt > 0.0) {
          ph = StopPhase::kBraking;
          c.decel[i] = v * v / (2.0 * to_halt);
          stop_motion(c, i, map, rng, T, qv, p, ds);  // this block's braking
          return true;
        }
      }
    }
  }
  v = std::max(0.0, v + qv * rng.normal());
  ds = v * T;
  return false;
}

}  // namespace

std::size_t predict_and_weigh(ParticleCloud& c, const AttitudeMap& map, Rng& rng, const PitchBlock& b, double R,
                              double accel_noise_mps2, double speed_var, const std::vector<SegmentId>* route,
                              const StopProposal* stops) {
  const double T = b.t_s;
  const double zbar = b.pitch_sum / static_cast<double>(b.n);
  const bool have_speed = b.speed_n > 0;
  const double speed = have_speed ? b.speed_sum / static_cast<double>(b.speed_n) : 0.0;
  const double qv = accel_noise_mps2 * std::sqrt(T);
  const bool mixture = stops != nullptr && c.has_phases();
  std::size_t began = 0;
  for (std::size_t i = 0; i < c.size(); ++i) {
    double ds;
    if (mixture) {
      began += stop_motion(c, i, map, rng, T, qv, *stops, ds) ? 1 : 0;
    } else {
      c.v[i] = std::max(0.0, c.v[i] + qv * rng.normal());
      ds = c.v[i] * T;
    }
    move_along_graph(map, rng, c.seg[i], c.s[i], ds, route);
    const double lo = std::max(0.0, c.s[i] - ds);
    const double y = zbar - map.pitch_box_mean(c.seg[i], 0.5 * (lo + c.s[i]), c.s[i] - lo);
    c.logw[i] += -0.5 * y * y / R;
    if (have_speed) {
      const double yv = speed - c.v[i];
      c.logw[i] += -0.5 * yv * yv / speed_var;
    }
  }
  return began;
}

void normalize_weights(ParticleCloud& c, CloudWeights& cw) {
  const double mx = *std::max_element(c.logw.begin(), c.logw.end());
  cw.w.resize(c.size());
  double sum = 0.0, sum2 = 0.0;
  for (std::size_t i = 0; i < c.size(); ++i) {
    c.logw[i] -= mx;
    const double w = std::exp(c.logw[i]);
    cw.w[i] = w;
    sum += w;
    sum2 += w * w;
  }
  cw.sum = sum;
  cw.ess = sum * sum / sum2;
}

void compute_weights(const ParticleCloud& c, CloudWeights& cw) {
  cw.w.resize(c.size());
  cw.sum = 0.0;
  for (std::size_t i = 0; i < c.size(); ++i) {
    cw.w[i] = std::exp(c.logw[i]);
    cw.sum += cw.w[i];
  }
}

bool resample_if_degenerate(ParticleCloud& c, CloudWeights& cw, Rng& rng, const AttitudeMap& map,
                            double ess_fraction, double roughen_s_m, double roughen_v_mps, std::size_t count) {
  const std::size_t n = c.size();
  if (count == n && cw.ess >= ess_fraction * static_cast<double>(n)) return false;
  // Systematic resampling of `count` particles from the n.
  ParticleCloud& r = cw.scratch;
  r.seg.resize(count);
  r.s.resize(count);
  r.v.resize(count);
  const bool phases = c.has_phases();
  if (phases) {
    r.phase.resize(count);
    r.decel.resize(count);
  }
  const double step = cw.sum / static_cast<double>(count);
  double u = rng.uniform() * step, acc = cw.w[0];
  std::size_t j = 0;
  for (std::size_t i = 0; i < count; ++i) {
    while (u > acc && j + 1 < n) acc += cw.w[++j];
    r.seg[i] = c.seg[j];
    r.s[i] = std::clamp(c.s[j] + roughen_s_m * rng.normal(), 0.0, map.segment(c.seg[j]).length_m);
    r.v[i] = std::max(0.0, c.v[j] + roughen_v_mps * rng.normal());
    if (phases) {
      r.phase[i] = c.phase[j];
      r.decel[i] = c.decel[j];
    }
    u += step;
  }
  c.seg.swap(r.seg);
  c.s.swap(r.s);
  c.v.swap(r.v);
  if (phases) {
    c.phase.swap(r.phase);
    c.decel.swap(r.decel);
  }
  c.logw.assign(count, 0.0);
  cw.w.assign(count, 1.0);
  cw.sum = static_cast<double>(count);
  cw.ess = static_cast<double>(count);
  return true;
}

ClusterStats heaviest_cluster(const ParticleCloud& c, const std::vector<double>& w, double sum, double half_m) {
  const std::size_t n = c.size();
  ClusterStats out;
  if (n == 0) return out;
  std::size_t best = 0;
  for (std::size_t i = 1; i < n; ++i)
    if (w[i] > w[best]) best = i;
  // Cluster: weighted mean of the particles on the best particle's segment
  // within a generous window, refined once around the cluster mean.
  const SegmentId cs = c.seg[best];
  double centre = c.s[best];
  double cw = 0, ms = 0, mv = 0;
  for (int pass = 0; pass < 2; ++pass) {
    const double half = pass == 0 ? 25.0 : half_m;
    cw = ms = mv = 0;
    for (std::size_t i = 0; i < n; ++i)
      if (c.seg[i] == cs && std::abs(c.s[i] - centre) <= half) {
        cw += w[i];
        ms += w[i] * c.s[i];
        mv += w[i] * c.v[i];
      }
    ms /= cw;
    mv /= cw;
    centre = ms;
  }
  double vs = 0, vv = 0;
  for (std::size_t i = 0; i < n; ++i)
    if (c.seg[i] == cs && std::abs(c.s[i] - centre) <= half_m) {
      vs += w[i] * (c.s[i] - ms) * (c.s[i] - ms);
      vv += w[i] * (c.v[i] - mv) * (c.v[i] - mv);
    }
  out.segment = cs;
  out.weight = cw / sum;
  out.s_m = ms;
  out.v_mps = mv;
  out.sigma_s_m = std::sqrt(vs / cw);
  out.sigma_v_mps = std::sqrt(vv / cw);
  return out;
}

}  // namespace terraloc
