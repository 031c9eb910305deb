// CLI11 checks shared by the `terraloc` subcommands: a number flag must be
// finite and within its physical range (CLI::Range lets NaN through).
#pragma once

#include <CLI/CLI.hpp>

namespace terraloc::cli {

/// The flag's value is a finite number in [lo, hi]; `open_lo` / `open_hi`
/// exclude the end. CLI11 prefixes the error with the flag's name:
/// "--rate: must be a finite number in (0, 1e+06] (got 'nan')".
CLI::Validator finite_in(double lo, double hi, bool open_lo = false, bool open_hi = false);

/// A finite number in (0, hi].
inline CLI::Validator finite_positive(double hi) { return finite_in(0.0, hi, true, false); }

}  // namespace terraloc::cli
