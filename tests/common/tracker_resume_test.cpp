// Tests of resuming a tracker from a published status after a gap, the way a
// sharded server adopts the vehicles of a killed peer
// (server/app/peer_status_cache.cpp, SessionManager::open_held): start_known
// from the last status's segment, s, σ_s ≥ 5 m widened by 30 % of the gap's
// distance, v, σ_v 3 m/s at the last sample's time, then the samples after
// the gap.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include "core/random.hpp"
#include "map/synth_network.hpp"
#include "map/synth_profile.hpp"
#include "sensor/attitude_sensor.hpp"
#include "sensor/sensor_catalog.hpp"
#include "track/drive_sim.hpp"
#include "track/terrain_tracker.hpp"
#include "track/resume_run.hpp"
#include "track/tracking_run.hpp"

namespace terraloc {
namespace {

const AttitudeMap& test_map() {
  static const AttitudeMap map = default_map();
  return map;
}

ResumeResult resume_run(std::size_t i, double resume_at_s, double gap_s) {
  auto r = resume_after_gap(test_map(), i, resume_at_s, gap_s);
  EXPECT_TRUE(r.ok()) << (r.ok() ? "" : r.error());
  return r.ok() ? *r : ResumeResult{INFINITY, INFINITY, {}};
}

}  // namespace

// The sharded takeover tests kill a server 25 s into the fleet's drive; its
// vehicles resume from the status published some 24–27 s in, 3.5 s later.
// Every vehicle of that fleet resumed from any of those statuses tracks
// again: within a few metres after the resume, a few decimetres at the end.
// (Started as one wide UKF, vehicle 9 resumed from 25.5–27 s ended 318 m off
// and the takeover test saw a drive's RMS error of 116 m.)
TEST(TrackerResume, FromAPublishedStatusAfterAGapTracksAgain) {
  for (std::size_t i = 0; i < 12; ++i)
    for (double t = 24.0; t <= 27.0; t += 0.5) {
      const ResumeResult r = resume_run(i, t, 3.5);
      EXPECT_LT(r.rms_after_m, 10.0) << "vehicle " << i << " status at " << t << " s: v " << r.hint.v_mps
                                     << ", segment " << r.hint.segment << " s " << r.hint.s_m;
      EXPECT_LT(r.final_abs_m, 1.0) << "vehicle " << i << " status at " << t << " s";
    }
}

// The measurements that sweep the resume time and the restart fleet's gap
// are bench/resume_bench.cpp (terraloc_bench_resume sweep | gap).

}  // namespace terraloc
