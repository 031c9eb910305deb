// One vehicle's tracking session: a TerrainTracker built from the vehicle's
// open message (sensor profile, start hint, route), input validation with
// counted rejection reasons, and the conversion of tracker estimates into
// EstimateMsg answers.
#pragma once

#include <array>
#include <chrono>
#include <cstddef>
#include <cstdint>
#include <deque>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "core/status.hpp"
#include "map/attitude_map.hpp"
#include "sensor/sensor_catalog.hpp"
#include "session/log_throttle.hpp"
#include "wire_names.hpp"
#include "track/terrain_tracker.hpp"

namespace terraloc::service {

struct SessionSnapshot;

/// What the server accepts from a vehicle (docs/RELIABILITY.md, "Bad input").
struct InputPolicy {
  double max_abs_pitch_deg = 30.0;  ///< steeper than any road (a 35 % grade is 19.3 deg)
  double max_abs_roll_deg = 45.0;
  /// Gaps up to this are predicted across; a longer gap re-initializes the
  /// session (unknown-start search from the sample after the gap).
  double max_gap_s = 30.0;
  /// Samples arriving (wall clock) faster than this x the declared rate_hz are
  /// rejected (token bucket; 0: no limit).
  double rate_limit_factor = 4.0;
  double rate_burst_s = 2.0;     ///< bucket depth, in seconds at the limit rate
  double log_interval_s = 10.0;  ///< at most one log line per session and reason this often

  Status IsValid() const;
};

struct SessionCounters {
  std::size_t samples = 0;  ///< every sample seen (= answers sent)
  std::size_t accepted = 0, gated = 0;
  std::array<std::size_t, static_cast<std::size_t>(RejectReason::kCount)> rejected{};
  std::size_t gaps_bridged = 0;        ///< gaps > 5 sample periods and <= max_gap_s, predicted across
  std::size_t gaps_reinitialized = 0;  ///< gaps > max_gap_s: tracker restarted (unknown start)
  std::size_t rejected_total() const;
};

/// What the server assumes for a vehicle that sends samples without opening.
struct SessionDefaults {
  std::string sensor_profile = "HG1700";
  AttitudeMode attitude_mode = AttitudeMode::kDirect;
  double rate_hz = 100.0;
  TrackerOptions tracker;  ///< error models are replaced from the sensor profile
  InputPolicy input;       ///< validation bounds, gap policy, rate limit

  Status IsValid() const;
};

/// The tracker options a session uses for an open message (shared with tests
/// and offline tools so they can reproduce the server exactly).
Result<TrackerOptions> tracker_options_for_open(const ControlMsg& open, const SensorCatalog& catalog,
                                                const SessionDefaults& defaults);

/// True if `a` and `b` ask for the same session (every field but the kind).
bool same_session_parameters(const ControlMsg& a, const ControlMsg& b);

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
  std::uint8_t last_reject_reason = 0;  ///< wire code of the last rejection (0: none yet)
  double last_sample_t_s = 0.0;         ///< sensor time of the last tracked sample (NaN: none yet)
  double last_latency_s = 0.0;          ///< processing time of the last sample
  double idle_s = 0.0;                  ///< wall time since the last message
  double estimate_rate_hz = 0.0;        ///< 0: every sample answered
  std::vector<PitchTracePoint> trace;   ///< oldest first, ~10 Hz, last kTraceLength points
};

inline constexpr std::size_t kTraceLength = 200;

class VehicleSession {
 public:
  using Clock = std::chrono::steady_clock;

  /// Builds the tracker for `open`; an error names the offending field and
  /// `refusal` (if given) gets its code.
  /// `lazy_tracker`: the session holds no tracker (1.4 kB with its first
  /// hypothesis) until a sample or command needs one, only its start
  /// estimate; it is then built as it would have been at the open. `catalog`
  /// and `defaults` must then outlive the session (SessionManager's do).
  static Result<std::unique_ptr<VehicleSession>> open(const AttitudeMap& map, const SensorCatalog& catalog,
                                                      const SessionDefaults& defaults, const ControlMsg& open,
                                                      OpenRefusal* refusal = nullptr, bool lazy_tracker = false);

  /// Validates and tracks one sample at wall time `now` (the rate limit uses
  /// `m.received` when set); returns its answer
  /// (`reason` = the rejection's wire code, 0 if not rejected).
  EstimateMsg on_sample(const SampleMsg& m, Clock::time_point now);

  /// The open message this session was built from (re-open comparison).
  const ControlMsg& open_message() const { return open_; }
  /// True if the session was opened by a sample, not by an open message.
  bool implicit() const { return implicit_; }
  void set_implicit(bool v) { implicit_ = v; }
  /// True once the estimate writer was told to release this vehicle's
  /// instance (SessionManager, sessions.estimate_release_s); false again
  /// after the next estimate for it is written.
  bool estimate_released() const { return estimate_released_; }
  void set_estimate_released(bool v) { estimate_released_ = v; }
  /// Per-reason rate limit for this session's bad-input log lines.
  LogThrottle& reject_log() { return reject_log_; }

