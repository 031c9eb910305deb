// `terraloc allan`: Allan characterization of a gyro log (N, B, K, Tc), with
// an optional log-log plot and JSON output.
#include <cmath>
#include <cstdio>
#include <memory>
#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "allan/noise_estimate.hpp"
#include "cli/commands.hpp"
#include "cli/plot.hpp"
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

const char* kind_name(allan::BiasKind k) {
  switch (k) {
    case allan::BiasKind::kHump: return "hump";
    case allan::BiasKind::kFloor: return "floor";
    default: return "upper_bound";
  }
}

void write_plot(const std::string& out, const allan::NoiseEstimate& e) {
  DataBlock curve{"adev", {}};
  for (const auto& p : e.curve.points) curve.rows.push_back({p.tau_s, p.adev, p.lo, p.hi});
  const double t0 = e.curve.points.front().tau_s, t1 = e.curve.points.back().tau_s;
  std::vector<DataBlock> blocks{curve};
  std::string cmd =
      "set logscale xy\nset grid xtics ytics mxtics mytics\nset format x '10^{%L}'\nset format y '10^{%L}'\n"
      "set xlabel 'averaging time {/Symbol t} [s]'\nset ylabel 'Allan deviation {/Symbol s}({/Symbol t}) [°/s]'\n"
      "set key bottom left\n";
  cmd += fmt::format("set xrange [{}:{}]\n", t0 / 1.5, t1 * 1.5);
  cmd += fmt::format("set title 'Allan deviation ({} % CI)'\n", 100 * e.curve.confidence_level);
  std::string plot = "plot $adev using 1:2:3:4 with yerrorbars pt 7 ps 0.5 lc rgb '#1f77b4' title 'overlapping ADEV'";
  DataBlock marks{"marks", {}};
  if (e.N.present) {
    cmd += fmt::format("fN(x) = {} / sqrt(x)\n", e.N.value);
    plot += fmt::format(", fN(x) lw 1.5 dt 2 lc rgb '#d62728' title 'N = {:.3g} °/√s (−½ line)'", e.N.value);
    marks.rows.push_back({1.0, e.N.value});
    cmd += fmt::format("set label 'N at 1 s' at 1,{} offset 1,1\n", e.N.value);
  }
  if (e.K.present) {
    cmd += fmt::format("fK(x) = {} * sqrt(x / 3.0)\n", e.K.value);
    plot += fmt::format(", fK(x) lw 1.5 dt 2 lc rgb '#2ca02c' title 'K = {:.3g} °/s/√s (+½ line)'", e.K.value);
    marks.rows.push_back({3.0, e.K.value});
    cmd += fmt::format("set label 'K at 3 s' at 3,{} offset 1,-1\n", e.K.value);
  }
  if (e.B.present) {
    plot += fmt::format(", {} lw 1.5 dt 3 lc rgb '#9467bd' title '0.6643·B, B = {:.3g} °/s ({})'", e.sigma_flat,
                        e.B.value, kind_name(e.B_kind));
    marks.rows.push_back({e.B.tau_s, e.sigma_flat});
    cmd += fmt::format("set label 'B read here' at {},{} offset 0,1.5 center\n", e.B.tau_s, e.sigma_flat);
  }
  if (e.N.present)
    cmd += fmt::format("set object 1 rect from {},graph 0 to {},graph 1 fc rgb '#d62728' fs transparent solid 0.06 noborder\n",
                       e.N.tau_from_s, e.N.tau_to_s);
  if (e.K.present)
    cmd += fmt::format("set object 2 rect from {},graph 0 to {},graph 1 fc rgb '#2ca02c' fs transparent solid 0.06 noborder\n",
                       e.K.tau_from_s, e.K.tau_to_s);
  if (!marks.rows.empty()) {
    blocks.push_back(marks);
    plot += ", $marks using 1:2 with points pt 6 ps 2 lw 2 lc rgb 'black' title 'read points'";
  }
  render_plot(out, blocks, cmd + plot + "\n");
}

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
  std::string why;
  if (!opt.IsValid(&why)) fail(why);
  auto est = allan::characterize(log->values, log->dt_s, opt);
  if (!est) fail(a.file + ": " + est.error());
  const auto& e = *est;
  if (!a.plot.empty()) write_plot(a.plot, e);

  if (a.json) {
    nlohmann::json j;
    j["file"] = a.file;
    j["column"] = a.column;
    j["samples"] = log->values.size();
    j["dt_s"] = log->dt_s;
    j["confidence_level"] = a.level;
    j["N_deg_per_sqrt_s"] = e.N.present ? nlohmann::json(e.N.value) : nlohmann::json();
    j["N_ci"] = e.N.present ? nlohmann::json({e.N.lo, e.N.hi}) : nlohmann::json();
    j["N_fit_tau_s"] = e.N.present ? nlohmann::json({e.N.tau_from_s, e.N.tau_to_s}) : nlohmann::json();
    j["B_deg_per_s"] = e.B.value;
    j["B_ci"] = {e.B.lo, e.B.hi};
    j["B_tau_s"] = e.B.tau_s;
    j["B_kind"] = kind_name(e.B_kind);
    j["sigma_flat_deg_per_s"] = e.sigma_flat;
    j["K_deg_per_s_sqrt_s"] = e.K.present ? e.K.value : 0.0;
    j["K_present"] = e.K.present;
    j["K_ci"] = e.K.present ? nlohmann::json({e.K.lo, e.K.hi}) : nlohmann::json();
    j["K_fit_tau_s"] = e.K.present ? nlohmann::json({e.K.tau_from_s, e.K.tau_to_s}) : nlohmann::json();
    j["Tc_s"] = e.Tc.present ? nlohmann::json(e.Tc.value) : nlohmann::json();
    j["Tc_ci"] = e.Tc.present ? nlohmann::json({e.Tc.lo, e.Tc.hi}) : nlohmann::json();
    if (!e.Tc_note.empty()) j["Tc_note"] = e.Tc_note;
    j["Tc_allan_peak_s"] = e.Tc_allan_peak.present ? nlohmann::json(e.Tc_allan_peak.value) : nlohmann::json();
    j["Tc_allan_peak_ci"] =
        e.Tc_allan_peak.present ? nlohmann::json({e.Tc_allan_peak.lo, e.Tc_allan_peak.hi}) : nlohmann::json();
    nlohmann::json taus = nlohmann::json::array(), adev = taus, lo_v = taus, hi_v = taus, cl = taus, edf = taus;
    for (const auto& p : e.curve.points) {
      taus.push_back(p.tau_s);
      adev.push_back(p.adev);
      lo_v.push_back(p.lo);
      hi_v.push_back(p.hi);
      cl.push_back(p.clusters);
      edf.push_back(p.edf);
    }
    j["taus"] = taus;
    j["adev"] = adev;
    j["adev_lo"] = lo_v;
    j["adev_hi"] = hi_v;
    j["clusters"] = cl;
    j["edf"] = edf;
    if (!a.plot.empty()) j["plot"] = a.plot;
    std::puts(j.dump(2).c_str());
    return;
  }
  fmt::print("{}: {} samples of {} at {:.6g} Hz ({:.4g} h); {} tau values, {:.0f} % intervals\n", a.file,
             log->values.size(), a.column, 1.0 / log->dt_s,
             static_cast<double>(log->values.size()) * log->dt_s / 3600.0, e.curve.points.size(), 100 * a.level);
  fmt::print("{:<10} {:>11} {:>23}  {:<14} {}\n", "parameter", "value", "interval", "unit", "read at");
  auto row = [](const char* name, const allan::Estimate& x, const char* unit, const std::string& where) {
    if (!x.present) {
      fmt::print("{:<10} {:>11} {:>23}  {:<14} {}\n", name, "absent", "", unit, where);
      return;
    }
    fmt::print("{:<10} {:>11.4g} {:>23}  {:<14} {}\n", name, x.value, fmt::format("[{:.4g}, {:.4g}]", x.lo, x.hi),
               unit, where);
  };
  row("N", e.N, "°/√s", e.N.present ? fmt::format("−½ line at τ = 1 s (fit {:.3g}–{:.3g} s)", e.N.tau_from_s, e.N.tau_to_s)
                                   : "no −½ region");
  row("B", e.B, "°/s", fmt::format("{} at τ = {:.4g} s (σ = {:.4g} °/s)", kind_name(e.B_kind), e.B.tau_s, e.sigma_flat));
  row("K", e.K, "°/s/√s", e.K.present ? fmt::format("+½ line at τ = 3 s (fit {:.3g}–{:.3g} s)", e.K.tau_from_s, e.K.tau_to_s)
                                     : "no +½ region");
  row("Tc", e.Tc, "s", e.Tc.present ? fmt::format("autocorrelation 1/e, {:.3g} s low-pass", e.Tc.tau_s) : e.Tc_note);
  row("Tc(peak)", e.Tc_allan_peak, "s",
      e.Tc_allan_peak.present ? fmt::format("τ_peak = {:.4g} s / 1.89", e.Tc_allan_peak.tau_s) : "no hump");
  if (!a.plot.empty()) fmt::print("plot written to {}\n", a.plot);
}

}  // namespace

