// terraloc-server: composes the map, the session manager and one DDS
// transport; runs until SIGINT/SIGTERM, then drains the queues and exits.
#include <signal.h>
#include <spdlog/spdlog.h>

#include <CLI/CLI.hpp>
#include <atomic>
#include <cstdio>
#include <ctime>
#include <filesystem>
#include <map>
#include <memory>
#include <unistd.h>

#include "dds/transport.hpp"
#include "map/map_store.hpp"
#include "ops/ops_http.hpp"
#include "ops/ops_json.hpp"
#include "server_config.hpp"
#include "session/session_manager.hpp"
#include "state/checkpointer.hpp"
#include "state/state_store.hpp"

namespace {

using namespace terraloc;
using namespace terraloc::service;

struct Args {
  std::string map, dds, config;
  int domain = -1;
  int workers = -1;
  double inactivity_timeout_s = -1;
  int http_port = -1;
  bool no_http = false;
  bool print_config = false;
  std::string state_db;
  double checkpoint_interval_s = -1;
  bool state_move_aside = false;
  std::string log_level = "info";
};

int run(const Args& a, const sigset_t& signals) {
  ServerConfig cfg;
  if (!a.config.empty()) {
    auto c = load_server_config(a.config, cfg);
    if (!c) {
      spdlog::critical("{}", c.error());
      return 2;
    }
    cfg = std::move(c).value();
  }
  if (!a.map.empty()) cfg.map = a.map;
  if (!a.dds.empty()) {
    const auto v = parse_vendor(a.dds);
    if (!v) {
      spdlog::critical("--dds must be cyclone or fastdds, not '{}'", a.dds);
      return 2;
    }
    cfg.transport.vendor = *v;
  }
  if (a.domain >= 0) cfg.transport.domain = static_cast<std::uint32_t>(a.domain);
  if (a.workers >= 0) cfg.sessions.workers = static_cast<std::size_t>(a.workers);
  if (a.inactivity_timeout_s >= 0) cfg.sessions.inactivity_timeout_s = a.inactivity_timeout_s;
  if (a.http_port >= 0) cfg.http.port = a.http_port;
  if (a.no_http) cfg.http.enabled = false;
  if (!a.state_db.empty()) cfg.state.path = a.state_db;
  if (a.checkpoint_interval_s >= 0) cfg.state.checkpoint_interval_s = a.checkpoint_interval_s;
  if (a.state_move_aside) cfg.state.move_aside_bad_file = true;
  cfg.sessions.checkpoint_interval_s = cfg.state.checkpoint_interval_s;
  if (cfg.server_id.empty()) {
    char host[128] = {};
    gethostname(host, sizeof host - 1);
    cfg.server_id = std::string(host) + "-" + std::to_string(getpid());
  }
  cfg.transport.role = TransportRole::kServer;
  std::string why;
  if (!cfg.IsValid(&why)) {
    spdlog::critical("invalid configuration: {}", why);
    return 2;
  }

  auto map = open_map(cfg.map);
  if (!map) {
    spdlog::critical("cannot load map '{}': {}", cfg.map, map.error());
    return 2;
  }
  spdlog::info("map {}: {} segments, {:.1f} km", cfg.map, map->segment_count(),
               map->total_length_m() / 1000.0);

  // State database: opened before anything listens, so a bad file stops the start.
  std::unique_ptr<StateStore> store;
  if (!cfg.state.path.empty()) {
    auto st = StateStore::open(cfg.state.path, cfg.state.synchronous);
    if (!st && cfg.state.move_aside_bad_file && std::filesystem::exists(cfg.state.path) &&
        st.error().find(kStateInUse) == std::string::npos) {
      spdlog::error("{}", st.error());
      auto moved = move_state_aside(cfg.state.path);
      if (!moved) {
        spdlog::critical("{}", moved.error());
        return 2;
      }
      spdlog::warn("moved the bad state database aside to '{}'; starting with a fresh one", *moved);
      st = StateStore::open(cfg.state.path, cfg.state.synchronous);
    }
    if (!st) {
      if (st.error().find(kStateInUse) != std::string::npos)
        spdlog::critical("{}: is another terraloc-server running on it?", st.error());
      else
        spdlog::critical("{} (start with --state-move-aside to move it aside and begin a fresh one)", st.error());
      return 2;
    }
    store = std::move(st).value();
  }
  std::unique_ptr<Checkpointer> checkpointer;
  if (store) checkpointer = std::make_unique<Checkpointer>(*store);

  // Owned here, destroyed in reverse order: transport last-created, first-stopped.
  std::unique_ptr<Transport> transport = make_transport(cfg.transport);
  const auto started = std::chrono::steady_clock::now();
  std::atomic<std::size_t> publish_failures{0};
  std::atomic<bool> ready{false};
  ServerMetrics metrics;
  SessionManager manager(*map, SensorCatalog::builtin(), cfg.sessions, [&](const EstimateMsg& e) {
    if (transport->publish(e)) {
      metrics.count_published();
    } else {
      publish_failures++;
      metrics.count_write_failure();
    }
    if (e.kind != EstimateKind::kAnswer)
      spdlog::info("vehicle {}: session {}", e.vehicle_id,
                   e.kind == EstimateKind::kOpened     ? "opened"
                   : e.kind == EstimateKind::kClosed   ? "closed"
                   : e.kind == EstimateKind::kTimedOut ? "timed out"
                                                       : "open refused");
  }, &metrics);
  if (store) {
    const auto t_restore = std::chrono::steady_clock::now();
    auto loaded = store->load_sessions();
    if (!loaded) {
      spdlog::critical("{}", loaded.error());
      return 2;
    }
    for (const std::string& bad : loaded->bad_rows) spdlog::error("state database '{}': {}", store->path(), bad);
    std::size_t adopted = 0;
    for (const SessionSnapshot& snap : loaded->sessions) {
      auto sess = VehicleSession::restore(*map, snap);
      if (!sess) {
        spdlog::error("vehicle {}: saved session not restored: {}", snap.open.vehicle_id, sess.error());
        continue;
      }
      if (manager.adopt(std::move(sess).value())) adopted++;
    }
    spdlog::info("state database {}: restored {} of {} saved sessions in {:.3f} s ({} unreadable rows)",
                 store->path(), adopted, loaded->sessions.size() + loaded->bad_rows.size(),
                 std::chrono::duration<double>(std::chrono::steady_clock::now() - t_restore).count(),
                 loaded->bad_rows.size());
    // Rows that could not be restored are left in the file for inspection; a
    // session of that vehicle opened later overwrites its row.
    manager.set_checkpoint_sink([&](CheckpointBatch&& b) { checkpointer->submit(std::move(b)); });
  }
  std::atomic<bool> accepting{true};
  transport->set_sample_handler([&](std::vector<SampleMsg>& batch) {
    if (!accepting) return;
    for (auto& m : batch) manager.submit(std::move(m));
  });
  transport->set_control_handler([&](std::vector<ControlMsg>& batch) {
    if (!accepting) return;
    for (auto& m : batch) manager.submit(std::move(m));
  });
  manager.set_ack_sink([&](const CommandAck& ack) {
    CommandAck out = ack;
    if (out.error.size() > kMaxErrorLength) out.error.resize(kMaxErrorLength);
    if (!transport->publish(out)) metrics.count_write_failure();
    spdlog::info("command {} for {}: {}", ack.request_id, ack.vehicle_id, ack.ok ? "ok" : ack.error);
  });
  transport->set_command_handler([&](std::vector<CommandMsg>& batch) {
    if (!accepting) return;
    for (auto& m : batch) manager.submit(std::move(m));
  });
  if (!transport->start(&why)) {
    spdlog::critical("cannot start DDS transport: {}", why);
    return 3;
  }
  ready = true;

  auto uptime = [&] { return std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count(); };
  OpsSources src;
  src.ready = [&] { return ready.load(); };
  src.metrics_text = [&] {
    MetricsSnapshot m = metrics.snapshot();
    const SessionManagerSummary sum = manager.summary();
    m.dropped_queue_full = sum.dropped_queue_full;
    m.sessions_restored = sum.sessions_restored;
    if (checkpointer) {
      const CheckpointStats cs = checkpointer->stats();
      m.checkpoints = cs.transactions;
      m.checkpoint_failures = cs.failures;
      m.checkpoint_sessions = cs.sessions_written;
      m.checkpoint_last_s = cs.last_write_s;
    }
    for (const SessionInfo& i : manager.sessions())
      if (i.status < m.sessions_by_status.size()) m.sessions_by_status[i.status]++;
    read_process_stats(m.process_cpu_seconds, m.process_resident_bytes);
    m.uptime_s = uptime();
    return format_prometheus(m);
  };
  src.sessions_json = [&] { return service::sessions_json(manager.sessions(), cfg.server_id); };
  src.session_json = [&](const std::string& id) -> std::optional<std::string> {
    auto s = manager.session(id);
    if (!s) return std::nullopt;
    return service::session_json(*s, cfg.server_id, true);
  };
  const std::string map_doc = service::map_json(*map);
  src.map_json = [&] { return map_doc; };
  src.server_json = [&] {
    ServerInfo i;
    i.server_id = cfg.server_id;
    i.version = "0.1.0";
    i.vendor = std::string(to_string(cfg.transport.vendor));
    i.domain = cfg.transport.domain;
    i.map = cfg.map;
    i.map_segments = map->segment_count();
    i.map_length_m = map->total_length_m();
    i.uptime_s = uptime();
    i.sessions = manager.sessions().size();
    i.state_db = cfg.state.path;
    const SessionManagerSummary sum = manager.summary();
    i.sessions_restored = sum.sessions_restored;
    i.sessions_opened = sum.sessions_opened;
    return server_info_json(i);
  };
  std::unique_ptr<OpsHttpServer> http;
  if (cfg.http.enabled) {
    http = std::make_unique<OpsHttpServer>(cfg.http, std::move(src));
    if (!http->start(&why)) {
      spdlog::critical("cannot start the HTTP endpoint: {}", why);
      transport->stop();
      return 3;
    }
    spdlog::info("operator endpoint http://{}:{}/", cfg.http.address, http->port());
  }
  spdlog::info("terraloc-server up: dds {} domain {}, {} workers, inactivity timeout {} s",
               to_string(cfg.transport.vendor), cfg.transport.domain, cfg.sessions.workers,
               cfg.sessions.inactivity_timeout_s);

  // Session status topic: every second, write the sessions whose status or
  // segment changed (and open = false for closed ones); all of them every 5 s.
  std::map<std::string, SessionStatusMsg> last_status;
  auto publish_status = [&](bool all) {
    std::map<std::string, SessionStatusMsg> now;
    for (const SessionInfo& i : manager.sessions()) {
      SessionStatusMsg m;
      m.vehicle_id = i.vehicle_id;
      m.server_id = cfg.server_id.substr(0, kMaxServerIdLength);
      m.sensor_profile = i.sensor_profile;
      m.status = i.status;
      m.segment = i.segment;
      m.s_m = i.s_m;
      m.sigma_s_m = i.sigma_s_m;
      m.v_mps = i.v_mps;
      m.x_m = i.x_m;
      m.y_m = i.y_m;
      m.samples = i.counters.samples;
      m.accepted = i.counters.accepted;
      m.gated = i.counters.gated;
      m.rejected = i.counters.rejected_total();
      m.last_sample_t_s = i.last_sample_t_s;
      m.estimate_latency_s = i.last_latency_s;
      m.estimate_rate_hz = i.estimate_rate_hz;
      auto old = last_status.find(m.vehicle_id);
      const bool changed = old == last_status.end() || old->second.status != m.status ||
                           old->second.segment != m.segment ||
                           old->second.estimate_rate_hz != m.estimate_rate_hz;
      if ((all || changed) && !transport->publish(m)) metrics.count_write_failure();
      now[m.vehicle_id] = m;
    }
    for (auto& [id, m] : last_status)
      if (!now.count(id)) {
        m.open = false;
        if (!transport->publish(m)) metrics.count_write_failure();
      }
    last_status = std::move(now);
  };
  const timespec tick{1, 0};
  double next_log = cfg.status_interval_s > 0 ? cfg.status_interval_s : 1e300;
  double next_full = 5.0;
  for (;;) {
    const int sig = sigtimedwait(&signals, nullptr, &tick);
    if (sig == SIGINT || sig == SIGTERM) {
      spdlog::info("signal {}: draining", sig);
      break;
    }
    const double t = uptime();
    publish_status(t >= next_full);
    if (t >= next_full) next_full = t + 5.0;
    if (t >= next_log) {
      spdlog::info("status: {}", manager.summary().BriefReport());
      next_log = t + cfg.status_interval_s;
    }
  }
  accepting = false;
  ready = false;
  if (http) http->stop();
  manager.drain_and_stop();
  if (checkpointer) {
    checkpointer->stop();
    const CheckpointStats cs = checkpointer->stats();
    spdlog::info("state database {}: {} checkpoints, {} failed{}{}; {} sessions saved", store->path(),
                 cs.transactions, cs.failures, cs.failures ? ", last error: " : "", cs.last_error,
                 store->row_count());
  }
  transport->stop();
  spdlog::info("final: {}; publish failures {}", manager.summary().BriefReport(), publish_failures.load());
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  // Block the stop signals in every thread (DDS threads inherit this mask);
  // the main thread takes them synchronously with sigtimedwait.
  sigset_t signals;
  sigemptyset(&signals);
  sigaddset(&signals, SIGINT);
  sigaddset(&signals, SIGTERM);
  pthread_sigmask(SIG_BLOCK, &signals, nullptr);

  Args a;
  CLI::App app{
      "terraloc-server — tracks every vehicle that publishes attitude, publishes position estimates"};
  app.set_version_flag("--version", "terraloc-server 0.1.0");
  app.add_option("--map", a.map, "Terrain map database, or 'builtin' (default)");
  app.add_option("--dds", a.dds, "DDS implementation: cyclone|fastdds (default cyclone)");
  app.add_option("--domain", a.domain, "DDS domain id (default 0)");
  app.add_option("--config", a.config, "Configuration file, YAML (.yaml/.yml) or JSON (keys: docs/SERVICE.md)");
  app.add_option("--workers", a.workers, "Tracker worker threads (default 2)");
  app.add_option("--inactivity-timeout", a.inactivity_timeout_s,
                 "Close sessions silent this long [s] (0: never)");
  app.add_option("--log-level", a.log_level, "trace|debug|info|warn|error")->capture_default_str();
  app.add_option("--http-port", a.http_port, "Operator HTTP port on loopback (default 8642; 0: any free)");
  app.add_flag("--no-http", a.no_http, "Disable the operator HTTP endpoint");
  app.add_option("--state-db", a.state_db,
                 "State database (SQLite): sessions are checkpointed to it and resumed from it at start");
  app.add_option("--checkpoint-interval", a.checkpoint_interval_s,
                 "Seconds between checkpoints of changed sessions (default 1)");
  app.add_flag("--state-move-aside", a.state_move_aside,
               "If the state database is corrupt or not ours, rename it to <file>.bad-<time> and start fresh");
  app.add_flag("--print-config", a.print_config, "Print a configuration file with every default and exit");
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  }
  if (a.print_config) {
    std::puts(default_config_json().c_str());
    return 0;
  }
  spdlog::set_level(spdlog::level::from_str(a.log_level));
  try {
    return run(a, signals);
  } catch (const std::exception& e) {
    spdlog::critical("{}", e.what());
    return 1;
  }
}
