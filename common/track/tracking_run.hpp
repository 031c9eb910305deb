// One offline tracking run: simulate a drive on a realisation of the road,
// corrupt its attitude with a sensor model, track it, and score the tracker
// against the truth and against the posterior Cramér–Rao bound.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "core/status.hpp"
#include "map/attitude_map.hpp"
#include "map/synth_profile.hpp"
#include "sensor/attitude_sensor.hpp"
#include "track/drive_sim.hpp"
#include "track/sensor_model.hpp"
#include "track/terrain_tracker.hpp"

namespace terraloc {

struct RunOptions {
  AttitudeSensorOptions sensor;     ///< gyro profile and attitude mode
  DriveOptions drive;
  /// How the driven road differs from the map (PerturbOptions::preset()); a
  /// known mismatch_model() is applied to the tracker when the map has none.
  PerturbOptions road;
  TrackerOptions tracker;           ///< error models are filled from `sensor` by run_tracking()
  bool unknown_start = false;       ///< particle-filter initialization over the network
  bool route_hint = false;          ///< give the tracker the driven route
  bool odometer = false;            ///< the vehicle sends its speed
  double odometer_noise_mps = 0.05;
  double init_sigma_s_m = 2.0;      ///< known start: initial uncertainty
  double init_sigma_v_mps = 1.0;
  std::uint64_t seed = 1;
  bool keep_series = false;         ///< keep the per-sample error series (for plots)
  /// The driven road, if already realised with realise_road(map, *this) for
  /// this seed (a study reuses it across grid points); nullptr: realise it.
  const AttitudeMap* true_road = nullptr;
};

struct RunSeriesPoint {
  double t_s, error_m, sigma_m, pcrb_m;
  TrackStatus status;
  double v_true_mps = 0.0, v_est_mps = 0.0, nis_average = 0.0;
  std::size_t hypotheses = 0;
  SegmentId segment_true = kNoSegment, segment_est = kNoSegment;
  bool wrong_branch = false;
  double guard_error_m = NAN;  ///< along-road error of the guard's cluster (NaN: no guard)
  bool guard_confident = false;
};

struct RunResult {
  std::size_t samples = 0, scored_samples = 0;
  double distance_m = 0.0;
  double mean_abs_error_m = 0.0, rms_error_m = 0.0, error_variance_m2 = 0.0, max_abs_error_m = 0.0;
  double mean_error_m = 0.0;
  double pcrb_rms_m = 0.0;          ///< √(mean PCRB of s) over the scored samples
  double converged_after_m = 0.0;   ///< distance driven before the first fix (0: known start)
  double converged_after_s = 0.0;
  bool converged = false;
  double nees_mean = 0.0, nis_mean = 0.0;
  double nees_lo = 0.0, nees_hi = 0.0;  ///< 95 % band of the mean NEES (2 dof, samples taken as independent)
  double tracking_fraction = 0.0;       ///< share of scored samples with status tracking
  double final_abs_error_m = 0.0;
  std::size_t wrong_branch_samples = 0;
  std::size_t branch_decisions = 0, branch_decisions_correct = 0;
  TrackerCounters counters;
  std::vector<RunSeriesPoint> series;
};

/// The "true" road of a run: perturbed_map() of the map with the run's seed.
Result<AttitudeMap> realise_road(const AttitudeMap& map, const RunOptions& opts);

/// Runs the whole experiment; deterministic per options.seed.
Result<RunResult> run_tracking(const AttitudeMap& map, const RunOptions& opts);

/// Along-road error (true − estimated distance) of an estimate against a drive
/// at sample k; a wrong branch counts the distance via the shared junction.
/// Sets *wrong_branch when the estimate is not on the driven route.
double along_road_error(const AttitudeMap& map, const Drive& drive, std::size_t k, SegmentId est_seg,
                        double est_s, bool* wrong_branch);

}  // namespace terraloc
