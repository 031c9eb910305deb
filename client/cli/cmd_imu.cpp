// `terraloc imu`: simulate a gyro log from a noise profile; list profiles.
#include <algorithm>
#include <cmath>
#include <memory>
#include <unistd.h>
#include <cstdio>
#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "cli/commands.hpp"
#include "cli/flag_checks.hpp"
#include "cli/sensor_options.hpp"
#include "allan/noise_estimate.hpp"
#include "cli/allan_report.hpp"
#include "sensor/gyro_noise.hpp"

namespace terraloc::cli {
namespace {

struct SimulateArgs {
  SensorChoice sensor;
  double duration_s = 3600.0;
  double rate_hz = 100.0;
  std::uint64_t seed = 1;
  std::string out;
  bool with_attitude = false;
  bool json = false;
};

void run_simulate(const SimulateArgs& a) {
  const SensorProfile p = a.sensor.resolve();
  if (!(a.rate_hz > 0) || !std::isfinite(a.rate_hz)) fail("--rate must be > 0");
  if (!(a.duration_s > 0) || !std::isfinite(a.duration_s)) fail("--duration must be > 0");
  const double dt = 1.0 / a.rate_hz;
  if (a.duration_s * a.rate_hz > 3e7)
    fail(fmt::format("--duration × --rate gives {:.3g} samples, beyond the 3e7 rows of a log `terraloc allan` reads (1 GiB)", a.duration_s * a.rate_hz));
  const auto n = static_cast<std::size_t>(std::llround(a.duration_s * a.rate_hz));
  if (n < 2) fail("--duration * --rate gives fewer than 2 samples");

  std::FILE* f = std::fopen(a.out.c_str(), "w");
  if (f == nullptr) fail("cannot write '" + a.out + "'");
  GyroNoise gyro(p.gyro, dt, a.seed);
  fmt::memory_buffer buf;
  fmt::format_to(std::back_inserter(buf), "# terraloc imu simulate: sensor={} N={} B={} Tc={} K={} rate_hz={} seed={}\n",
                 p.name, p.gyro.N_deg_per_sqrt_s, p.gyro.B_deg_per_s, p.gyro.Tc_s,
                 p.gyro.K_deg_per_s_sqrt_s, a.rate_hz, a.seed);
  fmt::format_to(std::back_inserter(buf), "{}", a.with_attitude ? "t_s,rate_dps,attitude_deg\n" : "t_s,rate_dps\n");
  double angle = 0.0;
  const std::size_t progress_step = std::max<std::size_t>(n / 20, 1);
  const bool tty = isatty(fileno(stderr)) != 0;
  for (std::size_t k = 0; k < n; ++k) {
    const double r = gyro.measure(0.0);
    const double t = static_cast<double>(k) * dt;
    if (a.with_attitude) {
      angle += r * dt;
      fmt::format_to(std::back_inserter(buf), "{:.6f},{:.9g},{:.9g}\n", t, r, angle);
    } else {
      fmt::format_to(std::back_inserter(buf), "{:.6f},{:.9g}\n", t, r);
    }
    if (buf.size() > (1 << 20)) {
      std::fwrite(buf.data(), 1, buf.size(), f);
      buf.clear();
    }
    if (tty && !a.json && k % progress_step == 0)
      std::fprintf(stderr, "\rsimulating %3.0f%%", 100.0 * static_cast<double>(k) / static_cast<double>(n));
  }
  std::fwrite(buf.data(), 1, buf.size(), f);
  if (std::fclose(f) != 0) fail("error writing '" + a.out + "'");
  if (tty && !a.json) std::fprintf(stderr, "\r                \r");

  if (a.json) {
    nlohmann::json j = {{"out", a.out},           {"samples", n},
                        {"rate_hz", a.rate_hz},   {"seed", a.seed},
                        {"sensor", p.name},       {"N_deg_per_sqrt_s", p.gyro.N_deg_per_sqrt_s},
                        {"B_deg_per_s", p.gyro.B_deg_per_s}, {"Tc_s", p.gyro.Tc_s},
                        {"K_deg_per_s_sqrt_s", p.gyro.K_deg_per_s_sqrt_s}};
    std::puts(j.dump(2).c_str());
  } else {
    fmt::print("wrote {} samples ({} s at {} Hz) of sensor {} to {}\n", n, a.duration_s, a.rate_hz,
               p.name, a.out);
  }
}

void run_profiles(const SensorChoice& choice, bool json) {
  const SensorCatalog cat = choice.catalog();
  if (json) {
    nlohmann::json arr = nlohmann::json::array();
    for (const auto& p : cat.profiles())
      arr.push_back({{"name", p.name}, {"grade", p.grade},
                     {"N_deg_per_sqrt_s", p.gyro.N_deg_per_sqrt_s}, {"B_deg_per_s", p.gyro.B_deg_per_s},
                     {"Tc_s", p.gyro.Tc_s}, {"price_usd", p.price_usd ? nlohmann::json(*p.price_usd) : nlohmann::json()},
                     {"assumed", p.assumed}, {"source", p.source}});
    std::puts(arr.dump(2).c_str());
    return;
  }
  fmt::print("{:<12} {:<11} {:>10} {:>10} {:>7} {:>9}  {}\n", "name", "grade", "N[°/√s]", "B[°/s]",
             "Tc[s]", "price$", "assumed");
  for (const auto& p : cat.profiles()) {
    std::string assumed;
    for (const auto& s : p.assumed) assumed += (assumed.empty() ? "" : ",") + s;
    fmt::print("{:<12} {:<11} {:>10.4g} {:>10.4g} {:>7.0f} {:>9}  {}\n", p.name, p.grade,
               p.gyro.N_deg_per_sqrt_s, p.gyro.B_deg_per_s, p.gyro.Tc_s,
               p.price_usd ? fmt::format("{:.0f}", *p.price_usd) : "-", assumed);
  }
}

struct CharacterizeArgs {
  SensorChoice sensor;
  double duration_s = 360000.0;
  double rate_hz = 100.0;
  std::uint64_t seed = 2024;
  std::string plot;
  bool json = false;
};

/// Simulates a stationary gyro in memory, characterizes it, and compares the
/// recovered N, B, Tc with the inputs (the seed's Table 1 experiment).
void run_characterize(const CharacterizeArgs& a) {
  const SensorProfile p = a.sensor.resolve();
  if (!(a.rate_hz > 0) || !(a.duration_s > 0)) fail("--rate and --duration must be > 0");
  const double dt = 1.0 / a.rate_hz;
  // The samples are held in memory (8 bytes each, plus the analysis' copies).
  if (a.duration_s * a.rate_hz > 2e8)
    fail(fmt::format("--duration × --rate gives {:.3g} samples, beyond the 2e8 held in memory", a.duration_s * a.rate_hz));
  const auto n = static_cast<std::size_t>(std::llround(a.duration_s * a.rate_hz));
  const bool tty = isatty(fileno(stderr)) != 0 && !a.json;
  if (tty) std::fprintf(stderr, "simulating %zu samples (%.0f h at %.0f Hz)...\n", n, a.duration_s / 3600, a.rate_hz);
  std::vector<double> rate(n);
  GyroNoise gyro(p.gyro, dt, a.seed);
  for (auto& r : rate) r = gyro.measure(0.0);
  if (tty) std::fprintf(stderr, "characterizing (overlapping Allan deviation, dense tau grid)...\n");
  allan::Options opt;
  opt.allan.grid = allan::TauGrid::kDense;
  auto est = allan::characterize(rate, dt, opt);
  if (!est) fail(est.error());
  const auto& e = *est;
  if (!a.plot.empty()) write_allan_plot(a.plot, e);
  // A Gauss–Markov bias of stationary std b has its Allan hump at 0.6175·b,
  // so IEEE 952 reads B = 0.6175·b / 0.6643 = 0.929·b (seed Table 1: 0.005 → 0.0047).
  const double b_expected = p.gyro.B_deg_per_s * 0.6175 / allan::kFlickerFloorFactor;
  struct Row { const char* name; double input, expected; const allan::Estimate* got; const char* unit; };
  const Row rows[] = {{"N", p.gyro.N_deg_per_sqrt_s, p.gyro.N_deg_per_sqrt_s, &e.N, "°/√s"},
                      {"B", p.gyro.B_deg_per_s, b_expected, &e.B, "°/s"},
                      {"Tc", p.gyro.Tc_s, p.gyro.Tc_s, &e.Tc, "s"},
                      {"Tc(peak)", p.gyro.Tc_s, p.gyro.Tc_s, &e.Tc_allan_peak, "s"}};
  if (a.json) {
    nlohmann::json j = allan_json(e);
    j["sensor"] = p.name;
    j["seed"] = a.seed;
    j["duration_s"] = a.duration_s;
    j["rate_hz"] = a.rate_hz;
    nlohmann::json cmp = nlohmann::json::array();
    for (const Row& r : rows)
      cmp.push_back({{"parameter", r.name}, {"input", r.input}, {"expected_reading", r.expected},
                     {"recovered", r.got->present ? nlohmann::json(r.got->value) : nlohmann::json()},
                     {"relative_error", r.got->present ? nlohmann::json(r.got->value / r.expected - 1) : nlohmann::json()}});
    j["comparison"] = cmp;
    if (!a.plot.empty()) j["plot"] = a.plot;
    std::puts(j.dump(2).c_str());
    return;
  }
  fmt::print("sensor {}: {:.0f} h at {:.0f} Hz, seed {}\n", p.name, a.duration_s / 3600, a.rate_hz, a.seed);
  fmt::print("{:<9} {:>11} {:>14} {:>11} {:>24} {:>8}  {}\n", "parameter", "input", "expected read", "recovered",
             "95 % interval", "error", "unit");
  for (const Row& r : rows) {
    if (!r.got->present) {
      fmt::print("{:<9} {:>11.4g} {:>14.4g} {:>11}\n", r.name, r.input, r.expected, "absent");
      continue;
    }
    fmt::print("{:<9} {:>11.4g} {:>14.4g} {:>11.4g} {:>24} {:>+7.1f}%  {}\n", r.name, r.input, r.expected,
               r.got->value, fmt::format("[{:.4g}, {:.4g}]", r.got->lo, r.got->hi),
               100 * (r.got->value / r.expected - 1), r.unit);
  }
  fmt::print("B is read as sigma_flat/0.6643 (IEEE Std 952); a Gauss-Markov bias of std b reads 0.929 b.\n");
  if (!a.plot.empty()) fmt::print("Allan plot: {}\n", a.plot);
}

}  // namespace

void register_imu(CLI::App& app) {
  auto* imu = app.add_subcommand("imu", "Inertial sensor noise: simulate logs, list profiles");
  imu->require_subcommand(1);

  auto sim_args = std::make_shared<SimulateArgs>();
  auto* sim = imu->add_subcommand("simulate", "Write a simulated stationary gyro log (t_s,rate_dps[,attitude_deg])");
  sim_args->sensor.add_to(*sim, false);
  sim->add_option("--duration", sim_args->duration_s, "Log length [s]")->capture_default_str()->check(finite_positive(1e7));
  sim->add_option("--rate", sim_args->rate_hz, "Sample rate [Hz]")->capture_default_str()->check(finite_positive(1e6));
  sim->add_option("--seed", sim_args->seed, "Random seed (same seed, same log)")->capture_default_str();
  sim->add_option("--out", sim_args->out, "Output CSV file")->required();
  sim->add_flag("--with-attitude", sim_args->with_attitude,
                "Add attitude_deg: the integrated rate (stationary attitude drift)");
  sim->add_flag("--json", sim_args->json, "Print a JSON summary on stdout");
  sim->callback([sim_args] { run_simulate(*sim_args); });

  auto ch = std::make_shared<CharacterizeArgs>();
  auto* chc = imu->add_subcommand(
      "characterize", "Simulate a stationary gyro in memory and recover N, B, Tc by Allan analysis (seed Table 1)");
  ch->sensor.sensor = "Table1";
  ch->sensor.add_to(*chc, true);
  chc->add_option("--duration", ch->duration_s, "Simulated log length [s] (100 h reads B to ~3 %)")
      ->capture_default_str()
      ->check(finite_positive(1e7));
  chc->add_option("--rate", ch->rate_hz, "Sample rate [Hz]")->capture_default_str()->check(finite_positive(1e6));
  chc->add_option("--seed", ch->seed, "Random seed")->capture_default_str();
  chc->add_option("--plot", ch->plot, "Write the Allan deviation plot (.png or .svg)");
  chc->add_flag("--json", ch->json, "JSON output");
  chc->callback([ch] { run_characterize(*ch); });

  auto prof_args = std::make_shared<std::pair<SensorChoice, bool>>();
  auto* prof = imu->add_subcommand("profiles", "List the sensor catalog (seed Table 3 and examples)");
  prof->add_option("--catalog", prof_args->first.catalog_file, "Extra sensor catalog JSON")
      ->check(CLI::ExistingFile);
  prof->add_flag("--json", prof_args->second, "JSON output");
  prof->callback([prof_args] { run_profiles(prof_args->first, prof_args->second); });
}

}  // namespace terraloc::cli
