// `terraloc load`: a load generator against a running terraloc-server. It
// ramps a fleet of cheap simulated vehicles (a few pre-generated drives
// replayed at 100 Hz each, one client Connection for all) through levels and
// reports per level the offered and achieved sample rates, lost samples, the
// publish→estimate latency and the server's CPU and RSS; or (--idle-sessions)
// opens sessions without streaming to measure memory per session.
#include <fmt/format.h>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <atomic>
#include <chrono>
#include <memory>
#include <mutex>
#include <nlohmann/json.hpp>
#include <sstream>
#include <thread>

#include "cli/flag_checks.hpp"
#include "cli/commands.hpp"
#include "cli/security_options.hpp"
#include "cli/fleet_sim.hpp"
#include "cli/map_source.hpp"
#include "core/proc_stats.hpp"
#include "cli/sensor_options.hpp"

namespace terraloc::cli {
namespace {

using Clock = std::chrono::steady_clock;

struct LoadArgs {
  std::string map = "builtin";
  std::string levels = "50,100,200,500,1000,2000";
  double seconds_per_level = 5.0;
  /// Before a level is measured, its new vehicles start their streams one
  /// after another over this long (unmeasured), as a real fleet's vehicles
  /// start at independent times. 0: all in lockstep.
  double stagger_s = 4.0;
  double rate_hz = 100.0;
  std::size_t drives = 4;
  double answer_timeout_s = 2.0;  ///< an answer later than this after the level ends is lost
  double max_loss = 0.01;
  double max_p99_ms = 100.0;
  std::string dds = "cyclone";
  std::uint32_t domain = 0;
  int server_pid = 0;
  std::int32_t writer_max_instances = 5000;
  double connect_timeout_s = 15.0;
  // Idle-session mode.
  std::size_t idle_sessions = 0;
  std::size_t idle_step = 1000;
  std::size_t open_threads = 8;
  double time_limit_s = 120.0;
  double idle_settle_s = 0.0;  ///< wait after the last open, then read the RSS once more
  bool json = false;
  bool batch = false;       ///< fleet batches (ConnectionOptions::batch)
  bool clean_exit = false;  ///< close every session and delete the participant before exiting
  SecurityArgs security;
};

/// Without --clean-exit the report is flushed and the process ends without the
/// DDS teardown: after a saturated level a Fast DDS writer took minutes to
/// delete (heartbeat thread in add_gaps_for_holes_in_history_); the server's
/// sessions then end by its inactivity timeout or its own shutdown.
[[noreturn]] void quick_exit_after_report() {
  std::fflush(stdout);
  std::fflush(stderr);
  std::_Exit(0);
}

std::vector<std::size_t> parse_levels(const std::string& s) {
  std::vector<std::size_t> out;
  std::stringstream ss(s);
  std::string item;
  while (std::getline(ss, item, ',')) {
    if (item.empty()) continue;
    // Digits only (stoul takes "-5" as a huge count and "1x" as 1), at most a million vehicles.
    if (item.size() > 7 || item.find_first_not_of("0123456789") != std::string::npos || std::stoul(item) > 1000000)
      fail("--levels: '" + item.substr(0, 20) + "' is not a vehicle count in [1, 1000000]");
    out.push_back(static_cast<std::size_t>(std::stoul(item)));
  }
  if (out.empty() || !std::is_sorted(out.begin(), out.end()) || out.front() == 0)
    fail("--levels: a rising comma-separated list of vehicle counts, e.g. 50,100,200");
  return out;
}

std::int64_t now_ns() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(Clock::now().time_since_epoch()).count();
}

/// Send times of one vehicle's recent samples, indexed by seq modulo the ring
/// size; written by the publishing thread, read by the receive callback.
struct SendLog {
  static constexpr std::size_t kRing = 1024;  // 10 s at 100 Hz
  std::unique_ptr<std::atomic<std::uint64_t>[]> seq{new std::atomic<std::uint64_t>[kRing]};
  std::unique_ptr<std::atomic<std::int64_t>[]> t_ns{new std::atomic<std::int64_t>[kRing]};
  std::atomic<std::uint64_t> level_first_seq{0};
  SendLog() {
    for (std::size_t i = 0; i < kRing; ++i) seq[i].store(~0ull, std::memory_order_relaxed);
  }
};

/// What the receive thread collects during one level.
struct LevelCollector {
  std::mutex mu;
  std::vector<float> latency_ms;
  std::atomic<std::size_t> answered{0}, stale{0};
  std::atomic<std::int64_t> last_answer_ns{0};
};

struct LoadVehicle {
  std::unique_ptr<client::VehicleClient> client;
  std::size_t drive = 0;
  SendLog log;
};

struct LevelResult {
  std::size_t vehicles = 0, sent = 0, answered = 0, lost = 0, publish_failures = 0, late_or_stale = 0;
  double offered_hz = 0, sent_hz = 0, achieved_hz = 0;
  double p50_ms = 0, p90_ms = 0, p99_ms = 0, max_ms = 0;
  double publisher_lag_s = 0;  ///< how far the publishing loop finished behind schedule
  double open_s = 0;           ///< time to open this level's new sessions
  double server_cpu_pct = -1, server_rss_mb = -1, client_cpu_pct = -1;
  bool saturated = false;
  std::string why_saturated;
};

double percentile(std::vector<float>& v, double q) {
  if (v.empty()) return 0.0;
  const auto k = static_cast<std::size_t>(q * static_cast<double>(v.size() - 1));
  std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(k), v.end());
  return v[k];
}

