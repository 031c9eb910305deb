// Reader of gyro log CSV files (t_s,rate_dps[,attitude_deg]; docs/FORMATS.md).
#pragma once

#include <istream>
#include <string>
#include <vector>

#include "core/status.hpp"

namespace terraloc::io {

/// Options of the gyro log reader.
struct GyroLogOptions {
  std::string column = "rate_dps";  ///< column to read
  double rate_hz = 0.0;             ///< > 0: use this rate and ignore t_s
  double max_dt_deviation = 0.05;   ///< allowed |Δt − Δt_mean| / Δt_mean per row
  std::size_t min_samples = 10;     ///< fewer data rows is an error

  /// True when usable; otherwise `why` names the bad field.
  bool IsValid(std::string* why) const;
};

/// A uniformly sampled signal read from a log.
struct GyroLog {
  std::vector<double> values;  ///< the selected column
  double dt_s = 0.0;           ///< sample interval
  std::string column;
};

/// Parses a log from `in`. Rows are counted as file line numbers (1-based).
/// Errors name the row and column: missing column, wrong field count,
/// non-numeric value, non-increasing time, non-uniform sampling, too short.
Result<GyroLog> parse_gyro_log(std::istream& in, const GyroLogOptions& opt);

/// Opens and parses `path` (errors start with the file name).
Result<GyroLog> read_gyro_log(const std::string& path, const GyroLogOptions& opt);

}  // namespace terraloc::io
