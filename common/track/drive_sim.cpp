// Implementation of the drive simulator.
#include "track/drive_sim.hpp"

#include <algorithm>
#include <cmath>

#include "core/random.hpp"

namespace terraloc {

Status DriveOptions::IsValid() const {
  auto fail = [](const std::string& m) { return Status(Error{m}); };
  if (!(duration_s > 0) || !std::isfinite(duration_s)) return fail("duration must be > 0");
  if (!(rate_hz > 0) || !std::isfinite(rate_hz)) return fail("rate must be > 0");
  if (!(v_min_mps > 0 && v_max_mps >= v_min_mps && v_max_mps < 70)) return fail("need 0 < v_min <= v_max < 70 m/s");
  if (!(accel_mps2 > 0) || !(brake_mps2 > 0)) return fail("accel and brake must be > 0");
  if (!(stop_probability >= 0 && stop_probability <= 1)) return fail("stop_probability must be in [0, 1]");
  if (!(stop_min_s >= 0 && stop_max_s >= stop_min_s)) return fail("need 0 <= stop_min_s <= stop_max_s");
  return Status::Ok();
}

Result<Drive> simulate_drive(const AttitudeMap& road, const DriveOptions& o, std::uint64_t seed) {
  if (const Status st = o.IsValid(); !st) return Error{"drive options: " + st.error()};
  if (road.segment_count() == 0) return Error{"drive: the map has no segments"};
  for (std::size_t i = 0; i < o.route.size(); ++i) {
    if (o.route[i] >= road.segment_count())
      return Error{"drive: route segment " + std::to_string(o.route[i]) + " does not exist"};
    if (i > 0 && road.segment(o.route[i - 1]).end != road.segment(o.route[i]).start)
      return Error{"drive: route segments " + std::to_string(o.route[i - 1]) + " and " +
                   std::to_string(o.route[i]) + " are not connected"};
  }
  Rng rng(seed);
  Drive d;
  SegmentId seg = !o.route.empty() ? o.route[0]
                  : o.start_segment != kNoSegment
                      ? o.start_segment
                      : static_cast<SegmentId>(std::min<double>(rng.uniform() * road.segment_count(),
                                                                road.segment_count() - 1));
  if (seg >= road.segment_count()) return Error{"drive: start segment does not exist"};
  double s = o.start_s_m >= 0 ? std::min(o.start_s_m, road.segment(seg).length_m)
                              : rng.uniform(0.0, 0.5 * road.segment(seg).length_m);
  d.route.push_back(seg);
  d.route_start.push_back(0.0);
  auto cruise = [&] { return rng.uniform(o.v_min_mps, o.v_max_mps); };
  double target = cruise();
  double v = o.start_speed_mps >= 0 ? o.start_speed_mps : target;
  bool stop_here = rng.uniform() < o.stop_probability;
  double wait = 0.0;
  const double dt = 1.0 / o.rate_hz;
  const auto n = static_cast<std::size_t>(std::llround(o.duration_s * o.rate_hz));
  d.samples.reserve(n);
  double prev_pitch = road.pitch(seg, s).value_deg;
  double prev_roll = road.has_roll(seg) ? road.roll(seg, s).value_deg : NAN;

  auto next_segment = [&](SegmentId cur) -> SegmentId {
    const std::size_t idx = d.route.size();
    if (idx < o.route.size()) return o.route[idx];
    const Segment& sg = road.segment(cur);
    std::vector<SegmentId> cand;
    for (SegmentId x : road.outgoing(sg.end))
      if (x != sg.reverse) cand.push_back(x);
    if (cand.empty()) {
      if (sg.reverse == kNoSegment) return kNoSegment;
      return sg.reverse;
    }
    return cand[std::min(cand.size() - 1, static_cast<std::size_t>(rng.uniform() * cand.size()))];
  };

  for (std::size_t k = 0; k < n; ++k) {
    const double len = road.segment(seg).length_m;
    const double remaining = len - s;
    // Speed control: cruise, brake for a planned stop, dwell, pull away.
    if (wait > 0) {
      v = 0.0;
      wait -= dt;
      if (wait <= 0) stop_here = false;
    } else if (stop_here && v * v / (2 * o.brake_mps2) >= remaining - 0.3) {
      v = std::max(0.0, v - o.brake_mps2 * dt);
      if (v < 0.2 && remaining < 1.5) {
        v = 0.0;
        wait = rng.uniform(o.stop_min_s, o.stop_max_s);
      }
    } else if (v < target) {
      v = std::min(target, v + o.accel_mps2 * dt);
    } else {
      v = std::max(target, v - o.brake_mps2 * dt);
    }
    s += v * dt;
    if (wait > 0 && stop_here) s = std::min(s, len);  // dwell at the stop line
    while (s > road.segment(seg).length_m) {
      const SegmentId nx = next_segment(seg);
      if (nx == kNoSegment) {
        s = road.segment(seg).length_m;
        v = 0.0;
        break;
      }
      s -= road.segment(seg).length_m;
      d.route_start.push_back(d.route_start.back() + road.segment(seg).length_m);
      d.route.push_back(nx);
      seg = nx;
      target = cruise();
      stop_here = rng.uniform() < o.stop_probability;
    }
    const double pitch = road.pitch(seg, s).value_deg;
    const double roll = road.has_roll(seg) ? road.roll(seg, s).value_deg : NAN;
    TruthSample ts;
    ts.t_s = static_cast<double>(k + 1) * dt;
    ts.segment = seg;
    ts.s_m = s;
    ts.v_mps = v;
    ts.distance_m = d.route_start.back() + s;
    ts.pitch_deg = pitch;
    ts.pitch_rate_dps = (pitch - prev_pitch) / dt;
    ts.roll_deg = roll;
    ts.roll_rate_dps = std::isfinite(roll) && std::isfinite(prev_roll) ? (roll - prev_roll) / dt : 0.0;
    ts.route_index = static_cast<std::uint32_t>(d.route.size() - 1);
    prev_pitch = pitch;
    prev_roll = roll;
    d.samples.push_back(ts);
  }
  return d;
}

}  // namespace terraloc
