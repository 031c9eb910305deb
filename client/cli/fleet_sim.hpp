// A simulated fleet for `terraloc sim`: each vehicle drives a realisation of
// the map (perturbed_map + simulate_drive), its IMU is a sensor-profile model,
// and its estimates are scored against the truth. No DDS here: the command
// feeds the readings to the client library.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "map/attitude_map.hpp"
#include "sensor/sensor_catalog.hpp"
#include "terraloc/vehicle_client.hpp"
#include "track/drive_sim.hpp"

namespace terraloc::cli {

struct FleetOptions {
  std::size_t vehicles = 4;
  std::vector<std::string> sensors = {"HG1700"};  ///< assigned round-robin
  double duration_s = 60.0;
  double rate_hz = 100.0;
  std::uint64_t seed = 1;
  bool unknown_start = false;  ///< no start hint: the server's particle search
  double start_sigma_m = 2.0;
  std::string id_prefix = "sim-vehicle-";
};

struct SimVehicle {
  std::string id, sensor;
  Drive drive;
  std::vector<client::AttitudeReading> readings;
  client::SessionSpec spec;
};

/// Builds every vehicle's drive and readings; throws std::runtime_error with a reason.
std::vector<SimVehicle> make_fleet(const AttitudeMap& map, const SensorCatalog& catalog,
                                   const FleetOptions& o);

struct VehicleScore {
  std::size_t published = 0, answered = 0, scored = 0, tracking = 0;
  double mean_abs_m = 0, rms_m = 0, max_abs_m = 0, final_abs_m = 0;
};

/// Along-road error of each answered fix (indexed by seq) against the drive.
VehicleScore score_vehicle(const AttitudeMap& map, const SimVehicle& v,
                           const std::vector<client::PositionFix>& fixes, std::size_t published);

}  // namespace terraloc::cli
