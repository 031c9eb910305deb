// The service's messages as plain C++ (no DDS): what a transport adapter
// produces from and turns into the IDL types of idl/terraloc.idl.
#pragma once

#include <array>
#include <chrono>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace terraloc::wire {

inline constexpr std::size_t kMaxVehicleIdLength = 32;    ///< string<32> in the IDL
inline constexpr std::size_t kMaxProfileNameLength = 32;  ///< string<32> in the IDL
inline constexpr std::size_t kMaxRouteHint = 64;          ///< sequence<uint32, 64> in the IDL
inline constexpr std::uint32_t kNoSegmentId = 0xFFFFFFFFu;
inline constexpr std::size_t kMaxSourceIdLength = 64;   ///< AttitudeBatch.source_id: string<64>
inline constexpr std::size_t kMaxBatchSamples = 1024;   ///< sequence<..., 1024> of the batch types
/// Samples per batch a writer sends at most (a fuller one is split): 256
/// answers serialize to ~38 kB, one UDP datagram for Fast DDS. Full 1024-answer
/// batches (~150 kB, fragmented) from a Fast DDS server were lost at a Cyclone
/// client at a hot-standby takeover (docs/PERFORMANCE.md, "Fifth session").
inline constexpr std::size_t kBatchWriteSamples = 256;
/// SampleMsg/EstimateMsg::source of the per-vehicle topics (no batch).
inline constexpr std::uint32_t kNoBatchSource = 0;

/// Why a sample was not given to the tracker (or the tracker refused it).
/// On the wire (PositionEstimate.reason, SessionStatus) the code is index + 1;
/// 0 means "not rejected". Append only: the codes are part of the wire format.
enum class RejectReason : std::size_t {
  kNonFinitePitch,
  kNonFiniteRoll,
  kBadSpeed,  ///< speed NaN/Inf or negative (when has_speed)
  kNonFiniteTime,
  kTimeNotIncreasing,  ///< t_s <= the last tracked sample's (backwards or repeated)
  kTrackerInput,       ///< the tracker's kRejectedInput
  kPitchOutOfRange,    ///< |pitch| > InputPolicy::max_abs_pitch_deg
  kRollOutOfRange,     ///< |roll| > InputPolicy::max_abs_roll_deg
  kDuplicateSeq,       ///< seq <= the previous sample's seq
  kRateExceeded,       ///< arrivals above rate_limit_factor x the declared rate_hz
  kCount
};
/// The wire code of `r` (index + 1; 0 = none).
inline std::uint8_t wire_code(RejectReason r) {
  return static_cast<std::uint8_t>(static_cast<std::size_t>(r) + 1);
}

/// Why an open message was refused (PositionEstimate kind 4, `reason` = index + 1).
enum class OpenRefusal : std::size_t {
  kUnknownSensorProfile,
  kBadSensorParameters,  ///< gyro N/B/Tc invalid
  kBadAttitudeMode,
  kBadRate,       ///< rate_hz not finite or <= 0
  kBadStartTime,  ///< t0_s not finite
  kBadPositionHint,
  kBadRouteHint,
  kOutOfBounds,     ///< id, profile name or route longer than the IDL allows
  kAlreadyOpen,     ///< the vehicle has an open session with other parameters
  kTrackerOptions,  ///< the derived tracker options are invalid
  kBadKind,         ///< SessionControl.kind neither 0 (open) nor 1 (close)
  kSessionLimit,    ///< the server holds sessions.max_sessions sessions already
  kCount
};
inline std::uint8_t wire_code(OpenRefusal r) {
  return static_cast<std::uint8_t>(static_cast<std::size_t>(r) + 1);
}

inline constexpr std::array<std::string_view, static_cast<std::size_t>(RejectReason::kCount)>
    kRejectReasonNames = {"non_finite_pitch",    "non_finite_roll", "bad_speed",          "non_finite_time",
                          "time_not_increasing", "tracker_input",   "pitch_out_of_range", "roll_out_of_range",
                          "duplicate_seq",       "rate_exceeded"};
