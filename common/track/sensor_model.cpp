// Tracker error models from a sensor's attitude model.
#include "track/sensor_model.hpp"

namespace terraloc {

TrackerOptions tracker_options_for(const AttitudeSensorOptions& sensor, double rate_hz, TrackerOptions base) {
  const AttitudeSensor probe(sensor, 1.0 / rate_hz, 0);
  base.pitch_error = probe.error_model();
  base.roll_error = probe.error_model();
  return base;
}

}  // namespace terraloc