std::unique_ptr<client::Connection> connect(const LoadArgs& a) {
  client::ConnectionOptions co;
  co.dds = a.dds;
  co.domain = a.domain;
  co.match_timeout = std::chrono::milliseconds(static_cast<long>(a.connect_timeout_s * 1000));
  co.writer_max_instances = a.writer_max_instances;
  co.security = security_files(a.security);
  co.batch = a.batch;
  auto conn = client::Connection::create(co);
  if (!conn) fail(conn.error());
  return std::move(conn).value();
}

nlohmann::json to_json(const LevelResult& r) {
  return {{"vehicles", r.vehicles},
          {"offered_samples_per_s", r.offered_hz},
          {"sent_samples_per_s", r.sent_hz},
          {"achieved_samples_per_s", r.achieved_hz},
          {"sent", r.sent},
          {"answered", r.answered},
          {"lost", r.lost},
          {"loss_fraction", r.sent ? double(r.lost) / double(r.sent) : 0.0},
          {"publish_failures", r.publish_failures},
          {"late_or_stale_answers", r.late_or_stale},
          {"latency_ms", {{"p50", r.p50_ms}, {"p90", r.p90_ms}, {"p99", r.p99_ms}, {"max", r.max_ms}}},
          {"publisher_lag_s", r.publisher_lag_s},
          {"open_s", r.open_s},
          {"server_cpu_pct", r.server_cpu_pct},
          {"server_rss_mb", r.server_rss_mb},
          {"client_cpu_pct", r.client_cpu_pct},
          {"saturated", r.saturated},
          {"why_saturated", r.why_saturated}};
}

/// The vehicles fleet[first..] start streaming one after another over
/// a.stagger_s, unmeasured. The tracker's periodic work (the windowed
/// re-match every 1–4 s of a vehicle's own sample clock) then falls at
/// spread instants, as in a fleet whose vehicles started at different times;
/// in lockstep every vehicle matches in the same period (measured:
/// docs/PERFORMANCE.md, "Fifth session").
void stagger_start(const LoadArgs& a, client::Connection& conn, std::vector<std::unique_ptr<LoadVehicle>>& fleet,
                   std::size_t first, const std::vector<SimVehicle>& drives) {
  const std::size_t added = fleet.size() - first;
  const auto periods = static_cast<std::size_t>(a.stagger_s * a.rate_hz);
  if (added == 0 || periods == 0) return;
  const double period = 1.0 / a.rate_hz;
  const auto t0 = Clock::now();
  const auto hard_stop = t0 + std::chrono::duration<double>(3.0 * a.stagger_s + 5.0);
  for (std::size_t k = 0; k < periods && Clock::now() < hard_stop; ++k) {
    std::this_thread::sleep_until(t0 + std::chrono::duration<double>(period * static_cast<double>(k)));
    for (std::size_t j = 0; j < added && j * periods / added <= k; ++j) {
      LoadVehicle& v = *fleet[first + j];
      const auto& readings = drives[v.drive].readings;
      const std::uint64_t seq = v.client->published();
      if (seq < readings.size()) v.client->publish(readings[seq]);
    }
    conn.flush();
  }
}

