// Reader of recorded attitude logs of one vehicle (CSV: t_s, pitch_deg and
// optional roll_deg, yaw_deg, speed_mps, a lat_deg/lon_deg truth track and a
// quality column; docs/FORMATS.md), as `terraloc replay` streams and
// `terraloc track --log` evaluates.
#pragma once

#include <cmath>
#include <istream>
#include <string>
#include <vector>

#include "core/status.hpp"

namespace terraloc::io {

/// One row; an absent column or an empty field is NaN (the server counts a
/// NaN pitch as a rejected sample). Time is always finite.
struct AttitudeLogRow {
  double t_s = 0.0;
  double pitch_deg = 0.0;
  double roll_deg, yaw_deg, speed_mps;
  double lat_deg = NAN, lon_deg = NAN;  ///< truth track (GNSS), NaN when absent
};

struct AttitudeLogOptions {
  /// Keep only rows whose value in this column is 1 (e.g. "rtk_fixed");
  /// empty: every row. A named column must exist.
  std::string quality_column;
  /// A row failing the quality column keeps its speed as an odometer-only
  /// row (pitch and roll NaN) instead of being dropped: the vehicle's
  /// odometer does not stop when its RTK attitude does. Rows without a
  /// speed are dropped either way.
  bool keep_failed_speed = false;
};

/// A parsed log and what the quality filter left out.
struct AttitudeLog {
  std::vector<AttitudeLogRow> rows;
  std::size_t rows_read = 0;         ///< data rows in the file
  std::size_t dropped_quality = 0;   ///< rows whose quality column was not 1 (dropped)
  std::size_t odometer_only = 0;     ///< rows failing it kept for their speed (keep_failed_speed)
  bool has_roll = false, has_speed = false, has_truth = false;
};

/// Parses a log from `in`. Errors name the 1-based line: missing t_s or
/// pitch_deg column, wrong field count, a field that is not a number, a
/// non-finite time, time not increasing, no data rows.
Result<std::vector<AttitudeLogRow>> parse_attitude_log(std::istream& in);
/// As above, with the quality filter and what the header held.
Result<AttitudeLog> parse_attitude_log(std::istream& in, const AttitudeLogOptions& opt);

}  // namespace terraloc::io
