// A tracker resumed after a sample gap, as a takeover resumes a killed
// server's vehicle from its last published status: the experiment behind
// tests/common/tracker_resume_test.cpp and bench/resume_bench.cpp.
#pragma once

#include <cstddef>

#include "core/status.hpp"
#include "map/attitude_map.hpp"
#include "track/terrain_tracker.hpp"

namespace terraloc {

struct ResumeResult {
  double rms_after_m = 0.0;  ///< along-road RMS error after the resume (inf: no estimate after it)
  double final_abs_m = 0.0;
  TrackEstimate hint;  ///< what the first tracker published
};

/// Vehicle `i` of `terraloc sim`'s fleet (seed 1, HG1700, 100 Hz, 60 s) on
/// `map`: a first tracker runs until `resume_at_s`, a second one starts from
/// its estimate after `gap_s` without samples (start_known from the last
/// status's segment, s, σ_s ≥ 5 m widened by 30 % of the gap's distance, v,
/// σ_v 3 m/s, as the server's resume hint) and runs to the end.
Result<ResumeResult> resume_after_gap(const AttitudeMap& map, std::size_t i, double resume_at_s, double gap_s);

}  // namespace terraloc
