// Gauss–Markov correlation time from the autocorrelation of the low-passed
// rate signal (1/e lag), with a rough interval from independent segments.
#pragma once

#include <cstddef>
#include <vector>

#include "core/status.hpp"

namespace terraloc::allan {

/// Correlation time estimate and how it was read.
struct CorrelationTime {
  double Tc_s = 0.0;
  double lo_s = 0.0;           ///< rough interval: Tc ± z·sd(segment Tc)/√segments
  double hi_s = 0.0;
  std::size_t segments = 0;    ///< segments that gave a value (0 = no interval)
  double window_s = 0.0;       ///< low-pass (block average) length used
};

/// Estimates Tc of the correlated part of `rate`:
/// 1. low-pass and decimate: block means over `window_s` (≥ 1 sample);
/// 2. normalized autocorrelation ρ(k) of the block means (mean removed);
/// 3. Tc = (k* − 1)·window, k* the first lag (linearly interpolated) where
///    ρ(k) ≤ ρ(1)/e. Referencing lag 1 instead of lag 0 removes the white
///    noise (uncorrelated between blocks) and the block-averaging factor,
///    both of which only scale ρ(k ≥ 1) of an exponential.
/// The interval repeats the estimate on `segments` equal parts of the log.
/// Lags are searched up to a quarter of the block count; no crossing = error.
Result<CorrelationTime> correlation_time(const std::vector<double>& rate, double dt_s, double window_s,
                                         int segments, double level);

}  // namespace terraloc::allan
