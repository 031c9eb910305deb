// `terraloc load`: a load generator against a running terraloc-server. It
// ramps a fleet of cheap simulated vehicles (a few pre-generated drives
// replayed at 100 Hz each) through levels and reports per level the offered
// and achieved sample rates, lost samples, the publish→estimate latency and
// the server's CPU and RSS; or (--idle-sessions) opens sessions without
// streaming to measure memory per session. By default every vehicle shares
// one client Connection (one DDS participant, as a gateway would); with
// --participants P the vehicles are spread over P worker processes of one
// participant each (the shape of a fleet: a participant per vehicle), which
// the parent starts in lockstep level by level and whose reports it merges.
#include <fmt/format.h>

#include <poll.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <atomic>
#include <cerrno>
#include <csignal>
#include <cstring>
#include <chrono>
#include <memory>
#include <optional>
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
  std::size_t participants = 1;  ///< > 1: one worker process (one participant) each
  std::string worker;            ///< "I/P": this process is worker I of P (started by the parent)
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
  double server_cpu_us_per_answer = -1;  ///< server CPU time over the level / answers
  std::size_t participants = 1;
  /// Estimate-topic samples the participants' readers delivered per vehicle
  /// per second, all of them and those for other participants' vehicles.
  double estimates_per_vehicle_s = 0, others_estimates_per_vehicle_s = 0;
  bool saturated = false;
  std::string why_saturated;
};

double percentile(std::vector<float>& v, double q) {
  if (v.empty()) return 0.0;
  const auto k = static_cast<std::size_t>(q * static_cast<double>(v.size() - 1));
  std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(k), v.end());
  return v[k];
}

/// Latencies mergeable across processes: buckets 1 % wide from 1 µs (bucket k
/// holds [1e-3 · 1.01^k, 1e-3 · 1.01^(k+1)) ms); a percentile is read at its
/// bucket's geometric middle, so within 0.5 % of the exact value.
struct LatencyHistogram {
  static constexpr double kLoMs = 1e-3, kRatio = 1.01;
  static constexpr std::size_t kBuckets = 2200;  // up to ~3e6 ms
  std::vector<std::uint64_t> n = std::vector<std::uint64_t>(kBuckets, 0);
  std::uint64_t total = 0;
  double max_ms = 0;

  void add(double ms) {
    const double k = ms <= kLoMs ? 0.0 : std::floor(std::log(ms / kLoMs) / std::log(kRatio));
    n[std::min(static_cast<std::size_t>(k), kBuckets - 1)]++;
    total++;
    max_ms = std::max(max_ms, ms);
  }
  void merge(const LatencyHistogram& o) {
    for (std::size_t k = 0; k < kBuckets; ++k) n[k] += o.n[k];
    total += o.total;
    max_ms = std::max(max_ms, o.max_ms);
  }
  double percentile(double q) const {
    if (total == 0) return 0.0;
    const auto want = static_cast<std::uint64_t>(q * static_cast<double>(total - 1));
    std::uint64_t seen = 0;
    for (std::size_t k = 0; k < kBuckets; ++k) {
      seen += n[k];
      if (seen > want) return std::min(max_ms, kLoMs * std::pow(kRatio, static_cast<double>(k) + 0.5));
    }
    return max_ms;
  }
  nlohmann::json to_json() const {
    nlohmann::json b = nlohmann::json::array();
    for (std::size_t k = 0; k < kBuckets; ++k)
      if (n[k]) b.push_back({k, n[k]});
    return {{"buckets", b}, {"max_ms", max_ms}};
  }
  static LatencyHistogram from_json(const nlohmann::json& j) {
    LatencyHistogram h;
    for (const auto& kv : j.at("buckets")) {
      const auto k = kv.at(0).get<std::size_t>();
      const auto c = kv.at(1).get<std::uint64_t>();
      if (k >= kBuckets) throw std::runtime_error("histogram bucket out of range");
      h.n[k] += c;
      h.total += c;
    }
    h.max_ms = j.at("max_ms").get<double>();
    return h;
  }
};