inline constexpr std::array<std::string_view, static_cast<std::size_t>(OpenRefusal::kCount)>
    kOpenRefusalNames = {
        "unknown_sensor_profile", "bad_sensor_parameters", "bad_attitude_mode", "bad_rate",
        "bad_start_time",         "bad_position_hint",     "bad_route_hint",    "out_of_bounds",
        "already_open",           "tracker_options",       "bad_kind",          "session_limit"};
inline std::string_view to_string(RejectReason r) {
  const auto i = static_cast<std::size_t>(r);
  return i < kRejectReasonNames.size() ? kRejectReasonNames[i] : "?";
}
inline std::string_view to_string(OpenRefusal r) {
  const auto i = static_cast<std::size_t>(r);
  return i < kOpenRefusalNames.size() ? kOpenRefusalNames[i] : "?";
}
/// Name of a RejectReason wire code ("" for 0, "?" for an unknown code).
inline std::string_view reject_reason_name(std::uint8_t code) {
  return code == 0 ? std::string_view{} : to_string(static_cast<RejectReason>(code - 1));
}
/// Name of an OpenRefusal wire code ("" for 0, "?" for an unknown code).
inline std::string_view open_refusal_name(std::uint8_t code) {
  return code == 0 ? std::string_view{} : to_string(static_cast<OpenRefusal>(code - 1));
}

/// No region (unsharded, or not known).
inline constexpr std::uint32_t kNoRegionId = 0xFFFFFFFFu;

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
  /// When the server queued it (SessionManager::submit; not on the wire). The
  /// rate limit counts arrivals, so a backlog after a worker stall is no burst.
  std::chrono::steady_clock::time_point received{};
  /// Not on the wire: the fleet batch source it came in (the server
  /// transport's index of AttitudeBatch.source_id), kNoBatchSource for the
  /// per-vehicle topic. Copied into its answer, which goes back the same way.
  std::uint32_t source = kNoBatchSource;
  /// Not on the wire: the region partition it came in (sharded server; kNoRegionId otherwise).
  std::uint32_t region = kNoRegionId;
};

/// Other values arrive from the wire as they are and are refused (OpenRefusal::kBadKind).
enum class ControlKind : std::uint8_t { kOpen = 0, kClose = 1 };

/// Known start of a session: where the vehicle is, and how sure.
struct PositionHint {
  std::uint32_t segment = kNoSegmentId;
  double s_m = 0.0, sigma_s_m = 5.0;
  double v_mps = 0.0, sigma_v_mps = 2.0;
};

/// Physical bounds of a position hint (open hint, reset command): a road
/// vehicle's speed is at most 100 m/s (360 km/h); a speed uncertainty beyond
/// that or a position uncertainty beyond 10 km tells the tracker nothing.
inline constexpr double kMaxHintSpeedMps = 100.0;
inline constexpr double kMaxHintSigmaSM = 10000.0;
inline constexpr double kMaxHintSigmaVMps = 100.0;

/// Why a hint's values are not physical (nullopt when they are). Map-free:
/// the segment and s within its length are checked by whoever has the map.
inline std::optional<std::string> hint_value_problem(const PositionHint& h) {
  if (!(h.s_m >= 0 && std::isfinite(h.s_m))) return "s must be finite and >= 0 m";
  if (!(h.v_mps >= 0 && h.v_mps <= kMaxHintSpeedMps)) return "v must be in [0, 100] m/s";
  if (!(h.sigma_s_m > 0 && h.sigma_s_m <= kMaxHintSigmaSM)) return "sigma of s must be in (0, 10000] m";
  if (!(h.sigma_v_mps > 0 && h.sigma_v_mps <= kMaxHintSigmaVMps)) return "sigma of v must be in (0, 100] m/s";
  return std::nullopt;
}

