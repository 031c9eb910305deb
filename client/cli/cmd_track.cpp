// `terraloc track`: offline tracking runs on a map — simulated drive, sensor
// model, tracker — scored against the truth and the PCRB (the seed's Fig. 7).
#include <fmt/format.h>

#include <memory>
#include <nlohmann/json.hpp>
#include <sstream>

#include "cli/commands.hpp"
#include "cli/flag_checks.hpp"
#include "cli/map_source.hpp"
#include "cli/json_runs.hpp"
#include "cli/plot.hpp"
#include "cli/sensor_options.hpp"
#include "io/quality_guard.hpp"
#include "cli/track_log.hpp"
#include "track/tracking_run.hpp"

namespace terraloc::cli {
namespace {

struct TrackArgs {
  std::string map = "builtin";
  std::string sensors = "tactical";
  std::string catalog;
  double duration_s = 150.0;
  double stop_probability = 0.3;
  std::uint64_t seed = 1;
  std::string mode = "direct";
  bool bias_state = false;
  bool window_match = true;
  bool guard = true;
  std::size_t guard_calm_count = GuardOptions{}.calm_count;
  bool guard_stops = GuardOptions{}.stops;
  bool guard_stopped_override = GuardOptions{}.stopped_override;
  bool guard_stopped_constant = GuardOptions{}.stopped_needs_constant_pitch;
  StopProposal guard_stop = GuardOptions{}.stop;
  bool unknown_start = false;
  bool route_hint = false;
  int odometer = 0;  ///< --odometer +1, --no-odometer -1; unset: off for simulated drives, on for --log
  std::string log, quality_column, start;
  bool roll = true;
  bool quality_keeps_speed = true;
  double quality_guard_s = io::kDefaultQualityGuardS;
  double rate_hz = 0.0;
  std::string route;
  std::string road = "iso";
  bool road_model = true;
  double nis_gate = TrackerOptions{}.nis_gate;
  std::string plot;
  std::string csv;
  bool json = false;
};

nlohmann::json to_json(const std::string& sensor, const RunResult& r) {
  return {{"sensor", sensor},
          {"samples", r.samples},
          {"distance_m", r.distance_m},
          {"mean_abs_error_m", r.mean_abs_error_m},
          {"mean_error_m", r.mean_error_m},
          {"rms_error_m", r.rms_error_m},
          {"error_variance_m2", r.error_variance_m2},
          {"max_abs_error_m", r.max_abs_error_m},
          {"final_abs_error_m", r.final_abs_error_m},
          {"pcrb_rms_m", r.pcrb_rms_m},
          {"converged", r.converged},
          {"converged_after_m", r.converged_after_m},
          {"converged_after_s", r.converged_after_s},
          {"nees_mean", r.nees_mean},
          {"nees_95_band", {r.nees_lo, r.nees_hi}},
          {"nis_mean", r.nis_mean},
          {"tracking_fraction", r.tracking_fraction},
          {"wrong_branch_samples", r.wrong_branch_samples},
          {"branch_decisions", r.branch_decisions},
          {"branch_decisions_correct", r.branch_decisions_correct},
          {"updates", r.counters.updates},
          {"gated", r.counters.gated},
          {"relocations", r.counters.relocations},
          {"rematches", r.counters.rematches},
          {"guard_corrections", r.counters.guard_corrections},
          {"guard_starts", r.counters.guard_starts},
          {"guard_refused", r.counters.guard_refused},
          {"guard_lost", r.counters.guard_lost},
          {"guard_stop_proposals", r.counters.guard_stop_proposals},
          {"guard_stop_overrides", r.counters.guard_stop_overrides},
          {"filter_failures", r.counters.filter_failures}};
}

TrackerOptions base_tracker(const TrackArgs& a) {
  TrackerOptions t;
  t.estimate_bias = a.bias_state;
  t.window.enabled = a.window_match;
  t.guard.enabled = a.guard;
  t.guard.calm_count = a.guard_calm_count;
  t.guard.stops = a.guard_stops;
  t.guard.stop = a.guard_stop;
  t.guard.stopped_override = a.guard_stopped_override;
  t.guard.stopped_needs_constant_pitch = a.guard_stopped_constant;
  t.nis_gate = a.nis_gate;
  return t;
}

void run_track(const TrackArgs& a) {
  if (!a.log.empty()) {
    if (a.road != "iso") fail("--road applies to simulated drives only (a --log drive is its own road)");
    TrackLogArgs l;
    l.map = a.map;
    l.log = a.log;
    l.quality_column = a.quality_column;
    l.quality_keeps_speed = a.quality_keeps_speed;
    l.quality_guard_s = a.quality_guard_s;
    l.sensors = a.sensors;
    l.catalog = a.catalog;
    l.start = a.start;
    l.unknown_start = a.unknown_start;
    l.odometer = a.odometer >= 0;
    l.roll = a.roll;
    l.rate_hz = a.rate_hz;
    l.seed = a.seed;
    l.tracker = base_tracker(a);
    l.plot = a.plot;
    l.csv = a.csv;
    l.json = a.json;
    run_track_log(l);
    return;
  }
  if (!a.quality_column.empty() || !a.start.empty() || a.rate_hz != 0.0)
    fail("--col-quality, --start and --rate apply to --log runs only");
  const auto road = parse_road_mismatch(a.road);
  if (!road) fail("--road must be iso or surveyed, not '" + a.road + "'");
  const AttitudeMap map = resolve_map(a.map);
  SensorChoice choice;
  choice.catalog_file = a.catalog;
  const SensorCatalog cat = choice.catalog();
  const auto mode = parse_attitude_mode(a.mode);
  if (!mode) fail("--mode must be direct or strapdown, not '" + a.mode + "'");

  RunOptions base;
  base.drive.duration_s = a.duration_s;
  base.drive.stop_probability = a.stop_probability;
  base.seed = a.seed;
  base.unknown_start = a.unknown_start;
  base.route_hint = a.route_hint;
  base.odometer = a.odometer > 0;
  base.keep_series = !a.plot.empty() || !a.csv.empty();
  base.tracker = base_tracker(a);
  base.sensor.mode = *mode;
  base.road = PerturbOptions::preset(*road);
  if (!a.road_model) base.tracker.use_map_mismatch = false;
  for (const auto& id : split_list(a.route)) {
    try {
      base.drive.route.push_back(static_cast<SegmentId>(std::stoul(id)));
    } catch (const std::exception&) {
      fail("--route: '" + id + "' is not a segment id");
    }
  }

  std::vector<std::pair<std::string, RunResult>> results;
  for (const auto& name : split_list(a.sensors)) {
    const SensorProfile* p = cat.find(name);
    if (p == nullptr) fail("unknown sensor '" + name + "'; known: " + cat.names());
    RunOptions o = base;
    o.sensor.gyro = p->gyro;
    auto r = run_tracking(map, o);
    if (!r) fail(r.error());
    results.emplace_back(p->name, std::move(r).value());
  }
  if (results.empty()) fail("--sensor: give at least one sensor name");

  if (!a.csv.empty()) {
    std::FILE* f = std::fopen(a.csv.c_str(), "w");
    if (f == nullptr) fail("cannot write '" + a.csv + "'");
    std::fputs(
        "sensor,t_s,error_m,sigma_m,pcrb_m,status,v_true_mps,v_est_mps,nis_average,hypotheses,segment_true,"
        "segment_est,wrong_branch,guard_error_m,guard_confident\n",
        f);
    for (const auto& [name, r] : results)
      for (const auto& p : r.series)
        std::fprintf(f, "%s,%.2f,%.4f,%.4f,%.4f,%s,%.3f,%.3f,%.3f,%zu,%u,%u,%d,%.4f,%d\n", name.c_str(), p.t_s,
                     p.error_m, p.sigma_m, p.pcrb_m, std::string(to_string(p.status)).c_str(), p.v_true_mps,
                     p.v_est_mps, p.nis_average, p.hypotheses, p.segment_true, p.segment_est,
                     p.wrong_branch ? 1 : 0, p.guard_error_m, p.guard_confident ? 1 : 0);
    std::fclose(f);
  }
  if (!a.plot.empty()) {
    std::vector<DataBlock> blocks;
    std::string cmd =
        "set title 'Tracking error over time (seed " + std::to_string(a.seed) + ", " + a.mode +
        " attitude)'\nset xlabel 'time [s]'\nset ylabel 'tracking error: true - estimated distance [m]'\n"
        "set grid\nset key outside right top\n";
    std::string plots;
    for (std::size_t i = 0; i < results.size(); ++i) {
      DataBlock b{"e" + std::to_string(i), {}};
      for (std::size_t k = 0; k < results[i].second.series.size(); k += 10) {
        const auto& p = results[i].second.series[k];
        b.rows.push_back({p.t_s, p.error_m, p.pcrb_m});
      }
      blocks.push_back(std::move(b));
      plots += fmt::format("{}$e{} using 1:2 with lines lw 1.5 lc {} title '{}'",
                           plots.empty() ? "plot " : ", ", i, i + 1, results[i].first);
      plots +=
          fmt::format(", $e{} using 1:3 with lines dt 2 lc {} title '{} PCRB σ'", i, i + 1, results[i].first);
    }
    render_plot(a.plot, blocks, cmd + plots + "\n", 1000, 560);
  }

  if (a.json) {
    nlohmann::json j = to_json(results[0].first, results[0].second);
    j["map"] = a.map;
    j["seed"] = a.seed;
    j["mode"] = a.mode;
    j["bias_state"] = a.bias_state;
    j["unknown_start"] = a.unknown_start;
    j["road"] = a.road;
    print_json_runs(std::move(j), results, [](const std::string& n, const auto& r) { return to_json(n, r); });
    return;
  }
  fmt::print("map {} ({:.1f} km of directed road), {} road, seed {}, {} attitude{}{}\n", a.map,
             map.total_length_m() / 1000.0, a.road, a.seed, a.mode, a.bias_state ? ", bias state" : "",
             a.unknown_start ? ", unknown start" : "");
  fmt::print("{:<11} {:>7} {:>9} {:>8} {:>9} {:>8} {:>8} {:>9} {:>6} {:>6} {:>7} {:>8}\n", "sensor", "dist_m",
             "mean|e|", "rms", "var_m2", "max|e|", "pcrb", "conv_m", "NEES", "track%", "relocs", "branches");
  for (const auto& [name, r] : results)
    fmt::print(
        "{:<11} {:>7.0f} {:>9.3f} {:>8.3f} {:>9.3f} {:>8.2f} {:>8.3f} {:>9.1f} {:>6.2f} {:>6.1f} {:>7} "
        "{:>5}/{}\n",
        name, r.distance_m, r.mean_abs_error_m, r.rms_error_m, r.error_variance_m2, r.max_abs_error_m,
        r.pcrb_rms_m, r.converged_after_m, r.nees_mean, 100.0 * r.tracking_fraction, r.counters.relocations,
        r.branch_decisions_correct, r.branch_decisions);
  if (!a.plot.empty()) fmt::print("plot: {}\n", a.plot);
}

}  // namespace

namespace {
/// Accelerations of a road vehicle stay within 2 g (hard braking is ~1 g).
constexpr double kMaxAccelMps2 = 20.0;
}  // namespace

void register_track(CLI::App& app) {
  auto a = std::make_shared<TrackArgs>();
  auto* c = app.add_subcommand(
      "track",
      "Offline tracking run: a simulated drive + sensor model + terrain tracker, or (--log) a recorded drive "
      "scored against its own GNSS track");
  add_map_option(*c, &a->map);
  c->add_option("--sensor", a->sensors, "Sensor profile(s), comma-separated")->capture_default_str();
  c->add_option("--catalog", a->catalog, "Extra sensor catalog JSON")->check(CLI::ExistingFile);
  c->add_option("--duration", a->duration_s, "Drive length [s]")->capture_default_str()->check(finite_positive(1e7));
  c->add_option("--stop-probability", a->stop_probability, "Chance the vehicle stops at each intersection")
      ->capture_default_str()
      ->check(finite_in(0.0, 1.0));
  c->add_option("--seed", a->seed, "Random seed (drive, road realisation, sensor noise)")
      ->capture_default_str();
  c->add_option("--mode", a->mode, "Attitude measurement model: direct|strapdown")->capture_default_str();
  c->add_flag("--bias-state", a->bias_state, "Estimate the attitude-sensor bias as a filter state");
  c->add_flag("--window-match,!--no-window-match", a->window_match,
              "Windowed re-match of the last 8 s of pitch against every hypothesis' path (adds or raises a "
              "hypothesis where the map fits far better; on by default, see docs/SCIENCE.md)");
  c->add_flag("--guard,!--no-guard", a->guard,
              "Guard particle filter beside the UKF bank: its confident cluster enters the bank when the "
              "bank's best has left it (on by default, see docs/SCIENCE.md)");
  c->add_option("--guard-calm-count", a->guard_calm_count,
                "Guard particles while it is calm (confident, agreeing with a sure bank, moving, not near a "
                "junction; docs/SCIENCE.md); 0: always the full count")
      ->capture_default_str();
  c->add_flag("--guard-stops,!--no-guard-stops", a->guard_stops,
              "Stop proposal in the guard: a share of its particles nearing a segment's end brakes to halt "
              "there, dwells and pulls away (on by default, see docs/SCIENCE.md)");
  c->add_flag("--guard-stopped-override,!--no-guard-stopped-override", a->guard_stopped_override,
              "With --guard-stops: a guard the bank refused whose confident cluster is stopped replaces the "
              "bank instead of being re-drawn around it (on by default, see docs/SCIENCE.md)");
  c->add_flag("--guard-stopped-constant,!--no-guard-stopped-constant", a->guard_stopped_constant,
              "With --guard-stops: a stopped guard cluster is confident only while the measured pitch is "
              "constant (the standstill detector's test; on by default, see docs/SCIENCE.md)");
  c->add_option("--guard-stop-fraction", a->guard_stop.fraction,
                "Share of the guard's particles nearing a segment's end that brake to halt there")
      ->capture_default_str()
      ->check(finite_in(0.0, 1.0));
  c->add_option("--guard-stop-decel-min", a->guard_stop.decel_min_mps2,
                "Stop proposal: least deceleration to halt at the end that starts braking [m/s^2]")
      ->capture_default_str()
      ->check(finite_in(0.0, kMaxAccelMps2));
  c->add_option("--guard-stop-decel-max", a->guard_stop.decel_max_mps2,
                "Stop proposal: largest deceleration to halt at the end that starts braking [m/s^2]")
      ->capture_default_str()
      ->check(finite_in(0.0, kMaxAccelMps2));
  c->add_option("--guard-stop-halt", a->guard_stop.halt_max_m,
                "Stop proposal: braking particles halt U(0, this) metres before the end")
      ->capture_default_str()
      ->check(finite_in(0.0, 1000.0));
  c->add_option("--guard-stop-dwell", a->guard_stop.dwell_mean_s,
                "Stop proposal: mean (exponential) dwell of a halted particle [s]")
      ->capture_default_str()
      ->check(finite_in(0.0, 3600.0));
  c->add_option("--guard-stop-pull-min", a->guard_stop.pull_min_mps2,
                "Stop proposal: least pull-away acceleration of a halted particle [m/s^2]")
      ->capture_default_str()
      ->check(finite_in(0.0, kMaxAccelMps2));
  c->add_option("--guard-stop-pull-max", a->guard_stop.pull_max_mps2,
                "Stop proposal: largest pull-away acceleration of a halted particle [m/s^2]")
      ->capture_default_str()
      ->check(finite_in(0.0, kMaxAccelMps2));
  c->add_option("--guard-stop-pull", a->guard_stop.pull_mean_s,
                "Stop proposal: mean (exponential) time a particle keeps its pull-away acceleration [s]; 0: "
                "the speed random walk at once")
      ->capture_default_str()
      ->check(finite_in(0.0, 3600.0));
  c->add_flag("--unknown-start", a->unknown_start, "Start with no position: particle-filter initialization");
  c->add_flag("--route-hint", a->route_hint, "Give the tracker the driven route (no branch hypotheses)");
  c->add_flag("--odometer,!--no-odometer", a->odometer,
              "The vehicle also sends its odometer speed (simulated drives: off by default; --log: the log's "
              "speed_mps, on by default)");
  c->add_option("--log", a->log,
                "Track this recorded drive instead of a simulated one: CSV t_s,pitch_deg[,roll_deg][,speed_mps]"
                "[,lat_deg,lon_deg] (docs/FORMATS.md); a lat/lon truth track is projected onto the map and scored")
      ->check(CLI::ExistingFile);
  c->add_option("--col-quality", a->quality_column,
                "--log: keep only rows where this column is 1 (e.g. rtk_fixed)");
  c->add_option("--quality-guard", a->quality_guard_s, "With --col-quality: a row passing it within this many seconds of a failing one is treated as failing too (an RTK receiver flags a lost fix only after its attitude has degraded; 0: none)")
      ->capture_default_str()
      ->check(CLI::Range(0.0, 60.0));
  c->add_flag("--quality-keeps-speed,!--quality-drops-rows", a->quality_keeps_speed,
              "--log with --col-quality: a row failing it still gives its speed_mps as an odometer-only sample "
              "(default; the odometer does not stop when RTK does), or is dropped whole");
  c->add_option("--start", a->start,
                "--log: known start SEGMENT,S_M[,V_MPS] (default: the truth track's first point and speed)");
  c->add_flag("--roll,!--no-roll", a->roll, "--log: feed the log's roll_deg when the map has roll (default on)");
  c->add_option("--rate", a->rate_hz, "--log: declared sample rate [Hz] (default: 1 / the median interval)")
      ->check(finite_in(0.0, 10000.0));
  c->add_option("--road", a->road,
                "Simulated drives: the road as driven against its map. iso: an independent ISO 8608 roughness "
                "component (~0.02 deg RMS pitch; the tracker's synthetic defaults). surveyed: the mismatch of "
                "two real passes of one highway, two Gauss-Markov parts in distance (0.28 deg over 30 m + 0.16 "
                "deg over 500 m, 0.32 deg RMS; bench/mismatch_gm_fit.py), and the tracker is told that model as "
                "a surveyed map tells it (road_model.hpp: no guard, no windowed re-match)")
      ->capture_default_str();
  c->add_option("--nis-gate", a->nis_gate,
                "A sample whose normalized innovation squared exceeds this is gated (not applied); 0: none")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  c->add_flag("--road-model,!--no-road-model", a->road_model,
              "With --road surveyed: tell the tracker the road's mismatch model (default); --no-road-model keeps "
              "the synthetic defaults (guard, windowed re-match, R of the sensor alone) on the surveyed road");
  c->add_option("--route", a->route, "Drive these segment ids first (comma-separated, connected)");
  c->add_option("--plot", a->plot, "Write the error-over-time plot (seed Fig. 7), .png or .svg");
  c->add_option("--csv", a->csv, "Write the per-sample error series as CSV");
  c->add_flag("--json", a->json, "JSON output on stdout");
  c->callback([a] { run_track(*a); });
}

}  // namespace terraloc::cli
