// Aggregates, plots and the one-page report of a study.
#include "cli/study_report.hpp"

#include <algorithm>
#include <cmath>
#include <fmt/format.h>
#include <fstream>
#include <map>

#include "cli/plot.hpp"
#include "cli/sensor_options.hpp"

namespace terraloc::cli {
namespace {

constexpr double kConfidence = 0.95;
// The seed's fit of error variance against sensor price (its Fig. 13).
constexpr double kSeedA = 508.4, kSeedB = 0.586, kSeedR = 0.995;

struct Grid {
  std::vector<double> N, B;
  // [b][n] -> summary index (or -1)
  std::vector<std::vector<int>> idx;
};

Grid grid_of(const StudyPlan& plan, const std::vector<PointSummary>& sums) {
  Grid g;
  g.N = plan.options.N_values;
  g.B = plan.options.B_values;
  g.idx.assign(g.B.size(), std::vector<int>(g.N.size(), -1));
  for (std::size_t k = 0; k < sums.size(); ++k) {
    const StudyPoint& p = plan.points[sums[k].point];
    if (p.kind != "grid") continue;
    for (std::size_t b = 0; b < g.B.size(); ++b)
      for (std::size_t n = 0; n < g.N.size(); ++n)
        if (p.gyro.B_deg_per_s == g.B[b] && p.gyro.N_deg_per_sqrt_s == g.N[n]) g.idx[b][n] = static_cast<int>(k);
  }
  return g;
}

/// Per-run values of one point indexed by repetition (for paired tests);
/// NaN for a missing run or one that lost the vehicle.
std::vector<double> per_run(const std::vector<RunRecord>& runs, std::size_t point, bool variance, int reps) {
  std::vector<double> v(static_cast<std::size_t>(reps), NAN);
  for (const auto& r : runs)
    if (r.point == point && r.repetition < reps && r.final_abs_error_m <= kLostFinalErrorM)
      v[static_cast<std::size_t>(r.repetition)] = variance ? r.error_variance_m2 : r.mean_abs_error_m;
  return v;
}

void plot_vs(const std::string& path, const StudyPlan& plan, const Grid& g, const std::vector<PointSummary>& sums,
             bool over_N, bool variance) {
  const auto& xs = over_N ? g.N : g.B;
  const auto& ls = over_N ? g.B : g.N;
  std::vector<DataBlock> blocks;
  std::string plots;
  std::vector<double> avg(xs.size(), 0.0), pcrb(xs.size(), 0.0);
  std::vector<int> cnt(xs.size(), 0);
  for (std::size_t l = 0; l < ls.size(); ++l) {
    DataBlock b{fmt::format("l{}", l), {}};
    for (std::size_t x = 0; x < xs.size(); ++x) {
      const int k = over_N ? g.idx[l][x] : g.idx[x][l];
      if (k < 0) continue;
      const auto& s = sums[static_cast<std::size_t>(k)];
      const MeanCI& m = variance ? s.tracked_error_variance_m2 : s.tracked_mean_abs_error_m;
      if (m.n == 0) continue;
      b.rows.push_back({xs[x], m.mean, m.lo, m.hi});
      avg[x] += m.mean;
      pcrb[x] += variance ? s.pcrb_rms_m * s.pcrb_rms_m : s.pcrb_rms_m * std::sqrt(2.0 / M_PI);
      cnt[x]++;
    }
    if (b.rows.empty()) continue;
    blocks.push_back(b);
    plots += fmt::format("{}$l{} using 1:2:3:4 with yerrorlines lw 1 pt 7 ps 0.5 title '{}={:g}'",
                         plots.empty() ? "plot " : ", ", l, over_N ? "B" : "N", ls[l]);
  }
  // No point kept the vehicle in any run (a road that dominates every
  // sensor): nothing to draw, and a plot command without a first curve is
  // not gnuplot.
  if (plots.empty()) return;
  DataBlock a{"avg", {}}, c{"pcrb", {}};
  for (std::size_t x = 0; x < xs.size(); ++x)
    if (cnt[x] > 0) {
      a.rows.push_back({xs[x], avg[x] / cnt[x]});
      c.rows.push_back({xs[x], pcrb[x] / cnt[x]});
    }
  blocks.push_back(a);
  blocks.push_back(c);
  plots += fmt::format(", $avg using 1:2 with lines lw 4 lc rgb 'black' title 'average over {}'", over_N ? "B" : "N");
  plots += ", $pcrb using 1:2 with lines dt 2 lw 2 lc rgb 'gray40' title 'PCRB'";
  const std::string what = variance ? "variance of tracking error [m^2]" : "mean tracking error |e| [m]";
  const std::string xl = over_N ? "angle random walk N [deg/sqrt(s)]" : "bias instability B [deg/s]";
  const std::string cmd = fmt::format(
      "set title '{} vs {} ({} runs per point, runs that kept the vehicle, 95 % CI)'\nset xlabel '{}'\nset ylabel '{}'\nset grid\n"
      "set key outside right top\nset logscale y\n",
      variance ? "Error variance" : "Mean tracking error", over_N ? "N" : "B", plan.options.repetitions, xl, what);
  render_plot(path, blocks, cmd + plots + "\n", 1000, 600);
}

}  // namespace

nlohmann::json write_study_report(const std::string& dir, const StudyPlan& plan, const std::vector<RunRecord>& runs,
                                  const std::string& map_name, double elapsed_s) {
  const auto sums = summarize(plan, runs, kConfidence);
  const Grid g = grid_of(plan, sums);
  const int reps = plan.options.repetitions;
  const bool surveyed = plan.options.road == RoadMismatch::kSurveyedHighway;

  // aggregates.csv
  {
    std::ofstream f(dir + "/aggregates.csv");
    f << "kind,label,N_deg_per_sqrt_s,B_deg_per_s,Tc_s,price_usd,runs,mean_abs_error_m,mean_ci_lo,mean_ci_hi,"
         "mean_sd,error_variance_m2,var_ci_lo,var_ci_hi,pcrb_rms_m,lost_fraction,tracked_runs,tracked_mean_abs_error_m,"
         "tracked_mean_ci_lo,tracked_mean_ci_hi,tracked_error_variance_m2\n";
    for (const auto& s : sums) {
      const StudyPoint& p = plan.points[s.point];
      f << fmt::format("{},\"{}\",{:g},{:g},{:g},{:g},{},{:.6g},{:.6g},{:.6g},{:.6g},{:.6g},{:.6g},{:.6g},{:.6g},{:.3f},"
                       "{},{:.6g},{:.6g},{:.6g},{:.6g}\n",
                       p.kind, p.label, p.gyro.N_deg_per_sqrt_s, p.gyro.B_deg_per_s, p.gyro.Tc_s, p.price_usd,
                       s.mean_abs_error_m.n, s.mean_abs_error_m.mean, s.mean_abs_error_m.lo, s.mean_abs_error_m.hi,
                       s.mean_abs_error_m.sd, s.error_variance_m2.mean, s.error_variance_m2.lo,
                       s.error_variance_m2.hi, s.pcrb_rms_m, s.lost_fraction, s.tracked_mean_abs_error_m.n,
                       s.tracked_mean_abs_error_m.mean, s.tracked_mean_abs_error_m.lo, s.tracked_mean_abs_error_m.hi,
                       s.tracked_error_variance_m2.mean);
    }
  }

  nlohmann::json j;
  j["map"] = map_name;
  j["runs"] = runs.size();
  j["elapsed_s"] = elapsed_s;
  nlohmann::json grid = nlohmann::json::array(), sensors = nlohmann::json::array();
  for (const auto& s : sums) {
    const StudyPoint& p = plan.points[s.point];
    nlohmann::json e = {{"N", p.gyro.N_deg_per_sqrt_s}, {"B", p.gyro.B_deg_per_s},
                        {"mean_error_m", s.mean_abs_error_m.mean},
                        {"error_variance_m2", s.error_variance_m2.mean},
                        {"ci", {{"mean_error_m", {s.mean_abs_error_m.lo, s.mean_abs_error_m.hi}},
                                {"error_variance_m2", {s.error_variance_m2.lo, s.error_variance_m2.hi}},
                                {"level", kConfidence}}},
                        {"pcrb_rms_m", s.pcrb_rms_m}, {"lost_fraction", s.lost_fraction},
                        {"tracked", {{"runs", s.tracked_mean_abs_error_m.n},
                                     {"mean_error_m", s.tracked_mean_abs_error_m.mean},
                                     {"error_variance_m2", s.tracked_error_variance_m2.mean},
                                     {"mean_error_ci", {s.tracked_mean_abs_error_m.lo, s.tracked_mean_abs_error_m.hi}}}},
                        {"runs", s.mean_abs_error_m.n}};
    if (p.kind == "grid") grid.push_back(e);
    else {
      e["sensor"] = p.label;
      e["price_usd"] = p.price_usd > 0 ? nlohmann::json(p.price_usd) : nlohmann::json();
      sensors.push_back(e);
    }
  }
  j["grid"] = grid;
  j["sensors"] = sensors;

  const bool have_grid = g.N.size() >= 2 && g.B.size() >= 1 && !grid.empty();
  if (have_grid) {
    plot_vs(dir + "/fig8_mean_error_vs_N.png", plan, g, sums, true, false);
    plot_vs(dir + "/fig9_error_variance_vs_N.png", plan, g, sums, true, true);
    if (g.B.size() >= 2) {
      plot_vs(dir + "/fig10_mean_error_vs_B.png", plan, g, sums, false, false);
      plot_vs(dir + "/fig11_error_variance_vs_B.png", plan, g, sums, false, true);
    }
  }

  // Trend tests along N (each B) and along B (each N).
  struct TrendRow { double level; TrendTest mean, var; };
  std::vector<TrendRow> along_N, along_B;
  if (have_grid) {
    for (std::size_t b = 0; b < g.B.size(); ++b) {
      std::vector<double> xs;
      std::vector<std::vector<double>> pm, pv;
      for (std::size_t n = 0; n < g.N.size(); ++n) {
        if (g.idx[b][n] < 0) continue;
        const std::size_t pt = sums[static_cast<std::size_t>(g.idx[b][n])].point;
        xs.push_back(g.N[n]);
        pm.push_back(per_run(runs, pt, false, reps));
        pv.push_back(per_run(runs, pt, true, reps));
      }
      if (xs.size() >= 2) along_N.push_back({g.B[b], trend_test(xs, pm), trend_test(xs, pv)});
    }
    for (std::size_t n = 0; n < g.N.size() && g.B.size() >= 2; ++n) {
      std::vector<double> xs;
      std::vector<std::vector<double>> pm, pv;
      for (std::size_t b = 0; b < g.B.size(); ++b) {
        if (g.idx[b][n] < 0) continue;
        const std::size_t pt = sums[static_cast<std::size_t>(g.idx[b][n])].point;
        xs.push_back(g.B[b]);
        pm.push_back(per_run(runs, pt, false, reps));
        pv.push_back(per_run(runs, pt, true, reps));
      }
      if (xs.size() >= 2) along_B.push_back({g.N[n], trend_test(xs, pm), trend_test(xs, pv)});
    }
  }

  // Sensors: Figs. 12–13 and the power law.
  std::vector<double> cost, var;
  std::vector<std::vector<double>> srows;
  for (const auto& s : sums) {
    const StudyPoint& p = plan.points[s.point];
    if (p.kind != "sensor" || p.price_usd <= 0) continue;
    if (s.tracked_mean_abs_error_m.n == 0) continue;
    cost.push_back(p.price_usd);
    var.push_back(s.tracked_error_variance_m2.mean);
    srows.push_back({p.price_usd, s.tracked_mean_abs_error_m.mean, s.tracked_mean_abs_error_m.sd,
                     s.tracked_error_variance_m2.mean, s.pcrb_rms_m});
  }
  std::sort(srows.begin(), srows.end());
  auto law = fit_power_law(cost, var);
  if (law) j["power_law"] = {{"A", law->A}, {"B", law->B}, {"r", law->r}, {"points", law->n},
                             {"seed", {{"A", kSeedA}, {"B", kSeedB}, {"r", kSeedR}}}};
  if (srows.size() >= 2) {
    std::string labels;
    for (const auto& s : sums) {
      const StudyPoint& p = plan.points[s.point];
      if (p.kind == "sensor" && p.price_usd > 0)
        labels += fmt::format("set label '{}' at {:g},{:g} offset 1,0.5\n", p.label, p.price_usd,
                              s.mean_abs_error_m.mean);
    }
    DataBlock sb{"s", srows};
    render_plot(dir + "/fig12_price_vs_mean_error.png", {sb},
                "set title 'Sensor price vs mean tracking error (±1σ over the runs that kept the vehicle)'\nset xlabel 'price [USD]'\n"
                "set ylabel 'mean tracking error [m]'\nset logscale x\nset grid\n" + labels +
                    "plot $s using 1:2:3 with yerrorbars pt 7 ps 1.2 title 'mean |e| ± 1σ', "
                    "$s using 1:(($5)*sqrt(2/pi)) with linespoints dt 2 lc rgb 'gray40' title 'PCRB'\n",
                900, 600);
    std::string fit = law ? fmt::format(", {:g}*x**(-{:g}) lw 2 title 'fit: {:.4g}·Cost^-{:.3f} (r = {:.3f})'", law->A,
                                        law->B, law->A, law->B, law->r)
                          : "";
    render_plot(dir + "/fig13_price_vs_error_variance.png", {sb},
                "set title 'Sensor price vs error variance with the fitted power law'\nset xlabel 'price [USD]'\n"
                "set ylabel 'error variance [m^2]'\nset logscale xy\nset grid\nset xrange [300:50000]\n"
                "plot $s using 1:4 with points pt 7 ps 1.4 title 'this study'" + fit +
                    fmt::format(", {:g}*x**(-{:g}) dt 3 lc rgb 'gray50' title 'seed: 508.4·Cost^-0.586'", kSeedA,
                                kSeedB) +
                    ", $s using 1:(($5)**2) with linespoints dt 2 lc rgb 'gray40' title 'PCRB'\n",
                900, 600);
  }

  // report.md
  auto verdict = [](bool ok) { return ok ? "**confirmed**" : "**not confirmed**"; };
  std::ofstream md(dir + "/report.md");
  md << "# Sensor-selection study\n\n";
  md << fmt::format("Map `{}`; {} points × {} repetitions = {} runs of {:.0f} s drives (stop probability {:g} per "
                    "intersection){}; {} attitude, tracker {} bias "
                    "state; seed {}; {:.1f} s wall time. Values are means over repetitions with 95 % confidence "
                    "intervals (Student t); trend tests pair repetitions by seed (common random numbers) and use an "
                    "exact one-sided sign test between the lowest and highest setting, plus Spearman's ρ of the means. A run "
                    "that ends more than 50 m from the truth has lost the vehicle: the findings and figures use the "
                    "runs that kept it, and every table states the loss rate, so tracking accuracy and robustness are "
                    "read separately.\n\n",
                    map_name, plan.points.size(), reps, runs.size(), plan.options.drive_s,
                    plan.options.stop_probability, surveyed ? "; surveyed road (`--road surveyed`)" : "", to_string(plan.options.mode), plan.options.bias_state ? "with" : "without", plan.options.seed,
                    elapsed_s);
  nlohmann::json findings = nlohmann::json::array();
  if (!along_N.empty()) {
    int inc = 0;
    double slope = 0, vchange = 0;
    int vinc = 0;
    for (const auto& t : along_N) {
      inc += t.mean.increasing() ? 1 : 0;
      slope += t.mean.loglog_slope;
      vchange += t.var.relative_change;
      vinc += t.var.increasing() ? 1 : 0;
    }
    slope /= static_cast<double>(along_N.size());
    vchange /= static_cast<double>(along_N.size());
    const bool f1 = inc == static_cast<int>(along_N.size());
    md << "## 1. Mean error grows with N (the seed: roughly quadratically)\n\n";
    const bool quad = slope >= 1.5 && slope <= 2.5;
    md << fmt::format("Growth {}: the mean error increases significantly (p < 0.05) with N for {} of {} B values. "
                      "Quadratic shape {}: the average log–log exponent is {:.2f} (2 would be quadratic).\n\n",
                      verdict(f1), inc, along_N.size(), verdict(quad), slope);
    md << "| B [°/s] | exponent | ρ | increases | sign-test p | change N_min→N_max |\n|---|---|---|---|---|---|\n";
    for (const auto& t : along_N)
      md << fmt::format("| {:g} | {:.2f} | {:.2f} | {}/{} | {:.2g} | {:+.0f} % |\n", t.level, t.mean.loglog_slope,
                        t.mean.spearman_rho, t.mean.increases, t.mean.pairs, t.mean.sign_test_p,
                        100 * t.mean.relative_change);
    findings.push_back({{"finding", "mean error grows with N"}, {"confirmed", f1}, {"loglog_exponent", slope}});
    findings.push_back({{"finding", "mean error grows roughly quadratically with N"}, {"confirmed", quad},
                        {"loglog_exponent", slope}});
    md << "\nRuns that lost the vehicle (final error > 50 m), by N over all B:";
    for (std::size_t n = 0; n < g.N.size(); ++n) {
      double lost = 0;
      int cnt = 0;
      for (std::size_t b = 0; b < g.B.size(); ++b)
        if (g.idx[b][n] >= 0) {
          lost += sums[static_cast<std::size_t>(g.idx[b][n])].lost_fraction;
          ++cnt;
        }
      if (cnt > 0) md << fmt::format(" N={:g}: {:.0f} %;", g.N[n], 100 * lost / cnt);
    }
    md << "\n";
    const bool f2 = vinc == static_cast<int>(along_N.size());
    md << "\n## 2. Error variance grows roughly linearly with N (the seed: about +150 % from 0.001 to 0.01)\n\n";
    double vslope = 0;
    for (const auto& t : along_N) vslope += t.var.loglog_slope;
    vslope /= static_cast<double>(along_N.size());
    md << fmt::format("Growth {}: the variance increases significantly with N for {} of {} B values; the average "
                      "change from the lowest to the highest N is {:+.0f} % (seed: +150 %), log–log exponent {:.2f} "
                      "(1 would be linear in N).\n\n",
                      verdict(f2), vinc, along_N.size(), 100 * vchange, vslope);
    findings.push_back({{"finding", "variance grows with N"}, {"confirmed", f2}, {"relative_change", vchange}});
  }
  if (!along_B.empty()) {
    int inc = 0, vinc = 0;
    double ch = 0, vch = 0;
    for (const auto& t : along_B) {
      inc += t.mean.increasing() ? 1 : 0;
      vinc += t.var.increasing() ? 1 : 0;
      ch += t.mean.relative_change;
      vch += t.var.relative_change;
    }
    ch /= static_cast<double>(along_B.size());
    vch /= static_cast<double>(along_B.size());
    const bool f3 = inc * 2 > static_cast<int>(along_B.size());
    md << "## 3. Both grow moderately with B\n\n";
    md << fmt::format("{}: mean error increases significantly with B for {} of {} N values (average change {:+.0f} "
                      "% from the lowest to the highest B); variance for {} of {} (average {:+.0f} %).\n\n",
                      verdict(f3), inc, along_B.size(), 100 * ch, vinc, along_B.size(), 100 * vch);
    findings.push_back({{"finding", "errors grow moderately with B"}, {"confirmed", f3}, {"mean_change", ch},
                        {"variance_change", vch}});
  }
  if (!srows.empty()) {
    bool f4 = true;
    md << "## 4. Sensors under USD 2000 have mean error above 1 m, higher-end ones below\n\n";
    md << "| sensor | price [USD] (assumed) | mean error [m] (kept) | 95 % CI | variance [m²] (kept) | lost runs | "
          "mean error, all runs [m] |\n|---|---|---|---|---|---|---|\n";
    for (const auto& s : sums) {
      const StudyPoint& p = plan.points[s.point];
      if (p.kind != "sensor") continue;
      const bool cheap = p.price_usd > 0 && p.price_usd < 2000;
      const MeanCI& m = s.tracked_mean_abs_error_m;
      if (p.price_usd > 0) f4 = f4 && (cheap ? m.mean > 1.0 : m.mean < 1.0);
      md << fmt::format("| {} | {:.0f} | {:.3f} | [{:.3f}, {:.3f}] | {:.3f} | {:.0f} % | {:.3f} |\n", p.label,
                        p.price_usd, m.mean, m.lo, m.hi, s.tracked_error_variance_m2.mean, 100 * s.lost_fraction,
                        s.mean_abs_error_m.mean);
    }
    md << fmt::format("\n{}.\n\n", verdict(f4));
    findings.push_back({{"finding", "under USD 2000 above 1 m, higher-end below"}, {"confirmed", f4}});
  }
  if (law) {
    md << "## 5. Error variance against price follows a power law σ² = A·Cost^−B\n\n";
    md << fmt::format("| | A | B | r |\n|---|---|---|---|\n| seed | {} | {} | {} |\n| this study | {:.4g} | {:.3f} | "
                      "{:.3f} |\n\n",
                      kSeedA, kSeedB, kSeedR, law->A, law->B, law->r);
    md << fmt::format("{} as a falling power law (B > 0, |r| ≥ 0.9). The prices are assumed (the seed does not "
                      "state them), so A is not comparable; B and r are.\n\n",
                      verdict(law->B > 0 && std::abs(law->r) >= 0.9));
    findings.push_back({{"finding", "variance falls with price as a power law"},
                        {"confirmed", law->B > 0 && std::abs(law->r) >= 0.9}});
  }
  md << "## Where this reproduction differs from the seed, and why\n\n"
        "- **Road.** The seed drove a real test track; this study drives the map named above (by default a synthetic "
        "3×3-block street grid with ISO 8608 class B roughness and 2.5 % grades, 14.4 km of directed road), and the "
        "driven road is a different realisation than the map holds "
     << (surveyed ? "(`--road surveyed`: the mismatch of two real passes of one highway, 0.32° RMS pitch in two "
                    "Gauss–Markov parts in distance, 0.28° over 30 m and 0.16° over 500 m, told to the tracker as a "
                    "surveyed map tells it)"
                  : "(map mismatch 0.023° RMS)")
     << ", with turns at intersections.\n"
        "- **Attitude model.** The seed applies its Eq. 1 noise to the attitude channel; so does the default `direct` "
        "mode here (`strapdown` is available). B is used as the Gauss–Markov stationary std with Tc = 200 s (assumed; "
        "the seed does not give Tc for its sensors).\n"
        "- **Prices.** The seed does not state its prices; the catalog's are assumed (marked so in "
        "`common/data/sensors.json`), so the power law's A is not comparable — its exponent and r are.\n"
        "- **Tracker.** terraloc's tracker adapts its map resolution to its uncertainty, carries branch hypotheses at "
        "intersections and relocates with a particle filter after a loss; the seed's UKF followed one road. Lost runs "
        "are counted separately here.\n"
        "- **Drives.** Continuous drives with turns (stop probability as stated above); stops at intersections are "
        "the tracker's hardest case (see `docs/ARCHITECTURE.md`).\n\n";
  md << "## Figures\n\n";
  for (const char* f : {"fig8_mean_error_vs_N.png", "fig9_error_variance_vs_N.png", "fig10_mean_error_vs_B.png",
                        "fig11_error_variance_vs_B.png", "fig12_price_vs_mean_error.png",
                        "fig13_price_vs_error_variance.png"})
    md << fmt::format("![{}]({})\n", f, f);
  j["findings"] = findings;
  return j;
}

}  // namespace terraloc::cli
