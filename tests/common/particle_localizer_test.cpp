// Tests of the network-wide particle filter (track/particle_localizer.hpp):
// option checks, particle placement, reproducibility per seed, and
// convergence on synthetic drives over default_map().
#include "track/particle_localizer.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include "core/random.hpp"
#include "map/synth_network.hpp"
#include "map/synth_profile.hpp"
#include "sensor/attitude_sensor.hpp"
#include "sensor/sensor_catalog.hpp"
#include "track/drive_sim.hpp"
#include "track/sensor_model.hpp"
#include "track/terrain_tracker.hpp"
#include "track/tracking_run.hpp"

namespace terraloc {
namespace {

const AttitudeMap& test_map() {
  static const AttitudeMap map = default_map();
  return map;
}

// A drive on a perturbed copy of the map (the road as driven), measured by
// `sensor` at 100 Hz: the truth and the measured pitch of every sample.
struct MeasuredDrive {
  Drive drive;
  std::vector<double> pitch_deg;
  AttitudeErrorModel error;
  ParticleOptions particles;  // as the tracker configures them for this sensor
};

MeasuredDrive measured_drive(const char* sensor, std::uint64_t seed, double duration_s) {
  MeasuredDrive m;
  const SensorProfile* p = SensorCatalog::builtin().find(sensor);
  EXPECT_NE(p, nullptr) << sensor;
  if (p == nullptr) return m;
  auto road = perturbed_map(test_map(), PerturbOptions{}, Rng::stream(seed, 1).next_u64());
  EXPECT_TRUE(static_cast<bool>(road));
  DriveOptions d;
  d.duration_s = duration_s;
  d.stop_probability = 0.0;
  auto dr = simulate_drive(*road, d, Rng::stream(seed, 2).next_u64());
  EXPECT_TRUE(static_cast<bool>(dr));
  if (!road || !dr) return m;
  m.drive = std::move(*dr);
  AttitudeSensorOptions so;
  so.gyro = p->gyro;
  AttitudeSensor pitch(so, 1.0 / d.rate_hz, Rng::stream(seed, 3).next_u64());
  for (const TruthSample& ts : m.drive.samples) m.pitch_deg.push_back(pitch.measure(ts.pitch_deg, ts.pitch_rate_dps));
  const TrackerOptions topt = tracker_options_for(so, d.rate_hz, TrackerOptions{});
  m.error = topt.pitch_error;
  m.particles = topt.particles;
  return m;
}

struct FixResult {
  bool fixed = false;
  double t_s = 0.0;        ///< time of the first fix since the drive began
  double error_m = 0.0;    ///< along-road error of the first fix
  bool wrong_road = false;
};

FixResult localize(const MeasuredDrive& m, const std::vector<SearchRegion>& regions, const ParticleOptions& o,
                   std::uint64_t seed) {
  ParticleLocalizer pf(test_map(), regions, o, m.error, seed);
  FixResult r;
  const double dt = 0.01;
  for (std::size_t k = 0; k < m.drive.samples.size(); ++k) {
    pf.step(dt, m.pitch_deg[k], NAN);
    if (pf.fix()) {
      r.fixed = true;
      r.t_s = m.drive.samples[k].t_s - m.drive.samples.front().t_s;
      r.error_m = std::abs(along_road_error(test_map(), m.drive, k, pf.fix()->segment, pf.fix()->s_m, &r.wrong_road));
      return r;
    }
  }
  return r;
}

TEST(ParticleOptions, DefaultsAreValid) {
  EXPECT_EQ(ParticleOptions{}.IsValid().error(), "");
  EXPECT_TRUE(ParticleOptions{}.IsValid());
}

TEST(ParticleOptions, EachBadFieldIsRefusedWithAReason) {
  struct Case {
    const char* name;
    void (*spoil)(ParticleOptions&);
    const char* reason;
  };
  const Case cases[] = {
      {"count", [](ParticleOptions& o) { o.count = 1000001; }, "particle count"},
      {"v_max = v_min", [](ParticleOptions& o) { o.v_max_mps = o.v_min_mps; }, "v_min < v_max"},
      {"v_min < 0", [](ParticleOptions& o) { o.v_min_mps = -1.0; }, "v_min < v_max"},
      {"v_max NaN", [](ParticleOptions& o) { o.v_max_mps = NAN; }, "v_min < v_max"},
      {"window 0", [](ParticleOptions& o) { o.window_s = 0.0; }, "window_s"},
      {"window NaN", [](ParticleOptions& o) { o.window_s = NAN; }, "window_s"},
      {"accel noise", [](ParticleOptions& o) { o.accel_noise_mps2 = -0.1; }, "noise terms"},
      {"roughen s", [](ParticleOptions& o) { o.roughen_s_m = NAN; }, "noise terms"},
      {"roughen v", [](ParticleOptions& o) { o.roughen_v_mps = -1.0; }, "noise terms"},
      {"r_inflation", [](ParticleOptions& o) { o.r_inflation = 0.5; }, "r_inflation"},
      {"corr length", [](ParticleOptions& o) { o.map_corr_length_m = 1e6; }, "map_corr_length_m"},
      {"sigma s", [](ParticleOptions& o) { o.converge_sigma_m = 0.0; }, "convergence sigmas"},
      {"sigma v", [](ParticleOptions& o) { o.converge_sigma_v_mps = -1.0; }, "convergence sigmas"},
      {"weight 0", [](ParticleOptions& o) { o.converge_weight = 0.0; }, "converge_weight"},
      {"weight > 1", [](ParticleOptions& o) { o.converge_weight = 1.5; }, "converge_weight"},
  };
  for (const Case& k : cases) {
    ParticleOptions o;
    k.spoil(o);
    std::string why;
    why = o.IsValid().error();
    EXPECT_FALSE(why.empty()) << k.name;
    EXPECT_NE(why.find(k.reason), std::string::npos) << k.name << ": " << why;
    EXPECT_FALSE(o.IsValid()) << k.name;
  }
}

// Bad particle options stop a run before it starts, with the reason.
TEST(ParticleOptions, BadOptionsFailATrackingRunCleanly) {
  RunOptions o;
  o.sensor.gyro = SensorCatalog::builtin().find("HG1700")->gyro;
  o.drive.duration_s = 5.0;
  o.unknown_start = true;
  o.tracker.particles.window_s = 0.0;
  const auto r = run_tracking(test_map(), o);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.error(), "tracker: window_s must be > 0");
}

AttitudeErrorModel some_error() {
  AttitudeErrorModel e;
  e.white_var_deg2 = 1e-4;
  e.corr_std_deg = 0.01;
  return e;
}

TEST(ParticleLocalizer, AutomaticCountIsSixPerMetreWithinItsBounds) {
  const AttitudeMap& map = test_map();
  const ParticleOptions o;  // count 0: automatic
  const std::vector<SearchRegion> short_region = {{0, 0.0, 100.0}};
  EXPECT_EQ(ParticleLocalizer(map, short_region, o, some_error(), 1).particle_count(), 5000u);  // floor
  const std::vector<SearchRegion> km = {{0, 0.0, 250.0}, {1, 0.0, 250.0}, {2, 0.0, 250.0}, {3, 0.0, 250.0}};
  EXPECT_EQ(ParticleLocalizer(map, km, o, some_error(), 1).particle_count(), 6000u);
  const auto whole = whole_network(map);
  ASSERT_EQ(whole.size(), map.segment_count());
  const auto want = static_cast<std::size_t>(std::clamp(kParticlesPerMetre * map.total_length_m(), 5000.0, 100000.0));
  EXPECT_EQ(ParticleLocalizer(map, whole, o, some_error(), 1).particle_count(), want);
  ParticleOptions fixed;
  fixed.count = 1234;
  EXPECT_EQ(ParticleLocalizer(map, whole, fixed, some_error(), 1).particle_count(), 1234u);
}

// Stratified placement: each region holds its share of the particles by
// length (to one particle), inside its bounds, speeds from the prior.
TEST(ParticleLocalizer, ParticlesStartInsideTheRegionsInProportionToLength) {
  const std::vector<SearchRegion> regions = {{2, 10.0, 60.0}, {7, 0.0, 150.0}};
  ParticleOptions o;
  o.count = 4000;
  o.v_min_mps = 5.0;
  o.v_max_mps = 8.0;
  const ParticleLocalizer pf(test_map(), regions, o, some_error(), 3);
  const ParticleCloud& c = pf.particles();
  ASSERT_EQ(c.size(), 4000u);
  std::size_t on2 = 0, on7 = 0;
  for (std::size_t i = 0; i < c.size(); ++i) {
    ASSERT_TRUE(c.seg[i] == 2 || c.seg[i] == 7) << i;
    const SearchRegion& r = c.seg[i] == 2 ? regions[0] : regions[1];
    (c.seg[i] == 2 ? on2 : on7)++;
    EXPECT_GE(c.s[i], r.s_lo);
    EXPECT_LE(c.s[i], r.s_hi);
    EXPECT_GE(c.v[i], 5.0);
    EXPECT_LT(c.v[i], 8.0);
    EXPECT_EQ(c.logw[i], 0.0);
  }
  EXPECT_NEAR(static_cast<double>(on2), 1000.0, 1.0);
  EXPECT_NEAR(static_cast<double>(on7), 3000.0, 1.0);
}

TEST(ParticleLocalizer, NeighbourhoodHoldsTheStartAndStaysOnTheSegments) {
  const AttitudeMap& map = test_map();
  const auto regions = neighbourhood(map, 4, 120.0, 50.0);
  ASSERT_FALSE(regions.empty());
  EXPECT_EQ(regions[0].segment, 4u);
  EXPECT_DOUBLE_EQ(regions[0].s_lo, 70.0);
  EXPECT_DOUBLE_EQ(regions[0].s_hi, 170.0);
  bool reverse = false;
  for (const SearchRegion& r : regions) {
    EXPECT_GE(r.s_lo, 0.0);
    EXPECT_LE(r.s_hi, map.segment(r.segment).length_m);
    EXPECT_LE(r.s_lo, r.s_hi);
    reverse = reverse || r.segment == map.segment(4).reverse;
  }
  EXPECT_TRUE(reverse);  // a lost filter may have the wrong heading
}

TEST(ParticleLocalizer, SameSeedReproducesTheCloudOtherSeedsDiffer) {
  const MeasuredDrive m = measured_drive("HG1700", 5, 5.0);
  ParticleOptions o = m.particles;
  o.count = 3000;
  auto run = [&](std::uint64_t seed) {
    ParticleLocalizer pf(test_map(), whole_network(test_map()), o, m.error, seed);
    for (std::size_t k = 0; k < 300; ++k) pf.step(0.01, m.pitch_deg[k], NAN);
    EXPECT_EQ(pf.updates(), 15u);  // 3 s in 0.2 s blocks
    return pf.particles();
  };
  const ParticleCloud a = run(9), b = run(9), c = run(10);
  EXPECT_EQ(a.seg, b.seg);
  EXPECT_EQ(a.s, b.s);
  EXPECT_EQ(a.v, b.v);
  EXPECT_EQ(a.logw, b.logw);
  EXPECT_NE(a.s, c.s);
}

// No fix before the vehicle has moved converge_min_distance_m: with it out
// of reach the drive that fixes in 3 s by default never fixes.
TEST(ParticleLocalizer, NoFixBeforeTheMinimumDistance) {
  const MeasuredDrive m = measured_drive("HG1700", 1, 15.0);
  EXPECT_TRUE(localize(m, whole_network(test_map()), m.particles, 1).fixed);
  ParticleOptions far = m.particles;
  far.converge_min_distance_m = 1e9;
  EXPECT_FALSE(localize(m, whole_network(test_map()), far, 1).fixed);
}

// Unknown start over the whole of default_map() (86 400 particles), HG1700,
// no stops, no odometer. Measured over seeds 1–40 (40 s drives): every one
// fixed within 2.2–3.8 s, 0.00–0.78 m along the road from the truth, never
// on a wrong road. The bounds below (10 s, 2 m) leave a margin of 2.5×.
// (ADIS16367 on the same drives: 29 of 40 fixed, one on a wrong road; not
// a property to hold.)
TEST(ParticleLocalizer, ConvergesFromAnUnknownStartOnSyntheticDrives) {
  std::size_t fixed = 0;
  for (std::uint64_t seed = 1; seed <= 20; ++seed) {
    const MeasuredDrive m = measured_drive("HG1700", seed, 15.0);
    const FixResult r = localize(m, whole_network(test_map()), m.particles, seed);
    EXPECT_TRUE(r.fixed) << "seed " << seed;
    if (!r.fixed) continue;
    ++fixed;
    EXPECT_LT(r.t_s, 10.0) << "seed " << seed;
    EXPECT_LT(r.error_m, 2.0) << "seed " << seed;
    EXPECT_FALSE(r.wrong_road) << "seed " << seed;
  }
  EXPECT_EQ(fixed, 20u);
}

}  // namespace
}  // namespace terraloc