/// Why `id` cannot be a vehicle id (nullopt when it can): 1..32 bytes (UTF-8
/// is fine; the bound counts bytes, as the IDL's string<32> does) and no
/// control character, so an id is one printable token in logs and URLs.
inline std::optional<std::string> vehicle_id_problem(std::string_view id) {
  if (id.empty()) return "vehicle id is empty (1..32 bytes allowed)";
  if (id.size() > kMaxVehicleIdLength)
    return "vehicle id of " + std::to_string(id.size()) + " bytes (1..32 bytes allowed)";
  for (std::size_t i = 0; i < id.size(); ++i) {
    const auto c = static_cast<unsigned char>(id[i]);
    if (c < 0x20 || c == 0x7f) {
      static const char* hex = "0123456789abcdef";
      return std::string("vehicle id holds control character 0x") + hex[c >> 4] + hex[c & 15] + " at byte " +
             std::to_string(i);
    }
  }
  return std::nullopt;
}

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
  /// kAnswer: RejectReason wire code (0: not rejected); kRefused: OpenRefusal wire code.
  std::uint8_t reason = 0;
  std::uint32_t region = kNoRegionId;  ///< sharded: partition for this vehicle's samples
  /// Not on the wire: the answered sample's SampleMsg::source (kind kAnswer);
  /// the server transport writes such answers in an EstimateBatch to it.
  std::uint32_t source = kNoBatchSource;
};

/// An operator command for one session (topic terraloc_command).
enum class CommandKind : std::uint8_t { kReset = 0, kReinitialize = 1, kClose = 2, kSetEstimateRate = 3 };

struct CommandMsg {
  std::uint64_t request_id = 0;  ///< echoed in the acknowledgement
  std::string vehicle_id;
  CommandKind kind = CommandKind::kReset;
  PositionHint hint;       ///< kReset
  std::uint64_t seed = 1;  ///< kReinitialize
  double rate_hz = 0.0;    ///< kSetEstimateRate (0: every sample)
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
  std::uint8_t last_reject_reason = 0;            ///< RejectReason wire code (0: none)
  std::vector<std::uint64_t> rejected_by_reason;  ///< [code - 1] = count; at most kMaxReasonCodes
  std::uint64_t gaps_bridged = 0, gaps_reinitialized = 0;
};
inline constexpr std::size_t kMaxReasonCodes = 16;  ///< sequence<uint64, 16> in the IDL
static_assert(static_cast<std::size_t>(RejectReason::kCount) <= kMaxReasonCodes,
              "SessionStatus.rejected_by_reason holds one count per reason");
inline constexpr std::size_t kMaxServerIdLength = 64;  ///< string<64> in the IDL

/// One server's heartbeat in a hot-standby group (topic terraloc_server_heartbeat).
struct HeartbeatMsg {
  std::string server_id;  ///< at most kMaxServerIdLength characters
  std::int32_t priority = 0;
  bool active = false;
  std::uint64_t seq = 0;
  std::uint32_t sessions = 0;
  bool stopping = false;  ///< last heartbeat of a graceful stop
};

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
         m.server_id.size() <= kMaxServerIdLength && m.sensor_profile.size() <= kMaxProfileNameLength &&
         m.rejected_by_reason.size() <= kMaxReasonCodes;
}
inline bool fits_bounds(const CommandMsg& m) {
  return !m.vehicle_id.empty() && m.vehicle_id.size() <= kMaxVehicleIdLength;
}
inline bool fits_bounds(const CommandAck& m) {
  return !m.vehicle_id.empty() && m.vehicle_id.size() <= kMaxVehicleIdLength &&
         m.error.size() <= kMaxErrorLength;
}

inline bool fits_bounds(const HeartbeatMsg& m) {
  return !m.server_id.empty() && m.server_id.size() <= kMaxServerIdLength;
}

inline bool fits_bounds(const HandOverMsg& m) {
  return !m.vehicle_id.empty() && m.vehicle_id.size() <= kMaxVehicleIdLength &&
         m.from_server.size() <= kMaxServerIdLength && m.state.size() <= kMaxStateBytes;
}
inline bool fits_bounds(const ShardHeartbeatMsg& m) {
  return !m.server_id.empty() && m.server_id.size() <= kMaxServerIdLength && m.owned.size() <= kMaxOwnedRegions;
}

}  // namespace terraloc::wire