/// Bytes and packets received on the loopback interface so far (/proc/net/dev).
std::optional<std::pair<std::uint64_t, std::uint64_t>> loopback_bytes() {
  std::FILE* f = std::fopen("/proc/net/dev", "r");
  if (!f) return std::nullopt;
  char line[512];
  std::optional<std::pair<std::uint64_t, std::uint64_t>> out;
  while (std::fgets(line, sizeof line, f)) {
    unsigned long long bytes = 0, packets = 0;
    if (std::sscanf(line, " lo: %llu %llu", &bytes, &packets) == 2) out = std::pair{bytes, packets};
  }
  std::fclose(f);
  return out;
}

/// A worker's line to its parent: JSON lines on stdout, the parent's word
/// ("go" or "stop") on stdin before each measured level.
struct WorkerLink {
  std::size_t index = 0, count = 1;
  /// This worker's share of a level of n vehicles (vehicle j goes to worker j mod P).
  std::size_t share(std::size_t n) const { return n / count + (index < n % count ? 1 : 0); }
  void send(const nlohmann::json& j) const {
    std::puts(j.dump().c_str());
    std::fflush(stdout);
  }
  /// False when the parent said stop (or is gone).
  bool wait_go() const {
    char buf[16] = {};
    if (!std::fgets(buf, sizeof buf, stdin)) return false;
    return std::string_view(buf).substr(0, 2) == "go";
  }
};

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
          {"server_cpu_us_per_answer", r.server_cpu_us_per_answer},
          {"client_cpu_pct", r.client_cpu_pct},
          {"participants", r.participants},
          {"estimates_received_per_vehicle_per_s", r.estimates_per_vehicle_s},
          {"estimates_for_other_vehicles_per_vehicle_per_s", r.others_estimates_per_vehicle_s},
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

/// The ramp's report, JSON (--json) or a table, for either mode.
void print_report(const LoadArgs& a, const std::vector<LevelResult>& results, const nlohmann::json& jlevels,
                  std::size_t participants, double wall_s, const nlohmann::json* discovery = nullptr) {
  if (a.json) {
    nlohmann::json j = {{"dds", a.dds},
                        {"batch", a.batch},
                        {"participants", participants},
                        {"domain", a.domain},
                        {"rate_hz", a.rate_hz},
                        {"seconds_per_level", a.seconds_per_level},
                        {"answer_timeout_s", a.answer_timeout_s},
                        {"stagger_s", a.stagger_s},
                        {"drives", a.drives},
                        {"server_pid", a.server_pid},
                        {"wall_s", wall_s},
                        {"levels", jlevels}};
    if (discovery) j["discovery"] = *discovery;
    std::puts(j.dump(2).c_str());
    return;
  }
  fmt::print("terraloc load over {} domain {} ({:.0f} Hz per vehicle, {:.1f} s per level, {})\n", a.dds, a.domain,
             a.rate_hz, a.seconds_per_level,
             participants == 1 ? std::string("one participant") : fmt::format("{} participants", participants));
  fmt::print("{:>8} {:>10} {:>10} {:>10} {:>7} {:>8} {:>8} {:>8} {:>8} {:>9} {:>8} {:>8} {:>10}\n", "vehicles",
             "offered/s", "sent/s", "answered/s", "lost", "p50 ms", "p99 ms", "max ms", "srv CPU%", "µs/answer",
             "srv MB", "cli CPU%", "est/veh/s");
  for (const LevelResult& r : results)
    fmt::print(
        "{:>8} {:>10.0f} {:>10.0f} {:>10.0f} {:>7} {:>8.2f} {:>8.2f} {:>8.1f} {:>8.0f} {:>9.1f} {:>8.1f} {:>8.0f} "
        "{:>10.1f}{}\n",
        r.vehicles, r.offered_hz, r.sent_hz, r.achieved_hz, r.lost, r.p50_ms, r.p99_ms, r.max_ms, r.server_cpu_pct,
        r.server_cpu_us_per_answer, r.server_rss_mb, r.client_cpu_pct, r.estimates_per_vehicle_s,
        r.saturated ? "  saturated: " + r.why_saturated : "");
}

