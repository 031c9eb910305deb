// Drive simulator: a vehicle driving a road network with a speed profile
// (cruise speeds, stops at intersections, turns), sampled at the IMU rate,
// giving the true position and the true attitude of the road it drives.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "core/status.hpp"
#include "map/attitude_map.hpp"

namespace terraloc {

struct DriveOptions {
  double duration_s = 150.0;
  double rate_hz = 100.0;
  double v_min_mps = 12.0;         ///< cruise speed per segment, uniform in [v_min, v_max]
  double v_max_mps = 20.0;
  double accel_mps2 = 1.5;
  double brake_mps2 = 2.5;
  double stop_probability = 0.3;   ///< chance to stop at the end of a segment
  double stop_min_s = 2.0, stop_max_s = 6.0;
  std::vector<SegmentId> route;    ///< segments to follow first (consecutive); then random turns
  SegmentId start_segment = kNoSegment;  ///< kNoSegment: random (or route[0])
  double start_s_m = -1.0;         ///< < 0: random in the first half of the segment
  double start_speed_mps = -1.0;   ///< < 0: the first cruise speed

  Status IsValid() const;
};

struct TruthSample {
  double t_s;
  SegmentId segment;
  double s_m;
  double v_mps;
  double distance_m;       ///< path distance since the start of route[0]
  double pitch_deg;        ///< true road attitude under the vehicle
  double pitch_rate_dps;
  double roll_deg;         ///< NaN where the road has no roll
  double roll_rate_dps;
  std::uint32_t route_index;  ///< index into Drive::route
};

struct Drive {
  std::vector<TruthSample> samples;
  std::vector<SegmentId> route;     ///< every segment driven, in order
  std::vector<double> route_start;  ///< path distance at the start of each
};

/// Simulates a drive on `road` (the true road, e.g. perturbed_map() of the
/// map). Deterministic per seed. Turns: uniform among outgoing segments,
/// never a U-turn unless at a dead end.
Result<Drive> simulate_drive(const AttitudeMap& road, const DriveOptions& opts, std::uint64_t seed);

}  // namespace terraloc
