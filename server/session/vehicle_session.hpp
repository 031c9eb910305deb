// One vehicle's tracking session: a TerrainTracker built from the vehicle's
// open message (sensor profile, start hint, route), input validation with
// counted rejection reasons, and the conversion of tracker estimates into
// EstimateMsg answers.
#pragma once

#include <array>
#include <chrono>
#include <cstddef>
#include <deque>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "core/status.hpp"
#include "map/attitude_map.hpp"
#include "sensor/sensor_catalog.hpp"
#include "session/messages.hpp"
#include "track/terrain_tracker.hpp"

namespace terraloc::service {

struct SessionSnapshot;

/// Why a sample was not given to the tracker (or the tracker refused it).
enum class RejectReason : std::size_t {
  kNonFinitePitch,
  kNonFiniteRoll,
  kBadSpeed,
  kNonFiniteTime,
  kTimeNotIncreasing,  ///< the tracker's kRejectedTime
  kTrackerInput,       ///< the tracker's kRejectedInput
  kCount
};
std::string_view to_string(RejectReason r);

struct SessionCounters {
  std::size_t samples = 0;  ///< every sample seen (= answers sent)
  std::size_t accepted = 0, gated = 0;
  std::array<std::size_t, static_cast<std::size_t>(RejectReason::kCount)> rejected{};
  std::size_t rejected_total() const;
};

/// What the server assumes for a vehicle that sends samples without opening.
struct SessionDefaults {
  std::string sensor_profile = "HG1700";
  AttitudeMode attitude_mode = AttitudeMode::kDirect;
  double rate_hz = 100.0;
  TrackerOptions tracker;  ///< error models are replaced from the sensor profile

  bool IsValid(std::string* why) const;
};

/// The tracker options a session uses for an open message (shared with tests
/// and offline tools so they can reproduce the server exactly).
Result<TrackerOptions> tracker_options_for_open(const ControlMsg& open, const SensorCatalog& catalog,
                                                const SessionDefaults& defaults);

/// The open message the server assumes for a vehicle first seen by `first`.
ControlMsg implicit_open(const SampleMsg& first, const SessionDefaults& defaults);

/// Domain sample the tracker consumes for a wire sample.
AttitudeSample to_tracker_sample(const SampleMsg& m);

/// Fills the position fields of `out` from a tracker estimate.
void fill_estimate(const AttitudeMap& map, const TrackEstimate& est, EstimateMsg& out);

/// One point of the pitch-profile strip: measured pitch vs the map's pitch at
/// the estimated position (NaN while there is no position).
struct PitchTracePoint {
  double t_s = 0.0;
  double measured_deg = 0.0;
  double map_deg = 0.0;
};

struct SessionInfo {
  std::string vehicle_id;
  std::string sensor_profile;  ///< catalog name, or "custom" for N/B/Tc
  std::uint8_t status = 0;     ///< TrackStatus
  std::uint32_t segment = kNoSegmentId;
  double s_m = 0.0, sigma_s_m = 0.0, v_mps = 0.0;
  double x_m = 0.0, y_m = 0.0;
  SessionCounters counters;
  double last_sample_t_s = 0.0;        ///< sensor time of the last sample (NaN: none yet)
  double last_latency_s = 0.0;         ///< processing time of the last sample
  double idle_s = 0.0;                 ///< wall time since the last message
  double estimate_rate_hz = 0.0;       ///< 0: every sample answered
  std::vector<PitchTracePoint> trace;  ///< oldest first, ~10 Hz, last kTraceLength points
};

inline constexpr std::size_t kTraceLength = 200;

class VehicleSession {
 public:
  using Clock = std::chrono::steady_clock;

  /// Builds the tracker for `open`; an error names the offending field.
  static Result<std::unique_ptr<VehicleSession>> open(const AttitudeMap& map, const SensorCatalog& catalog,
                                                      const SessionDefaults& defaults,
                                                      const ControlMsg& open);

  /// Validates and tracks one sample; returns its answer.
  EstimateMsg on_sample(const SampleMsg& m, Clock::time_point now);

  const std::string& vehicle_id() const { return id_; }
  const SessionCounters& counters() const { return counters_; }
  Clock::time_point last_activity() const { return last_activity_; }
  const TerrainTracker& tracker() const { return *tracker_; }

  /// Restarts the tracker at a known position, at the last sample's time.
  Result<bool> reset_known(const PositionHint& hint);
  /// Restarts the tracker with the network-wide particle search (unknown start).
  void reinitialize(std::uint64_t seed);
  /// Answer at most this often (0: every sample). Session events are always sent.
  Result<bool> set_estimate_rate(double hz);
  /// True if the answer to the sample just processed should be published.
  bool should_publish(double t_s);

  void set_last_latency(double s) { last_latency_s_ = s; }
  /// Operator view of this session now.
  SessionInfo info(Clock::time_point now) const;

  /// Everything needed to resume this session (session/session_snapshot.hpp).
  SessionSnapshot snapshot() const;
  /// The session a snapshot describes, on `map`, active as of now. Refuses,
  /// naming the problem, a snapshot that does not fit the map or itself.
  static Result<std::unique_ptr<VehicleSession>> restore(const AttitudeMap& map, const SessionSnapshot& s);

 private:
  VehicleSession(const AttitudeMap& map, ControlMsg open, std::unique_ptr<TerrainTracker> tracker);
  void trace(const SampleMsg& m, const EstimateMsg& out);

  const AttitudeMap* map_;
  ControlMsg open_;
  std::string id_;
  std::unique_ptr<TerrainTracker> tracker_;
  std::string profile_;
  SessionCounters counters_;
  Clock::time_point last_activity_;
  double last_t_s_;
  bool has_seq_ = false;
  std::uint64_t last_seq_ = 0;
  double last_latency_s_ = 0.0;
  double estimate_rate_hz_ = 0.0;
  double last_published_t_s_;
  std::deque<PitchTracePoint> trace_;
};

}  // namespace terraloc::service