/// Saturation verdict of a measured level.
void judge(const LoadArgs& a, LevelResult& r) {
  const double loss = r.sent ? double(r.lost) / double(r.sent) : 1.0;
  if (loss > a.max_loss) r.why_saturated = fmt::format("loss {:.2f} % > {:.2f} %", 100 * loss, 100 * a.max_loss);
  if (r.p99_ms > a.max_p99_ms) r.why_saturated = fmt::format("p99 {:.1f} ms > {:.1f} ms", r.p99_ms, a.max_p99_ms);
  if (r.publish_failures > 0 && r.why_saturated.empty())
    r.why_saturated = fmt::format("{} publish failures", r.publish_failures);
  r.saturated = !r.why_saturated.empty();
}

/// The ramp in this process; `link`: as worker link->index of link->count,
/// holding its share of each level, measured when the parent says go.
void run_ramp(const LoadArgs& a, const WorkerLink* link = nullptr) {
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

  const auto t_connect = Clock::now();
  auto conn = connect(a);
  if (link) link->send({{"connected", std::chrono::duration<double>(Clock::now() - t_connect).count()}});
  std::vector<std::unique_ptr<LoadVehicle>> fleet;
  std::atomic<LevelCollector*> current{nullptr};
  const auto t_start = Clock::now();
  nlohmann::json jlevels = nlohmann::json::array();
  std::vector<LevelResult> results;
  const std::size_t per_level = static_cast<std::size_t>(a.seconds_per_level * a.rate_hz);
  constexpr std::size_t kSlots = 10;  // each period is split so vehicles do not all publish at once

  for (std::size_t level_n : levels) {
    const std::size_t n = link ? link->share(level_n) : level_n;  // vehicles of this process
    LevelResult r;
    r.vehicles = n;
    const auto t_open = Clock::now();
    const std::size_t prev_n = fleet.size();
    while (fleet.size() < n) {
      auto v = std::make_unique<LoadVehicle>();
      // Fleet-wide index: worker I holds vehicles I, I + P, I + 2P...
      const std::size_t j = link ? fleet.size() * link->count + link->index : fleet.size();
      v->drive = j % drives.size();
      v->client = std::make_unique<client::VehicleClient>(*conn, fmt::format("load-{:06d}", j));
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
      spec.seed = 1000 + j;
      // Up to --connect-timeout (at least 10 s): many participants discovered
      // at once may delay the server's first acknowledgements.
      const auto open_timeout = std::chrono::milliseconds(static_cast<long>(std::max(10.0, a.connect_timeout_s) * 1000));
      if (const Status st = v->client->open(spec, open_timeout); !st)
        fail(fmt::format("open vehicle {}: {}", j, st.error()));
      fleet.push_back(std::move(v));
    }
    r.open_s = std::chrono::duration<double>(Clock::now() - t_open).count();
    stagger_start(a, *conn, fleet, prev_n, drives);
    if (link) {
      link->send({{"ready", level_n}});
      if (!link->wait_go()) quick_exit_after_report();
    }

    LevelCollector col;
    col.latency_ms.reserve(n * per_level);
    for (auto& v : fleet) v->log.level_first_seq.store(v->client->published(), std::memory_order_relaxed);
    current.store(&col, std::memory_order_release);
    const auto srv0 = read_proc(a.server_pid);
    const auto self0 = read_proc(0);
    const std::uint64_t est0 = conn->estimates_received(), others0 = conn->estimates_for_others();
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
    const double est = static_cast<double>(conn->estimates_received() - est0);
    const double others = static_cast<double>(conn->estimates_for_others() - others0);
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
      if (r.answered) r.server_cpu_us_per_answer = 1e6 * (srv1->cpu_s - srv0->cpu_s) / double(r.answered);
    }
    if (self0 && self1) r.client_cpu_pct = 100.0 * (self1->cpu_s - self0->cpu_s) / wall;
    if (n > 0) {
      r.estimates_per_vehicle_s = est / double(n) / wall;
      r.others_estimates_per_vehicle_s = others / double(n) / wall;
    }
    if (link) {  // the parent merges and judges the level
      LatencyHistogram h;
      for (float ms : col.latency_ms) h.add(ms);
      link->send({{"level", level_n},
                  {"sent", r.sent},
                  {"answered", r.answered},
                  {"publish_failures", r.publish_failures},
                  {"late_or_stale", r.late_or_stale},
                  {"send_s", send_s},
                  {"answer_span_s", answer_span_s},
                  {"publisher_lag_s", r.publisher_lag_s},
                  {"open_s", r.open_s},
                  {"estimates_received", est},
                  {"estimates_for_others", others},
                  {"latency", h.to_json()}});
      continue;
    }
    judge(a, r);
    if (!a.json)
      fmt::print(stderr, "level {:>5} vehicles: sent {:.0f}/s answered {:.0f}/s lost {} p50 {:.2f} p99 {:.2f} ms{}\n",
                 n, r.sent_hz, r.achieved_hz, r.lost, r.p50_ms, r.p99_ms,
                 r.saturated ? " — saturated: " + r.why_saturated : "");
    results.push_back(r);
    jlevels.push_back(to_json(r));
    if (r.saturated) break;
  }
  if (link) quick_exit_after_report();  // the parent has every report
  if (a.clean_exit) {
    for (auto& v : fleet) v->client->close();
    std::this_thread::sleep_for(std::chrono::milliseconds(200));
    fleet.clear();
  }

  print_report(a, results, jlevels, 1, std::chrono::duration<double>(Clock::now() - t_start).count());
  if (!a.clean_exit) quick_exit_after_report();
}

