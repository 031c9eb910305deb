// Tests of resuming a tracker from a published status after a gap, the way a
// sharded server adopts the vehicles of a killed peer (server/main.cpp
// resume_hint, SessionManager::open_held): start_known from the last status's
// segment, s, σ_s ≥ 5 m widened by 30 % of the gap's distance, v, σ_v 3 m/s at
// the last sample's time, then the samples after the gap.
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
#include "track/tracking_run.hpp"

namespace terraloc {
namespace {

const AttitudeMap& test_map() {
  static const AttitudeMap map = default_map();
  return map;
}

struct ResumeResult {
  double rms_after_m = 0.0;  ///< along-road error after the resume
  double final_abs_m = 0.0;
  TrackEstimate hint;  ///< what the first tracker published
};

// Vehicle `i` of `terraloc sim`'s fleet (seed 1, HG1700, 100 Hz, 60 s): a
// first tracker runs until `resume_at_s`, a second one starts from its
// estimate after `gap_s` without samples and runs to the end.
ResumeResult resume_run(std::size_t i, double resume_at_s, double gap_s) {
  const AttitudeMap& map = test_map();
  const SensorCatalog& cat = SensorCatalog::builtin();
  const SensorProfile* p = cat.find("HG1700");
  EXPECT_NE(p, nullptr);
  auto road = perturbed_map(map, PerturbOptions{}, Rng::stream(1, 1).next_u64());
  EXPECT_TRUE(static_cast<bool>(road));
  DriveOptions d;
  d.duration_s = 60.0;
  const std::uint64_t seed = 1000 + i;
  auto dr = simulate_drive(*road, d, Rng::stream(seed, 2).next_u64());
  EXPECT_TRUE(static_cast<bool>(dr));
  AttitudeSensorOptions so;
  so.gyro = p->gyro;
  const double dt = 1.0 / d.rate_hz;
  AttitudeSensor pitch(so, dt, Rng::stream(seed, 3).next_u64());
  AttitudeSensor roll(so, dt, Rng::stream(seed, 4).next_u64());
  const TrackerOptions topt = tracker_options_for(so, d.rate_hz, TrackerOptions{});

  TerrainTracker first(map, topt);
  const TruthSample& t0 = dr->samples.front();
  first.start_known(t0.segment, t0.s_m, 2.0, t0.v_mps, 1.0, t0.t_s - dt);
  TerrainTracker second(map, topt);
  ResumeResult r;
  bool resumed = false;
  double sum_e2 = 0.0;
  std::size_t n = 0;
  for (std::size_t k = 0; k < dr->samples.size(); ++k) {
    const TruthSample& ts = dr->samples[k];
    AttitudeSample z;
    z.t_s = ts.t_s;
    z.pitch_deg = pitch.measure(ts.pitch_deg, ts.pitch_rate_dps);
    if (std::isfinite(ts.roll_deg)) z.roll_deg = roll.measure(ts.roll_deg, ts.roll_rate_dps);
    if (ts.t_s <= resume_at_s) {
      first.step(z);
      r.hint = first.estimate();
      continue;
    }
    if (ts.t_s <= resume_at_s + gap_s) continue;  // lost with the killed server
    if (!resumed) {
      const TrackEstimate& h = r.hint;
      const double sigma_s = std::max(h.sigma_s_m, 5.0) + 0.3 * std::max(h.v_mps, 0.0) * (ts.t_s - h.t_s);
      second.start_known(h.segment, std::clamp(h.s_m, 0.0, map.segment(h.segment).length_m), sigma_s,
                         std::max(h.v_mps, 0.0), 3.0, h.t_s);
      resumed = true;
    }
    second.step(z);
    const TrackEstimate e = second.estimate();
    if (e.segment == kNoSegment) continue;
    bool wrong = false;
    const double err = along_road_error(map, *dr, k, e.segment, e.s_m, &wrong);
    sum_e2 += err * err;
    ++n;
    r.final_abs_m = std::abs(err);
  }
  EXPECT_GT(n, 0u);
  r.rms_after_m = n > 0 ? std::sqrt(sum_e2 / static_cast<double>(n)) : INFINITY;
  return r;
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
