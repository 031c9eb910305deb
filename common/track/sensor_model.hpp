// The tracker's measurement error models from a sensor's attitude model: what
// the server and the offline runs both use to set up a tracker for a vehicle.
#pragma once

#include "sensor/attitude_sensor.hpp"
#include "track/terrain_tracker.hpp"

namespace terraloc {

/// Tracker options for a sensor sampled at rate_hz: measurement error models
/// from its attitude model, everything else from `base`.
TrackerOptions tracker_options_for(const AttitudeSensorOptions& sensor, double rate_hz, TrackerOptions base);

}  // namespace terraloc
