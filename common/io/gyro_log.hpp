// Reader of gyro log CSV files (t_s,rate_dps[,attitude_deg]; docs/FORMATS.md).
#pragma once

#include <cstdint>
#include <istream>
#include <string>
#include <vector>

#include "core/status.hpp"
#include "io/text_file.hpp"

namespace terraloc::io {

/// Bounds of what a gyro log may hold (docs/FORMATS.md "Gyro log"). A rate
/// column (name ending in "_dps") is bounded by ±1e4 °/s: five times the
/// ±2000 °/s full scale of the widest-range MEMS and tactical gyros, so
/// nothing real is refused and 1e200 (whose squares overflow the Allan sums)
/// is. Any other column (an integrated angle in °) by ±1e6. Time by ±1e10 s
/// (GPS or Unix seconds fit), the rate by 1 MHz. The file by 1 GiB (about
/// 36 M rows, 10 h at 1 kHz; the reader holds 24 bytes a row).
inline constexpr double kMaxAbsRateDps = 1e4;
inline constexpr double kMaxAbsValue = 1e6;
inline constexpr double kMaxRateHz = 1e6;
inline constexpr std::uintmax_t kMaxGyroLogBytes = std::uintmax_t{1} << 30;

/// Options of the gyro log reader.
struct GyroLogOptions {
  std::string column = "rate_dps";  ///< column to read
  double rate_hz = 0.0;             ///< > 0: use this rate and ignore t_s
  double max_dt_deviation = 0.05;   ///< allowed |Δt − Δt_mean| / Δt_mean per row
  std::size_t min_samples = 10;     ///< fewer data rows is an error

  /// True when usable; otherwise `why` names the bad field.
  Status IsValid() const;
};

/// A uniformly sampled signal read from a log.
struct GyroLog {
  std::vector<double> values;  ///< the selected column
  double dt_s = 0.0;           ///< sample interval
  std::string column;
};

/// Parses a log from `in`. Rows are counted as file line numbers (1-based).
/// Errors name the row and column: missing column, wrong field count,
/// non-numeric or out-of-bound value, non-increasing time, non-uniform
/// sampling, too short; a line or field beyond the limits of io/text_file.hpp.
Result<GyroLog> parse_gyro_log(std::istream& in, const GyroLogOptions& opt);

/// Opens and parses `path`, a regular file (errors start with the file name).
Result<GyroLog> read_gyro_log(const std::string& path, const GyroLogOptions& opt);

}  // namespace terraloc::io