void run_ramp(const LoadArgs& a) {
  const std::vector<std::size_t> levels = parse_levels(a.levels);
  if (!(a.seconds_per_level > 0) || !(a.rate_hz > 0) || a.drives < 1) fail("need seconds, rate, drives > 0");
  if (!(a.stagger_s >= 0) || a.stagger_s > 60) fail("--stagger must be in [0, 60] s");
  const AttitudeMap map = resolve_map(a.map);
  FleetOptions fo;
  fo.vehicles = a.drives;
  fo.sensors = {"HG1700", "Landmark30"};
  // Long enough for a vehicle that streams through every level.
  fo.duration_s = static_cast<double>(levels.size()) * (a.seconds_per_level + a.stagger_s) + 2.0;
  fo.rate_hz = a.rate_hz;
  fo.id_prefix = "load-drive-";
  const std::vector<SimVehicle> drives = make_fleet(map, SensorCatalog::builtin(), fo);

  auto conn = connect(a);
  std::vector<std::unique_ptr<LoadVehicle>> fleet;
  std::atomic<LevelCollector*> current{nullptr};
  const auto t_start = Clock::now();
  nlohmann::json jlevels = nlohmann::json::array();
  std::vector<LevelResult> results;
  const std::size_t per_level = static_cast<std::size_t>(a.seconds_per_level * a.rate_hz);
  constexpr std::size_t kSlots = 10;  // each period is split so vehicles do not all publish at once

  for (std::size_t n : levels) {
    LevelResult r;
    r.vehicles = n;
    const auto t_open = Clock::now();
    const std::size_t prev_n = fleet.size();
    while (fleet.size() < n) {
      auto v = std::make_unique<LoadVehicle>();
      v->drive = fleet.size() % drives.size();
      v->client = std::make_unique<client::VehicleClient>(*conn, fmt::format("load-{:06d}", fleet.size()));
      LoadVehicle* raw = v.get();
      v->client->on_fix([raw, &current](const client::PositionFix& f) {
        LevelCollector* c = current.load(std::memory_order_acquire);
        if (c == nullptr) return;
        const std::int64_t t = now_ns();
        SendLog& log = raw->log;
        const std::size_t slot = f.seq % SendLog::kRing;
        if (f.seq < log.level_first_seq.load(std::memory_order_relaxed) ||
            log.seq[slot].load(std::memory_order_acquire) != f.seq) {
          c->stale.fetch_add(1, std::memory_order_relaxed);
          return;
        }
        const double ms = static_cast<double>(t - log.t_ns[slot].load(std::memory_order_relaxed)) * 1e-6;
        c->answered.fetch_add(1, std::memory_order_relaxed);
        c->last_answer_ns.store(t, std::memory_order_relaxed);
        std::lock_guard l(c->mu);
        c->latency_ms.push_back(static_cast<float>(ms));
      });
      client::SessionSpec spec = drives[v->drive].spec;
      spec.seed = 1000 + fleet.size();
      if (const Status st = v->client->open(spec, std::chrono::seconds(10)); !st)
        fail(fmt::format("open vehicle {}: {}", fleet.size(), st.error()));
      fleet.push_back(std::move(v));
    }
    r.open_s = std::chrono::duration<double>(Clock::now() - t_open).count();
    stagger_start(a, *conn, fleet, prev_n, drives);

    LevelCollector col;
    col.latency_ms.reserve(n * per_level);
    for (auto& v : fleet) v->log.level_first_seq.store(v->client->published(), std::memory_order_relaxed);
    current.store(&col, std::memory_order_release);
    const auto srv0 = read_proc(a.server_pid);
    const auto self0 = read_proc(0);
    const auto t0 = Clock::now();
    const std::int64_t t0_ns = now_ns();
    const auto hard_stop = t0 + std::chrono::duration<double>(3.0 * a.seconds_per_level + 5.0);
    const double period = 1.0 / a.rate_hz;
    for (std::size_t k = 0; k < per_level && Clock::now() < hard_stop; ++k) {
      for (std::size_t j = 0; j < kSlots; ++j) {
        std::this_thread::sleep_until(
            t0 + std::chrono::duration<double>(period * (static_cast<double>(k) + double(j) / kSlots)));
        for (std::size_t i = j; i < n; i += kSlots) {
          LoadVehicle& v = *fleet[i];
          const std::uint64_t seq = v.client->published();
          const auto& readings = drives[v.drive].readings;
          const std::size_t slot = seq % SendLog::kRing;
          v.log.t_ns[slot].store(now_ns(), std::memory_order_relaxed);
          v.log.seq[slot].store(seq, std::memory_order_release);
          if (seq >= readings.size() || !v.client->publish(readings[seq])) {
            r.publish_failures++;
            continue;
          }
          r.sent++;
        }
        conn->flush();  // one burst per slot (Cyclone write batching, when configured)
      }
    }
    const auto t_sent = Clock::now();
    r.publisher_lag_s = std::chrono::duration<double>(t_sent - t0).count() - a.seconds_per_level;
    // Wait for the answers, bounded by the answer timeout.
    const auto deadline = t_sent + std::chrono::duration<double>(a.answer_timeout_s);
    while (col.answered.load() < r.sent && Clock::now() < deadline)
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
    current.store(nullptr, std::memory_order_release);
    const auto t1 = Clock::now();
    // A callback that loaded the collector just before may still be storing.
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
    std::lock_guard settle(col.mu);
    const double wall = std::chrono::duration<double>(t1 - t0).count();
    const auto srv1 = read_proc(a.server_pid);
    const auto self1 = read_proc(0);
    r.answered = col.answered.load();
    r.late_or_stale = col.stale.load();
    r.lost = r.sent > r.answered ? r.sent - r.answered : 0;
    r.offered_hz = static_cast<double>(n) * a.rate_hz;
    const double send_s = std::chrono::duration<double>(t_sent - t0).count();
    r.sent_hz = static_cast<double>(r.sent) / send_s;
    const double answer_span_s = std::max(send_s, static_cast<double>(col.last_answer_ns.load() - t0_ns) * 1e-9);
    r.achieved_hz = static_cast<double>(r.answered) / answer_span_s;
    r.p50_ms = percentile(col.latency_ms, 0.50);
    r.p90_ms = percentile(col.latency_ms, 0.90);
    r.p99_ms = percentile(col.latency_ms, 0.99);
    r.max_ms = col.latency_ms.empty() ? 0.0 : *std::max_element(col.latency_ms.begin(), col.latency_ms.end());
    if (a.server_pid > 0 && srv0 && srv1) {
      r.server_cpu_pct = 100.0 * (srv1->cpu_s - srv0->cpu_s) / wall;
      r.server_rss_mb = srv1->rss_kb / 1024.0;
    }
    if (self0 && self1) r.client_cpu_pct = 100.0 * (self1->cpu_s - self0->cpu_s) / wall;
    const double loss = r.sent ? double(r.lost) / double(r.sent) : 1.0;
    if (loss > a.max_loss) r.why_saturated = fmt::format("loss {:.2f} % > {:.2f} %", 100 * loss, 100 * a.max_loss);
    if (r.p99_ms > a.max_p99_ms) r.why_saturated = fmt::format("p99 {:.1f} ms > {:.1f} ms", r.p99_ms, a.max_p99_ms);
    if (r.publish_failures > 0 && r.why_saturated.empty())
      r.why_saturated = fmt::format("{} publish failures", r.publish_failures);
    r.saturated = !r.why_saturated.empty();
    if (!a.json)
      fmt::print(stderr, "level {:>5} vehicles: sent {:.0f}/s answered {:.0f}/s lost {} p50 {:.2f} p99 {:.2f} ms{}\n",
                 n, r.sent_hz, r.achieved_hz, r.lost, r.p50_ms, r.p99_ms,
                 r.saturated ? " — saturated: " + r.why_saturated : "");
    results.push_back(r);
    jlevels.push_back(to_json(r));
    if (r.saturated) break;
  }
  if (a.clean_exit) {
    for (auto& v : fleet) v->client->close();
    std::this_thread::sleep_for(std::chrono::milliseconds(200));
    fleet.clear();
  }

  if (a.json) {
    nlohmann::json j = {{"dds", a.dds},
                      {"batch", a.batch},
                        {"batch", a.batch},
                        {"domain", a.domain},
                        {"rate_hz", a.rate_hz},
                        {"seconds_per_level", a.seconds_per_level},
                        {"answer_timeout_s", a.answer_timeout_s},
                        {"stagger_s", a.stagger_s},
                        {"drives", a.drives},
                        {"server_pid", a.server_pid},
                        {"wall_s", std::chrono::duration<double>(Clock::now() - t_start).count()},
                        {"levels", jlevels}};
    std::puts(j.dump(2).c_str());
    if (!a.clean_exit) quick_exit_after_report();
    return;
  }
  fmt::print("terraloc load over {} domain {} ({:.0f} Hz per vehicle, {:.1f} s per level)\n", a.dds, a.domain,
             a.rate_hz, a.seconds_per_level);
  fmt::print("{:>8} {:>10} {:>10} {:>10} {:>7} {:>8} {:>8} {:>8} {:>8} {:>8} {:>8}\n", "vehicles", "offered/s",
             "sent/s", "answered/s", "lost", "p50 ms", "p99 ms", "max ms", "srv CPU%", "srv MB", "cli CPU%");
  for (const LevelResult& r : results)
    fmt::print("{:>8} {:>10.0f} {:>10.0f} {:>10.0f} {:>7} {:>8.2f} {:>8.2f} {:>8.1f} {:>8.0f} {:>8.1f} {:>8.0f}{}\n",
               r.vehicles, r.offered_hz, r.sent_hz, r.achieved_hz, r.lost, r.p50_ms, r.p99_ms, r.max_ms,
               r.server_cpu_pct, r.server_rss_mb, r.client_cpu_pct, r.saturated ? "  saturated: " + r.why_saturated : "");
  if (!a.clean_exit) quick_exit_after_report();
}

