// `terraloc track --log`: the tracker on a recorded drive, scored against the
// log's own GNSS track projected onto the map (table, JSON, CSV, Fig. 7 plot).
#include "cli/track_log.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <nlohmann/json.hpp>

#include "cli/map_source.hpp"
#include "cli/flag_checks.hpp"
#include "cli/json_runs.hpp"
#include "cli/plot.hpp"
#include "cli/sensor_options.hpp"
#include "track/recorded_run.hpp"
#include "track/tracking_run.hpp"

namespace terraloc::cli {
namespace {

/// A table cell: the number, or "-" when there is none (nothing scored).
std::string cell(double v, int precision) { return std::isfinite(v) ? fmt::format("{:.{}f}", v, precision) : "-"; }
std::string percent(double share) { return std::isfinite(share) ? fmt::format("{:.0f}%", 100.0 * share) : "-"; }

nlohmann::json to_json(const std::string& sensor, const RecordedRunResult& r) {
  auto num = [](double v) -> nlohmann::json { return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(); };
  return {{"sensor", sensor},
          {"samples", r.samples},
          {"scored", r.scored},
          {"skipped_before_map", r.skipped_before_map},
          {"distance_m", r.distance_m},
          {"median_abs_error_m", num(r.median_abs_error_m)},
          {"p95_abs_error_m", num(r.p95_abs_error_m)},
          {"mean_abs_error_m", num(r.mean_abs_error_m)},
          {"max_abs_error_m", num(r.max_abs_error_m)},
          {"rms_error_m", num(r.rms_error_m)},
          {"final_abs_error_m", num(r.final_abs_error_m)},
          {"lost", r.lost},
          {"converged", r.converged},
          {"converged_after_m", r.converged_after_m},
          {"converged_after_s", r.converged_after_s},
          {"nees_mean", num(r.nees_mean)},
          {"nis_mean", num(r.nis_mean)},
          {"nees_in_95_band", num(r.nees_in_band)},
          {"nis_in_95_band", num(r.nis_in_band)},
          {"tracking_fraction", r.tracking_fraction},
          {"model_fit_fraction", r.model_fit_fraction},
          {"odometer_only", r.counters.odometer_only},
          {"off_map", r.counters.off_map},
          {"filter_failures", r.counters.filter_failures},
          {"accepted", r.counters.accepted},
          {"updates", r.counters.updates},
          {"gated", r.counters.gated},
          {"relocations", r.counters.relocations},
          {"guard_corrections", r.counters.guard_corrections},
          {"rematches", r.counters.rematches}};
}

/// Declared rate of a log: 1 / its median sample interval.
double median_rate_hz(const io::AttitudeLog& log) {
  std::vector<double> dt;
  for (std::size_t k = 1; k < log.rows.size(); ++k) dt.push_back(log.rows[k].t_s - log.rows[k - 1].t_s);
  if (dt.empty()) return 10.0;
  std::nth_element(dt.begin(), dt.begin() + static_cast<std::ptrdiff_t>(dt.size() / 2), dt.end());
  return 1.0 / dt[dt.size() / 2];
}

}  // namespace

void run_track_log(const TrackLogArgs& a) {
  const AttitudeMap map = resolve_map(a.map);
  io::AttitudeLogOptions lo;
  lo.quality_column = a.quality_column;
  lo.keep_failed_speed = a.quality_keeps_speed && a.odometer;
  lo.quality_guard_s = a.quality_guard_s;
  auto log = io::read_attitude_log(a.log, lo);
  if (!log) fail(log.error());
  if (!log->has_truth)
    std::fprintf(stderr, "track: %s has no lat_deg/lon_deg truth track: the estimates are not scored\n",
                 a.log.c_str());
  const double rate = a.rate_hz > 0 ? a.rate_hz : median_rate_hz(*log);
  if (!(rate > 0 && std::isfinite(rate) && rate <= 10000)) fail(fmt::format("--rate: {} Hz is not a usable rate", rate));

  RecordedRunOptions base;
  base.rate_hz = rate;
  base.unknown_start = a.unknown_start;
  base.use_odometer = a.odometer && log->has_speed;
  base.use_roll = a.roll;
  base.seed = a.seed;
  base.keep_series = !a.csv.empty() || !a.plot.empty();
  if (!a.start.empty()) {
    const Result<StartFlag> parsed = parse_start_flag(a.start);
    if (!parsed) fail(parsed.error());
    const StartFlag& flag = *parsed;
    RecordedStart st;
    st.segment = flag.segment;
    st.s_m = flag.s_m;
    st.v_mps = flag.v_mps;
    if (st.segment >= map.segment_count())
      fail(fmt::format("--start: segment {} is not in the map ({} segments)", st.segment, map.segment_count()));
    base.start = st;
  } else if (!a.unknown_start && !log->has_truth) {
    fail("--start SEG,S[,V] or --unknown-start: the log has no truth track to take the start from");
  }

  SensorChoice choice;
  choice.catalog_file = a.catalog;
  const SensorCatalog cat = choice.catalog();
  std::vector<std::pair<std::string, RecordedRunResult>> results;
  for (const auto& name : split_list(a.sensors)) {
    const SensorProfile* p = cat.find(name);
    if (p == nullptr) fail("unknown sensor '" + name + "'; known: " + cat.names());
    AttitudeSensorOptions sensor;
    sensor.gyro = p->gyro;
    RecordedRunOptions o = base;
    o.tracker = tracker_options_for(sensor, rate, a.tracker);
    auto r = run_recorded(map, *log, o);
    if (!r) fail(r.error());
    results.emplace_back(p->name, std::move(r).value());
  }
  if (results.empty()) fail("--sensor: give at least one sensor name");

  if (!a.csv.empty()) {
    std::FILE* f = std::fopen(a.csv.c_str(), "w");
    if (f == nullptr) fail("cannot write '" + a.csv + "'");
    std::fputs("sensor,t_s,error_m,sigma_m,segment_true,s_true_m,segment_est,s_est_m,v_true_mps,v_est_mps,status,"
               "verdict,nis,nis_average,r_scale,offset_deg,hypotheses,odometer_scale\n",
               f);
    for (const auto& [name, r] : results)
      for (const auto& p : r.series)
        std::fprintf(f, "%s,%.3f,%.4f,%.4f,%d,%.3f,%d,%.3f,%.3f,%.3f,%s,%s,%.4f,%.4f,%.3f,%.4f,%zu,%.5f\n", name.c_str(), p.t_s,
                     p.error_m, p.sigma_m, p.segment_true == kNoSegment ? -1 : static_cast<int>(p.segment_true),
                     p.s_true_m, p.segment_est == kNoSegment ? -1 : static_cast<int>(p.segment_est), p.s_est_m,
                     p.v_true_mps, p.v_est_mps, std::string(to_string(p.status)).c_str(),
                     std::string(to_string(p.verdict)).c_str(), p.nis, p.nis_average, p.r_scale, p.offset_deg,
                     p.hypotheses, p.odometer_scale);
    std::fclose(f);
  }
  if (!a.plot.empty()) {
    std::vector<DataBlock> blocks;
    std::string plots;
    for (std::size_t i = 0; i < results.size(); ++i) {
      DataBlock b{"e" + std::to_string(i), {}};
      for (const auto& p : results[i].second.series)
        b.rows.push_back(std::isfinite(p.error_m) ? std::vector<double>{p.t_s, p.error_m, 2.0 * p.sigma_m,
                                                                        -2.0 * p.sigma_m}
                                                  : std::vector<double>{NAN});
      blocks.push_back(std::move(b));
      plots += fmt::format("{}$e{} using 1:2 with lines lw 1.5 lc {} title '{}'", plots.empty() ? "plot " : ", ", i,
                           i + 1, results[i].first);
      plots += fmt::format(", $e{} using 1:3 with lines dt 2 lc {} title '{} ±2σ', $e{} using 1:4 with lines dt 2 "
                           "lc {} notitle",
                           i, i + 1, results[i].first, i, i + 1);
    }
    const std::string cmd = "set title 'Tracking error on a recorded drive (" + a.log.substr(a.log.rfind('/') + 1) +
                            ")' noenhanced\nset xlabel 'time [s]'\nset ylabel 'true - estimated distance [m]'\n"
                            "set grid\nset key outside right top\nset yrange [-10:10]\n";
    render_plot(a.plot, blocks, cmd + plots + "\n", 1000, 560);
  }

  if (a.json) {
    nlohmann::json j;
    j["map"] = a.map;
    j["log"] = a.log;
    j["rows_read"] = log->rows_read;
    j["dropped_quality"] = log->dropped_quality;
    j["odometer_only_rows"] = log->odometer_only;
    j["quality_guarded_rows"] = log->guarded;
    j["rate_hz"] = rate;
    j["odometer"] = base.use_odometer;
    j["unknown_start"] = a.unknown_start;
    print_json_runs(std::move(j), results, [](const std::string& n, const auto& r) { return to_json(n, r); });
    return;
  }
  fmt::print("map {} ({:.1f} km of directed road), log {}: {} samples{} at {:.1f} Hz, {}{}\n", a.map,
             map.total_length_m() / 1000.0, a.log, log->rows.size(),
             log->dropped_quality + log->odometer_only > 0
                 ? fmt::format(" ({} rows failed '{}'{}: {} dropped, {} kept for their speed)",
                               log->dropped_quality + log->odometer_only, a.quality_column,
                               log->guarded > 0 ? fmt::format(" or were within {} s of a failing row", a.quality_guard_s)
                                                : std::string(),
                               log->dropped_quality, log->odometer_only)
                 : std::string(),
             rate, base.use_odometer ? "odometer" : "no odometer", a.unknown_start ? ", unknown start" : ", known start");
  fmt::print("{:<11} {:>7} {:>8} {:>8} {:>8} {:>8} {:>8} {:>5} {:>7} {:>6} {:>6} {:>6} {:>6} {:>7}\n", "sensor",
             "scored", "med|e|", "p95", "mean|e|", "max|e|", "final", "lost", "conv_m", "NEES", "NIS", "NEES95",
             "NIS95", "relocs");
  for (const auto& [name, r] : results)
    fmt::print("{:<11} {:>7} {:>8} {:>8} {:>8} {:>8} {:>8} {:>5} {:>7.0f} {:>6} {:>6} {:>6} {:>6} {:>7}\n", name,
               r.scored, cell(r.median_abs_error_m, 2), cell(r.p95_abs_error_m, 2), cell(r.mean_abs_error_m, 2),
               cell(r.max_abs_error_m, 1), cell(r.final_abs_error_m, 2), r.lost ? "yes" : "no", r.converged_after_m,
               cell(r.nees_mean, 2), cell(r.nis_mean, 2), percent(r.nees_in_band), percent(r.nis_in_band),
               r.counters.relocations);
  if (!a.plot.empty()) fmt::print("plot: {}\n", a.plot);
}

}  // namespace terraloc::cli
