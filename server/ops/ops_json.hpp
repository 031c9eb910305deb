// JSON documents of the operator API (/api/sessions, /api/map, /api/server):
// pure functions of snapshots, so they are unit-testable without a socket.
#pragma once

#include <string>
#include <vector>

#include "map/attitude_map.hpp"
#include "session/vehicle_session.hpp"

namespace terraloc::service {

/// Identity and figures of the running server for /api/server and `ctl server info`.
struct ServerInfo {
  std::string server_id, version, vendor, map;
  std::uint32_t domain = 0;
  std::size_t map_segments = 0;
  double map_length_m = 0.0, uptime_s = 0.0;
  std::size_t sessions = 0;
  bool ha_enabled = false, ha_active = true;  ///< hot standby: this server publishes
  std::string ha_role;
  std::int32_t ha_priority = 0;
  std::uint64_t ha_takeovers = 0;
  std::string state_db;             ///< state database path ("" when off)
  std::size_t sessions_restored = 0;
  std::size_t sessions_opened = 0;  ///< open messages (explicit or implicit) since start
};

/// One session; `with_trace` adds "pitch_trace" (the single-session endpoint).
std::string session_json(const SessionInfo& s, const std::string& server_id, bool with_trace);
/// {"server_id":..., "sessions":[...]} without traces.
std::string sessions_json(const std::vector<SessionInfo>& all, const std::string& server_id);
/// Segment polylines in local ENU metres plus the bounding box.
std::string map_json(const AttitudeMap& map);
std::string server_info_json(const ServerInfo& i);

}  // namespace terraloc::service