/// Opens up to --idle-sessions sessions (no samples) in steps, reading the
/// server's RSS after each step; stops at the time limit or the first failure.
void run_idle(const LoadArgs& a) {
  if (a.server_pid <= 0) fail("--idle-sessions needs --server-pid");
  if (a.idle_step < 1 || a.open_threads < 1) fail("--idle-step and --open-threads must be >= 1");
  if (!(a.idle_settle_s >= 0) || a.idle_settle_s > 600) fail("--idle-settle must be in [0, 600] s");
  auto conn = connect(a);
  const auto t0 = Clock::now();
  const auto stop_at = t0 + std::chrono::duration<double>(a.time_limit_s);
  std::vector<std::unique_ptr<client::VehicleClient>> clients;
  nlohmann::json steps = nlohmann::json::array();
  const auto base = read_proc(a.server_pid);
  if (!base) fail("server pid not readable");
  steps.push_back({{"sessions", 0}, {"server_rss_mb", base->rss_kb / 1024.0}, {"elapsed_s", 0.0}});
  std::string stop_reason = "reached --idle-sessions";
  client::SessionSpec spec;  // known start on segment 0: no particle search
  spec.start = client::StartHint{};
  while (clients.size() < a.idle_sessions) {
    if (Clock::now() >= stop_at) {
      stop_reason = "time limit";
      break;
    }
    const std::size_t first = clients.size();
    const std::size_t count = std::min(a.idle_step, a.idle_sessions - first);
    std::vector<std::unique_ptr<client::VehicleClient>> batch(count);
    std::atomic<std::size_t> next{0}, failures{0}, not_tried{0};
    std::vector<std::thread> pool;
    for (std::size_t t = 0; t < a.open_threads; ++t)
      pool.emplace_back([&] {
        for (std::size_t i; (i = next.fetch_add(1)) < count;) {
          if (Clock::now() >= stop_at) {  // the time limit fell inside this step
            not_tried++;
            continue;
          }
          batch[i] = std::make_unique<client::VehicleClient>(*conn, fmt::format("idle-{:07d}", first + i));
          if (!batch[i]->open(spec, std::chrono::seconds(5))) failures++;
        }
      });
    for (auto& t : pool) t.join();
    for (auto& c : batch)
      if (c) clients.push_back(std::move(c));
    std::this_thread::sleep_for(std::chrono::milliseconds(300));  // let the server settle
    const auto p = read_proc(a.server_pid);
    if (!p) {
      stop_reason = "server exited";
      break;
    }
    const double el = std::chrono::duration<double>(Clock::now() - t0).count();
    steps.push_back({{"sessions", clients.size() - failures.load()},
                     {"server_rss_mb", p->rss_kb / 1024.0},
                     {"elapsed_s", el},
                     {"open_failures", failures.load()}});
    if (!a.json)
      fmt::print(stderr, "{:>7} sessions: server RSS {:.1f} MB ({:.1f} s)\n", clients.size(), p->rss_kb / 1024.0, el);
    if (failures.load() > 0) {
      stop_reason = fmt::format("{} opens failed", failures.load());
      break;
    }
    if (not_tried.load() > 0) {
      stop_reason = "time limit";
      break;
    }
  }
  if (a.idle_settle_s > 0 && stop_reason != "server exited") {
    // What the server holds once idle sessions have settled (e.g. released
    // their estimate instances, sessions.estimate_release_s).
    std::this_thread::sleep_for(std::chrono::duration<double>(a.idle_settle_s));
    if (const auto p = read_proc(a.server_pid)) {
      const double el = std::chrono::duration<double>(Clock::now() - t0).count();
      nlohmann::json settled = steps.back();
      settled["server_rss_mb"] = p->rss_kb / 1024.0;
      settled["elapsed_s"] = el;
      settled["settled"] = true;
      steps.push_back(settled);
      if (!a.json)
        fmt::print(stderr, "{:>7} sessions: server RSS {:.1f} MB ({:.1f} s, after {:.0f} s settling)\n",
                   clients.size(), p->rss_kb / 1024.0, el, a.idle_settle_s);
    } else {
      stop_reason = "server exited";
    }
  }
  const nlohmann::json& last = steps.back();
  const double sessions = last["sessions"].get<double>();
  const double kb_per_1000 =
      sessions > 0 ? (last["server_rss_mb"].get<double>() - base->rss_kb / 1024.0) * 1024.0 / sessions * 1000.0 : 0.0;
  nlohmann::json j = {{"dds", a.dds},
                      {"sessions_held", sessions},
                      {"stop_reason", stop_reason},
                      {"rss_growth_kb_per_1000_sessions", kb_per_1000},
                      {"steps", steps}};
  if (a.json)
    std::puts(j.dump(2).c_str());
  else
    fmt::print("{} idle sessions held ({}); server RSS growth {:.0f} kB per 1000 sessions\n", sessions, stop_reason,
               kb_per_1000);
  if (!a.clean_exit) quick_exit_after_report();
  std::fflush(stdout);  // before the teardown: closing 10^5 sessions one message each takes a while
  const auto t_close = Clock::now();
  for (auto& c : clients) c.reset();
  if (!a.json)
    fmt::print(stderr, "closed {} sessions in {:.1f} s\n", clients.size(),
               std::chrono::duration<double>(Clock::now() - t_close).count());
}



}  // namespace

