// `terraloc study`: Monte Carlo sensor-selection study (the seed's
// experiments) — run/resume on all cores, report, and recommend a sensor.
#include <cmath>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <filesystem>
#include <fmt/format.h>
#include <fstream>
#include <memory>
#include <mutex>
#include <optional>
#include <set>
#include <sstream>
#include <thread>

#include "cli/commands.hpp"
#include "cli/map_source.hpp"
#include "cli/sensor_options.hpp"
#include "cli/study_io.hpp"
#include "cli/study_report.hpp"
#include "track/tracking_run.hpp"

namespace terraloc::cli {
namespace {

struct StudyArgs {
  std::string out = "out/study";
  std::string map = "builtin";
  std::string catalog;
  std::string grid_N, grid_B, sensors;
  bool no_grid = false, no_sensors = false;
  int reps = 20;
  double drive_s = 150.0;
  double stop_probability = 0.0;
  std::uint64_t seed = 1;
  std::string mode = "direct";
  std::string road = "iso";
  bool bias_state = false;
  unsigned threads = 0;
  bool json = false;
};

std::vector<double> parse_list(const std::string& s, const char* what) {
  std::vector<double> v;
  for (const auto& item : split_list(s)) {
    // The whole item, a finite number (stod stops at "1abc" and takes "nan").
    std::size_t used = 0;
    double x = 0;
    try {
      x = std::stod(item, &used);
    } catch (const std::exception&) {
      used = 0;
    }
    if (used != item.size() || !std::isfinite(x) || x < 0)
      fail(fmt::format("{}: '{}' is not a finite number >= 0", what, item));
    v.push_back(x);
  }
  return v;
}

RunRecord to_record(std::size_t point, int rep, const RunResult& r) {
  RunRecord rec;
  rec.point = point;
  rec.repetition = rep;
  rec.mean_abs_error_m = r.mean_abs_error_m;
  rec.rms_error_m = r.rms_error_m;
  rec.error_variance_m2 = r.error_variance_m2;
  rec.max_abs_error_m = r.max_abs_error_m;
  rec.final_abs_error_m = r.final_abs_error_m;
  rec.pcrb_rms_m = r.pcrb_rms_m;
  rec.tracking_fraction = r.tracking_fraction;
  rec.distance_m = r.distance_m;
  rec.relocations = static_cast<int>(r.counters.relocations);
  return rec;
}

void print_summary(const nlohmann::json& j) {
  if (j.contains("sensors") && !j["sensors"].empty()) {
    fmt::print("{:<12} {:>9} {:>10} {:>22} {:>11}\n", "sensor", "price$", "mean|e| m", "95 % CI", "var m²");
    for (const auto& s : j["sensors"])
      fmt::print("{:<12} {:>9} {:>10.3f} {:>22} {:>11.3f}\n", s["sensor"].get<std::string>(),
                 s["price_usd"].is_null() ? "-" : fmt::format("{:.0f}", s["price_usd"].get<double>()),
                 s["mean_error_m"].get<double>(),
                 fmt::format("[{:.3f}, {:.3f}]", s["ci"]["mean_error_m"][0].get<double>(),
                             s["ci"]["mean_error_m"][1].get<double>()),
                 s["error_variance_m2"].get<double>());
  }
  if (j.contains("power_law"))
    fmt::print("power law σ² = A·Cost^-B: A = {:.4g}, B = {:.3f}, r = {:.3f} (seed: 508.4, 0.586, 0.995)\n",
               j["power_law"]["A"].get<double>(), j["power_law"]["B"].get<double>(), j["power_law"]["r"].get<double>());
  for (const auto& f : j["findings"])
    fmt::print("  [{}] {}\n", f["confirmed"].get<bool>() ? "confirmed" : "NOT confirmed", f["finding"].get<std::string>());
}

void run_study(const StudyArgs& a) {
  SensorChoice sc;
  sc.catalog_file = a.catalog;
  const SensorCatalog cat = sc.catalog();
  StudyOptions so;
  if (!a.grid_N.empty()) so.N_values = parse_list(a.grid_N, "--grid-N");
  if (!a.grid_B.empty()) so.B_values = parse_list(a.grid_B, "--grid-B");
  if (a.no_grid) so.N_values.clear(), so.B_values.clear();
  if (!a.sensors.empty()) so.sensors = split_list(a.sensors);
  if (a.no_sensors) so.sensors.clear();
  so.repetitions = a.reps;
  so.drive_s = a.drive_s;
  so.stop_probability = a.stop_probability;
  so.seed = a.seed;
  so.bias_state = a.bias_state;
  const auto mode = parse_attitude_mode(a.mode);
  if (!mode) fail("--mode must be direct or strapdown");
  so.mode = *mode;
  const auto road_choice = parse_road_mismatch(a.road);
  if (!road_choice) fail("--road must be iso or surveyed, not '" + a.road + "'");
  so.road = *road_choice;
  auto planr = make_study_plan(so, cat);
  if (!planr) fail(planr.error());
  const StudyPlan& plan = *planr;
  const AttitudeMap map = resolve_map(a.map);

  namespace fs = std::filesystem;
  fs::create_directories(a.out);
  std::vector<RunRecord> done;
  if (fs::exists(a.out + "/study.json")) {
    const StudyPlan old = read_study_json(a.out, nullptr);
    if (old.fingerprint() != plan.fingerprint())
      fail(fmt::format("{} holds a different study (fingerprint {} vs {}); choose another --out or delete it",
                       a.out, old.fingerprint(), plan.fingerprint()));
    done = read_runs_csv(a.out, plan);
  } else {
    write_study_json(a.out, plan, a.map);
  }
  std::set<std::pair<std::size_t, int>> have;
  for (const auto& r : done) have.insert({r.point, r.repetition});
  std::vector<std::pair<std::size_t, int>> todo;
  for (int rep = 0; rep < plan.options.repetitions; ++rep)
    for (std::size_t p = 0; p < plan.points.size(); ++p)
      if (!have.count({p, rep})) todo.emplace_back(p, rep);

  const std::string csv_path = a.out + "/runs.csv";
  const bool fresh_csv = !fs::exists(csv_path) || fs::file_size(csv_path) == 0;
  bool torn_tail = false;  // an interrupted write left a row without its newline
  if (!fresh_csv) {
    std::ifstream in(csv_path, std::ios::binary);
    in.seekg(-1, std::ios::end);
    torn_tail = in.get() != '\n';
  }
  std::ofstream csv(csv_path, std::ios::app);
  if (fresh_csv) csv << runs_csv_header();
  if (torn_tail) csv << "\n";
  const bool tty = isatty(fileno(stderr)) != 0;
  if (!done.empty() && !a.json)
    fmt::print(stderr, "resuming {}: {} of {} runs already done\n", a.out, done.size(), plan.run_count());

  // The road realisation depends only on the repetition's seed: realise each
  // once and share it across the grid points (identical results, less work).
  auto base_options = [&](int rep) {
    RunOptions o;
    o.drive.duration_s = plan.options.drive_s;
    o.drive.stop_probability = plan.options.stop_probability;
    o.tracker.estimate_bias = plan.options.bias_state;
    o.road = PerturbOptions::preset(plan.options.road);
    o.seed = plan.run_seed(rep);
    return o;
  };
  std::vector<std::optional<AttitudeMap>> roads(static_cast<std::size_t>(plan.options.repetitions));
  std::vector<std::once_flag> road_once(roads.size());
  const unsigned nthreads = a.threads > 0 ? a.threads : std::max(1u, std::thread::hardware_concurrency());
  std::atomic<std::size_t> next{0}, finished{0};
  std::mutex mu;
  std::string first_error;
  const auto t0 = std::chrono::steady_clock::now();
  auto worker = [&] {
    for (;;) {
      const std::size_t i = next.fetch_add(1);
      if (i >= todo.size()) return;
      const auto [p, rep] = todo[i];
      RunOptions o = base_options(rep);
      o.sensor.mode = plan.options.mode;
      o.sensor.gyro = plan.points[p].gyro;
      const auto ri = static_cast<std::size_t>(rep);
      std::call_once(road_once[ri], [&] {
        auto road = realise_road(map, o);
        if (road) roads[ri] = std::move(road).value();
      });
      o.true_road = roads[ri] ? &*roads[ri] : nullptr;
      auto r = run_tracking(map, o);
      std::lock_guard<std::mutex> lock(mu);
      if (!r) {
        if (first_error.empty()) first_error = plan.points[p].label + ": " + r.error();
        next = todo.size();
        return;
      }
      const RunRecord rec = to_record(p, rep, *r);
      done.push_back(rec);
      csv << runs_csv_row(plan, rec);
      csv.flush();
      const std::size_t f = ++finished;
      if (tty && !a.json) {
        const double el = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
        const double eta = el / static_cast<double>(f) * static_cast<double>(todo.size() - f);
        fmt::print(stderr, "\rruns {}/{} ({:.0f} %), {:.0f} s elapsed, ETA {:.0f} s   ", done.size(),
                   plan.run_count(), 100.0 * static_cast<double>(done.size()) / static_cast<double>(plan.run_count()),
                   el, eta);
      }
    }
  };
  std::vector<std::thread> pool;
  for (unsigned t = 0; t < nthreads; ++t) pool.emplace_back(worker);
  for (auto& t : pool) t.join();
  if (tty && !a.json) fmt::print(stderr, "\n");
  if (!first_error.empty()) fail(first_error);
  const double elapsed = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();

  nlohmann::json j = write_study_report(a.out, plan, done, a.map, elapsed);
  j["threads"] = nthreads;
  j["out"] = a.out;
  {
    std::ofstream f(a.out + "/summary.json");
    f << j.dump(2) << "\n";
  }
  if (a.json) {
    std::puts(j.dump(2).c_str());
    return;
  }
  fmt::print("study: {} runs ({} new) in {:.1f} s on {} threads -> {}/report.md\n", done.size(), todo.size(), elapsed,
             nthreads, a.out);
  print_summary(j);
}

void run_recommend(const std::string& dir, double target, double confidence, bool json) {
  std::string map_name;
  const StudyPlan plan = read_study_json(dir, &map_name);
  const auto runs = read_runs_csv(dir, plan);
  if (runs.empty()) fail(dir + ": no finished runs in runs.csv");
  if (!(target > 0)) fail("--target-error-m must be > 0");
  if (!(confidence > 0 && confidence < 1)) fail("--confidence must be in (0, 1)");
  const auto sums = summarize(plan, runs, confidence);
  const Recommendation rec = recommend(plan, sums, target);
  if (json) {
    nlohmann::json env = nlohmann::json::array();
    for (const auto& [b, n] : rec.envelope_B_maxN)
      env.push_back({{"B_deg_per_s", b}, {"max_N_deg_per_sqrt_s", std::isnan(n) ? nlohmann::json() : nlohmann::json(n)}});
    nlohmann::json j = {{"target_error_m", target}, {"confidence", confidence}, {"map", map_name},
                        {"found", rec.found}, {"envelope", env}};
    if (rec.found)
      j["sensor"] = {{"name", rec.sensor}, {"price_usd", rec.price_usd}, {"mean_error_upper_m", rec.mean_error_upper_m}};
    std::puts(j.dump(2).c_str());
    return;
  }
  if (rec.found)
    fmt::print("cheapest sensor meeting mean error <= {} m at {:.0f} % confidence on map {}: {} (USD {:.0f}, upper "
               "bound {:.3f} m)\n",
               target, 100 * confidence, map_name, rec.sensor, rec.price_usd, rec.mean_error_upper_m);
  else
    fmt::print("no priced catalog sensor of this study meets mean error <= {} m at {:.0f} % confidence\n", target,
               100 * confidence);
  fmt::print("N/B envelope (largest grid N meeting the target, per B):\n");
  for (const auto& [b, n] : rec.envelope_B_maxN)
    fmt::print("  B = {:<8g} °/s : {}\n", b, std::isnan(n) ? std::string("none") : fmt::format("N <= {:g} °/√s", n));
}

}  // namespace

void register_study(CLI::App& app) {
  auto* st = app.add_subcommand("study", "Monte Carlo sensor-selection study (the seed's Figs. 8-13)");
  st->require_subcommand(1);
  auto a = std::make_shared<StudyArgs>();
  auto* run = st->add_subcommand("run", "Run (or resume) a study into a directory, then write its report");
  run->add_option("--out", a->out, "Study directory (resumes if it holds this study)")->capture_default_str();
  add_map_option(*run, &a->map);
  run->add_option("--catalog", a->catalog, "Extra sensor catalog JSON")->check(CLI::ExistingFile);
  run->add_option("--grid-N", a->grid_N, "Grid N values [deg/sqrt(s)], comma-separated (default: the seed's 10)");
  run->add_option("--grid-B", a->grid_B, "Grid B values [deg/s], comma-separated (default: the seed's 6)");
  run->add_flag("--no-grid", a->no_grid, "Run the catalog sensors only");
  run->add_option("--sensors", a->sensors, "Catalog sensors, comma-separated (default: the seed's Table 3)");
  run->add_flag("--no-sensors", a->no_sensors, "Run the grid only");
  run->add_option("--reps", a->reps, "Monte Carlo repetitions per point")->capture_default_str();
  run->add_option("--drive", a->drive_s, "Drive length per run [s]")->capture_default_str();
  run->add_option("--stop-probability", a->stop_probability,
                  "Chance to stop at each intersection (0: continuous drives, as the seed's)")
      ->capture_default_str()
      ->check(CLI::Range(0.0, 1.0));
  run->add_option("--seed", a->seed, "Study seed")->capture_default_str();
  run->add_option("--mode", a->mode, "Attitude model: direct|strapdown")->capture_default_str();
  run->add_option("--road", a->road,
                  "The road as driven against its map: iso (an independent ISO 8608 component, ~0.02 deg RMS "
                  "pitch) or surveyed (two real passes' mismatch, 0.32 deg RMS in two Gauss-Markov parts; the "
                  "tracker is told it as a surveyed map tells it). See `terraloc track --help`")
      ->capture_default_str();
  run->add_flag("--bias-state", a->bias_state, "Tracker variant that estimates the attitude bias");
  run->add_option("--threads", a->threads, "Worker threads (default: all cores)");
  run->add_flag("--json", a->json, "Print the JSON summary on stdout");
  run->callback([a] { run_study(*a); });

  auto r = std::make_shared<std::tuple<std::string, double, double, bool>>("out/study", 1.0, 0.95, false);
  auto* rec = st->add_subcommand("recommend", "Cheapest catalog sensor of a finished study that meets an accuracy");
  rec->add_option("dir", std::get<0>(*r), "Study directory")->capture_default_str();
  rec->add_option("--target-error-m", std::get<1>(*r), "Required mean tracking error [m]")->required();
  rec->add_option("--confidence", std::get<2>(*r), "Confidence of the upper bound")->capture_default_str();
  rec->add_flag("--json", std::get<3>(*r), "JSON output");
  rec->callback([r] { run_recommend(std::get<0>(*r), std::get<1>(*r), std::get<2>(*r), std::get<3>(*r)); });
}

}  // namespace terraloc::cli
