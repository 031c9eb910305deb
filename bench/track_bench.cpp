// Benchmarks of the estimators: UKF predict+update with a map lookup, the
// whole tracker step, the particle-filter step versus particle count, and a
// complete offline tracking run.
#include <benchmark/benchmark.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <thread>
#include <vector>

#include "filter/ukf.hpp"
#include "map/synth_network.hpp"
#include "map/map_builder.hpp"
#include "track/global_matcher.hpp"
#include "track/particle_localizer.hpp"
#include "track/route_path.hpp"
#include "track/terrain_tracker.hpp"
#include "track/tracking_run.hpp"
#include "track/window_matcher.hpp"

namespace terraloc {
namespace {

const AttitudeMap& bench_map() {
  static const AttitudeMap m = default_map();
  return m;
}

/// One UKF time + measurement update on [s, v, b] with the full-resolution
/// map lookup of every sigma point: the per-sample core of the tracker.
void BM_UkfPredictUpdateWithMapLookup(benchmark::State& state) {
  const AttitudeMap& map = bench_map();
  RoutePath path(&map, 0);
  path.append(map.outgoing(map.segment(0).end)[0]);
  Ukf<3> ukf;
  ukf.reset(Eigen::Vector3d(10, 15, 0), Eigen::Vector3d(0.25, 0.25, 1e-8).asDiagonal());
  const double dt = 0.01;
  Eigen::Matrix3d Q = Eigen::Matrix3d::Zero();
  Q(0, 0) = 1e-6;
  Q(1, 1) = 0.02;
  auto f = [dt](const Eigen::Vector3d& x) -> Eigen::Vector3d { return {x(0) + x(1) * dt, x(1), x(2)}; };
  auto h = [&](const Eigen::Vector3d& x) { return Eigen::Matrix<double, 1, 1>(path.pitch(x(0)) + x(2)); };
  double s_true = 10;
  for (auto _ : state) {
    s_true += 15 * dt;
    if (s_true > 250) {
      s_true = 10;
      ukf.reset(Eigen::Vector3d(10, 15, 0), Eigen::Vector3d(0.25, 0.25, 1e-8).asDiagonal());
    }
    benchmark::DoNotOptimize(ukf.predict(f, Q));
    benchmark::DoNotOptimize(ukf.update<1>(h, Eigen::Matrix<double, 1, 1>(path.pitch(s_true)),
                                           Eigen::Matrix<double, 1, 1>(0.01)));
  }
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_UkfPredictUpdateWithMapLookup);

/// TerrainTracker::step on a realistic drive (tactical sensor): everything the
/// tracker does per sample, hypotheses and scale selection included.
void tracker_step(benchmark::State& state, bool window_match, bool guard, std::size_t guard_calm = 0,
                  bool guard_stops = false) {
  const AttitudeMap& map = bench_map();
  RunOptions o;
  o.sensor.gyro = {0.001, 0.0001, 200, 0, 0};
  o.drive.duration_s = 120;
  auto road = perturbed_map(map, o.road, 11);
  auto drive = simulate_drive(*road, o.drive, 12);
  AttitudeSensor sensor(o.sensor, 0.01, 13);
  std::vector<AttitudeSample> z;
  for (const auto& t : drive->samples)
    z.push_back({t.t_s, sensor.measure(t.pitch_deg, t.pitch_rate_dps), NAN, NAN});
  TrackerOptions topt = tracker_options_for(o.sensor, 100.0, o.tracker);
  topt.window.enabled = window_match;
  topt.guard.enabled = guard;
  topt.guard.calm_count = guard_calm;
  topt.guard.stops = guard_stops;
  const auto& t0 = drive->samples.front();
  std::size_t k = 0;
  std::unique_ptr<TerrainTracker> tr;
  for (auto _ : state) {
    if (!tr || k == z.size()) {
      state.PauseTiming();
      tr = std::make_unique<TerrainTracker>(map, topt);
      tr->start_known(t0.segment, t0.s_m, 1.0, t0.v_mps, 0.5, 0.0);
      k = 0;
      state.ResumeTiming();
    }
    benchmark::DoNotOptimize(tr->step(z[k++]));
  }
  state.SetItemsProcessed(state.iterations());
}
void BM_TrackerStep(benchmark::State& state) { tracker_step(state, false, false); }
BENCHMARK(BM_TrackerStep);
/// The same with the windowed re-match on (a match every 1–4 s of the drive).
void BM_TrackerStepWindowMatch(benchmark::State& state) { tracker_step(state, true, false); }
BENCHMARK(BM_TrackerStepWindowMatch);
/// Window re-match and the guard particle filter on, its stop proposal off
/// (--no-guard-stops).
void BM_TrackerStepGuard(benchmark::State& state) { tracker_step(state, true, true); }
BENCHMARK(BM_TrackerStepGuard);
/// The same with the guard's calm count of 256 particles (--guard-calm-count).
void BM_TrackerStepGuardCalm(benchmark::State& state) { tracker_step(state, true, true, 256); }
BENCHMARK(BM_TrackerStepGuardCalm);
/// The default tracker: the guard with its stop proposal.
void BM_TrackerStepGuardStops(benchmark::State& state) { tracker_step(state, true, true, 0, true); }
BENCHMARK(BM_TrackerStepGuardStops);

/// One windowed re-match: 8 s of history (40 blocks) against ±25 m of the map
/// for the 5 scaled profiles and 16 constant speeds.
void BM_WindowMatch(benchmark::State& state) {
  const AttitudeMap& map = bench_map();
  RoutePath p(&map, 0);
  const Segment& sg = map.segment(0);
  for (SegmentId o : map.outgoing(sg.end))
    if (o != sg.reverse) {
      p.append(o);
      break;
    }
  WindowMatchOptions wo;
  wo.enabled = true;
  AttitudeHistory h(42, 20);
  for (int k = 1; k <= 900; ++k) h.push(k * 0.01, 14.0 * k * 0.01, p.pitch(60.0 + 14.0 * k * 0.01));
  for (auto _ : state)
    benchmark::DoNotOptimize(match_window(p, 186.0, 14.0, 9.0, 126.0, 1.0, 0.0, h, wo, 0.09, 6.25e-4, 2.7, 30.0));
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_WindowMatch);

/// One particle-filter window update (0.2 s of samples) versus particle count.
void BM_ParticleWindow(benchmark::State& state) {
  const AttitudeMap& map = bench_map();
  ParticleOptions po;
  po.count = static_cast<std::size_t>(state.range(0));
  po.converge_min_distance_m = 1e12;  // never converge: measure the steady cost
  AttitudeErrorModel err{0.01, 0.003, 200};
  ParticleLocalizer pf(map, whole_network(map), po, err, 5);
  double t = 0;
  for (auto _ : state) {
    for (int i = 0; i < 20; ++i) {
      t += 0.01;
      pf.step(0.01, 0.5 * std::sin(0.7 * t), NAN);
    }
  }
  state.SetItemsProcessed(state.iterations() * state.range(0));
  state.SetLabel("items = particle updates");
}
BENCHMARK(BM_ParticleWindow)->Arg(1000)->Arg(10000)->Arg(30000)->Arg(100000)->Unit(benchmark::kMicrosecond);

/// A 12.9 km surveyed road (a highway's length) with pitch at several
/// wavelengths, and a drive along it: its own pitch (±0.17° of noise) at
/// 25 m/s, 10 Hz, from s = 3000 m.
struct MatchRoad {
  static constexpr double kLen = 12900.0;
  AttitudeMap map;
  MismatchModel mm{true, 0.2, 300.0, 0.25, 50.0, 1};
  /// periodic: the same pitch every 770 m, so every 770 m fits as well as
  /// the truth and the match never decides, while most candidates still
  /// fit badly (the search's pruning works as on a real road).
  explicit MatchRoad(bool periodic = false) {
    MapBuilder b(GeoOrigin{}, 0.5);
    const NodeId a = b.add_node({0, 0}), e = b.add_node({kLen, 0});
    SegmentSpec spec{a, e, {{0, 0}, {kLen, 0}}, {}, {}, "road", 0.0, {}};
    const double k = periodic ? 2.0 * std::acos(-1.0) : 1.0;
    for (double s = 0; s <= kLen + 1e-9; s += 0.5)
      spec.pitch_deg.push_back(
          static_cast<float>(1.5 * std::sin(k * s / 110.0) + 0.8 * std::sin(k * s / 22.0) + 2.0 * std::sin(k * s / 770.0)));
    (void)b.add_segment(spec);
    map = std::move(b.build()).value();
  }
  struct Drive {
    const AttitudeMap* map;
    std::uint64_t st = 7;
    double noise_span_deg = 0.35;  // uniform noise over this span
    double t = 0.0, s = 3000.0;
    void step(GlobalMatcher& g) {
      st = st * 6364136223846793005ULL + 1442695040888963407ULL;
      const double noise = (static_cast<double>(st >> 11) / 9007199254740992.0 - 0.5) * noise_span_deg;
      t += 0.1;
      s += 2.5;
      g.step(t, 0.1, map->pitch(0, s).value_deg + noise, 25.0);
    }
  };
};

/// One unknown-start search of the global matcher: a 2 km window (400
/// blocks) against every 2 m of the road, over 2·Arg+1 odometer scales
/// (Arg 0: the scale not searched), on the caller's thread.
void BM_GlobalMatchSearch(benchmark::State& state) {
  static const MatchRoad road;
  GlobalMatchOptions o;
  o.scale_steps = static_cast<int>(state.range(0));
  o.min_window_m = o.window_m;  // the first search comes once the window is full
  o.background = false;
  const auto verdict_steps = static_cast<int>(std::ceil(o.verdict_delay_s / 0.1)) + 3;
  for (auto _ : state) {
    // Untimed: a fresh matcher fed up to 2.5 m short of a full window; timed:
    // the step that starts the search through the one that takes its verdict
    // (one search with one clear best, as on a real road).
    state.PauseTiming();
    GlobalMatcher g(road.map, o, road.mm);
    MatchRoad::Drive d{&road.map};
    for (int k = 0; k < 799; ++k) d.step(g);
    state.ResumeTiming();
    const std::size_t before = g.searches();
    for (int k = 0; k < verdict_steps && g.searches() == before; ++k) d.step(g);
    if (g.searches() != before + 1) {
      state.SkipWithError("no search's verdict within the timed steps");
      break;
    }
    benchmark::DoNotOptimize(g.fix());
  }
  state.SetItemsProcessed(state.iterations());
  state.SetLabel("items = searches");
}
BENCHMARK(BM_GlobalMatchSearch)->Arg(0)->Arg(2)->Unit(benchmark::kMillisecond);

/// The sample path of a vehicle still searching (on the periodic road: never
/// decisive, each search costing what a real one does): 30 s of samples
/// paced at 10 Hz in real time after a full window, the search on the
/// caller's thread (Arg 0) or off it (Arg 1). The longest step() is what
/// every other vehicle of a server's session worker waits behind.
void BM_GlobalMatchSamplePath(benchmark::State& state) {
  static const MatchRoad road(true);
  GlobalMatchOptions o;
  o.background = state.range(0) != 0;
  std::vector<double> step_s;
  bool g_fixed = false;
  for (auto _ : state) {
    state.PauseTiming();
    GlobalMatcher g(road.map, o, road.mm);
    MatchRoad::Drive d{&road.map};
    for (int k = 0; k < 800; ++k) d.step(g);
    state.ResumeTiming();
    const auto t0 = std::chrono::steady_clock::now();
    for (int k = 1; k <= 300; ++k) {
      std::this_thread::sleep_until(t0 + std::chrono::milliseconds(100 * k));
      const auto a = std::chrono::steady_clock::now();
      d.step(g);
      step_s.push_back(std::chrono::duration<double>(std::chrono::steady_clock::now() - a).count());
    }
    g_fixed = g_fixed || g.fix().has_value();
  }
  std::sort(step_s.begin(), step_s.end());
  double sum = 0.0;
  for (double x : step_s) sum += x;
  state.counters["max_step_ms"] = 1e3 * step_s.back();
  state.counters["p99_step_ms"] = 1e3 * step_s[step_s.size() * 99 / 100];
  state.counters["mean_step_us"] = 1e6 * sum / static_cast<double>(step_s.size());
  if (g_fixed) state.SkipWithError("the match decided: not a vehicle still searching");
  state.SetLabel(o.background ? "search off the sample path" : "search on the sample path");
}
BENCHMARK(BM_GlobalMatchSamplePath)->Arg(0)->Arg(1)->Iterations(1)->Unit(benchmark::kSecond);

/// A whole offline run (150 s drive, ~2 km) of the study's inner loop.
void BM_TrackingRun150s(benchmark::State& state) {
  const AttitudeMap& map = bench_map();
  RunOptions o;
  o.sensor.gyro = {0.01, 0.003, 200, 0, 0};
  o.drive.duration_s = 150;
  std::uint64_t seed = 1;
  for (auto _ : state) {
    o.seed = seed++;
    benchmark::DoNotOptimize(run_tracking(map, o));
  }
}
BENCHMARK(BM_TrackingRun150s)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace terraloc

BENCHMARK_MAIN();