/// One worker process of --participants: its pid and the pipes to it.
struct Worker {
  pid_t pid = -1;
  int to = -1;    ///< its stdin
  int from = -1;  ///< its stdout
  std::string buf;
  bool eof = false;
};

/// The worker command line: the parent's ramp options, each worker one participant.
std::vector<std::string> worker_args(const LoadArgs& a, std::size_t i) {
  const client::SecurityOptions sec = security_files(a.security);
  std::vector<std::string> v = {"terraloc", "load", "--worker", fmt::format("{}/{}", i, a.participants),
                                "--map", a.map, "--levels", a.levels,
                                "--seconds-per-level", fmt::format("{}", a.seconds_per_level),
                                "--rate", fmt::format("{}", a.rate_hz), "--stagger", fmt::format("{}", a.stagger_s),
                                "--drives", std::to_string(a.drives),
                                "--answer-timeout", fmt::format("{}", a.answer_timeout_s),
                                "--dds", a.dds, "--domain", std::to_string(a.domain),
                                "--writer-max-instances", std::to_string(a.writer_max_instances),
                                "--connect-timeout", fmt::format("{}", a.connect_timeout_s)};
  if (a.batch) v.push_back("--batch");
  const std::pair<const char*, const std::string*> files[] = {
      {"--security-identity-ca", &sec.identity_ca},       {"--security-cert", &sec.identity_certificate},
      {"--security-key", &sec.private_key},               {"--security-permissions-ca", &sec.permissions_ca},
      {"--security-governance", &sec.governance},         {"--security-permissions", &sec.permissions}};
  for (const auto& [flag, value] : files)
    if (!value->empty()) {
      v.push_back(flag);
      v.push_back(*value);
    }
  return v;
}