void register_allan(CLI::App& app) {
  auto args = std::make_shared<AllanArgs>();
  auto* cmd = app.add_subcommand("allan", "Allan characterization of a gyro log: N, B, K, Tc (IEEE Std 952)");
  cmd->add_option("FILE", args->file, "Gyro log CSV (t_s,rate_dps[,attitude_deg])")->required();
  cmd->add_option("--column", args->column, "Column to analyse")->capture_default_str();
  cmd->add_option("--rate", args->rate_hz, "Sample rate [Hz] (default: from t_s)");
  cmd->add_option("--grid", args->grid, "Tau grid: octave or dense")
      ->check(CLI::IsMember({"octave", "dense"}))
      ->capture_default_str();
  cmd->add_option("--per-decade", args->per_decade, "Points per decade of the dense grid")->capture_default_str();
  cmd->add_option("--max-tau", args->max_tau_s, "Longest tau [s] (default: log length / 5)");
  cmd->add_option("--window", args->window_s, "Low-pass window before the Tc autocorrelation [s]")
      ->capture_default_str();
  cmd->add_option("--confidence", args->level, "Two-sided confidence level of the intervals")->capture_default_str();
  cmd->add_option("--plot", args->plot, "Write a log-log plot (.png or .svg)");
  cmd->add_flag("--json", args->json, "JSON output");
  cmd->callback([args] { run_allan(*args); });
}

}  // namespace terraloc::cli
