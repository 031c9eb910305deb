// CLI11 checks shared by the `terraloc` subcommands: a number flag must be
// finite and within its physical range (CLI::Range lets NaN through).
#pragma once

#include <CLI/CLI.hpp>

#include <string>

#include "core/status.hpp"

namespace terraloc::cli {

/// The flag's value is a finite number in [lo, hi]; `open_lo` / `open_hi`
/// exclude the end. CLI11 prefixes the error with the flag's name:
/// "--rate: must be a finite number in (0, 1e+06] (got 'nan')".
CLI::Validator finite_in(double lo, double hi, bool open_lo = false, bool open_hi = false);

/// A finite number in (0, hi].
inline CLI::Validator finite_positive(double hi) { return finite_in(0.0, hi, true, false); }

/// A known start, `SEGMENT,S_M[,V_MPS]`, as `--start` of `replay` and
/// `track --log` take it.
struct StartFlag {
  unsigned segment = 0;
  double s_m = 0.0;
  double v_mps = 0.0;  ///< 0 when not given
};

/// Parses `--start`: a segment id, s in [0, 1e7] m, v in [0, 100] m/s (as
/// the attitude log's speed), nothing else. The error names the flag and
/// quotes the value short.
Result<StartFlag> parse_start_flag(const std::string& text);

}  // namespace terraloc::cli
