// The resumable state of one VehicleSession — its open message, counters,
// last sequence and time, estimate rate and the tracker snapshot — and its
// versioned binary encoding (docs/FORMATS.md, "Session snapshot"): what the
// state database stores per vehicle and what a hand-over will carry.
#pragma once

#include <cmath>
#include <cstdint>
#include <vector>

#include "core/status.hpp"
#include "wire_names.hpp"
#include "session/vehicle_session.hpp"
#include "track/tracker_snapshot.hpp"

namespace terraloc::service {

inline constexpr std::uint16_t kSessionSnapshotVersion = 1;

struct SessionSnapshot {
  ControlMsg open;  ///< the open message the session was built from (implicit opens too)
  SessionCounters counters;
  bool has_seq = false;
  std::uint64_t last_seq = 0;    ///< of the last sample processed (has_seq)
  double last_sample_t_s = NAN;  ///< sensor time of the last sample
  double estimate_rate_hz = 0.0;
  double last_published_t_s = -INFINITY;
  TrackerSnapshot tracker;
};

/// Versioned, CRC-checked bytes; the tracker snapshot is nested as its own frame.
std::vector<std::uint8_t> encode_session_snapshot(const SessionSnapshot& s);
/// Parses encode_session_snapshot() bytes; damage is an error naming it.
Result<SessionSnapshot> decode_session_snapshot(const std::uint8_t* data, std::size_t size);

}  // namespace terraloc::service