  const std::string& vehicle_id() const { return id_; }
  const SessionCounters& counters() const { return counters_; }
  Clock::time_point last_activity() const { return last_activity_; }
  /// The tracker (a lazy session builds it now).
  const TerrainTracker& tracker() const { return built_tracker(); }
  /// The tracker's current estimate (a lazy session's start, without building it).
  TrackEstimate estimate() const { return tracker_ ? tracker_->estimate() : start_estimate_; }
  /// False while a lazy session has not needed its tracker yet.
  bool has_tracker() const { return tracker_ != nullptr; }

  /// Restarts the tracker at a known position, at the last sample's time.
  Status reset_known(const PositionHint& hint);
  /// Restarts the tracker with the network-wide particle search (unknown start).
  void reinitialize(std::uint64_t seed);
  /// Answer at most this often (0: every sample). Session events are always sent.
  Status set_estimate_rate(double hz);
  /// True if the answer to the sample just processed should be published.
  bool should_publish(double t_s);

  void set_last_latency(double s) { last_latency_s_ = s; }

  /// Sharded: the region whose partition carries this vehicle's samples
  /// (reported in every estimate); kNoRegionId unsharded.
  std::uint32_t region() const { return region_; }
  void set_region(std::uint32_t r) { region_ = r; }
  /// Sequence number of the last sample processed (nullopt: none yet).
  std::optional<std::uint64_t> last_seq() const {
    return has_seq_ ? std::optional<std::uint64_t>(last_seq_) : std::nullopt;
  }

  /// The session's state for a hand-over to another server: the encoded
  /// session snapshot (session_snapshot.hpp) when it fits kMaxStateBytes,
  /// else that snapshot without the window match's pitch history, else a
  /// compact CBOR best-fix document (format: docs/FORMATS.md).
  std::vector<std::uint8_t> export_state() const;
  /// Rebuilds a session from export_state() bytes: a snapshot resumes the
  /// filter exactly; the CBOR fallback restarts it at the transferred
  /// position (known start) at the last sample's time.
  static Result<std::unique_ptr<VehicleSession>> import_state(const AttitudeMap& map,
                                                              const SensorCatalog& catalog,
                                                              const SessionDefaults& defaults,
                                                              const std::string& vehicle_id,
                                                              const std::vector<std::uint8_t>& state);
  /// Operator view of this session now.
  SessionInfo info(Clock::time_point now) const;

  /// Everything needed to resume this session (session/session_snapshot.hpp).
  /// with_guard false: the tracker's guard particles left out (checkpoints:
  /// ≈ 28 kB per vehicle each interval otherwise; a restore draws them anew).
  SessionSnapshot snapshot(bool with_guard = true) const;
  /// The session a snapshot describes, on `map`, active as of now. Refuses,
  /// naming the problem, a snapshot that does not fit the map or itself.
  static Result<std::unique_ptr<VehicleSession>> restore(const AttitudeMap& map, const SessionSnapshot& s,
                                                         const InputPolicy& policy = InputPolicy{});

 private:
  VehicleSession(const AttitudeMap& map, const ControlMsg& open, InputPolicy policy, std::string profile,
                 std::unique_ptr<TerrainTracker> tracker);
  void trace(const SampleMsg& m, const EstimateMsg& out);
  /// Token bucket on arrival time; false if this sample exceeds the rate limit.
  bool take_token(Clock::time_point now);
  /// tracker_, built first for a lazy session.
  TerrainTracker& built_tracker() const;

  const AttitudeMap* map_;
  ControlMsg open_;
  InputPolicy policy_;
  bool implicit_ = false;
  bool estimate_released_ = false;  // in implicit_'s padding: no bytes per session
  std::uint32_t region_ = kNoRegionId;
  std::string id_;
  /// Null while lazy (open(..., lazy_tracker)); then built from open_ with
  /// catalog_ and defaults_. Worker thread only, like the whole session.
  mutable std::unique_ptr<TerrainTracker> tracker_;
  const SensorCatalog* catalog_ = nullptr;
  const SessionDefaults* defaults_ = nullptr;
  TrackEstimate start_estimate_;  ///< a lazy session's estimate
  std::string profile_;
  SessionCounters counters_;
  Clock::time_point last_activity_;
  double last_t_s_;  ///< time of the last sample given to the tracker
  bool has_seq_ = false;
  std::uint64_t last_seq_ = 0;
  std::uint8_t last_reject_ = 0;
  double tokens_ = 0.0;  ///< rate-limit bucket
  Clock::time_point tokens_at_;
  LogThrottle reject_log_;
  double last_latency_s_ = 0.0;
  double estimate_rate_hz_ = 0.0;
  double last_published_t_s_;
  std::optional<std::deque<PitchTracePoint>> trace_;  ///< created on the first sample (a deque allocates ~0.5 kB)
};

}  // namespace terraloc::service
