// Tests of the guard particle filter: option validation, tracking a drive on
// its own, exact continuation from its state, and as the bank's safety net.
#include "track/guard_filter.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <cstring>

#include "map/synth_network.hpp"
#include "map/synth_profile.hpp"
#include "sensor/attitude_sensor.hpp"
#include "sensor/sensor_catalog.hpp"
#include "track/drive_sim.hpp"
#include "study/study_stats.hpp"
#include "track/tracking_run.hpp"

namespace terraloc {
namespace {

const AttitudeMap& test_map() {
  static const AttitudeMap map = default_map();
  return map;
}

TEST(GuardOptions, ValidatesFields) {
  std::string why;
  why = GuardOptions{}.IsValid().error();
  EXPECT_TRUE(why.empty()) << why;
  auto bad = [&](auto edit, const char* word) {
    GuardOptions o;
    edit(o);
    why.clear();
    why = o.IsValid().error();
    EXPECT_FALSE(why.empty()) << word;
    EXPECT_NE(why.find(word), std::string::npos) << why;
  };
  bad([](GuardOptions& o) { o.count = 4; }, "count");
  bad([](GuardOptions& o) { o.block_s = -0.1; }, "block_s");
  bad([](GuardOptions& o) { o.ess_fraction = 0; }, "ess_fraction");
  bad([](GuardOptions& o) { o.r_inflation = 0.5; }, "r_inflation");
  bad([](GuardOptions& o) { o.confident_weight = 1.5; }, "confidence");
  bad([](GuardOptions& o) { o.inject_log_odds = NAN; }, "inject_log_odds");
  bad([](GuardOptions& o) { o.unconfident_far_m = 0; }, "unconfident");
  bad([](GuardOptions& o) { o.calm_count = 8; }, "calm_count");
  bad([](GuardOptions& o) { o.stop.fraction = 1.0; }, "stop.fraction");
  bad([](GuardOptions& o) { o.stop.decel_max_mps2 = 0.5; }, "decel");
  bad([](GuardOptions& o) { o.stop.dwell_mean_s = 0; }, "dwell_mean_s");
  bad([](GuardOptions& o) { o.stop.pull_min_mps2 = NAN; }, "pull_min_mps2");
  bad([](GuardOptions& o) { o.stopped_speed_mps = -1; }, "stopped_speed_mps");
  GuardOptions small;
  small.count = 32;  // a calm count above the count is capped: always the count
  EXPECT_EQ(small.IsValid().error(), "");
  EXPECT_EQ(small.calm_particles(), 32u);
  small.calm_count = 0;
  EXPECT_EQ(small.calm_particles(), 32u);
  TrackerOptions t;
  t.pitch_error.white_var_deg2 = 1e-4;
  t.guard.count = 1;
  why = t.IsValid().error();
  EXPECT_FALSE(why.empty());
  EXPECT_NE(why.find("guard.count"), std::string::npos) << why;
}

struct GuardDrive {
  std::vector<TruthSample> truth;
  std::vector<double> pitch;
  AttitudeErrorModel err;
};

GuardDrive guard_drive(const std::string& sensor, std::uint64_t seed, double stops) {
  GuardDrive g;
  auto road = perturbed_map(test_map(), PerturbOptions{}, seed);
  EXPECT_TRUE(road.ok());
  DriveOptions d;
  d.duration_s = 60.0;
  d.stop_probability = stops;
  auto drive = simulate_drive(*road, d, seed);
  EXPECT_TRUE(drive.ok());
  AttitudeSensorOptions so;
  so.gyro = SensorCatalog::builtin().find(sensor)->gyro;
  AttitudeSensor pitch(so, 0.01, seed + 10);
  for (const TruthSample& t : drive->samples) g.pitch.push_back(pitch.measure(t.pitch_deg, t.pitch_rate_dps));
  g.truth = drive->samples;
  g.err = tracker_options_for(so, 100.0, TrackerOptions{}).pitch_error;
  return g;
}

// On its own, from a known start, the guard follows an ADIS16367 drive
// through stops: at the end its cluster is on the driven segment within 5 m.
TEST(GuardFilter, FollowsADriveOnItsOwn) {
  for (std::uint64_t seed : {1u, 2u}) {
    const GuardDrive g = guard_drive("ADIS16367", seed, 0.3);
    GuardFilter f(test_map(), GuardOptions{}, g.err, 0.025, 2.7, 99);
    const TruthSample& t0 = g.truth.front();
    f.start(t0.segment, t0.s_m, 2.0, t0.v_mps, 1.0, nullptr);
    for (std::size_t k = 1; k < g.truth.size(); ++k)
      f.step(g.truth[k].t_s - g.truth[k - 1].t_s, g.pitch[k], NAN, nullptr);
    const ClusterStats c = f.cluster();
    EXPECT_EQ(c.segment, g.truth.back().segment) << "seed " << seed;
    EXPECT_NEAR(c.s_m, g.truth.back().s_m, 5.0) << "seed " << seed;
    EXPECT_GT(f.updates(), 500u);
  }
}

// A guard set to another's state continues bit for bit (particles, blocks
// and random stream); a damaged state is refused and names the problem.
TEST(GuardFilter, StateContinuesExactlyAndDamageIsRefused) {
  const GuardDrive g = guard_drive("HG1700", 3, 0.5);
  GuardOptions o;
  o.count = 64;
  o.stops = true;  // the stop proposal's phases are part of the state
  GuardFilter a(test_map(), o, g.err, 0.025, 2.7, 5);
  const TruthSample& t0 = g.truth.front();
  a.start(t0.segment, t0.s_m, 2.0, t0.v_mps, 1.0, nullptr);
  GuardFilter b(test_map(), o, g.err, 0.025, 2.7, 12345);
  for (std::size_t k = 1; k < g.truth.size(); ++k) {
    const double dt = g.truth[k].t_s - g.truth[k - 1].t_s;
    if (k == 1234) {
      const Status st = b.set_state(a.state());
      ASSERT_TRUE(st) << st.error();
    }
    const bool ua = a.step(dt, g.pitch[k], NAN, nullptr);
    if (k < 1234) continue;
    ASSERT_EQ(ua, b.step(dt, g.pitch[k], NAN, nullptr)) << k;
    const ClusterStats ca = a.cluster(), cb = b.cluster();
    ASSERT_EQ(ca.segment, cb.segment) << k;
    ASSERT_EQ(std::memcmp(&ca.s_m, &cb.s_m, sizeof(double)), 0) << k;
  }
  GuardFilter::State s = a.state();
  s.cloud.v[3] = -1.0;
  Status st = b.set_state(s);
  EXPECT_FALSE(st);
  EXPECT_NE(st.error().find("guard particle"), std::string::npos);
  s = a.state();
  for (auto& w : s.rng.s) w = 0;
  st = b.set_state(s);
  EXPECT_FALSE(st);
  EXPECT_NE(st.error().find("random"), std::string::npos);
  s = a.state();
  s.cloud.resize(10);
  st = b.set_state(s);
  EXPECT_FALSE(st);
  EXPECT_NE(st.error().find("count"), std::string::npos);
  // The stop proposal's phases: present with guard.stops, each in range.
  s = a.state();
  ASSERT_TRUE(s.cloud.has_phases());
  s.cloud.phase[5] = static_cast<StopPhase>(7);
  st = b.set_state(s);
  EXPECT_FALSE(st);
  EXPECT_NE(st.error().find("stop phase"), std::string::npos) << st.error();
  s = a.state();
  s.cloud.phase.clear();
  s.cloud.decel.clear();
  st = b.set_state(s);
  EXPECT_FALSE(st);
  EXPECT_NE(st.error().find("guard.stops"), std::string::npos) << st.error();
}

// The stop proposal: on drives that stop at every junction, the guard alone
// (from a known start) is within 5 m and confident for more of the dwell
// blocks with it than with the speed random walk alone, and its braking
// counter moves only with it.
TEST(GuardFilter, StopProposalMakesTheDwellConfident) {
  std::size_t near_conf[2] = {0, 0}, dwell_blocks = 0;
  for (std::uint64_t seed : {1u, 2u, 3u}) {
    const GuardDrive g = guard_drive("ADIS16367", seed, 1.0);
    for (int with : {0, 1}) {
      GuardOptions o;
      o.stops = with == 1;
      GuardFilter f(test_map(), o, g.err, 0.025, 2.7, 99 + seed);
      const TruthSample& t0 = g.truth.front();
      f.start(t0.segment, t0.s_m, 2.0, t0.v_mps, 1.0, nullptr);
      std::size_t proposals = 0;
      for (std::size_t k = 1; k < g.truth.size(); ++k) {
        if (!f.step(g.truth[k].t_s - g.truth[k - 1].t_s, g.pitch[k], NAN, nullptr)) continue;
        proposals += f.block_stop_proposals();
        const TruthSample& t = g.truth[k];
        if (t.v_mps > 0.0) continue;
        if (with == 1) ++dwell_blocks;
        const ClusterStats c = f.cluster();
        if (c.segment == t.segment && std::abs(c.s_m - t.s_m) < 5.0 && f.confident(c)) ++near_conf[with];
      }
      if (with == 1) EXPECT_GT(proposals, 0u) << "seed " << seed;
      else EXPECT_EQ(proposals, 0u) << "seed " << seed;
    }
  }
  ASSERT_GT(dwell_blocks, 100u);
  std::printf("dwell blocks %zu, near and confident: %zu without, %zu with the stop proposal\n", dwell_blocks,
              near_conf[0], near_conf[1]);
  EXPECT_GT(near_conf[1], near_conf[0] + dwell_blocks / 10);
}

// set_count resamples to the calm count and back; a state taken at the calm
// count restores and continues exactly through both counts; any other count
// is refused.
TEST(GuardFilter, CountChangesAndItsStateRestores) {
  const GuardDrive g = guard_drive("HG1700", 3, 0.0);
  GuardOptions o;
  o.count = 128;
  o.calm_count = 32;
  GuardFilter a(test_map(), o, g.err, 0.025, 2.7, 5);
  const TruthSample& t0 = g.truth.front();
  a.start(t0.segment, t0.s_m, 2.0, t0.v_mps, 1.0, nullptr);
  GuardFilter b(test_map(), o, g.err, 0.025, 2.7, 99);
  // Alternately 4 s calm and 4 s full; b restored from a once calm.
  auto want = [&](std::size_t k) { return (k / 400) % 2 ? o.count : o.calm_count; };
  const std::size_t k0 = 1010;  // in a calm stretch (800–1199)
  std::size_t sizes_seen[2] = {0, 0};
  for (std::size_t k = 1; k < g.truth.size(); ++k) {
    const double dt = g.truth[k].t_s - g.truth[k - 1].t_s;
    if (k == k0) {
      ASSERT_EQ(a.size(), o.calm_count);
      const Status st = b.set_state(a.state());
      ASSERT_TRUE(st) << st.error();
    }
    if (a.step(dt, g.pitch[k], NAN, nullptr)) {
      a.set_count(want(k));
      ASSERT_EQ(a.size(), want(k)) << k;
    }
    if (k < k0) continue;
    if (b.step(dt, g.pitch[k], NAN, nullptr)) b.set_count(want(k));
    ASSERT_EQ(a.size(), b.size()) << k;
    sizes_seen[a.size() == o.count]++;
    const ClusterStats ca = a.cluster(), cb = b.cluster();
    ASSERT_EQ(ca.segment, cb.segment) << k;
    ASSERT_EQ(std::memcmp(&ca.s_m, &cb.s_m, sizeof(double)), 0) << k;
    ASSERT_EQ(std::memcmp(&ca.weight, &cb.weight, sizeof(double)), 0) << k;
  }
  EXPECT_GT(sizes_seen[0], 100u);
  EXPECT_GT(sizes_seen[1], 100u);
  GuardFilter::State s = a.state();
  s.cloud.resize(64);
  const Status st = b.set_state(s);
  EXPECT_FALSE(st);
  EXPECT_NE(st.error().find("calm_count"), std::string::npos) << st.error();
}

// The safety net: ADIS16367 seed 3 with stops (tuning set) loses the vehicle
// without the guard (final error hundreds of metres) and keeps it with it,
// the guard having corrected the bank.
TEST(GuardFilter, KeepsAnAdisDriveTheBankAloneLoses) {
  RunOptions o;
  o.sensor.gyro = SensorCatalog::builtin().find("ADIS16367")->gyro;
  o.drive.duration_s = 150.0;
  o.drive.stop_probability = 0.3;
  o.seed = 3;
  for (bool guard : {false, true}) {
    o.tracker.guard.enabled = guard;
    auto r = run_tracking(test_map(), o);
    ASSERT_TRUE(r.ok()) << r.error();
    if (guard) {
      EXPECT_LT(r->final_abs_error_m, kLostFinalErrorM);
      EXPECT_GT(r->counters.guard_corrections, 0u);
    } else {
      EXPECT_GT(r->final_abs_error_m, kLostFinalErrorM) << "(without the guard)";
      EXPECT_EQ(r->counters.guard_corrections, 0u);
    }
  }
}

}  // namespace
}  // namespace terraloc
