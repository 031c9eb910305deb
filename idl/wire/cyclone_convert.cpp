// IDL (Cyclone C) <-> service message conversions, field by field.
#include "wire/cyclone_convert.hpp"

#include <cstring>

namespace terraloc::wire::cyclone {
namespace {

template <std::size_t N>
void copy_bounded(const std::string& s, char (&dst)[N]) {
  const std::size_t n = s.size() < N - 1 ? s.size() : N - 1;
  std::memcpy(dst, s.data(), n);
  dst[n] = '\0';
}

template <std::size_t N>
std::string from_bounded(const char (&src)[N]) {
  return std::string(src, strnlen(src, N));
}

}  // namespace

void to_idl(const SampleMsg& m, terraloc_AttitudeSample& o) {
  std::memset(&o, 0, sizeof o);
  copy_bounded(m.vehicle_id, o.vehicle_id);
  o.t_s = m.t_s;
  o.seq = m.seq;
  o.roll_deg = m.roll_deg;
  o.pitch_deg = m.pitch_deg;
  o.yaw_deg = m.yaw_deg;
  o.has_roll = m.has_roll;
  o.speed_mps = m.speed_mps;
  o.has_speed = m.has_speed;
  o.roll_rate_dps = m.roll_rate_dps;
  o.pitch_rate_dps = m.pitch_rate_dps;
  o.yaw_rate_dps = m.yaw_rate_dps;
  o.has_rates = m.has_rates;
}

void to_idl(const EstimateMsg& m, terraloc_PositionEstimate& o) {
  std::memset(&o, 0, sizeof o);
  copy_bounded(m.vehicle_id, o.vehicle_id);
  o.kind = static_cast<uint8_t>(m.kind);
  o.t_s = m.t_s;
  o.seq = m.seq;
  o.verdict = m.verdict;
  o.segment = m.segment;
  o.s_m = m.s_m;
  o.sigma_s_m = m.sigma_s_m;
  o.v_mps = m.v_mps;
  o.sigma_v_mps = m.sigma_v_mps;
  o.x_m = m.x_m;
  o.y_m = m.y_m;
  o.lat_deg = m.lat_deg;
  o.lon_deg = m.lon_deg;
  o.status = m.status;
  o.nis = m.nis;
  o.reason = m.reason;
  o.region = m.region;
}

void to_idl(const ControlMsg& m, terraloc_SessionControl& o) {
  std::memset(&o, 0, sizeof o);
  copy_bounded(m.vehicle_id, o.vehicle_id);
  o.kind = static_cast<uint8_t>(m.kind);
  copy_bounded(m.sensor_profile, o.sensor_profile);
  o.gyro_n = m.gyro_n;
  o.gyro_b = m.gyro_b;
  o.gyro_tc = m.gyro_tc;
  o.attitude_mode = m.attitude_mode;
  o.rate_hz = m.rate_hz;
  o.t0_s = m.t0_s;
  o.seed = m.seed;
  o.has_position_hint = m.hint.has_value();
  if (m.hint) {
    o.hint_segment = m.hint->segment;
    o.hint_s_m = m.hint->s_m;
    o.hint_sigma_s_m = m.hint->sigma_s_m;
    o.hint_v_mps = m.hint->v_mps;
    o.hint_sigma_v_mps = m.hint->sigma_v_mps;
  }
  o.route_hint._length = o.route_hint._maximum = static_cast<uint32_t>(m.route.size());
  o.route_hint._buffer = const_cast<uint32_t*>(m.route.data());  // borrowed, never freed by us
  o.route_hint._release = false;
}

SampleMsg from_idl(const terraloc_AttitudeSample& s) {
  SampleMsg m;
  m.vehicle_id = from_bounded(s.vehicle_id);
  m.t_s = s.t_s;
  m.seq = s.seq;
  m.roll_deg = s.roll_deg;
  m.pitch_deg = s.pitch_deg;
  m.yaw_deg = s.yaw_deg;
  m.has_roll = s.has_roll;
  m.speed_mps = s.speed_mps;
  m.has_speed = s.has_speed;
  m.roll_rate_dps = s.roll_rate_dps;
  m.pitch_rate_dps = s.pitch_rate_dps;
  m.yaw_rate_dps = s.yaw_rate_dps;
  m.has_rates = s.has_rates;
  return m;
}

EstimateMsg from_idl(const terraloc_PositionEstimate& s) {
  EstimateMsg m;
  m.vehicle_id = from_bounded(s.vehicle_id);
  m.kind = static_cast<EstimateKind>(s.kind);
  m.t_s = s.t_s;
  m.seq = s.seq;
  m.verdict = s.verdict;
  m.segment = s.segment;
  m.s_m = s.s_m;
  m.sigma_s_m = s.sigma_s_m;
  m.v_mps = s.v_mps;
  m.sigma_v_mps = s.sigma_v_mps;
  m.x_m = s.x_m;
  m.y_m = s.y_m;
  m.lat_deg = s.lat_deg;
  m.lon_deg = s.lon_deg;
  m.status = s.status;
  m.nis = s.nis;
  m.reason = s.reason;
  m.region = s.region;
  return m;
}

ControlMsg from_idl(const terraloc_SessionControl& s) {
  ControlMsg m;
  m.vehicle_id = from_bounded(s.vehicle_id);
  m.kind = static_cast<ControlKind>(s.kind);
  m.sensor_profile = from_bounded(s.sensor_profile);
  m.gyro_n = s.gyro_n;
  m.gyro_b = s.gyro_b;
  m.gyro_tc = s.gyro_tc;
  m.attitude_mode = s.attitude_mode;
  m.rate_hz = s.rate_hz;
  m.t0_s = s.t0_s;
  m.seed = s.seed;
  if (s.has_position_hint)
    m.hint = PositionHint{s.hint_segment, s.hint_s_m, s.hint_sigma_s_m, s.hint_v_mps, s.hint_sigma_v_mps};
  if (s.route_hint._buffer != nullptr)
    m.route.assign(s.route_hint._buffer, s.route_hint._buffer + s.route_hint._length);
  return m;
}

void to_idl(const SessionStatusMsg& m, terraloc_SessionStatus& o) {
  std::memset(&o, 0, sizeof o);
  copy_bounded(m.vehicle_id, o.vehicle_id);
  copy_bounded(m.server_id, o.server_id);
  copy_bounded(m.sensor_profile, o.sensor_profile);
  o.open = m.open;
  o.status = m.status;
  o.segment = m.segment;
  o.s_m = m.s_m;
  o.sigma_s_m = m.sigma_s_m;
  o.v_mps = m.v_mps;
  o.x_m = m.x_m;
  o.y_m = m.y_m;
  o.samples = m.samples;
  o.accepted = m.accepted;
  o.gated = m.gated;
  o.rejected = m.rejected;
  o.last_sample_t_s = m.last_sample_t_s;
  o.estimate_latency_s = m.estimate_latency_s;
  o.estimate_rate_hz = m.estimate_rate_hz;
  o.last_reject_reason = m.last_reject_reason;
  o.rejected_by_reason._length = o.rejected_by_reason._maximum =
      static_cast<uint32_t>(m.rejected_by_reason.size());
  o.rejected_by_reason._buffer = const_cast<uint64_t*>(m.rejected_by_reason.data());  // borrowed
  o.rejected_by_reason._release = false;
  o.gaps_bridged = m.gaps_bridged;
  o.gaps_reinitialized = m.gaps_reinitialized;
}

void to_idl(const CommandMsg& m, terraloc_SessionCommand& o) {
  std::memset(&o, 0, sizeof o);
  copy_bounded(m.vehicle_id, o.vehicle_id);
  o.request_id = m.request_id;
  o.kind = static_cast<uint8_t>(m.kind);
  o.hint_segment = m.hint.segment;
  o.hint_s_m = m.hint.s_m;
  o.hint_sigma_s_m = m.hint.sigma_s_m;
  o.hint_v_mps = m.hint.v_mps;
  o.hint_sigma_v_mps = m.hint.sigma_v_mps;
  o.seed = m.seed;
  o.rate_hz = m.rate_hz;
}

void to_idl(const CommandAck& m, terraloc_CommandAck& o) {
  std::memset(&o, 0, sizeof o);
  copy_bounded(m.vehicle_id, o.vehicle_id);
  o.request_id = m.request_id;
  o.ok = m.ok;
  copy_bounded(m.error, o.error);
}

SessionStatusMsg from_idl(const terraloc_SessionStatus& s) {
  SessionStatusMsg m;
  m.vehicle_id = from_bounded(s.vehicle_id);
  m.server_id = from_bounded(s.server_id);
  m.sensor_profile = from_bounded(s.sensor_profile);
  m.open = s.open;
  m.status = s.status;
  m.segment = s.segment;
  m.s_m = s.s_m;
  m.sigma_s_m = s.sigma_s_m;
  m.v_mps = s.v_mps;
  m.x_m = s.x_m;
  m.y_m = s.y_m;
  m.samples = s.samples;
  m.accepted = s.accepted;
  m.gated = s.gated;
  m.rejected = s.rejected;
  m.last_sample_t_s = s.last_sample_t_s;
  m.estimate_latency_s = s.estimate_latency_s;
  m.estimate_rate_hz = s.estimate_rate_hz;
  m.last_reject_reason = s.last_reject_reason;
  if (s.rejected_by_reason._buffer != nullptr)
    m.rejected_by_reason.assign(s.rejected_by_reason._buffer,
                                s.rejected_by_reason._buffer + s.rejected_by_reason._length);
  m.gaps_bridged = s.gaps_bridged;
  m.gaps_reinitialized = s.gaps_reinitialized;
  return m;
}

CommandMsg from_idl(const terraloc_SessionCommand& s) {
  CommandMsg m;
  m.vehicle_id = from_bounded(s.vehicle_id);
  m.request_id = s.request_id;
  m.kind = static_cast<CommandKind>(s.kind);
  m.hint = PositionHint{s.hint_segment, s.hint_s_m, s.hint_sigma_s_m, s.hint_v_mps, s.hint_sigma_v_mps};
  m.seed = s.seed;
  m.rate_hz = s.rate_hz;
  return m;
}

CommandAck from_idl(const terraloc_CommandAck& s) {
  return CommandAck{s.request_id, from_bounded(s.vehicle_id), s.ok, from_bounded(s.error)};
}

void to_idl(const HeartbeatMsg& m, terraloc_ServerHeartbeat& o) {
  std::memset(&o, 0, sizeof o);
  copy_bounded(m.server_id, o.server_id);
  o.priority = m.priority;
  o.active = m.active;
  o.seq = m.seq;
  o.sessions = m.sessions;
  o.stopping = m.stopping;
}

HeartbeatMsg from_idl(const terraloc_ServerHeartbeat& s) {
  return HeartbeatMsg{from_bounded(s.server_id), s.priority, s.active, s.seq, s.sessions, s.stopping};
}

void to_idl(const HandOverMsg& m, terraloc_SessionHandOver& o) {
  std::memset(&o, 0, sizeof o);
  copy_bounded(m.vehicle_id, o.vehicle_id);
  o.from_region = m.from_region;
  o.to_region = m.to_region;
  copy_bounded(m.from_server, o.from_server);
  o.last_seq = m.last_seq;
  o.state._length = o.state._maximum = static_cast<uint32_t>(m.state.size());
  o.state._buffer = const_cast<uint8_t*>(m.state.data());  // borrowed, never freed by us
  o.state._release = false;
}

void to_idl(const ShardHeartbeatMsg& m, terraloc_ShardHeartbeat& o) {
  std::memset(&o, 0, sizeof o);
  copy_bounded(m.server_id, o.server_id);
  o.regions = m.regions;
  o.owned._length = o.owned._maximum = static_cast<uint32_t>(m.owned.size());
  o.owned._buffer = const_cast<uint32_t*>(m.owned.data());  // borrowed
  o.owned._release = false;
  o.beat = m.beat;
}

HandOverMsg from_idl(const terraloc_SessionHandOver& s) {
  HandOverMsg m;
  m.vehicle_id = from_bounded(s.vehicle_id);
  m.from_region = s.from_region;
  m.to_region = s.to_region;
  m.from_server = from_bounded(s.from_server);
  m.last_seq = s.last_seq;
  if (s.state._buffer != nullptr) m.state.assign(s.state._buffer, s.state._buffer + s.state._length);
  return m;
}

ShardHeartbeatMsg from_idl(const terraloc_ShardHeartbeat& s) {
  ShardHeartbeatMsg m;
  m.server_id = from_bounded(s.server_id);
  m.regions = s.regions;
  if (s.owned._buffer != nullptr) m.owned.assign(s.owned._buffer, s.owned._buffer + s.owned._length);
  m.beat = s.beat;
  return m;
}

}  // namespace terraloc::wire::cyclone

namespace terraloc::wire::cyclone {

BatchHeader header(const terraloc_AttitudeBatch& b) {
  return {from_bounded(b.source_id), b.batch_seq, b.samples._length};
}
BatchHeader header(const terraloc_EstimateBatch& b) {
  return {from_bounded(b.source_id), b.batch_seq, b.estimates._length};
}
void append(const terraloc_AttitudeBatch& b, std::vector<SampleMsg>& out) {
  for (uint32_t k = 0; k < b.samples._length; ++k) out.push_back(from_idl(b.samples._buffer[k]));
}
void append(const terraloc_EstimateBatch& b, std::vector<EstimateMsg>& out) {
  for (uint32_t k = 0; k < b.estimates._length; ++k) out.push_back(from_idl(b.estimates._buffer[k]));
}

}  // namespace terraloc::wire::cyclone
