// The service's messages as plain C++ (no DDS): what a transport adapter
// produces from and turns into the IDL types of idl/terraloc.idl.
#pragma once

#include <cstddef>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

namespace terraloc::service {

inline constexpr std::size_t kMaxVehicleIdLength = 32;    ///< string<32> in the IDL
inline constexpr std::size_t kMaxProfileNameLength = 32;  ///< string<32> in the IDL
inline constexpr std::size_t kMaxRouteHint = 64;          ///< sequence<uint32, 64> in the IDL
inline constexpr std::uint32_t kNoSegmentId = 0xFFFFFFFFu;

/// One attitude sample of one vehicle (topic terraloc/attitude).
struct SampleMsg {
  std::string vehicle_id;
  double t_s = 0.0;
  std::uint64_t seq = 0;
  double roll_deg = 0.0, pitch_deg = 0.0, yaw_deg = 0.0;
  bool has_roll = false;
  double speed_mps = 0.0;
  bool has_speed = false;
  double roll_rate_dps = 0.0, pitch_rate_dps = 0.0, yaw_rate_dps = 0.0;
  bool has_rates = false;
};

enum class ControlKind : std::uint8_t { kOpen = 0, kClose = 1 };

/// Known start of a session: where the vehicle is, and how sure.
struct PositionHint {
  std::uint32_t segment = kNoSegmentId;
  double s_m = 0.0, sigma_s_m = 5.0;
  double v_mps = 0.0, sigma_v_mps = 2.0;
};

/// Open or close one vehicle's session (topic terraloc/session).
struct ControlMsg {
  std::string vehicle_id;
  ControlKind kind = ControlKind::kOpen;
  std::string sensor_profile;  ///< catalog name; empty: gyro_n/b/tc below
  double gyro_n = 0.0, gyro_b = 0.0, gyro_tc = 100.0;
  std::uint8_t attitude_mode = 0;  ///< 0 direct, 1 strapdown
  double rate_hz = 100.0;
  double t0_s = 0.0;
  std::uint64_t seed = 1;
  std::optional<PositionHint> hint;
  std::vector<std::uint32_t> route;  ///< empty: no route hint
};

/// What a PositionEstimate carries: an answer to a sample or a session event.
enum class EstimateKind : std::uint8_t {
  kAnswer = 0,
  kOpened = 1,
  kClosed = 2,
  kTimedOut = 3,
  kRefused = 4,
  kHandedOver = 5  ///< sharded: `region` now takes this vehicle's samples
};

inline constexpr std::uint32_t kNoRegionId = 0xFFFFFFFFu;

/// The server's answer (topic terraloc/estimate).
struct EstimateMsg {
  std::string vehicle_id;
  EstimateKind kind = EstimateKind::kAnswer;
  double t_s = 0.0;
  std::uint64_t seq = 0;
  std::uint8_t verdict = 0;  ///< SampleVerdict: 0 accepted, 1 gated, 2 rejected input, 3 rejected time
  std::uint32_t segment = kNoSegmentId;
  double s_m = 0.0, sigma_s_m = 0.0, v_mps = 0.0, sigma_v_mps = 0.0;
  double x_m = 0.0, y_m = 0.0, lat_deg = 0.0, lon_deg = 0.0;
  std::uint8_t status = 0;  ///< TrackStatus: 0 initializing, 1 tracking, 2 uncertain, 3 lost
  double nis = 0.0;
  std::uint32_t region = kNoRegionId;  ///< sharded: partition for this vehicle's samples
};

/// An operator command for one session (topic terraloc_command).
enum class CommandKind : std::uint8_t { kReset = 0, kReinitialize = 1, kClose = 2, kSetEstimateRate = 3 };

struct CommandMsg {
  std::uint64_t request_id = 0;  ///< echoed in the acknowledgement
  std::string vehicle_id;
  CommandKind kind = CommandKind::kReset;
  PositionHint hint;             ///< kReset
  std::uint64_t seed = 1;        ///< kReinitialize
  double rate_hz = 0.0;          ///< kSetEstimateRate (0: every sample)
};

/// The server's reply to one CommandMsg (topic terraloc_command_ack).
struct CommandAck {
  std::uint64_t request_id = 0;
  std::string vehicle_id;
  bool ok = false;
  std::string error;  ///< empty when ok; at most kMaxErrorLength characters
};
inline constexpr std::size_t kMaxErrorLength = 128;  ///< string<128> in the IDL

/// The server's view of one session (topic terraloc_session_status).
struct SessionStatusMsg {
  std::string vehicle_id, server_id, sensor_profile;
  bool open = true;
  std::uint8_t status = 0;
  std::uint32_t segment = kNoSegmentId;
  double s_m = 0.0, sigma_s_m = 0.0, v_mps = 0.0, x_m = 0.0, y_m = 0.0;
  std::uint64_t samples = 0, accepted = 0, gated = 0, rejected = 0;
  double last_sample_t_s = 0.0, estimate_latency_s = 0.0, estimate_rate_hz = 0.0;
};
inline constexpr std::size_t kMaxServerIdLength = 64;  ///< string<64> in the IDL

inline constexpr std::size_t kMaxStateBytes = 4096;  ///< sequence<octet, 4096> in the IDL
inline constexpr std::size_t kMaxOwnedRegions = 64;  ///< sequence<uint32, 64> in the IDL

/// A session moving between sharded servers (topic terraloc_handover).
struct HandOverMsg {
  std::string vehicle_id;
  std::uint32_t from_region = 0, to_region = 0;
  std::string from_server;
  std::uint64_t last_seq = 0;
  std::vector<std::uint8_t> state;
};

/// A sharded server's ownership record (topic terraloc_server).
struct ShardHeartbeatMsg {
  std::string server_id;
  std::uint32_t regions = 0;
  std::vector<std::uint32_t> owned;
  std::uint64_t beat = 0;
};

/// True when every string and sequence fits its IDL bound (check before writing).
inline bool fits_bounds(const SampleMsg& m) {
  return !m.vehicle_id.empty() && m.vehicle_id.size() <= kMaxVehicleIdLength;
}
inline bool fits_bounds(const ControlMsg& m) {
  return !m.vehicle_id.empty() && m.vehicle_id.size() <= kMaxVehicleIdLength &&
         m.sensor_profile.size() <= kMaxProfileNameLength && m.route.size() <= kMaxRouteHint;
}
inline bool fits_bounds(const EstimateMsg& m) {
  return !m.vehicle_id.empty() && m.vehicle_id.size() <= kMaxVehicleIdLength;
}

inline bool fits_bounds(const SessionStatusMsg& m) {
  return !m.vehicle_id.empty() && m.vehicle_id.size() <= kMaxVehicleIdLength &&
         m.server_id.size() <= kMaxServerIdLength && m.sensor_profile.size() <= kMaxProfileNameLength;
}
inline bool fits_bounds(const CommandMsg& m) {
  return !m.vehicle_id.empty() && m.vehicle_id.size() <= kMaxVehicleIdLength;
}
inline bool fits_bounds(const CommandAck& m) {
  return !m.vehicle_id.empty() && m.vehicle_id.size() <= kMaxVehicleIdLength && m.error.size() <= kMaxErrorLength;
}

inline bool fits_bounds(const HandOverMsg& m) {
  return !m.vehicle_id.empty() && m.vehicle_id.size() <= kMaxVehicleIdLength &&
         m.from_server.size() <= kMaxServerIdLength && m.state.size() <= kMaxStateBytes;
}
inline bool fits_bounds(const ShardHeartbeatMsg& m) {
  return !m.server_id.empty() && m.server_id.size() <= kMaxServerIdLength && m.owned.size() <= kMaxOwnedRegions;
}

}  // namespace terraloc::service
