// One vehicle's tracking session: a TerrainTracker built from the vehicle's
// open message (sensor profile, start hint, route), input validation with
// counted rejection reasons, and the conversion of tracker estimates into
// EstimateMsg answers.
#pragma once

#include <array>
#include <chrono>
#include <cstddef>
#include <memory>
#include <string>
#include <string_view>

#include "core/status.hpp"
#include "map/attitude_map.hpp"
#include "sensor/sensor_catalog.hpp"
#include "session/messages.hpp"
#include "track/terrain_tracker.hpp"

namespace terraloc::service {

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

 private:
  VehicleSession(const AttitudeMap& map, std::string id, std::unique_ptr<TerrainTracker> tracker);

  const AttitudeMap* map_;
  std::string id_;
  std::unique_ptr<TerrainTracker> tracker_;
  SessionCounters counters_;
  Clock::time_point last_activity_;
};

}  // namespace terraloc::service
