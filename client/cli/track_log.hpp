// `terraloc track --log`: offline tracking of a recorded attitude log.
#pragma once

#include <cstdint>
#include <string>

#include "io/quality_guard.hpp"
#include "track/terrain_tracker.hpp"

namespace terraloc::cli {

struct TrackLogArgs {
  std::string map = "builtin";
  std::string log;                 ///< t_s,pitch_deg[,roll_deg][,speed_mps][,lat_deg,lon_deg][,QUALITY]
  std::string quality_column;      ///< keep rows where this column is 1
  bool quality_keeps_speed = true; ///< a failing row still gives its speed (odometer-only sample)
  double quality_guard_s = io::kDefaultQualityGuardS;  ///< passing rows this near a failing one fail too
  std::string sensors = "HG1700";
  std::string catalog;
  std::string start;               ///< SEG,S[,V]; empty: the truth track's first point
  bool unknown_start = false;
  bool odometer = true;            ///< feed the log's speed_mps
  bool roll = true;                ///< feed the log's roll_deg
  double rate_hz = 0.0;            ///< declared rate; 0: from the median interval
  std::uint64_t seed = 1;
  TrackerOptions tracker;          ///< base options (guard, window match, ...)
  std::string plot, csv;
  bool json = false;
};

/// Runs every sensor profile over the log and prints the table (or JSON).
void run_track_log(const TrackLogArgs& a);

}  // namespace terraloc::cli
