// The tracker's road model from the map's own mismatch model: a surveyed map
// says how far the road as driven departs from it, and the tracker's
// measurement model (R, the offset state b, the particle filters' noise)
// follows that instead of the synthetic defaults (docs/SCIENCE.md "Real roads").
#pragma once

#include "map/attitude_map.hpp"
#include "track/terrain_tracker.hpp"

namespace terraloc {

/// The odometer's correlated speed error on a surveyed road [m/s], over
/// 30 s: what a drive's odometer departs from the map's s (its lane on the
/// curves, its path against the survey's), measured on the 14 same-direction
/// pairs of the I-376 passes with bench/odometer_error.py (the median pair's
/// 30-s-mean error 0.031 m/s RMS, as a 30 s Gauss–Markov std 0.0355 m/s;
/// range 0.027–0.059). Was 0.02, below every pair.
inline constexpr double kSurveyedOdometerCorrStdMps = 0.035;

/// `o` with the measurement model of a map whose mismatch model is known:
/// the long-wave offset into the b state, the rest as correlated noise in R
/// (inflated by the samples per its correlation length, no cap), adaptive R
/// on, the odometer's correlated error, and the guard particle filter and
/// the windowed re-match off (both weigh block means as if the mismatch were
/// white at their block scale; on the I-376 passes they drew confident
/// clusters onto stretches 15–30 m off). Unchanged when the model is unknown
/// or o.use_map_mismatch is false. Idempotent.
TrackerOptions apply_road_model(TrackerOptions o, const MismatchModel& m);

}  // namespace terraloc
