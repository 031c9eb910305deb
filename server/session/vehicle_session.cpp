// Implementation of one vehicle's session: tracker set-up and per-sample work.
#include "session/vehicle_session.hpp"

#include <cmath>
#include <functional>
#include <numeric>

#include "session/session_snapshot.hpp"
#include "track/tracking_run.hpp"

namespace terraloc::service {

std::string_view to_string(RejectReason r) {
  switch (r) {
    case RejectReason::kNonFinitePitch:
      return "non_finite_pitch";
    case RejectReason::kNonFiniteRoll:
      return "non_finite_roll";
    case RejectReason::kBadSpeed:
      return "bad_speed";
    case RejectReason::kNonFiniteTime:
      return "non_finite_time";
    case RejectReason::kTimeNotIncreasing:
      return "time_not_increasing";
    case RejectReason::kTrackerInput:
      return "tracker_input";
    case RejectReason::kCount:
      break;
  }
  return "?";
}

std::size_t SessionCounters::rejected_total() const {
  return std::accumulate(rejected.begin(), rejected.end(), std::size_t{0});
}

bool SessionDefaults::IsValid(std::string* why) const {
  if (sensor_profile.empty() || SensorCatalog::builtin().find(sensor_profile) == nullptr) {
    if (why) *why = "default sensor profile '" + sensor_profile + "' is not in the catalog";
    return false;
  }
  if (!(rate_hz > 0) || !std::isfinite(rate_hz)) {
    if (why) *why = "default rate_hz must be finite and > 0";
    return false;
  }
  return true;
}

Result<TrackerOptions> tracker_options_for_open(const ControlMsg& open, const SensorCatalog& catalog,
                                                const SessionDefaults& defaults) {
  AttitudeSensorOptions sensor;
  if (open.attitude_mode > 1) return Error{"attitude_mode must be 0 (direct) or 1 (strapdown)"};
  sensor.mode = open.attitude_mode == 1 ? AttitudeMode::kStrapdown : AttitudeMode::kDirect;
  if (!open.sensor_profile.empty()) {
    const SensorProfile* p = catalog.find(open.sensor_profile);
    if (p == nullptr) return Error{"unknown sensor profile '" + open.sensor_profile + "'"};
    sensor.gyro = p->gyro;
  } else {
    sensor.gyro.N_deg_per_sqrt_s = open.gyro_n;
    sensor.gyro.B_deg_per_s = open.gyro_b;
    sensor.gyro.Tc_s = open.gyro_tc;
  }
  std::string why;
  if (!sensor.IsValid(&why)) return Error{"sensor: " + why};
  if (!(open.rate_hz > 0) || !std::isfinite(open.rate_hz)) return Error{"rate_hz must be finite and > 0"};
  TrackerOptions t = tracker_options_for(sensor, open.rate_hz, defaults.tracker);
  if (!t.IsValid(&why)) return Error{"tracker: " + why};
  return t;
}

ControlMsg implicit_open(const SampleMsg& first, const SessionDefaults& defaults) {
  ControlMsg o;
  o.vehicle_id = first.vehicle_id;
  o.kind = ControlKind::kOpen;
  o.sensor_profile = defaults.sensor_profile;
  o.attitude_mode = defaults.attitude_mode == AttitudeMode::kStrapdown ? 1 : 0;
  o.rate_hz = defaults.rate_hz;
  o.t0_s = first.t_s - 1.0 / defaults.rate_hz;
  o.seed = std::hash<std::string>{}(first.vehicle_id);
  return o;
}

AttitudeSample to_tracker_sample(const SampleMsg& m) {
  AttitudeSample z;
  z.t_s = m.t_s;
  z.pitch_deg = m.pitch_deg;
  z.roll_deg = m.has_roll ? m.roll_deg : NAN;
  z.speed_mps = m.has_speed ? m.speed_mps : NAN;
  return z;
}

void fill_estimate(const AttitudeMap& map, const TrackEstimate& est, EstimateMsg& out) {
  out.segment = est.segment;
  out.s_m = est.s_m;
  out.sigma_s_m = est.sigma_s_m;
  out.v_mps = est.v_mps;
  out.sigma_v_mps = est.sigma_v_mps;
  out.status = static_cast<std::uint8_t>(est.status);
  out.nis = est.nis;
  if (est.segment != kNoSegment && est.segment < map.segment_count()) {
    const Eigen::Vector2d p = map.xy(est.segment, est.s_m);
    out.x_m = p.x();
    out.y_m = p.y();
    const LatLon ll = map.latlon(est.segment, est.s_m);
    out.lat_deg = ll.lat_deg;
    out.lon_deg = ll.lon_deg;
  }
}

Result<std::unique_ptr<VehicleSession>> VehicleSession::open(const AttitudeMap& map,
                                                             const SensorCatalog& catalog,
                                                             const SessionDefaults& defaults,
                                                             const ControlMsg& o) {
  if (!fits_bounds(o)) return Error{"vehicle id, profile name or route hint exceeds its bound"};
  if (!std::isfinite(o.t0_s)) return Error{"t0_s must be finite"};
  auto topt = tracker_options_for_open(o, catalog, defaults);
  if (!topt) return Error{topt.error()};
  for (std::uint32_t seg : o.route)
    if (seg >= map.segment_count())
      return Error{"route hint segment " + std::to_string(seg) + " is not in the map"};
  if (o.hint) {
    const PositionHint& h = *o.hint;
    if (h.segment >= map.segment_count()) return Error{"position hint segment is not in the map"};
    if (!(h.s_m >= 0 && h.s_m <= map.segment(h.segment).length_m))
      return Error{"position hint s outside the segment"};
    if (!(h.sigma_s_m > 0 && std::isfinite(h.sigma_s_m)) ||
        !(h.sigma_v_mps > 0 && std::isfinite(h.sigma_v_mps)) || !(h.v_mps >= 0 && std::isfinite(h.v_mps)))
      return Error{"position hint: need finite v >= 0 and sigmas > 0"};
  }
  auto tracker = std::make_unique<TerrainTracker>(map, *topt);
  if (!o.route.empty()) tracker->set_route(std::vector<SegmentId>(o.route.begin(), o.route.end()));
  if (o.hint)
    tracker->start_known(o.hint->segment, o.hint->s_m, o.hint->sigma_s_m, o.hint->v_mps, o.hint->sigma_v_mps,
                         o.t0_s);
  else
    tracker->start_unknown(o.t0_s, o.seed);
  return std::unique_ptr<VehicleSession>(new VehicleSession(map, o, std::move(tracker)));
}

VehicleSession::VehicleSession(const AttitudeMap& map, ControlMsg open, std::unique_ptr<TerrainTracker> tracker)
    : map_(&map),
      open_(std::move(open)),
      id_(open_.vehicle_id),
      tracker_(std::move(tracker)),
      profile_(open_.sensor_profile.empty() ? std::string("custom") : open_.sensor_profile),
      last_activity_(Clock::now()),
      last_t_s_(NAN),
      last_published_t_s_(-INFINITY) {}

Result<bool> VehicleSession::reset_known(const PositionHint& h) {
  if (h.segment >= map_->segment_count()) return Error{"segment " + std::to_string(h.segment) + " is not in the map"};
  if (!(h.s_m >= 0 && h.s_m <= map_->segment(h.segment).length_m)) return Error{"s outside the segment"};
  if (!(h.sigma_s_m > 0 && std::isfinite(h.sigma_s_m)) || !(h.sigma_v_mps > 0 && std::isfinite(h.sigma_v_mps)) ||
      !(h.v_mps >= 0 && std::isfinite(h.v_mps)))
    return Error{"need finite v >= 0 and sigmas > 0"};
  const double t0 = std::isfinite(last_t_s_) ? last_t_s_ : tracker_->estimate().t_s;
  tracker_->start_known(h.segment, h.s_m, h.sigma_s_m, h.v_mps, h.sigma_v_mps, t0);
  return true;
}

void VehicleSession::reinitialize(std::uint64_t seed) {
  const double t0 = std::isfinite(last_t_s_) ? last_t_s_ : tracker_->estimate().t_s;
  tracker_->start_unknown(t0, seed);
}

Result<bool> VehicleSession::set_estimate_rate(double hz) {
  if (!(hz >= 0) || !std::isfinite(hz)) return Error{"estimate rate must be finite and >= 0"};
  estimate_rate_hz_ = hz;
  return true;
}

bool VehicleSession::should_publish(double t_s) {
  if (estimate_rate_hz_ <= 0) return true;
  if (!std::isfinite(t_s) || t_s - last_published_t_s_ >= 1.0 / estimate_rate_hz_ - 1e-9 ||
      t_s < last_published_t_s_) {
    last_published_t_s_ = t_s;
    return true;
  }
  return false;
}

void VehicleSession::trace(const SampleMsg& m, const EstimateMsg& out) {
  if (!std::isfinite(m.t_s) || !std::isfinite(m.pitch_deg)) return;
  if (!trace_.empty() && m.t_s - trace_.back().t_s < 0.1 && m.t_s >= trace_.back().t_s) return;
  PitchTracePoint p;
  p.t_s = m.t_s;
  p.measured_deg = m.pitch_deg;
  p.map_deg = out.segment < map_->segment_count() ? map_->pitch(out.segment, out.s_m).value_deg : NAN;
  trace_.push_back(p);
  while (trace_.size() > kTraceLength) trace_.pop_front();
}

SessionInfo VehicleSession::info(Clock::time_point now) const {
  SessionInfo i;
  i.vehicle_id = id_;
  i.sensor_profile = profile_;
  const TrackEstimate e = tracker_->estimate();
  i.status = static_cast<std::uint8_t>(e.status);
  i.segment = e.segment;
  i.s_m = e.s_m;
  i.sigma_s_m = e.sigma_s_m;
  i.v_mps = e.v_mps;
  if (e.segment != kNoSegment && e.segment < map_->segment_count()) {
    const Eigen::Vector2d p = map_->xy(e.segment, e.s_m);
    i.x_m = p.x();
    i.y_m = p.y();
  }
  i.counters = counters_;
  i.last_sample_t_s = last_t_s_;
  i.last_latency_s = last_latency_s_;
  i.idle_s = std::chrono::duration<double>(now - last_activity_).count();
  i.estimate_rate_hz = estimate_rate_hz_;
  i.trace.assign(trace_.begin(), trace_.end());
  return i;
}

EstimateMsg VehicleSession::on_sample(const SampleMsg& m, Clock::time_point now) {
  last_activity_ = now;
  counters_.samples++;
  EstimateMsg out;
  out.vehicle_id = id_;
  out.kind = EstimateKind::kAnswer;
  out.t_s = m.t_s;
  out.seq = m.seq;
  if (std::isfinite(m.t_s)) last_t_s_ = m.t_s;
  has_seq_ = true;
  last_seq_ = m.seq;

  auto reject = [&](RejectReason r) {
    counters_.rejected[static_cast<std::size_t>(r)]++;
    out.verdict = static_cast<std::uint8_t>(
        r == RejectReason::kTimeNotIncreasing ? SampleVerdict::kRejectedTime : SampleVerdict::kRejectedInput);
    fill_estimate(*map_, tracker_->estimate(), out);
    return out;
  };
  if (!std::isfinite(m.t_s)) return reject(RejectReason::kNonFiniteTime);
  if (!std::isfinite(m.pitch_deg)) return reject(RejectReason::kNonFinitePitch);
  if (m.has_roll && !std::isfinite(m.roll_deg)) return reject(RejectReason::kNonFiniteRoll);
  if (m.has_speed && !(std::isfinite(m.speed_mps) && m.speed_mps >= 0))
    return reject(RejectReason::kBadSpeed);

  const SampleVerdict v = tracker_->step(to_tracker_sample(m));
  switch (v) {
    case SampleVerdict::kAccepted:
      counters_.accepted++;
      break;
    case SampleVerdict::kGated:
      counters_.gated++;
      break;
    case SampleVerdict::kRejectedInput:
      return reject(RejectReason::kTrackerInput);
    case SampleVerdict::kRejectedTime:
      return reject(RejectReason::kTimeNotIncreasing);
  }
  out.verdict = static_cast<std::uint8_t>(v);
  fill_estimate(*map_, tracker_->estimate(), out);
  trace(m, out);
  return out;
}

SessionSnapshot VehicleSession::snapshot() const {
  SessionSnapshot s;
  s.open = open_;
  s.counters = counters_;
  s.has_seq = has_seq_;
  s.last_seq = last_seq_;
  s.last_sample_t_s = last_t_s_;
  s.estimate_rate_hz = estimate_rate_hz_;
  s.last_published_t_s = last_published_t_s_;
  s.tracker = tracker_->snapshot();
  return s;
}

Result<std::unique_ptr<VehicleSession>> VehicleSession::restore(const AttitudeMap& map, const SessionSnapshot& s) {
  if (!fits_bounds(s.open)) return Error{"vehicle id, profile name or route hint exceeds its bound"};
  if (!(s.estimate_rate_hz >= 0) || !std::isfinite(s.estimate_rate_hz))
    return Error{"estimate rate must be finite and >= 0"};
  if (std::isinf(s.last_sample_t_s)) return Error{"last sample time is infinite"};
  auto tracker = TerrainTracker::restore(map, s.tracker);
  if (!tracker) return Error{tracker.error()};
  std::unique_ptr<VehicleSession> v(new VehicleSession(map, s.open, std::move(tracker).value()));
  v->counters_ = s.counters;
  v->has_seq_ = s.has_seq;
  v->last_seq_ = s.last_seq;
  v->last_t_s_ = s.last_sample_t_s;
  v->estimate_rate_hz_ = s.estimate_rate_hz;
  v->last_published_t_s_ = s.last_published_t_s;
  return v;
}

}  // namespace terraloc::service
