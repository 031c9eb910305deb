// Implementation of one vehicle's session: tracker set-up and per-sample work.
#include "session/vehicle_session.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <functional>
#include <nlohmann/json.hpp>
#include <numeric>

#include "session/session_snapshot.hpp"
#include "track/sensor_model.hpp"

namespace terraloc::service {

Status InputPolicy::IsValid() const {
  auto fail = [](const std::string& m) { return Status(Error{m}); };
  if (!(max_abs_pitch_deg > 0 && max_abs_pitch_deg <= 90))
    return fail("input.max_abs_pitch_deg must be in (0, 90]");
  if (!(max_abs_roll_deg > 0 && max_abs_roll_deg <= 180))
    return fail("input.max_abs_roll_deg must be in (0, 180]");
  if (!(max_gap_s > 0) || !std::isfinite(max_gap_s)) return fail("input.max_gap_s must be finite and > 0");
  if (!(rate_limit_factor == 0 || (rate_limit_factor >= 1 && std::isfinite(rate_limit_factor))))
    return fail("input.rate_limit_factor must be 0 (off) or finite and >= 1");
  if (!(rate_burst_s > 0) || !std::isfinite(rate_burst_s))
    return fail("input.rate_burst_s must be finite and > 0");
  if (!(log_interval_s >= 0) || !std::isfinite(log_interval_s))
    return fail("input.log_interval_s must be finite and >= 0");
  return Status::Ok();
}

std::size_t SessionCounters::rejected_total() const {
  return std::accumulate(rejected.begin(), rejected.end(), std::size_t{0});
}

Status SessionDefaults::IsValid() const {
  if (sensor_profile.empty() || SensorCatalog::builtin().find(sensor_profile) == nullptr) {
    return Error{"default sensor profile '" + sensor_profile + "' is not in the catalog"};
  }
  if (!(rate_hz > 0) || !std::isfinite(rate_hz)) {
    return Error{"default rate_hz must be finite and > 0"};
  }
  // Each open derives the tracker's options from its own sensor; the
  // defaults' derivation is checked here, so a bad tracker key stops the
  // server at start rather than refusing every vehicle.
  if (const Status st = tracker.guard.IsValid(); !st) {
    return Error{"tracker.guard_particles / guard_calm_particles: " + st.error()};
  }
  ControlMsg probe;
  probe.sensor_profile = sensor_profile;
  probe.attitude_mode = attitude_mode == AttitudeMode::kStrapdown ? 1 : 0;
  probe.rate_hz = rate_hz;
  if (auto t = tracker_options_for_open(probe, SensorCatalog::builtin(), *this); !t) {
    return Error{"with the default sensor: " + t.error()};
  }
  return input.IsValid();
}

bool same_session_parameters(const ControlMsg& a, const ControlMsg& b) {
  auto same_hint = [](const std::optional<PositionHint>& x, const std::optional<PositionHint>& y) {
    if (x.has_value() != y.has_value()) return false;
    if (!x) return true;
    return x->segment == y->segment && x->s_m == y->s_m && x->sigma_s_m == y->sigma_s_m &&
           x->v_mps == y->v_mps && x->sigma_v_mps == y->sigma_v_mps;
  };
  return a.vehicle_id == b.vehicle_id && a.sensor_profile == b.sensor_profile && a.gyro_n == b.gyro_n &&
         a.gyro_b == b.gyro_b && a.gyro_tc == b.gyro_tc && a.attitude_mode == b.attitude_mode &&
         a.rate_hz == b.rate_hz && a.t0_s == b.t0_s && a.seed == b.seed && same_hint(a.hint, b.hint) &&
         a.route == b.route;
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
  if (const Status st = sensor.IsValid(); !st) return Error{"sensor: " + st.error()};
  if (!(open.rate_hz > 0) || !std::isfinite(open.rate_hz)) return Error{"rate_hz must be finite and > 0"};
  TrackerOptions t = tracker_options_for(sensor, open.rate_hz, defaults.tracker);
  if (const Status st = t.IsValid(); !st) return Error{"tracker: " + st.error()};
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

namespace {
/// A length for an error message: 1 decimal ("1234.5").
std::string fmt_m(double m) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.1f", m);
  return buf;
}

/// The tracker an open message starts (deterministic: a lazy session builds the same one later).
std::unique_ptr<TerrainTracker> tracker_at_open(const AttitudeMap& map, const ControlMsg& o,
                                                const TrackerOptions& topt) {
  auto tracker = std::make_unique<TerrainTracker>(map, topt);
  if (!o.route.empty()) tracker->set_route(std::vector<SegmentId>(o.route.begin(), o.route.end()));
  if (o.hint)
    tracker->start_known(o.hint->segment, o.hint->s_m, o.hint->sigma_s_m, o.hint->v_mps, o.hint->sigma_v_mps,
                         o.t0_s);
  else
    tracker->start_unknown(o.t0_s, o.seed);
  return tracker;
}
}  // namespace

Result<std::unique_ptr<VehicleSession>> VehicleSession::open(const AttitudeMap& map,
                                                             const SensorCatalog& catalog,
                                                             const SessionDefaults& defaults,
                                                             const ControlMsg& o, OpenRefusal* refusal,
                                                             bool lazy_tracker) {
  auto refuse = [&](OpenRefusal r, std::string why) -> Result<std::unique_ptr<VehicleSession>> {
    if (refusal) *refusal = r;
    return Error{std::move(why)};
  };
  if (!fits_bounds(o))
    return refuse(OpenRefusal::kOutOfBounds, "vehicle id, profile name or route hint exceeds its bound");
  if (!std::isfinite(o.t0_s)) return refuse(OpenRefusal::kBadStartTime, "t0_s must be finite");
  if (o.attitude_mode > 1)
    return refuse(OpenRefusal::kBadAttitudeMode, "attitude_mode must be 0 (direct) or 1 (strapdown)");
  if (!o.sensor_profile.empty() && catalog.find(o.sensor_profile) == nullptr)
    return refuse(OpenRefusal::kUnknownSensorProfile, "unknown sensor profile '" + o.sensor_profile + "'");
  if (!(o.rate_hz > 0) || !std::isfinite(o.rate_hz))
    return refuse(OpenRefusal::kBadRate, "rate_hz must be finite and > 0");
  auto topt = tracker_options_for_open(o, catalog, defaults);
  if (!topt)
    return refuse(topt.error().rfind("sensor:", 0) == 0 ? OpenRefusal::kBadSensorParameters
                                                        : OpenRefusal::kTrackerOptions,
                  topt.error());
  for (std::uint32_t seg : o.route)
    if (seg >= map.segment_count())
      return refuse(OpenRefusal::kBadRouteHint,
                    "route hint segment " + std::to_string(seg) + " is not in the map");
  if (o.hint) {
    const PositionHint& h = *o.hint;
    if (h.segment >= map.segment_count())
      return refuse(OpenRefusal::kBadPositionHint, "position hint segment is not in the map");
    if (auto bad = hint_value_problem(h)) return refuse(OpenRefusal::kBadPositionHint, "position hint: " + *bad);
    if (!(h.s_m <= map.segment(h.segment).length_m))
      return refuse(OpenRefusal::kBadPositionHint, "position hint s outside the segment");
  }
  auto tracker = tracker_at_open(map, o, *topt);
  std::string profile = o.sensor_profile.empty() ? std::string("custom") : o.sensor_profile;
  const TrackEstimate start = tracker->estimate();
  std::unique_ptr<VehicleSession> v(new VehicleSession(map, o, defaults.input, std::move(profile),
                                                       lazy_tracker ? nullptr : std::move(tracker)));
  if (lazy_tracker) {
    v->catalog_ = &catalog;
    v->defaults_ = &defaults;
    v->start_estimate_ = start;
  }
  return v;
}

TerrainTracker& VehicleSession::built_tracker() const {
  if (!tracker_) {
    // Validated at the open with the same catalog and defaults: cannot fail.
    auto topt = tracker_options_for_open(open_, *catalog_, *defaults_);
    tracker_ = tracker_at_open(*map_, open_, topt.value());
  }
  return *tracker_;
}

namespace {
constexpr int kStateVersion = 1;
}

std::vector<std::uint8_t> VehicleSession::export_state() const {
  // The full session snapshot (every hypothesis with its covariance, the
  // monitors, counters — the same bytes the state database keeps) when it
  // fits the hand-over message; else the compact best-fix document below.
  // Never with the guard's particles (28 B each, 1024 by default: far over
  // the limit); the receiver draws the guard anew around the best hypothesis.
  SessionSnapshot snap = snapshot(/*with_guard=*/false);
  std::vector<std::uint8_t> full = encode_session_snapshot(snap);
  if (full.size() <= kMaxStateBytes) return full;
  // The window match's pitch history (≈ 2 kB) makes a bank of several
  // hypotheses overflow: without it the bank usually fits; the receiver
  // refills the history within its 8 s window.
  snap.tracker.history_ready = false;
  snap.tracker.history = AttitudeHistory::State{};
  full = encode_session_snapshot(snap);
  if (full.size() <= kMaxStateBytes) return full;
  const TrackEstimate e = estimate();
  nlohmann::json j = {{"version", kStateVersion},
                      {"profile", open_.sensor_profile},
                      {"gyro", {open_.gyro_n, open_.gyro_b, open_.gyro_tc}},
                      {"mode", open_.attitude_mode},
                      {"rate_hz", open_.rate_hz},
                      {"seed", open_.seed},
                      {"route", open_.route},
                      {"t_s", std::isfinite(last_t_s_) ? last_t_s_ : e.t_s},
                      {"segment", e.segment},
                      {"s_m", e.s_m},
                      {"sigma_s_m", e.sigma_s_m},
                      {"v_mps", e.v_mps},
                      {"sigma_v_mps", e.sigma_v_mps},
                      {"samples", counters_.samples},
                      {"accepted", counters_.accepted},
                      {"gated", counters_.gated},
                      {"rejected", counters_.rejected},
                      {"estimate_rate_hz", estimate_rate_hz_}};
  if (has_seq_) j["last_seq"] = last_seq_;
  return nlohmann::json::to_cbor(j);
}

Result<std::unique_ptr<VehicleSession>> VehicleSession::import_state(const AttitudeMap& map,
                                                                     const SensorCatalog& catalog,
                                                                     const SessionDefaults& defaults,
                                                                     const std::string& vehicle_id,
                                                                     const std::vector<std::uint8_t>& state) {
  if (auto snap = decode_session_snapshot(state.data(), state.size()); snap.ok()) {
    if (snap->open.vehicle_id != vehicle_id)
      return Error{"session state is for vehicle '" + snap->open.vehicle_id + "', not '" + vehicle_id + "'"};
    return restore(map, *snap, defaults.input);
  }
  nlohmann::json j;
  try {
    j = nlohmann::json::from_cbor(state);
  } catch (const std::exception& e) {
    return Error{std::string("session state is not CBOR: ") + e.what()};
  }
  try {
    if (j.value("version", 0) != kStateVersion)
      return Error{"session state version " + std::to_string(j.value("version", 0)) + " is not " +
                   std::to_string(kStateVersion)};
    ControlMsg o;
    o.vehicle_id = vehicle_id;
    o.sensor_profile = j.at("profile").get<std::string>();
    const auto g = j.at("gyro").get<std::vector<double>>();
    if (g.size() != 3) return Error{"session state: gyro needs 3 values"};
    o.gyro_n = g[0];
    o.gyro_b = g[1];
    o.gyro_tc = g[2];
    o.attitude_mode = j.at("mode").get<std::uint8_t>();
    o.rate_hz = j.at("rate_hz").get<double>();
    o.seed = j.at("seed").get<std::uint64_t>();
    o.route = j.at("route").get<std::vector<std::uint32_t>>();
    o.t0_s = j.at("t_s").get<double>();
    const auto seg = j.at("segment").get<std::uint32_t>();
    if (seg < map.segment_count()) {
      PositionHint h;
      h.segment = seg;
      h.s_m = std::clamp(j.at("s_m").get<double>(), 0.0, map.segment(seg).length_m);
      h.sigma_s_m = std::max(j.at("sigma_s_m").get<double>(), 0.1);
      h.v_mps = std::max(j.at("v_mps").get<double>(), 0.0);
      h.sigma_v_mps = std::max(j.at("sigma_v_mps").get<double>(), 0.05);
      o.hint = h;
    }
    auto sess = open(map, catalog, defaults, o);
    if (!sess) return Error{"session state: " + sess.error()};
    VehicleSession& v = **sess;
    v.counters_.samples = j.at("samples").get<std::size_t>();
    v.counters_.accepted = j.at("accepted").get<std::size_t>();
    v.counters_.gated = j.at("gated").get<std::size_t>();
    const auto rej = j.at("rejected").get<std::vector<std::size_t>>();
    for (std::size_t i = 0; i < std::min(rej.size(), v.counters_.rejected.size()); ++i)
      v.counters_.rejected[i] = rej[i];
    v.estimate_rate_hz_ = j.at("estimate_rate_hz").get<double>();
    if (j.contains("last_seq")) {
      v.has_seq_ = true;
      v.last_seq_ = j.at("last_seq").get<std::uint64_t>();
    }
    v.last_t_s_ = o.t0_s;
    return sess;
  } catch (const nlohmann::json::exception& e) {
    return Error{std::string("session state: ") + e.what()};
  }
}

VehicleSession::VehicleSession(const AttitudeMap& map, const ControlMsg& open, InputPolicy policy,
                               std::string profile, std::unique_ptr<TerrainTracker> tracker)
    : map_(&map),
      open_(open),
      policy_(policy),
      id_(open.vehicle_id),
      tracker_(std::move(tracker)),
      profile_(std::move(profile)),
      last_activity_(Clock::now()),
      last_t_s_(NAN),
      tokens_(policy.rate_limit_factor * open.rate_hz * policy.rate_burst_s),
      tokens_at_(Clock::now()),
      reject_log_(static_cast<std::size_t>(RejectReason::kCount), policy.log_interval_s),
      last_published_t_s_(-INFINITY) {}

bool VehicleSession::take_token(Clock::time_point now) {
  if (policy_.rate_limit_factor <= 0) return true;
  const double limit_hz = policy_.rate_limit_factor * open_.rate_hz;
  const double depth = limit_hz * policy_.rate_burst_s;
  const double dt = std::chrono::duration<double>(now - tokens_at_).count();
  if (dt > 0) {
    tokens_ = std::min(depth, tokens_ + dt * limit_hz);
    tokens_at_ = now;
  }
  if (tokens_ < 1.0) return false;
  tokens_ -= 1.0;
  return true;
}

Status VehicleSession::reset_known(const PositionHint& h) {
  if (h.segment >= map_->segment_count())
    return Error{"segment " + std::to_string(h.segment) + " is not in the map"};
  if (auto bad = hint_value_problem(h)) return Error{std::move(*bad)};
  if (!(h.s_m <= map_->segment(h.segment).length_m))
    return Error{"s " + fmt_m(h.s_m) + " m beyond segment " + std::to_string(h.segment) + "'s length " +
                 fmt_m(map_->segment(h.segment).length_m) + " m"};
  const double t0 = std::isfinite(last_t_s_) ? last_t_s_ : estimate().t_s;
  built_tracker().start_known(h.segment, h.s_m, h.sigma_s_m, h.v_mps, h.sigma_v_mps, t0);
  return Status::Ok();
}

void VehicleSession::reinitialize(std::uint64_t seed) {
  const double t0 = std::isfinite(last_t_s_) ? last_t_s_ : estimate().t_s;
  built_tracker().start_unknown(t0, seed);
}

Status VehicleSession::set_estimate_rate(double hz) {
  if (!(hz >= 0) || !std::isfinite(hz)) return Error{"estimate rate must be finite and >= 0"};
  estimate_rate_hz_ = hz;
  return Status::Ok();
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
  if (trace_ && !trace_->empty() && m.t_s - trace_->back().t_s < 0.1 && m.t_s >= trace_->back().t_s) return;
  PitchTracePoint p;
  p.t_s = m.t_s;
  p.measured_deg = m.pitch_deg;
  p.map_deg = out.segment < map_->segment_count() ? map_->pitch(out.segment, out.s_m).value_deg : NAN;
  if (!trace_) trace_.emplace();  // not before the first sample: an idle session holds no trace
  trace_->push_back(p);
  while (trace_->size() > kTraceLength) trace_->pop_front();
}

SessionInfo VehicleSession::info(Clock::time_point now) const {
  SessionInfo i;
  i.vehicle_id = id_;
  i.sensor_profile = profile_;
  const TrackEstimate e = estimate();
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
  i.last_reject_reason = last_reject_;
  i.last_sample_t_s = last_t_s_;
  i.last_latency_s = last_latency_s_;
  i.idle_s = std::chrono::duration<double>(now - last_activity_).count();
  i.estimate_rate_hz = estimate_rate_hz_;
  if (trace_) i.trace.assign(trace_->begin(), trace_->end());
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
  out.region = region_;
  out.source = m.source;

  auto reject = [&](RejectReason r) {
    counters_.rejected[static_cast<std::size_t>(r)]++;
    last_reject_ = wire_code(r);
    out.reason = last_reject_;
    out.verdict =
        static_cast<std::uint8_t>(r == RejectReason::kTimeNotIncreasing || r == RejectReason::kDuplicateSeq
                                      ? SampleVerdict::kRejectedTime
                                      : SampleVerdict::kRejectedInput);
    fill_estimate(*map_, estimate(), out);
    return out;
  };
  // Order: sequence first, then flooding, then values. A sample already seen
  // (a writer's history delivered again after a restart) must not spend the
  // rate limit's tokens that the vehicle's new samples need; both checks cost
  // nothing, so a flood of duplicates is as cheap to refuse as any flood.
  if (has_seq_ && m.seq <= last_seq_) return reject(RejectReason::kDuplicateSeq);
  if (!take_token(m.received == Clock::time_point{} ? now : m.received))
    return reject(RejectReason::kRateExceeded);
  has_seq_ = true;
  last_seq_ = m.seq;
  if (!std::isfinite(m.t_s)) return reject(RejectReason::kNonFiniteTime);
  // A NaN pitch with a speed and no roll is an odometer reading (the vehicle
  // lost its attitude, not its odometer): the tracker dead-reckons on it.
  const bool odometer_only = std::isnan(m.pitch_deg) && m.has_speed && !m.has_roll;
  if (!std::isfinite(m.pitch_deg) && !odometer_only) return reject(RejectReason::kNonFinitePitch);
  if (m.has_roll && !std::isfinite(m.roll_deg)) return reject(RejectReason::kNonFiniteRoll);
  if (!odometer_only && std::abs(m.pitch_deg) > policy_.max_abs_pitch_deg)
    return reject(RejectReason::kPitchOutOfRange);
  if (m.has_roll && std::abs(m.roll_deg) > policy_.max_abs_roll_deg)
    return reject(RejectReason::kRollOutOfRange);
  if (m.has_speed && !(std::isfinite(m.speed_mps) && m.speed_mps >= 0))
    return reject(RejectReason::kBadSpeed);
  const double t_prev = std::isfinite(last_t_s_) ? last_t_s_ : open_.t0_s;
  if (!(m.t_s > t_prev)) return reject(RejectReason::kTimeNotIncreasing);

  // Gap policy: short gaps are predicted across by the tracker; past
  // max_gap_s the old state says nothing about the vehicle any more.
  const double gap = m.t_s - t_prev;
  if (std::isfinite(last_t_s_) && gap > policy_.max_gap_s) {
    counters_.gaps_reinitialized++;
    built_tracker().start_unknown(m.t_s - 1.0 / open_.rate_hz, open_.seed);
  } else if (std::isfinite(last_t_s_) && gap > 5.0 / open_.rate_hz) {
    counters_.gaps_bridged++;
  }

  const SampleVerdict v = built_tracker().step(to_tracker_sample(m));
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
  last_t_s_ = m.t_s;
  out.verdict = static_cast<std::uint8_t>(v);
  fill_estimate(*map_, tracker_->estimate(), out);
  trace(m, out);
  return out;
}

SessionSnapshot VehicleSession::snapshot(bool with_guard) const {
  SessionSnapshot s;
  s.open = open_;
  s.counters = counters_;
  s.has_seq = has_seq_;
  s.last_seq = last_seq_;
  s.last_sample_t_s = last_t_s_;
  s.estimate_rate_hz = estimate_rate_hz_;
  s.last_published_t_s = last_published_t_s_;
  // A lazy session's tracker as it would be now, built and dropped (a
  // checkpoint of an idle session does not keep one).
  if (tracker_) {
    s.tracker = tracker_->snapshot(with_guard);
  } else {
    auto topt = tracker_options_for_open(open_, *catalog_, *defaults_);
    s.tracker = tracker_at_open(*map_, open_, topt.value())->snapshot(with_guard);
  }
  return s;
}

Result<std::unique_ptr<VehicleSession>> VehicleSession::restore(const AttitudeMap& map, const SessionSnapshot& s,
                                                                const InputPolicy& policy) {
  if (!fits_bounds(s.open)) return Error{"vehicle id, profile name or route hint exceeds its bound"};
  if (!(s.estimate_rate_hz >= 0) || !std::isfinite(s.estimate_rate_hz))
    return Error{"estimate rate must be finite and >= 0"};
  if (std::isinf(s.last_sample_t_s)) return Error{"last sample time is infinite"};
  auto tracker = TerrainTracker::restore(map, s.tracker);
  if (!tracker) return Error{tracker.error()};
  std::string profile = s.open.sensor_profile.empty() ? std::string("custom") : s.open.sensor_profile;
  std::unique_ptr<VehicleSession> v(
      new VehicleSession(map, s.open, policy, std::move(profile), std::move(tracker).value()));
  v->counters_ = s.counters;
  v->has_seq_ = s.has_seq;
  v->last_seq_ = s.last_seq;
  v->last_t_s_ = s.last_sample_t_s;
  v->estimate_rate_hz_ = s.estimate_rate_hz;
  v->last_published_t_s_ = s.last_published_t_s;
  return v;
}

}  // namespace terraloc::service
