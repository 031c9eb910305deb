// IDL (Fast DDS C++) <-> service message conversions, field by field.
#include "wire/fastdds_convert.hpp"

namespace terraloc::wire::fastdds {

void to_idl(const SampleMsg& m, ::terraloc::AttitudeSample& o) {
  o.vehicle_id(m.vehicle_id);
  o.t_s(m.t_s);
  o.seq(m.seq);
  o.roll_deg(m.roll_deg);
  o.pitch_deg(m.pitch_deg);
  o.yaw_deg(m.yaw_deg);
  o.has_roll(m.has_roll);
  o.speed_mps(m.speed_mps);
  o.has_speed(m.has_speed);
  o.roll_rate_dps(m.roll_rate_dps);
  o.pitch_rate_dps(m.pitch_rate_dps);
  o.yaw_rate_dps(m.yaw_rate_dps);
  o.has_rates(m.has_rates);
}

void to_idl(const EstimateMsg& m, ::terraloc::PositionEstimate& o) {
  o.vehicle_id(m.vehicle_id);
  o.kind(static_cast<uint8_t>(m.kind));
  o.t_s(m.t_s);
  o.seq(m.seq);
  o.verdict(m.verdict);
  o.segment(m.segment);
  o.s_m(m.s_m);
  o.sigma_s_m(m.sigma_s_m);
  o.v_mps(m.v_mps);
  o.sigma_v_mps(m.sigma_v_mps);
  o.x_m(m.x_m);
  o.y_m(m.y_m);
  o.lat_deg(m.lat_deg);
  o.lon_deg(m.lon_deg);
  o.status(m.status);
  o.nis(m.nis);
  o.reason(m.reason);
  o.region(m.region);
}

void to_idl(const ControlMsg& m, ::terraloc::SessionControl& o) {
  o.vehicle_id(m.vehicle_id);
  o.kind(static_cast<uint8_t>(m.kind));
  o.sensor_profile(m.sensor_profile);
  o.gyro_n(m.gyro_n);
  o.gyro_b(m.gyro_b);
  o.gyro_tc(m.gyro_tc);
  o.attitude_mode(m.attitude_mode);
  o.rate_hz(m.rate_hz);
  o.t0_s(m.t0_s);
  o.seed(m.seed);
  o.has_position_hint(m.hint.has_value());
  const PositionHint h = m.hint.value_or(PositionHint{0, 0, 0, 0, 0});
  o.hint_segment(h.segment);
  o.hint_s_m(h.s_m);
  o.hint_sigma_s_m(h.sigma_s_m);
  o.hint_v_mps(h.v_mps);
  o.hint_sigma_v_mps(h.sigma_v_mps);
  o.route_hint(m.route);
}

SampleMsg from_idl(const ::terraloc::AttitudeSample& s) {
  SampleMsg m;
  m.vehicle_id = s.vehicle_id().to_string();
  m.t_s = s.t_s();
  m.seq = s.seq();
  m.roll_deg = s.roll_deg();
  m.pitch_deg = s.pitch_deg();
  m.yaw_deg = s.yaw_deg();
  m.has_roll = s.has_roll();
  m.speed_mps = s.speed_mps();
  m.has_speed = s.has_speed();
  m.roll_rate_dps = s.roll_rate_dps();
  m.pitch_rate_dps = s.pitch_rate_dps();
  m.yaw_rate_dps = s.yaw_rate_dps();
  m.has_rates = s.has_rates();
  return m;
}

EstimateMsg from_idl(const ::terraloc::PositionEstimate& s) {
  EstimateMsg m;
  m.vehicle_id = s.vehicle_id().to_string();
  m.kind = static_cast<EstimateKind>(s.kind());
  m.t_s = s.t_s();
  m.seq = s.seq();
  m.verdict = s.verdict();
  m.segment = s.segment();
  m.s_m = s.s_m();
  m.sigma_s_m = s.sigma_s_m();
  m.v_mps = s.v_mps();
  m.sigma_v_mps = s.sigma_v_mps();
  m.x_m = s.x_m();
  m.y_m = s.y_m();
  m.lat_deg = s.lat_deg();
  m.lon_deg = s.lon_deg();
  m.status = s.status();
  m.nis = s.nis();
  m.reason = s.reason();
  m.region = s.region();
  return m;
}

ControlMsg from_idl(const ::terraloc::SessionControl& s) {
  ControlMsg m;
  m.vehicle_id = s.vehicle_id().to_string();
  m.kind = static_cast<ControlKind>(s.kind());
  m.sensor_profile = s.sensor_profile().to_string();
  m.gyro_n = s.gyro_n();
  m.gyro_b = s.gyro_b();
  m.gyro_tc = s.gyro_tc();
  m.attitude_mode = s.attitude_mode();
  m.rate_hz = s.rate_hz();
  m.t0_s = s.t0_s();
  m.seed = s.seed();
  if (s.has_position_hint())
    m.hint = PositionHint{s.hint_segment(), s.hint_s_m(), s.hint_sigma_s_m(), s.hint_v_mps(),
                          s.hint_sigma_v_mps()};
  m.route = s.route_hint();
  return m;
}

void to_idl(const SessionStatusMsg& m, ::terraloc::SessionStatus& o) {
  o.vehicle_id(m.vehicle_id);
  o.server_id(m.server_id);
  o.sensor_profile(m.sensor_profile);
  o.open(m.open);
  o.status(m.status);
  o.segment(m.segment);
  o.s_m(m.s_m);
  o.sigma_s_m(m.sigma_s_m);
  o.v_mps(m.v_mps);
  o.x_m(m.x_m);
  o.y_m(m.y_m);
  o.samples(m.samples);
  o.accepted(m.accepted);
  o.gated(m.gated);
  o.rejected(m.rejected);
  o.last_sample_t_s(m.last_sample_t_s);
  o.estimate_latency_s(m.estimate_latency_s);
  o.estimate_rate_hz(m.estimate_rate_hz);
  o.last_reject_reason(m.last_reject_reason);
  o.rejected_by_reason(std::vector<uint64_t>(m.rejected_by_reason.begin(), m.rejected_by_reason.end()));
  o.gaps_bridged(m.gaps_bridged);
  o.gaps_reinitialized(m.gaps_reinitialized);
}

void to_idl(const CommandMsg& m, ::terraloc::SessionCommand& o) {
  o.vehicle_id(m.vehicle_id);
  o.request_id(m.request_id);
  o.kind(static_cast<uint8_t>(m.kind));
  o.hint_segment(m.hint.segment);
  o.hint_s_m(m.hint.s_m);
  o.hint_sigma_s_m(m.hint.sigma_s_m);
  o.hint_v_mps(m.hint.v_mps);
  o.hint_sigma_v_mps(m.hint.sigma_v_mps);
  o.seed(m.seed);
  o.rate_hz(m.rate_hz);
}

void to_idl(const CommandAck& m, ::terraloc::CommandAck& o) {
  o.vehicle_id(m.vehicle_id);
  o.request_id(m.request_id);
  o.ok(m.ok);
  o.error(m.error);
}

SessionStatusMsg from_idl(const ::terraloc::SessionStatus& s) {
  SessionStatusMsg m;
  m.vehicle_id = s.vehicle_id().to_string();
  m.server_id = s.server_id().to_string();
  m.sensor_profile = s.sensor_profile().to_string();
  m.open = s.open();
  m.status = s.status();
  m.segment = s.segment();
  m.s_m = s.s_m();
  m.sigma_s_m = s.sigma_s_m();
  m.v_mps = s.v_mps();
  m.x_m = s.x_m();
  m.y_m = s.y_m();
  m.samples = s.samples();
  m.accepted = s.accepted();
  m.gated = s.gated();
  m.rejected = s.rejected();
  m.last_sample_t_s = s.last_sample_t_s();
  m.estimate_latency_s = s.estimate_latency_s();
  m.estimate_rate_hz = s.estimate_rate_hz();
  m.last_reject_reason = s.last_reject_reason();
  m.rejected_by_reason.assign(s.rejected_by_reason().begin(), s.rejected_by_reason().end());
  m.gaps_bridged = s.gaps_bridged();
  m.gaps_reinitialized = s.gaps_reinitialized();
  return m;
}

CommandMsg from_idl(const ::terraloc::SessionCommand& s) {
  CommandMsg m;
  m.vehicle_id = s.vehicle_id().to_string();
  m.request_id = s.request_id();
  m.kind = static_cast<CommandKind>(s.kind());
  m.hint =
      PositionHint{s.hint_segment(), s.hint_s_m(), s.hint_sigma_s_m(), s.hint_v_mps(), s.hint_sigma_v_mps()};
  m.seed = s.seed();
  m.rate_hz = s.rate_hz();
  return m;
}

CommandAck from_idl(const ::terraloc::CommandAck& s) {
  return CommandAck{s.request_id(), s.vehicle_id().to_string(), s.ok(), s.error().to_string()};
}

void to_idl(const HeartbeatMsg& m, ::terraloc::ServerHeartbeat& o) {
  o.server_id(m.server_id);
  o.priority(m.priority);
  o.active(m.active);
  o.seq(m.seq);
  o.sessions(m.sessions);
  o.stopping(m.stopping);
}

HeartbeatMsg from_idl(const ::terraloc::ServerHeartbeat& s) {
  return HeartbeatMsg{s.server_id().to_string(), s.priority(), s.active(), s.seq(), s.sessions(), s.stopping()};
}

void to_idl(const HandOverMsg& m, ::terraloc::SessionHandOver& o) {
  o.vehicle_id(m.vehicle_id);
  o.from_region(m.from_region);
  o.to_region(m.to_region);
  o.from_server(m.from_server);
  o.last_seq(m.last_seq);
  o.state(m.state);
}

void to_idl(const ShardHeartbeatMsg& m, ::terraloc::ShardHeartbeat& o) {
  o.server_id(m.server_id);
  o.regions(m.regions);
  o.owned(m.owned);
  o.beat(m.beat);
}

HandOverMsg from_idl(const ::terraloc::SessionHandOver& s) {
  HandOverMsg m;
  m.vehicle_id = s.vehicle_id();
  m.from_region = s.from_region();
  m.to_region = s.to_region();
  m.from_server = s.from_server();
  m.last_seq = s.last_seq();
  m.state = s.state();
  return m;
}

ShardHeartbeatMsg from_idl(const ::terraloc::ShardHeartbeat& s) {
  ShardHeartbeatMsg m;
  m.server_id = s.server_id();
  m.regions = s.regions();
  m.owned = s.owned();
  m.beat = s.beat();
  return m;
}

}  // namespace terraloc::wire::fastdds

namespace terraloc::wire::fastdds {

BatchHeader header(const ::terraloc::AttitudeBatch& b) {
  return {b.source_id().to_string(), b.batch_seq(), b.samples().size()};
}
BatchHeader header(const ::terraloc::EstimateBatch& b) {
  return {b.source_id().to_string(), b.batch_seq(), b.estimates().size()};
}
void append(const ::terraloc::AttitudeBatch& b, std::vector<SampleMsg>& out) {
  for (const auto& s : b.samples()) out.push_back(from_idl(s));
}
void append(const ::terraloc::EstimateBatch& b, std::vector<EstimateMsg>& out) {
  for (const auto& e : b.estimates()) out.push_back(from_idl(e));
}

}  // namespace terraloc::wire::fastdds
