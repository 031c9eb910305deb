// The tracker's road model from the map's own mismatch model: a surveyed map
// says how far the road as driven departs from it, and the tracker's
// measurement model (R, the offset state b, the particle filters' noise)
// follows that instead of the synthetic defaults (docs/SCIENCE.md "Real roads").
#pragma once

#include "map/attitude_map.hpp"
#include "track/terrain_tracker.hpp"

namespace terraloc {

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
