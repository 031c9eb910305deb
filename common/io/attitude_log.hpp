// Reader of recorded attitude logs of one vehicle (CSV: t_s, pitch_deg and
// optional roll_deg, yaw_deg, speed_mps; docs/FORMATS.md), as `terraloc replay` streams.
#pragma once

#include <istream>
#include <vector>

#include "core/status.hpp"

namespace terraloc::io {

/// One row; an absent column or an empty field is NaN (the server counts a
/// NaN pitch as a rejected sample). Time is always finite.
struct AttitudeLogRow {
  double t_s = 0.0;
  double pitch_deg = 0.0;
  double roll_deg, yaw_deg, speed_mps;
};

/// Parses a log from `in`. Errors name the 1-based line: missing t_s or
/// pitch_deg column, wrong field count, a field that is not a number, a
/// non-finite time, time not increasing, no data rows.
Result<std::vector<AttitudeLogRow>> parse_attitude_log(std::istream& in);

}  // namespace terraloc::io
