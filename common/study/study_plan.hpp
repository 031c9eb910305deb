// The sensor-selection study plan: which (N, B) grid points and catalog
// sensors are run, how many Monte Carlo repetitions, and the seed of each run.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "core/status.hpp"
#include "map/synth_profile.hpp"
#include "sensor/attitude_sensor.hpp"
#include "sensor/sensor_catalog.hpp"

namespace terraloc {

struct StudyOptions {
  /// The seed's grid: N from 0.001 to 0.01 °/√s (10 values) ...
  std::vector<double> N_values = {0.001, 0.002, 0.003, 0.004, 0.005, 0.006, 0.007, 0.008, 0.009, 0.010};
  /// ... for B in {0.0001, 0.002, ..., 0.01} °/s. The transposed sweep (error
  /// vs B for each N) reads the same grid the other way.
  std::vector<double> B_values = {0.0001, 0.002, 0.004, 0.006, 0.008, 0.010};
  double Tc_s = 200.0;                 ///< Gauss–Markov correlation time of the grid points
  std::vector<std::string> sensors = {"HG1700", "Landmark30", "Landmark10", "ADIS16367"};
  int repetitions = 20;                ///< Monte Carlo runs per point (seed default ≥ 20)
  double drive_s = 150.0;              ///< drive length per run (≈ 2 km at the default speeds)
  /// Chance to stop at an intersection. 0 by default: the seed's drives were
  /// continuous test-track runs; stops are the tracker's hardest case and
  /// are studied separately (`--stop-probability`).
  double stop_probability = 0.0;
  std::uint64_t seed = 1;
  AttitudeMode mode = AttitudeMode::kDirect;
  bool bias_state = false;             ///< tracker variant: estimate the attitude bias
  /// The road as driven against its map (PerturbOptions::preset()).
  RoadMismatch road = RoadMismatch::kIsoRoughness;

  Status IsValid() const;
};

struct StudyPoint {
  std::string kind;       ///< "grid" or "sensor"
  std::string label;      ///< "N=0.004,B=0.002" or the sensor name
  GyroNoiseParams gyro;
  double price_usd = 0;   ///< sensors with a price; 0 = unknown
};

struct StudyPlan {
  StudyOptions options;
  std::vector<StudyPoint> points;
  /// Seed of repetition r. The same for every point (common random numbers:
  /// the same road realisation, drive and unit noise streams across points),
  /// so trends between points are not buried in drive-to-drive scatter.
  std::uint64_t run_seed(int repetition) const;
  std::size_t run_count() const { return points.size() * static_cast<std::size_t>(options.repetitions); }
  /// A short fingerprint of everything that changes results (for resume).
  std::string fingerprint() const;
};

/// Builds the plan; unknown sensor names are an error naming them.
Result<StudyPlan> make_study_plan(const StudyOptions& opts, const SensorCatalog& catalog);

}  // namespace terraloc
