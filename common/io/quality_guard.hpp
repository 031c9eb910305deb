// The guard band of a quality column: a row that passes it but lies within
// a short time of a row that fails it has an attitude of doubtful quality too.
// A GNSS receiver flags a lost RTK fix only once its ambiguity checks fail,
// after its solution has already degraded. On the six I-376 passes the
// pitch change over 0.5 s between "fixed" rows within 1 s of a failing row
// has a p95 of 0.90° (715 pairs), against 0.52° more than 5 s from any
// (9,426 pairs); the two largest pulls on the pass pairs (a 1.7° and a 2.5°
// step in under 1.5 s) came from the last "fixed" rows before a loss
// (docs/SCIENCE.md "Real roads"). Used by the attitude log reader and the
// survey import alike.
#pragma once

#include <algorithm>
#include <vector>

namespace terraloc::io {

/// Default guard band [s] on either side of a row failing the quality column.
inline constexpr double kDefaultQualityGuardS = 1.0;

/// True when a time of `failed_t` (ascending) lies within ±guard_s of t.
inline bool near_quality_failure(const std::vector<double>& failed_t, double t, double guard_s) {
  if (!(guard_s > 0) || failed_t.empty()) return false;
  const auto it = std::lower_bound(failed_t.begin(), failed_t.end(), t - guard_s);
  return it != failed_t.end() && *it <= t + guard_s;
}

}  // namespace terraloc::io
