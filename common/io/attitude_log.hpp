// Reader of recorded attitude logs of one vehicle (CSV: t_s, pitch_deg and
// optional roll_deg, yaw_deg, speed_mps, a lat_deg/lon_deg truth track and a
// quality column; docs/FORMATS.md), as `terraloc replay` streams and
// `terraloc track --log` evaluates.
#pragma once

#include <cmath>
#include <cstdint>
#include <istream>
#include <string>
#include <vector>

#include "core/status.hpp"
#include "io/quality_guard.hpp"
#include "io/text_file.hpp"

namespace terraloc::io {

/// One row; an absent column or an empty field is NaN (the server counts a
/// NaN pitch as a rejected sample). Time is always finite.
struct AttitudeLogRow {
  double t_s = 0.0;
  double pitch_deg = 0.0;
  double roll_deg, yaw_deg, speed_mps;
  double lat_deg = NAN, lon_deg = NAN;  ///< truth track (GNSS), NaN when absent
};

/// Bounds of the values of a log (docs/FORMATS.md): |pitch|, |roll| ≤ 90°
/// (beyond is not an attitude), |yaw| ≤ 1e6° (an unwrapped heading may
/// exceed 360°), |speed| ≤ 100 m/s (360 km/h, beyond any road vehicle), time
/// within ±1e10 s; the file at most 1 GiB (the reader holds 56 bytes a row).
inline constexpr double kMaxAbsAngleDeg = 90.0;
inline constexpr double kMaxAbsYawDeg = 1e6;
inline constexpr double kMaxAbsSpeedMps = 100.0;
inline constexpr std::uintmax_t kMaxAttitudeLogBytes = std::uintmax_t{1} << 30;

struct AttitudeLogOptions {
  /// Keep only rows whose value in this column is 1 (e.g. "rtk_fixed");
  /// empty: every row. A named column must exist.
  std::string quality_column;
  /// A row failing the quality column keeps its speed as an odometer-only
  /// row (pitch and roll NaN) instead of being dropped: the vehicle's
  /// odometer does not stop when its RTK attitude does. Rows without a
  /// speed are dropped either way.
  bool keep_failed_speed = false;
  /// With a quality column: a passing row within this many seconds of a
  /// failing one is treated as failing too (io/quality_guard.hpp); 0: none.
  double quality_guard_s = kDefaultQualityGuardS;
};

/// A parsed log and what the quality filter left out.
struct AttitudeLog {
  std::vector<AttitudeLogRow> rows;
  std::size_t rows_read = 0;         ///< data rows in the file
  std::size_t dropped_quality = 0;   ///< rows whose quality column was not 1 (dropped)
  std::size_t odometer_only = 0;     ///< rows failing it kept for their speed (keep_failed_speed)
  std::size_t guarded = 0;           ///< rows passing it but within quality_guard_s of a failing one (counted as failing above)
  bool has_roll = false, has_speed = false, has_truth = false;
};

/// Parses a log from `in`. Errors name the 1-based line: missing t_s or
/// pitch_deg column, wrong field count, a field that is not a number, a
/// non-finite time, a value beyond its bound, time not increasing, no data
/// rows, a line or field beyond the limits of io/text_file.hpp.
Result<std::vector<AttitudeLogRow>> parse_attitude_log(std::istream& in);
/// As above, with the quality filter and what the header held.
Result<AttitudeLog> parse_attitude_log(std::istream& in, const AttitudeLogOptions& opt);
/// Opens `path` (a regular file of at most kMaxAttitudeLogBytes) and parses
/// it; errors start with the path.
Result<AttitudeLog> read_attitude_log(const std::string& path, const AttitudeLogOptions& opt);

}  // namespace terraloc::io
