// Survey import: turns GPS drive logs (CSV) into a terrain attitude map, one
// one-way segment per drive, with the geodetic origin at the first fix.
#pragma once

#include <string>
#include <vector>

#include "core/status.hpp"
#include "map/attitude_map.hpp"

namespace terraloc {

/// CSV column names. pitch/roll: "" = use "pitch_deg"/"roll_deg" if the
/// header has them; a non-empty name must exist.
struct SurveyColumns {
  std::string time = "t_s";
  std::string lat = "lat_deg";
  std::string lon = "lon_deg";
  std::string elev = "elev_m";
  std::string pitch;
  std::string roll;
};

struct SurveyOptions {
  SurveyColumns columns;
  double spacing_m = 0.5;             ///< resampling step along arc length
  double min_step_m = 0.3;            ///< fixes closer than this to the last kept one are stationary/duplicates
  double gap_time_s = 1.0;            ///< a time step above this (while moving) is a GPS gap
  double gap_distance_m = 15.0;       ///< a position jump above this is a GPS gap
  double max_gap_m = 500.0;           ///< gaps up to this are bridged by a straight line; longer ones fail
  double elevation_sigma_m = 8.0;     ///< Gaussian smoothing of elevation along s (GPS noise, 0.1 m steps)

  bool IsValid(std::string* why) const;
};

/// A bridged GPS gap.
struct SurveyGap {
  std::size_t row;     ///< 1-based data row after the gap
  double t_s;          ///< time of that row
  double duration_s;   ///< time since the previous kept fix
  double distance_m;   ///< straight-line distance bridged
};

/// What happened to one drive.
struct SurveyReport {
  std::string source;
  std::size_t rows = 0;
  std::size_t kept = 0;
  std::size_t dropped = 0;            ///< stationary or duplicate fixes
  std::vector<SurveyGap> gaps;
  double length_m = 0.0;
  double gap_length_m = 0.0;          ///< total bridged distance
  bool pitch_measured = false;        ///< pitch from the log rather than derived from elevation
  bool roll_measured = false;
  double elevation_residual_std_m = 0.0;  ///< std of raw − smoothed elevation at the fixes
};

struct SurveyImport {
  AttitudeMap map;
  std::vector<SurveyReport> reports;
};

/// Imports one or more drive logs `t_s,lat_deg,lon_deg,elev_m[,pitch_deg,roll_deg]`.
/// Errors name the file, the 1-based data row and the column.
Result<SurveyImport> import_surveys(const std::vector<std::string>& csv_paths, const SurveyOptions& opt);

}  // namespace terraloc
