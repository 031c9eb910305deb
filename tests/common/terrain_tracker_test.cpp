// Tests of the terrain tracker: end-to-end tracking runs on the default map
// (known and unknown start, intersections, route hint) and input rejection.
#include "track/terrain_tracker.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include "sensor/sensor_catalog.hpp"
#include "map/synth_network.hpp"
#include "track/standstill_detector.hpp"
#include "track/tracking_run.hpp"
#include "study/study_stats.hpp"
#include "core/random.hpp"

namespace terraloc {
namespace {

RunOptions run_options(const std::string& sensor, std::uint64_t seed) {
  const SensorCatalog& cat = SensorCatalog::builtin();
  const SensorProfile* p = cat.find(sensor);
  EXPECT_NE(p, nullptr) << sensor;
  RunOptions o;
  if (p != nullptr) o.sensor.gyro = p->gyro;
  o.drive.duration_s = 150.0;
  o.seed = seed;
  return o;
}

const AttitudeMap& test_map() {
  static const AttitudeMap map = default_map();
  return map;
}

RunResult run(const RunOptions& o) {
  auto r = run_tracking(test_map(), o);
  EXPECT_TRUE(static_cast<bool>(r)) << (r ? std::string() : r.error());
  return r ? *r : RunResult{};
}

// (a) Tactical grade, known start, stops at 30 % of the intersections on the
// rough default map: every seed of 1..10 holds the vehicle to sub-metre mean
// error (measured 0.08–0.30 m). Before the acceleration state and the capped
// divergence monitor seed 6 lost the vehicle at a junction pull-away (283 m)
// and seed 5 lagged one by 16 m.
TEST(TerrainTracker, TacticalThroughStopsHoldsEverySeed) {
  for (std::uint64_t seed = 1; seed <= 10; ++seed) {
    const RunResult r = run(run_options("tactical", seed));
    EXPECT_LT(r.mean_abs_error_m, 0.5) << "seed " << seed;
    EXPECT_LT(r.final_abs_error_m, 1.0) << "seed " << seed;
    EXPECT_EQ(r.counters.relocations, 0u) << "seed " << seed;
  }
}

// (a2) A recurring disagreement is not a refusal when the guard's moving
// cluster is ahead of a bank that fell behind on its own road (> 2 m/s
// faster): it corrects the bank again. Tactical seed 908 with stops: after a
// pull-away the bank's speed decayed towards 0 while the vehicle accelerated;
// refused, the right guard was re-drawn 10 m behind and the drive ended
// 800 m off (mean 387 m). With the rule: mean 0.39 m, final 0.23 m.
// A cluster on another branch is still refused: Landmark10 seed 1004 without
// stops, where the rule without its branch condition let a wrong one at
// 18.7-20.5 m/s correct a right bank (mean 398.9 m); as built 0.33 m.
// Without the rule the first half fails (386.7 m), without the branch
// condition the second.
TEST(TerrainTracker, GuardAheadOfABankThatFellBehindOnItsRoadCorrectsIt) {
  const RunResult behind = run(run_options("tactical", 908));
  EXPECT_LT(behind.mean_abs_error_m, 1.0);
  EXPECT_LT(behind.final_abs_error_m, 1.0);
  RunOptions o = run_options("Landmark10", 1004);
  o.drive.stop_probability = 0.0;
  const RunResult other_branch = run(o);
  EXPECT_LT(other_branch.mean_abs_error_m, 1.0);
  EXPECT_LT(other_branch.final_abs_error_m, 1.0);
}

// (a3) Without stops every tactical seed of 1..10 tracks to about a decimetre
// (0.07–0.09 m measured).
TEST(TerrainTracker, TacticalWithoutStopsTracksAllSeeds) {
  for (std::uint64_t seed = 1; seed <= 10; ++seed) {
    RunOptions o = run_options("tactical", seed);
    o.drive.stop_probability = 0.0;
    const RunResult r = run(o);
    EXPECT_LT(r.mean_abs_error_m, 0.15) << "seed " << seed;
  }
}

// (a4) The standstill detector: a constant pitch with white noise is a stop,
// a pull-away ends it, a moving vehicle's pitch never enters it.
TEST(StandstillDetector, EntersOnConstantPitchAndLeavesOnPullAway) {
  Rng rng(7);
  const double sd = 0.01;
  StandstillDetector d(50, 20, sd * sd, 4.0, 1e-3);
  bool entered = false;
  for (int i = 0; i < 300; ++i) entered = d.push(1.0 + sd * rng.normal(), true) || entered;
  EXPECT_TRUE(entered);
  EXPECT_TRUE(d.stopped());
  bool left = false;
  for (int i = 0; i < 100 && !left; ++i) {
    d.push(1.0 + 0.002 * i + sd * rng.normal(), false);  // attitude ramps as the vehicle rolls off
    left = d.take_left();
  }
  EXPECT_TRUE(left);
  EXPECT_FALSE(d.stopped());
}

TEST(StandstillDetector, NeverEntersWhileTheAttitudeChanges) {
  Rng rng(8);
  const double sd = 0.01;
  StandstillDetector d(50, 20, sd * sd, 4.0, 1e-3);
  for (int i = 0; i < 1000; ++i) EXPECT_FALSE(d.push(0.003 * i + sd * rng.normal(), true)) << i;  // 0.3 °/s: rolling onto a grade
}

// A vehicle rolling over road texture whose two window means happen to agree
// (here a ripple of exactly two periods per window) is not stopped: its
// samples spread far beyond the white noise. The mean test alone entered.
TEST(StandstillDetector, NeverEntersOnTextureWithEqualWindowMeans) {
  Rng rng(9);
  const double sd = 0.01;
  StandstillDetector d(50, 20, sd * sd, 4.0, 1e-3);
  for (int i = 0; i < 1000; ++i)
    EXPECT_FALSE(d.push(1.0 + 0.1 * std::sin(2.0 * 3.141592653589793 * i / 25.0) + sd * rng.normal(), true)) << i;
}

TEST(StandstillDetector, NeedsALowSpeedEstimate) {
  StandstillDetector d(50, 20, 1e-4, 4.0, 1e-3);
  for (int i = 0; i < 300; ++i) EXPECT_FALSE(d.push(1.0, false));
}

// (b) ADIS16367 (MEMS) on the rough map through stops, window match on (the
// default), over 20 seeds drawn from Rng(19) (not hand-picked): few drives
// lost (final error above the study's loss threshold) and a median mean
// error of a few metres, with and without the guard's stop proposal.
// Measured over the first 60 seeds of that generator (150 s drives):
//   stop proposal (default): 2 of 60 lost, median mean error 2.7 m; of the
//     first 20: 0 lost, median 2.45 m; every drive used the proposal;
//   without it (--no-guard-stops): 5 of 60 lost, median 3.0 m; of the
//     first 20: 3 lost, median 3.0 m.
// The bounds (3 and 6 lost of 20, median below 5 m) leave that margin.
// (This replaces pinned seeds 1, 7, 9, 10 with seed 10 exempt from the mean
// bound: it kept 80 m mean without the proposal, 5.9 m with it.)
TEST(TerrainTracker, AdisThroughStopsKeepsMostVehiclesOverRandomSeeds) {
  Rng gen(19);
  std::vector<std::uint64_t> seeds(20);
  for (auto& s : seeds) s = gen.next_u64();
  for (bool stops : {true, false}) {
    std::vector<double> mean_err;
    std::size_t lost = 0, proposing = 0;
    for (std::uint64_t seed : seeds) {
      RunOptions o = run_options("ADIS16367", seed);
      ASSERT_TRUE(o.tracker.guard.stops);  // the default
      o.tracker.guard.stops = stops;
      const RunResult r = run(o);
      mean_err.push_back(r.mean_abs_error_m);
      if (r.final_abs_error_m > kLostFinalErrorM) ++lost;
      if (r.counters.guard_stop_proposals > 0) ++proposing;
    }
    std::sort(mean_err.begin(), mean_err.end());
    const double median = mean_err[mean_err.size() / 2];
    const char* which = stops ? "with the stop proposal" : "without the stop proposal";
    EXPECT_LE(lost, stops ? 3u : 6u) << which;
    EXPECT_LT(median, 5.0) << which;
    EXPECT_EQ(proposing, stops ? seeds.size() : 0u) << which;
  }
}

// (b2) Without stops the ADIS16367 keeps the vehicle on seeds 1–8 of 1..10
// (mean 1.9–4.1 m measured; seed 6 was lost before the acceleration state).
TEST(TerrainTracker, AdisWithoutStopsKeepsTheVehicle) {
  for (std::uint64_t seed = 1; seed <= 8; ++seed) {
    RunOptions o = run_options("ADIS16367", seed);
    o.drive.stop_probability = 0.0;
    const RunResult r = run(o);
    EXPECT_LT(r.final_abs_error_m, kLostFinalErrorM) << "seed " << seed;
    EXPECT_LT(r.mean_abs_error_m, 6.0) << "seed " << seed;
  }
}

// (b3) The windowed re-match (opt-in) keeps the ADIS16367 on seed 9 without
// stops, which the tracker without it loses: σ_s grows to 20 m on a weakly
// textured stretch and the bank takes the wrong branch 24 m early. (Seed 10,
// a speed collapse behind a moving vehicle at 113 s, is lost with and
// without it; over held-out seeds 31–60 it loses as many runs as it keeps,
// docs/SCIENCE.md.)
TEST(TerrainTracker, AdisWindowMatchKeepsSeedNine) {
  for (bool window : {false, true}) {
    RunOptions o = run_options("ADIS16367", 9);
    o.drive.stop_probability = 0.0;
    o.tracker.window.enabled = window;
    o.tracker.guard.enabled = false;  // the window match alone (the guard keeps this seed too)
    const RunResult r = run(o);
    if (window) {
      EXPECT_LT(r.final_abs_error_m, kLostFinalErrorM);
      EXPECT_LT(r.mean_abs_error_m, 6.0);
      EXPECT_GT(r.counters.rematches, 0u);
    } else {
      EXPECT_GT(r.final_abs_error_m, kLostFinalErrorM) << "(without the window match)";
    }
  }
}

// (b4) With the window match on the tactical profile through stops is as
// before: every seed of 1..10 below 0.5 m mean (0.08–0.30 m measured).
TEST(TerrainTracker, WindowMatchLeavesTacticalThroughStopsAlone) {
  for (std::uint64_t seed = 1; seed <= 10; ++seed) {
    RunOptions o = run_options("tactical", seed);
    o.tracker.window.enabled = true;
    const RunResult r = run(o);
    EXPECT_LT(r.mean_abs_error_m, 0.5) << "seed " << seed;
    EXPECT_EQ(r.counters.relocations, 0u) << "seed " << seed;
  }
}

// (c) Intersections (with stops) without a route hint: every branch decision
// correct on drives that resolve 4–5 junctions (seeds 1, 3, 8). On other seeds
// the bank keeps a junction's losers below the prune weight and records no
// decision, while the estimate follows the driven branch.
TEST(TerrainTracker, PicksTheDrivenBranches) {
  for (std::uint64_t seed : {1u, 3u, 8u}) {
    const RunResult r = run(run_options("tactical", seed));
    EXPECT_GE(r.branch_decisions, 4u) << "seed " << seed;
    EXPECT_EQ(r.branch_decisions_correct, r.branch_decisions) << "seed " << seed;
  }
}

// (d) Unknown start, with stops: the particle filter hands over after 45–55 m
// and the tracker ends within 1 m. Seeds 5 and 9 found the wrong place first
// with 2 particles per metre (below); with the default 6 their first fix is
// right.
TEST(TerrainTracker, UnknownStartConverges) {
  for (std::uint64_t seed : {1u, 3u, 5u, 8u, 9u, 10u}) {
    RunOptions o = run_options("tactical", seed);
    o.unknown_start = true;
    const RunResult r = run(o);
    EXPECT_TRUE(r.converged) << "seed " << seed;
    EXPECT_LT(r.converged_after_m, 100.0) << "seed " << seed;
    EXPECT_LT(r.final_abs_error_m, 1.0) << "seed " << seed;
  }
}

// (d2) With the search at 2 particles per metre (28,800 on this map, the
// density before 2026-12-15) the first fix of seeds 5 and 9 is a wrong place
// (612 and 769 m off); the probation after it restarts the search and the
// tracker ends on the vehicle. Before the probation both ended hundreds of
// metres off.
TEST(TerrainTracker, WrongFirstFixOfAnUnknownStartIsSearchedAgain) {
  for (std::uint64_t seed : {5u, 9u}) {
    RunOptions o = run_options("tactical", seed);
    o.unknown_start = true;
    o.tracker.particles.count = 28800;
    const RunResult r = run(o);
    EXPECT_TRUE(r.converged) << "seed " << seed;
    EXPECT_GE(r.counters.relocations, 1u) << "seed " << seed;
    EXPECT_LT(r.final_abs_error_m, 1.0) << "seed " << seed;
  }
}

// (e) Bad input is rejected and changes nothing.
TEST(TerrainTracker, RejectsBadInputAndLeavesTheEstimate) {
  const SensorCatalog& cat = SensorCatalog::builtin();
  AttitudeSensorOptions so;
  so.gyro = cat.find("tactical")->gyro;
  TrackerOptions topt = tracker_options_for(so, 100.0, TrackerOptions{});
  ASSERT_EQ(topt.IsValid().error(), "");
  const AttitudeMap map = default_map();
  TerrainTracker t(map, topt);
  t.start_known(0, 50.0, 1.0, 10.0, 0.5, 0.0);
  AttitudeSample z;
  z.t_s = 0.01;
  z.pitch_deg = map.pitch(0, 50.1).value_deg;
  ASSERT_NE(t.step(z), SampleVerdict::kRejectedInput);
  const TrackEstimate before = t.estimate();

  for (double bad : {NAN, INFINITY, -INFINITY}) {
    AttitudeSample b = z;
    b.t_s = 0.02;
    b.pitch_deg = bad;
    EXPECT_EQ(t.step(b), SampleVerdict::kRejectedInput);
  }
  for (double bad_t : {0.01, 0.005, -1.0}) {
    AttitudeSample b = z;
    b.t_s = bad_t;
    EXPECT_EQ(t.step(b), SampleVerdict::kRejectedTime);
  }
  const TrackEstimate after = t.estimate();
  EXPECT_EQ(after.t_s, before.t_s);
  EXPECT_EQ(after.segment, before.segment);
  EXPECT_EQ(after.s_m, before.s_m);
  EXPECT_EQ(after.sigma_s_m, before.sigma_s_m);
  EXPECT_EQ(after.v_mps, before.v_mps);
  EXPECT_EQ(t.counters().rejected_input, 3u);
  EXPECT_EQ(t.counters().rejected_time, 3u);
}

// (f) With the driven route as a hint, the tracker follows it through the
// intersections without a wrong-branch sample.
TEST(TerrainTracker, RouteHintFollowsTheRoute) {
  for (std::uint64_t seed : {3u, 7u}) {
    RunOptions o = run_options("tactical", seed);
    o.route_hint = true;
    const RunResult r = run(o);
    EXPECT_LT(r.mean_abs_error_m, 1.0) << "seed " << seed;
    EXPECT_EQ(r.wrong_branch_samples, 0u) << "seed " << seed;
    EXPECT_GT(r.distance_m, 600.0) << "seed " << seed;  // several 300 m blocks: intersections crossed
  }
}

// The along-road error of an estimate just past a junction on a branch the
// vehicle did not take is the way round by that junction, also when the
// route drove that branch earlier: the nearer of the two readings counts
// (ADIS16367 seed 488 with stops had scored a 2 m wrong branch as 1187 m).
TEST(TrackingRun, WrongBranchScoredByTheJunctionNotAnEarlierVisit) {
  const AttitudeMap& map = test_map();
  // A segment a whose end node has two outgoing segments b and c.
  SegmentId a = kNoSegment, b = kNoSegment, c = kNoSegment;
  for (SegmentId i = 0; i < map.segment_count() && a == kNoSegment; ++i) {
    const auto& out = map.outgoing(map.segment(i).end);
    if (out.size() >= 2) a = i, b = out[0], c = out[1];
  }
  ASSERT_NE(a, kNoSegment);
  // The route: c first (driven long ago), then a and b.
  Drive d;
  d.route = {c, a, b};
  const double la = map.segment(a).length_m, lc = map.segment(c).length_m;
  d.route_start = {0.0, lc, lc + la};
  TruthSample t{};
  t.segment = a;
  t.s_m = la - 1.0;
  t.distance_m = lc + la - 1.0;
  t.route_index = 1;
  d.samples.push_back(t);
  bool wrong = false;
  // On c 1.5 m past the junction: 1 m back to it plus 1.5 m beyond.
  EXPECT_NEAR(along_road_error(map, d, 0, c, 1.5, &wrong), 2.5, 1e-9);
  EXPECT_TRUE(wrong);
  // On a itself: the plain difference, not a wrong branch.
  EXPECT_NEAR(along_road_error(map, d, 0, a, la - 3.0, &wrong), 2.0, 1e-9);
  EXPECT_FALSE(wrong);
  // On c 2 m before its end: the earlier visit reads la + 1 m, the way by
  // the junction lc - 1 m; the nearer one counts.
  const double far = along_road_error(map, d, 0, c, lc - 2.0, &wrong);
  EXPECT_NEAR(std::abs(far), std::min(la + 1.0, lc - 1.0), 1e-9);
  EXPECT_EQ(wrong, lc - 1.0 < la + 1.0);
}

}  // namespace
}  // namespace terraloc