void register_load(CLI::App& app) {
  auto a = std::make_shared<LoadArgs>();
  auto* c = app.add_subcommand("load", "Load ramp against a running terraloc-server: rate, loss, latency, CPU, RSS");
  c->add_option("--map", a->map, "Terrain map database, or 'builtin' (must match the server's)")
      ->capture_default_str();
  c->add_option("--levels", a->levels, "Vehicle counts, rising, comma-separated")->capture_default_str();
  c->add_option("--seconds-per-level", a->seconds_per_level, "Streaming time per level [s]")
      ->capture_default_str()
      ->check(finite_positive(3600));
  c->add_option("--rate", a->rate_hz, "Samples per second per vehicle")
      ->capture_default_str()
      ->check(finite_positive(10000));
  c->add_option("--stagger", a->stagger_s,
                "Before each level is measured, its new vehicles start streaming one after another over this "
                "long [s] (0: all start in lockstep)")
      ->capture_default_str()
      ->check(finite_in(0, 60));
  c->add_option("--drives", a->drives, "Pre-generated drives replayed by the vehicles")
      ->capture_default_str()
      ->check(CLI::Range(1, 10000));
  c->add_option("--answer-timeout", a->answer_timeout_s, "Answers later than this after a level are lost [s]")
      ->capture_default_str()
      ->check(finite_positive(3600));
  c->add_option("--max-loss", a->max_loss, "Saturation: lost fraction above this")
      ->capture_default_str()
      ->check(finite_in(0, 1));
  c->add_option("--max-p99-ms", a->max_p99_ms, "Saturation: p99 latency above this [ms]")
      ->capture_default_str()
      ->check(finite_positive(1e6));
  c->add_option("--dds", a->dds, "DDS implementation: cyclone|fastdds")->capture_default_str();
  c->add_option("--domain", a->domain, "DDS domain id")->capture_default_str()->check(CLI::Range(0, 232));
  add_security_options(c, a->security, "vehicle");
  c->add_option("--server-pid", a->server_pid, "terraloc-server's pid, for CPU and RSS from /proc");
  c->add_option("--writer-max-instances", a->writer_max_instances,
                "Vehicles this client's writers may hold (the server's dds.writer_max_instances must be as large)")
      ->capture_default_str();
  c->add_option("--connect-timeout", a->connect_timeout_s, "Wait this long for the server [s]")
      ->capture_default_str()
      ->check(finite_positive(3600));
  c->add_option("--idle-sessions", a->idle_sessions, "Instead of the ramp: open up to N idle sessions")
      ->capture_default_str();
  c->add_option("--idle-step", a->idle_step, "Idle mode: sessions per RSS reading")
      ->capture_default_str()
      ->check(CLI::Range(1, 10000000));
  c->add_option("--open-threads", a->open_threads, "Idle mode: concurrent opens")
      ->capture_default_str()
      ->check(CLI::Range(1, 256));
  c->add_option("--time-limit", a->time_limit_s, "Idle mode: stop opening after this long [s]")
      ->capture_default_str()
      ->check(finite_positive(86400));
  c->add_option("--idle-settle", a->idle_settle_s,
                "Idle mode: after the last open wait this long and read the server's RSS once more (the reported "
                "growth uses that reading) [s]")
      ->capture_default_str()
      ->check(finite_in(0, 3600));
  c->add_flag("--json", a->json, "JSON report on stdout");
  c->add_flag("--batch", a->batch,
              "Fleet batches: each 1/10 of a period's samples of all vehicles in one AttitudeBatch, answers "
              "as EstimateBatch (the server needs --batch / dds.batch: true)");
  c->add_flag("--clean-exit", a->clean_exit,
              "Close every session and delete the DDS participant before exiting (slow after saturation)");
  c->callback([a] {
    if (a->idle_sessions > 0)
      run_idle(*a);
    else
      run_ramp(*a);
  });
}

}  // namespace terraloc::cli
