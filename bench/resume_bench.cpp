// Measurements of resuming a tracker after a sample gap (docs/SCIENCE.md,
// docs/RELIABILITY.md), moved out of the unit tests: `sweep` resumes the
// takeover fleet from the status of every 0.5 s of 10–50 s; `gap` runs the
// restart fleet across a sample gap with and without it. Tables on stdout.
#include <CLI/CLI.hpp>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>

#include "core/random.hpp"
#include "map/synth_network.hpp"
#include "map/synth_profile.hpp"
#include "sensor/attitude_sensor.hpp"
#include "sensor/sensor_catalog.hpp"
#include "track/drive_sim.hpp"
#include "track/sensor_model.hpp"
#include "track/terrain_tracker.hpp"
#include "track/resume_run.hpp"
#include "track/tracking_run.hpp"

namespace {

using namespace terraloc;


// Every vehicle resumed from the status of every 0.5 s of 10–50 s after a
// 3.5 s gap; prints the resumes that end over 10 m RMS or 5 m off.
int sweep(const AttitudeMap& map, std::size_t vehicles, double gap_s) {
  std::size_t bad = 0, n = 0;
  for (std::size_t i = 0; i < vehicles; ++i)
    for (double t = 10.0; t <= 50.0; t += 0.5, ++n) {
      auto run = resume_after_gap(map, i, t, gap_s);
      if (!run) {
        std::fprintf(stderr, "vehicle %zu: %s\n", i, run.error().c_str());
        return 1;
      }
      const ResumeResult& r = *run;
      if (r.rms_after_m > 10.0 || r.final_abs_m > 5.0) {
        ++bad;
        std::printf("vehicle %zu status at %.1f s (segment %u s %.1f v %.2f): rms %.1f m, final %.1f m\n", i,
                    t, r.hint.segment, r.hint.s_m, r.hint.v_mps, r.rms_after_m, r.final_abs_m);
      }
    }
  std::printf("%zu of %zu resumes over 10 m RMS or 5 m final\n", bad, n);
  return 0;
}

// The fleet of restart.kill9_resumes (road seed 31, drives 700 + i, HG1700
// and Landmark10 alternating, no stops), one tracker continuing across a
// sample gap of `gap_s` from `at_s`, the gap a Cyclone server restart leaves;
// prints each vehicle's RMS error over 37–42 s with and without it.
int gap(const AttitudeMap& map, double gap_s, double at_s) {
  auto road = perturbed_map(map, PerturbOptions{}, 31);
  if (!road) {
    std::fprintf(stderr, "road: %s\n", road.error().c_str());
    return 1;
  }
  const char* sensors[] = {"HG1700", "Landmark10"};
  for (int i = 0; i < 20; ++i) {
    const SensorProfile* p = SensorCatalog::builtin().find(sensors[i % 2]);
    if (p == nullptr) return 1;
    DriveOptions d;
    d.duration_s = 46.0;
    d.stop_probability = 0.0;
    auto dr = simulate_drive(*road, d, 700 + static_cast<std::uint64_t>(i));
    if (!dr) {
      std::fprintf(stderr, "drive: %s\n", dr.error().c_str());
      return 1;
    }
    AttitudeSensorOptions so;
    so.gyro = p->gyro;
    AttitudeSensor pitch(so, 0.01, 40 + static_cast<std::uint64_t>(i)),
        roll(so, 0.01, 4000 + static_cast<std::uint64_t>(i));
    const TrackerOptions topt = tracker_options_for(so, 100.0, TrackerOptions{});
    TerrainTracker whole(map, topt), gapped(map, topt);
    const TruthSample& t0 = dr->samples.front();
    for (TerrainTracker* t : {&whole, &gapped})
      t->start_known(t0.segment, t0.s_m, 2.0, t0.v_mps, 1.0, t0.t_s - 0.01);
    double e2_whole = 0.0, e2_gapped = 0.0;
    std::size_t n = 0;
    for (std::size_t k = 0; k < dr->samples.size() && dr->samples[k].t_s <= 42.0; ++k) {
      const TruthSample& ts = dr->samples[k];
      AttitudeSample z;
      z.t_s = ts.t_s;
      z.pitch_deg = pitch.measure(ts.pitch_deg, ts.pitch_rate_dps);
      if (std::isfinite(ts.roll_deg)) z.roll_deg = roll.measure(ts.roll_deg, ts.roll_rate_dps);
      whole.step(z);
      if (!(ts.t_s > at_s && ts.t_s <= at_s + gap_s)) gapped.step(z);
      if (ts.t_s <= 37.0) continue;
      bool wrong = false;
      const TrackEstimate a = whole.estimate(), b = gapped.estimate();
      e2_whole += std::pow(along_road_error(map, *dr, k, a.segment, a.s_m, &wrong), 2);
      e2_gapped += std::pow(along_road_error(map, *dr, k, b.segment, b.s_m, &wrong), 2);
      ++n;
    }
    std::printf("vehicle %d %s: RMS 37-42 s %.2f m without the gap, %.2f m with it\n", i, p->name.c_str(),
                std::sqrt(e2_whole / static_cast<double>(n)), std::sqrt(e2_gapped / static_cast<double>(n)));
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"terraloc resume measurements: trackers resumed or continued across a sample gap"};
  app.require_subcommand(1);
  std::size_t vehicles = 12;
  double sweep_gap_s = 3.5;
  CLI::App* s = app.add_subcommand("sweep", "Resume each takeover vehicle from the status of every 0.5 s of 10-50 s");
  s->add_option("--vehicles", vehicles, "Vehicles of the fleet")->capture_default_str()->check(CLI::Range(1, 1000));
  s->add_option("--gap-s", sweep_gap_s, "Samples lost before the resume [s]")
      ->capture_default_str()
      ->check(CLI::Range(0.0, 60.0));
  double gap_s = 1.1, at_s = 11.0;
  CLI::App* g = app.add_subcommand("gap", "The restart fleet across a sample gap, with and without it");
  g->add_option("--gap-s", gap_s, "Gap length [s]")->capture_default_str()->check(CLI::Range(0.0, 25.0));
  g->add_option("--at-s", at_s, "Gap start [s]")->capture_default_str()->check(CLI::Range(0.0, 36.0));
  CLI11_PARSE(app, argc, argv);
  const AttitudeMap map = default_map();
  if (s->parsed()) return sweep(map, vehicles, sweep_gap_s);
  return gap(map, gap_s, at_s);
}