/// --participants P: P worker processes (one DDS participant each) run the
/// ramp in lockstep; per level the parent waits until every worker has opened
/// and started its share, says go, and merges the reports.
void run_fleet(const LoadArgs& a) {
  const std::vector<std::size_t> levels = parse_levels(a.levels);
  const std::size_t P = a.participants;
  if (levels.front() < P)
    fail(fmt::format("--levels: every level needs at least --participants ({}) vehicles, the first has {}", P,
                     levels.front()));
  std::signal(SIGPIPE, SIG_IGN);
  std::vector<Worker> workers(P);
  auto kill_all = [&] {
    for (Worker& w : workers)
      if (w.pid > 0) kill(w.pid, SIGKILL);
    for (Worker& w : workers)
      if (w.pid > 0) waitpid(w.pid, nullptr, 0);
  };
  auto die = [&](const std::string& why) {
    kill_all();
    fail(why);
  };
  const auto t_start = Clock::now();  // discovery is timed from the first worker's start
  const auto lo0 = loopback_bytes();
  for (std::size_t i = 0; i < P; ++i) {
    int in[2], out[2];
    if (pipe(in) != 0 || pipe(out) != 0) die(fmt::format("pipe for participant {}: {}", i, std::strerror(errno)));
    const std::vector<std::string> args = worker_args(a, i);
    const pid_t pid = fork();
    if (pid < 0) die(fmt::format("fork participant {}: {}", i, std::strerror(errno)));
    if (pid == 0) {
      dup2(in[0], 0);
      dup2(out[1], 1);
      for (int fd : {in[0], in[1], out[0], out[1]}) close(fd);
      for (const Worker& w : workers) {
        if (w.to >= 0) close(w.to);
        if (w.from >= 0) close(w.from);
      }
      std::vector<char*> argv;
      for (const std::string& s : args) argv.push_back(const_cast<char*>(s.c_str()));
      argv.push_back(nullptr);
      execv("/proc/self/exe", argv.data());
      std::_Exit(127);
    }
    close(in[0]);
    close(out[1]);
    workers[i] = Worker{pid, in[1], out[0], {}, false};
  }

  // The next JSON line of every worker, within `limit`; dies naming the first worker that failed.
  auto collect = [&](const char* what, std::size_t level, std::chrono::duration<double> limit) {
    std::vector<nlohmann::json> lines(P);
    std::vector<bool> have(P, false);
    std::size_t got = 0;
    const auto deadline = Clock::now() + limit;
    auto last_note = Clock::now();
    // A line already read with an earlier one (a fast worker's "connected"
    // and "ready" in one read) is taken from its buffer, not waited for.
    auto take_line = [&](std::size_t i) {
      Worker& w = workers[i];
      const auto nl = w.buf.find('\n');
      if (have[i] || nl == std::string::npos) return;
      try {
        lines[i] = nlohmann::json::parse(w.buf.substr(0, nl));
      } catch (const std::exception& e) {
        die(fmt::format("participant {}: unreadable report: {}", i, e.what()));
      }
      w.buf.erase(0, nl + 1);
      have[i] = true;
      got++;
    };
    for (std::size_t i = 0; i < P; ++i) take_line(i);
    while (got < P) {
      if (Clock::now() > deadline)
        die(fmt::format("level {}: {} of {} participants did not report '{}' within {:.0f} s", level, P - got, P,
                        what, limit.count()));
      std::vector<pollfd> fds;
      std::vector<std::size_t> idx;
      for (std::size_t i = 0; i < P; ++i)
        if (!have[i]) {
          fds.push_back({workers[i].from, POLLIN, 0});
          idx.push_back(i);
        }
      if (poll(fds.data(), fds.size(), 200) < 0 && errno != EINTR) die(std::string("poll: ") + std::strerror(errno));
      for (std::size_t k = 0; k < fds.size(); ++k) {
        if (!(fds[k].revents & (POLLIN | POLLHUP | POLLERR))) continue;
        Worker& w = workers[idx[k]];
        char chunk[65536];
        const ssize_t r = read(w.from, chunk, sizeof chunk);
        if (r <= 0)
          die(fmt::format("participant {} (pid {}) ended before reporting '{}' of level {} (its error above)",
                          idx[k], w.pid, what, level));
        w.buf.append(chunk, static_cast<std::size_t>(r));
        take_line(idx[k]);
      }
      if (!a.json && Clock::now() - last_note > std::chrono::seconds(5)) {
        fmt::print(stderr, "level {}: {} of {} participants {}\n", level, got, P, what);
        last_note = Clock::now();
      }
    }
    return lines;
  };
  auto say = [&](const char* word) {
    for (Worker& w : workers) {
      const std::string line = std::string(word) + "\n";
      if (write(w.to, line.data(), line.size()) != static_cast<ssize_t>(line.size()))
        die(fmt::format("participant pid {} is gone (write: {})", w.pid, std::strerror(errno)));
    }
  };
  auto cpu_of_workers = [&] {
    double s = 0;
    for (const Worker& w : workers)
      if (const auto p = read_proc(w.pid)) s += p->cpu_s;
    return s;
  };

  // Discovery: until every worker's participant has matched the server, with
  // the bytes the loopback interface carried meanwhile (what else runs on the
  // host counts too: measure on a quiet one).
  const auto connected = collect("connected", 0, std::chrono::duration<double>(a.connect_timeout_s + 30.0));
  const double discovery_s = std::chrono::duration<double>(Clock::now() - t_start).count();
  const auto lo1 = loopback_bytes();
  double connect_max_s = 0;
  for (const auto& c : connected) connect_max_s = std::max(connect_max_s, c.at("connected").get<double>());
  nlohmann::json discovery = {{"all_connected_s", discovery_s}, {"slowest_participant_s", connect_max_s}};
  if (lo0 && lo1) {
    discovery["loopback_bytes"] = lo1->first - lo0->first;
    discovery["loopback_packets"] = lo1->second - lo0->second;
  }
  if (!a.json)
    fmt::print(stderr, "{} participants matched the server in {:.2f} s{}\n", P, discovery_s,
               lo0 && lo1 ? fmt::format(" ({:.1f} kB on loopback)", double(lo1->first - lo0->first) / 1e3) : "");
  std::vector<LevelResult> results;
  nlohmann::json jlevels = nlohmann::json::array();
  std::size_t prev = 0;
  for (std::size_t n : levels) {
    // Opening: each worker opens its new sessions one by one (up to
    // --connect-timeout each unacknowledged) and staggers them; generous, bounded.
    const double open_limit = 2.0 * a.connect_timeout_s + 3.0 * a.stagger_s + 30.0 + 0.05 * double(n - prev) / double(P);
    collect("ready", n, std::chrono::duration<double>(open_limit));
    prev = n;
    const auto srv0 = read_proc(a.server_pid);
    const double cli0 = cpu_of_workers();
    const auto t0 = Clock::now();
    say("go");
    const auto reports =
        collect("done", n, std::chrono::duration<double>(3.0 * a.seconds_per_level + a.answer_timeout_s + 30.0));
    const double wall = std::chrono::duration<double>(Clock::now() - t0).count();
    const auto srv1 = read_proc(a.server_pid);
    const double cli1 = cpu_of_workers();

    LevelResult r;
    r.vehicles = n;
    r.participants = P;
    LatencyHistogram h;
    double est = 0, others = 0, send_s = 0, span_s = 0;
    for (const nlohmann::json& w : reports) {
      r.sent += w.at("sent").get<std::size_t>();
      r.answered += w.at("answered").get<std::size_t>();
      r.publish_failures += w.at("publish_failures").get<std::size_t>();
      r.late_or_stale += w.at("late_or_stale").get<std::size_t>();
      r.publisher_lag_s = std::max(r.publisher_lag_s, w.at("publisher_lag_s").get<double>());
      r.open_s = std::max(r.open_s, w.at("open_s").get<double>());
      send_s = std::max(send_s, w.at("send_s").get<double>());
      span_s = std::max(span_s, w.at("answer_span_s").get<double>());
      est += w.at("estimates_received").get<double>();
      others += w.at("estimates_for_others").get<double>();
      h.merge(LatencyHistogram::from_json(w.at("latency")));
    }
    r.lost = r.sent > r.answered ? r.sent - r.answered : 0;
    r.offered_hz = static_cast<double>(n) * a.rate_hz;
    r.sent_hz = send_s > 0 ? static_cast<double>(r.sent) / send_s : 0.0;
    r.achieved_hz = span_s > 0 ? static_cast<double>(r.answered) / span_s : 0.0;
    r.p50_ms = h.percentile(0.50);
    r.p90_ms = h.percentile(0.90);
    r.p99_ms = h.percentile(0.99);
    r.max_ms = h.max_ms;
    if (a.server_pid > 0 && srv0 && srv1) {
      r.server_cpu_pct = 100.0 * (srv1->cpu_s - srv0->cpu_s) / wall;
      r.server_rss_mb = srv1->rss_kb / 1024.0;
      if (r.answered) r.server_cpu_us_per_answer = 1e6 * (srv1->cpu_s - srv0->cpu_s) / double(r.answered);
    }
    r.client_cpu_pct = 100.0 * (cli1 - cli0) / wall;  // all workers together
    r.estimates_per_vehicle_s = est / double(n) / send_s;
    r.others_estimates_per_vehicle_s = others / double(n) / send_s;
    judge(a, r);
    if (!a.json)
      fmt::print(stderr,
                 "level {:>5} vehicles on {} participants: sent {:.0f}/s answered {:.0f}/s lost {} p50 {:.2f} p99 "
                 "{:.2f} ms{}\n",
                 n, P, r.sent_hz, r.achieved_hz, r.lost, r.p50_ms, r.p99_ms,
                 r.saturated ? " — saturated: " + r.why_saturated : "");
    results.push_back(r);
    jlevels.push_back(to_json(r));
    if (r.saturated) break;
  }
  // Workers still waiting for a level end on "stop"; the others after their last report.
  for (Worker& w : workers) {
    (void)!write(w.to, "stop\n", 5);
    close(w.to);
  }
  const auto reap_deadline = Clock::now() + std::chrono::seconds(10);
  for (Worker& w : workers) {
    while (waitpid(w.pid, nullptr, WNOHANG) == 0) {
      if (Clock::now() > reap_deadline) {
        kill(w.pid, SIGKILL);
        waitpid(w.pid, nullptr, 0);
        break;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    close(w.from);
    w.pid = -1;
  }
  print_report(a, results, jlevels, P, std::chrono::duration<double>(Clock::now() - t_start).count(), &discovery);
  quick_exit_after_report();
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
  c->add_option("--participants", a->participants,
                "Spread the vehicles over this many DDS participants, one worker process each (the shape of a "
                "fleet: a participant per vehicle); 1: every vehicle in one participant, as a gateway")
      ->capture_default_str()
      ->check(CLI::Range(1, 1000));
  c->add_option("--worker", a->worker, "(internal) run as worker I/P of --participants P")->group("");
  c->callback([a] {
    if (!a->worker.empty()) {
      WorkerLink link;
      const auto slash = a->worker.find('/');
      try {
        link.index = std::stoul(a->worker.substr(0, slash));
        link.count = std::stoul(a->worker.substr(slash + 1));
      } catch (const std::exception&) {
        fail("--worker: I/P expected, not '" + a->worker + "'");
      }
      if (slash == std::string::npos || link.count < 1 || link.index >= link.count)
        fail("--worker: I/P with I < P expected, not '" + a->worker + "'");
      run_ramp(*a, &link);
    } else if (a->idle_sessions > 0) {
      if (a->participants > 1) fail("--idle-sessions runs in one participant (drop --participants)");
      run_idle(*a);
    } else if (a->participants > 1) {
      run_fleet(*a);
    } else {
      run_ramp(*a);
    }
  });
}

}  // namespace terraloc::cli
