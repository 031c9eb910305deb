// `terraloc allan`: Allan characterization of a gyro log (N, B, K, Tc), with
// an optional log-log plot and JSON output.
#include <cmath>
#include <cstdio>
#include <memory>
#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "allan/noise_estimate.hpp"
#include "cli/commands.hpp"
#include "cli/flag_checks.hpp"
#include "cli/allan_report.hpp"
#include "cli/sensor_options.hpp"
#include "io/gyro_log.hpp"

namespace terraloc::cli {
namespace {

struct AllanArgs {
  std::string file;
  std::string column = "rate_dps";
  double rate_hz = 0.0;
  std::string grid = "octave";
  int per_decade = 10;
  double max_tau_s = 0.0;
  double window_s = 1.0;
  double level = 0.95;
  std::string plot;
  bool json = false;
};

void run_allan(const AllanArgs& a) {
  io::GyroLogOptions lo;
  lo.column = a.column;
  lo.rate_hz = a.rate_hz;
  auto log = io::read_gyro_log(a.file, lo);
  if (!log) fail(log.error());

  allan::Options opt;
  if (a.grid == "octave") {
    opt.allan.grid = allan::TauGrid::kOctave;
  } else if (a.grid == "dense") {
    opt.allan.grid = allan::TauGrid::kDense;
  } else {
    fail("--grid must be 'octave' or 'dense'");
  }
  opt.allan.points_per_decade = a.per_decade;
  opt.allan.max_tau_s = a.max_tau_s;
  opt.allan.confidence_level = a.level;
  opt.lowpass_window_s = a.window_s;
  if (const Status st = opt.IsValid(); !st) fail(st.error());
  auto est = allan::characterize(log->values, log->dt_s, opt);
  if (!est) fail(a.file + ": " + est.error());
  const auto& e = *est;
  if (!a.plot.empty()) write_allan_plot(a.plot, e);

  if (a.json) {
    nlohmann::json j;
    j["file"] = a.file;
    j["column"] = a.column;
    j["samples"] = log->values.size();
    j["dt_s"] = log->dt_s;
    j["confidence_level"] = a.level;
    j.update(allan_json(e));
    if (!a.plot.empty()) j["plot"] = a.plot;
    std::puts(j.dump(2).c_str());
    return;
  }
  fmt::print("{}: {} samples of {} at {:.6g} Hz ({:.4g} h); {} tau values, {:.0f} % intervals\n", a.file,
             log->values.size(), a.column, 1.0 / log->dt_s,
             static_cast<double>(log->values.size()) * log->dt_s / 3600.0, e.curve.points.size(), 100 * a.level);
  print_allan_table(e);
  if (!a.plot.empty()) fmt::print("plot written to {}\n", a.plot);
}

}  // namespace

void register_allan(CLI::App& app) {
  auto args = std::make_shared<AllanArgs>();
  auto* cmd = app.add_subcommand("allan", "Allan characterization of a gyro log: N, B, K, Tc (IEEE Std 952)");
  cmd->add_option("FILE", args->file, "Gyro log CSV (t_s,rate_dps[,attitude_deg])")->required();
  cmd->add_option("--column", args->column, "Column to analyse")->capture_default_str();
  cmd->add_option("--rate", args->rate_hz, "Sample rate [Hz] (default: from t_s)")->check(finite_in(0.0, 1e6));
  cmd->add_option("--grid", args->grid, "Tau grid: octave or dense")
      ->check(CLI::IsMember({"octave", "dense"}))
      ->capture_default_str();
  cmd->add_option("--per-decade", args->per_decade, "Points per decade of the dense grid")
      ->capture_default_str()
      ->check(CLI::Range(1, 1000));
  cmd->add_option("--max-tau", args->max_tau_s, "Longest tau [s] (default: log length / 5)")->check(finite_in(0.0, 1e10));
  cmd->add_option("--window", args->window_s, "Low-pass window before the Tc autocorrelation [s]")
      ->capture_default_str()
      ->check(finite_positive(1e8));
  cmd->add_option("--confidence", args->level, "Two-sided confidence level of the intervals")
      ->capture_default_str()
      ->check(finite_in(0.0, 1.0, true, true));
  cmd->add_option("--plot", args->plot, "Write a log-log plot (.png or .svg)");
  cmd->add_flag("--json", args->json, "JSON output");
  cmd->callback([args] { run_allan(*args); });
}

}  // namespace terraloc::cli
