// Shared presentation of an Allan characterization: JSON fields, the human
// table, and the log-log plot (used by `terraloc allan` and `imu characterize`).
#include "cli/allan_report.hpp"

#include <cmath>
#include <fmt/format.h>

#include "cli/plot.hpp"

namespace terraloc::cli {

const char* kind_name(allan::BiasKind k) {
  switch (k) {
    case allan::BiasKind::kHump: return "hump";
    case allan::BiasKind::kFloor: return "floor";
    default: return "upper_bound";
  }
}

void write_allan_plot(const std::string& out, const allan::NoiseEstimate& e) {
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

nlohmann::json allan_json(const allan::NoiseEstimate& e) {
  nlohmann::json j;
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
  return j;
}

void print_allan_table(const allan::NoiseEstimate& e) {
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
}

}  // namespace terraloc::cli
