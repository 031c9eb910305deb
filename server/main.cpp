// terraloc-server: composes the map, the session manager and one DDS
// transport; runs until SIGINT/SIGTERM, then drains the queues and exits.
#include <malloc.h>  // malloc_trim (glibc)
#include <signal.h>
#include <fmt/format.h>
#include <spdlog/spdlog.h>
#include <systemd/sd-daemon.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <atomic>
#include <cstdio>
#include <cmath>
#include <ctime>
#include <filesystem>
#include <functional>
#include <map>
#include <unordered_map>
#include <memory>
#include <mutex>
#include <optional>
#include <thread>
#include <unistd.h>

#include "core/proc_stats.hpp"
#include "wire/endpoints.hpp"
#include "ha/hot_standby.hpp"
#include "map/map_regions.hpp"
#include "map/map_store.hpp"
#include "ops/ops_http.hpp"
#include "ops/ops_json.hpp"
#include "server_config.hpp"
#include "session/log_format.hpp"
#include "session/log_text.hpp"
#include "session/session_manager.hpp"
#include "state/checkpointer.hpp"
#include "state/state_store.hpp"

namespace {

using namespace terraloc;
using namespace terraloc::service;

struct Args {
  std::string map, dds, config, http_address, server_id, ha_role;
  std::string security_dir, identity = "server";
  // Unset unless given: a given value is range-checked (validators below), never ignored.
  std::optional<std::uint32_t> regions, domain, workers;
  std::vector<std::uint32_t> own, backup;
  std::optional<double> inactivity_timeout_s, checkpoint_interval_s;
  std::optional<int> http_port;
  bool no_http = false;
  bool batch = false;
  bool print_config = false;
  bool check_config = false;
  std::string state_db;
  bool state_move_aside = false;
  std::string log_level = "info";
};

/// A flag's number must be finite (CLI::Range lets NaN through: no comparison fails).
const CLI::Validator kFinite(
    [](std::string& s) {
      double v = 0;
      return CLI::detail::lexical_cast(s, v) && std::isfinite(v) ? std::string{}
                                                                   : "must be a finite number, not '" + s + "'";
    },
    "FINITE");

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
  if (a.domain) cfg.transport.domain = *a.domain;
  if (!a.security_dir.empty()) cfg.transport.security = SecurityFiles::from_directory(a.security_dir, a.identity);
  if (a.workers) cfg.sessions.workers = *a.workers;
  if (a.inactivity_timeout_s) cfg.sessions.inactivity_timeout_s = *a.inactivity_timeout_s;
  if (a.http_port) cfg.http.port = *a.http_port;
  if (a.no_http) cfg.http.enabled = false;
  if (a.batch) cfg.transport.batch = true;
  if (!a.http_address.empty()) cfg.http.address = a.http_address;
  if (!a.server_id.empty()) cfg.server_id = a.server_id;
  if (!a.ha_role.empty()) {
    const auto r = parse_ha_role(a.ha_role);
    if (!r) {
      spdlog::critical("--ha-role must be primary or standby, not '{}'", a.ha_role);
      return 2;
    }
    cfg.ha.enabled = true;
    cfg.ha.role = *r;
  }
  if (a.regions) cfg.shard.regions = *a.regions;
  if (!a.own.empty()) cfg.shard.own = a.own;
  if (!a.backup.empty()) cfg.shard.backup = a.backup;
  if (!a.state_db.empty()) cfg.state.path = a.state_db;
  if (a.checkpoint_interval_s) cfg.state.checkpoint_interval_s = *a.checkpoint_interval_s;
  if (a.state_move_aside) cfg.state.move_aside_bad_file = true;
  cfg.sessions.checkpoint_interval_s = cfg.state.checkpoint_interval_s;
  if (cfg.server_id.empty()) {
    char host[128] = {};
    gethostname(host, sizeof host - 1);
    cfg.server_id = std::string(host) + "-" + std::to_string(getpid());
  }
  cfg.transport.role = TransportRole::kServer;
  cfg.transport.hot_standby = cfg.ha.enabled;
  // A killed server's endpoints stay matched at the clients until its lease
  // expires. Meanwhile a Fast DDS 2.9 client's reliable writers keep every
  // sample for the dead reader, and once their keep-last histories are full
  // each write costs O(history) (the client falls behind and loses answers),
  // then they stall for seconds releasing it all (docs/RELIABILITY.md, "Crash
  // and restart"): every server announces 2 s unless configured otherwise.
  if (cfg.transport.lease_duration_s == 0.0) cfg.transport.lease_duration_s = 2.0;
  std::string why;
  if (!cfg.IsValid(&why)) {
    spdlog::critical("invalid configuration: {}", why);
    return 2;
  }

  auto map = open_map(cfg.map);
  if (!map) {
    spdlog::critical("cannot load the map: {}", map.error());  // the error names the file
    return 2;
  }
  spdlog::info("map {}: {} segments, {:.1f} km", cfg.map, map->segment_count(),
               map->total_length_m() / 1000.0);
  std::optional<MapRegions> regions;
  if (cfg.shard.sharded()) {
    auto r = MapRegions::split(*map, cfg.shard.regions);
    if (!r) {
      spdlog::critical("shard: {}", r.error());
      return 2;
    }
    regions = std::move(r).value();
    cfg.transport.regions = cfg.shard.regions;
    // The own regions' partitions are subscribed only after the claim (below).
    cfg.transport.subscribe_regions.clear();
    spdlog::info("sharded: {} regions, own [{}] (segments {}), backup for [{}], takeover after {} s",
                 cfg.shard.regions, fmt::join(cfg.shard.own, ","),
                 [&] {
                   std::size_t n = 0;
                   for (std::uint32_t x : cfg.shard.own) n += regions->segments_in(x);
                   return n;
                 }(),
                 fmt::join(cfg.shard.backup, ","), cfg.shard.takeover_s);
  }
  if (a.check_config) {
    std::string state = "off";
    if (!cfg.state.path.empty()) {
      auto st = StateStore::check(cfg.state.path);
      if (!st && (!cfg.state.move_aside_bad_file || st.error().find(kStateNotAFile) != std::string::npos ||
                  st.error().find(kStateInUse) != std::string::npos)) {
        spdlog::critical("{}", st.error());
        return 2;
      }
      state = cfg.state.path + " " + (st ? *st : "bad: moved aside at start (" + st.error() + ")");
    }
    std::printf("configuration ok: %s; map %s (%zu segments, %.1f km); dds %s domain %u; http %s; state %s\n",
                a.config.empty() ? "defaults" : a.config.c_str(), cfg.map.c_str(), map->segment_count(),
                map->total_length_m() / 1000.0, std::string(to_string(cfg.transport.vendor)).c_str(),
                static_cast<unsigned>(cfg.transport.domain),
                cfg.http.enabled ? (cfg.http.address + ":" + std::to_string(cfg.http.port)).c_str() : "off",
                state.c_str());
    return 0;
  }

  // State database: opened before anything listens, so a bad file stops the start.
  std::unique_ptr<StateStore> store;
  if (!cfg.state.path.empty()) {
    auto st = StateStore::open(cfg.state.path, cfg.state.synchronous);
    if (!st && cfg.state.move_aside_bad_file && std::filesystem::is_regular_file(cfg.state.path) &&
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
      else if (st.error().find(kStateNotAFile) != std::string::npos)
        spdlog::critical("{}", st.error());
      else
        spdlog::critical("{} (start with --state-move-aside to move it aside and begin a fresh one)", st.error());
      return 2;
    }
    store = std::move(st).value();
  }
  std::unique_ptr<Checkpointer> checkpointer;
  if (store) checkpointer = std::make_unique<Checkpointer>(*store);

  // Owned here, destroyed in reverse order: transport last-created, first-stopped.
  std::unique_ptr<ServerEndpoint> transport = make_server_endpoint(cfg.transport);
  const auto started = std::chrono::steady_clock::now();
  std::atomic<std::size_t> publish_failures{0};
  std::atomic<bool> ready{false};
  ServerMetrics metrics;
  auto write_estimate = [&](const EstimateMsg& e) {
    if (transport->publish(e)) {
      metrics.count_published();
      return true;
    }
    publish_failures++;
    metrics.count_write_failure();
    return false;
  };
  // Hot standby: every estimate passes the gate, muted until this server is
  // the active one of its group (docs/RELIABILITY.md). Without ha: always open.
  std::unique_ptr<FailoverController> failover;
  std::unique_ptr<EstimateGate> gate;
  if (cfg.ha.enabled) {
    failover = std::make_unique<FailoverController>(cfg.ha, cfg.server_id, started);
    gate = std::make_unique<EstimateGate>(cfg.ha.replay_depth, write_estimate, cfg.ha.replay_margin);
  }
  auto is_active = [&] { return !gate || gate->active(); };
  SessionManager manager(*map, SensorCatalog::builtin(), cfg.sessions, [&](const EstimateMsg& e) {
    if (gate)
      gate->submit(e);
    else
      write_estimate(e);
    if (e.kind != EstimateKind::kAnswer && e.kind != EstimateKind::kRefused)  // refusals: notice sink
      spdlog::info("vehicle {}: session {}", printable(e.vehicle_id),
                   e.kind == EstimateKind::kOpened     ? "opened"
                   : e.kind == EstimateKind::kClosed   ? "closed"
                   : e.kind == EstimateKind::kTimedOut ? "timed out"
                                                       : "handed over to region " + std::to_string(e.region));
  }, &metrics);
  manager.set_notice_sink([](const std::string& line) { spdlog::warn("{}", line); });
  // Idle and ended sessions: the estimate writer frees its per-vehicle state
  // (Cyclone; Fast DDS frees nothing by an unregister, ServerEndpoint::release).
  // A muted standby has written nothing for them (asked again later).
  if (cfg.transport.vendor == DdsVendor::kCyclone)
    manager.set_release_sink([&](const std::string& id) { return is_active() && transport->release(id); });
  // Sharding: ownership from heartbeats, hand-overs, forwarding, takeover hints.
  std::unique_ptr<RegionOwnership> ownership;
  std::mutex peer_status_mu;
  std::map<std::string, SessionStatusMsg> peer_status;  // last status other servers published per vehicle
  // The last open status of sessions another server closed, kept 30 s: a
  // session handed over into a server killed before it answered is lost with
  // it, and its vehicle's samples then resume from here (without, it started
  // an unknown-start search that once ended 353 m off in scale.takeover).
  using SteadyClock = std::chrono::steady_clock;
  std::map<std::string, std::pair<SessionStatusMsg, SteadyClock::time_point>> closed_status;
  constexpr auto kClosedStatusKept = std::chrono::seconds(30);
  if (regions) {
    ownership = std::make_unique<RegionOwnership>(cfg.shard, cfg.server_id, started);
    ShardContext ctx;
    ctx.regions = &*regions;
    ctx.ownership = ownership.get();
    ctx.server_id = cfg.server_id;
    ctx.hold_s = cfg.shard.hold_s;
    ctx.handover_sink = [&](const HandOverMsg& h) {
      const bool ok = transport->publish(h);
      if (!ok) metrics.count_write_failure();
      return ok;
    };
    ctx.forward_sink = [&](std::uint32_t region, const SampleMsg& m) {
      if (!transport->publish_to(region, m)) metrics.count_write_failure();
    };
    ctx.resume_hint = [&](const std::string& id) -> std::optional<ResumeHint> {
      std::lock_guard l(peer_status_mu);
      const SessionStatusMsg* found = nullptr;
      if (auto it = peer_status.find(id); it != peer_status.end()) found = &it->second;
      else if (auto c = closed_status.find(id);
               c != closed_status.end() && SteadyClock::now() - c->second.second <= kClosedStatusKept)
        found = &c->second.first;
      if (found == nullptr || found->segment >= map->segment_count() || !std::isfinite(found->last_sample_t_s))
        return std::nullopt;
      const SessionStatusMsg& st = *found;
      ResumeHint r;
      r.hint.segment = st.segment;
      r.hint.s_m = std::clamp(st.s_m, 0.0, map->segment(st.segment).length_m);
      r.hint.sigma_s_m = std::max(st.sigma_s_m, 5.0);
      r.hint.v_mps = std::max(st.v_mps, 0.0);
      r.hint.sigma_v_mps = 3.0;
      r.t_s = st.last_sample_t_s;
      spdlog::info("vehicle {}: resuming from {}'s last status (segment {}, s {:.1f} m)", printable(id),
                   printable(st.server_id),
                   st.segment, st.s_m);
      return r;
    };
    manager.enable_sharding(std::move(ctx));
  }
  // Restores the saved sessions (`keep`: which of them this server serves).
  auto restore_sessions = [&](const std::function<bool(VehicleSession&)>& keep) -> bool {
    const auto t_restore = std::chrono::steady_clock::now();
    auto loaded = store->load_sessions();
    if (!loaded) {
      spdlog::critical("{}", loaded.error());
      return false;
    }
    for (const std::string& bad : loaded->bad_rows)
      spdlog::error("state database '{}': {}", store->path(), printable(bad));
    std::size_t adopted = 0, elsewhere = 0;
    for (const SessionSnapshot& snap : loaded->sessions) {
      auto sess = VehicleSession::restore(*map, snap, cfg.sessions.defaults.input);
      if (!sess) {
        spdlog::error("vehicle {}: saved session not restored: {}", printable(snap.open.vehicle_id),
                      printable(sess.error()));
        continue;
      }
      if (!keep(**sess)) {
        elsewhere++;
        continue;
      }
      if (manager.adopt(std::move(sess).value())) adopted++;
    }
    spdlog::info("state database {}: restored {} of {} saved sessions in {:.3f} s ({} unreadable rows{})",
                 store->path(), adopted, loaded->sessions.size() + loaded->bad_rows.size(),
                 std::chrono::duration<double>(std::chrono::steady_clock::now() - t_restore).count(),
                 loaded->bad_rows.size(),
                 elsewhere ? fmt::format(", {} in regions another server serves", elsewhere) : std::string());
    // Rows that could not be restored are left in the file for inspection; a
    // session of that vehicle opened later overwrites its row.
    manager.set_checkpoint_sink([&](CheckpointBatch&& b) { checkpointer->submit(std::move(b)); });
    return true;
  };
  // Unsharded: restored before anything listens. Sharded: after the claim.
  if (store && !ownership && !restore_sessions([](VehicleSession&) { return true; })) return 2;
  std::atomic<bool> accepting{true};
  transport->set_sample_handler([&](std::vector<SampleMsg>& batch) {
    if (!accepting) return;
    manager.submit(batch);  // one hand-off per shard per DDS take
  });
  transport->set_control_handler([&](std::vector<ControlMsg>& batch) {
    if (!accepting) return;
    for (auto& m : batch) manager.submit(std::move(m));
  });
  manager.set_batch_done([&] { transport->flush(); });
  if (cfg.transport.batch) {
    // A malformed fleet batch: counted (terraloc_batches_malformed_total), logged at
    // most once a second (the handler runs on the one receive thread).
    transport->set_batch_error_handler([last = SteadyClock::time_point{},
                                        held = std::size_t{0}](const std::string& what) mutable {
      const auto now = SteadyClock::now();
      if (now - last < std::chrono::seconds(1)) {
        held++;
        return;
      }
      spdlog::error("fleet batch: {}{}", what, held ? fmt::format(" ({} more since the last report)", held) : "");
      last = now;
      held = 0;
    });
  }
  manager.set_ack_sink([&](const CommandAck& ack) {
    if (!is_active()) return;  // applied here too (same state), acknowledged by the active server
    CommandAck out = ack;
    if (out.error.size() > kMaxErrorLength) out.error.resize(kMaxErrorLength);
    if (!transport->publish(out)) metrics.count_write_failure();
    spdlog::info("command {} for {}: {}", ack.request_id, printable(ack.vehicle_id),
                 ack.ok ? std::string("ok") : printable(ack.error));
  });
  transport->set_command_handler([&](std::vector<CommandMsg>& batch) {
    if (!accepting) return;
    for (auto& m : batch) manager.submit(std::move(m));
  });
  if (failover) {
    transport->set_heartbeat_handler([&](std::vector<HeartbeatMsg>& batch) {
      const auto now = std::chrono::steady_clock::now();
      for (const HeartbeatMsg& h : batch) failover->on_heartbeat(h, now);
    });
    transport->set_estimate_handler([&](std::vector<EstimateMsg>& batch) { gate->delivered(batch); });
  }
  if (ownership) {
    transport->set_handover_handler([&](std::vector<HandOverMsg>& batch) {
      if (!accepting) return;
      for (auto& m : batch) manager.submit(std::move(m));
    });
    transport->set_shard_heartbeat_handler([&](std::vector<ShardHeartbeatMsg>& batch) {
      const auto now = std::chrono::steady_clock::now();
      for (const auto& m : batch)
        if (ownership->heard(m, now)) {
          const std::vector<std::uint32_t> both = ownership->contested(m);
          spdlog::info("shard: server {} serves region(s) [{}]", printable(m.server_id), fmt::join(m.owned, ","));
          if (!both.empty())
            spdlog::error("shard: server {} serves region(s) [{}] as this one does: their vehicles are answered "
                          "twice (peer heard after the claim: raise shard.claim_wait_s; or a split network); "
                          "restart one of the two",
                          printable(m.server_id), fmt::join(both, ","));
        }
    });
    transport->set_status_handler([&](std::vector<SessionStatusMsg>& batch) {
      std::lock_guard l(peer_status_mu);
      const auto now = SteadyClock::now();
      std::erase_if(closed_status, [&](const auto& c) { return now - c.second.second > kClosedStatusKept; });
      for (auto& m : batch) {
        if (m.server_id == cfg.server_id) continue;
        auto it = peer_status.find(m.vehicle_id);
        if (m.open) {
          closed_status.erase(m.vehicle_id);
          peer_status[m.vehicle_id] = std::move(m);
        } else if (it != peer_status.end() && it->second.server_id == m.server_id) {
          closed_status[m.vehicle_id] = {std::move(it->second), now};
          peer_status.erase(it);
        }
      }
    });
  }
  if (!transport->start(&why)) {
    spdlog::critical("cannot start DDS transport: {}", why);
    return 3;
  }
  if (ownership) {
    // Claim: listen for peers first. An own region a live peer serves was
    // adopted while this server was down; taking it back would have both
    // answer its vehicles, so it stays with the peer (this server is its
    // backup from now on) and its saved sessions are not restored here.
    std::this_thread::sleep_for(std::chrono::duration<double>(cfg.shard.claim_wait_s));
    const std::vector<std::uint32_t> deferred = ownership->defer_served(std::chrono::steady_clock::now());
    const std::vector<std::uint32_t> claimed = ownership->owned();
    if (!deferred.empty())
      spdlog::warn("shard: region(s) [{}] are served by another server (adopted while this one was down); "
                   "not claimed, backup for them now",
                   fmt::join(deferred, ","));
    auto region_of_session = [&](const VehicleSession& v) {
      const TrackEstimate e = v.estimate();
      if (e.segment < map->segment_count()) return regions->region_of(e.segment);
      const auto& hint = v.open_message().hint;
      if (hint && hint->segment < map->segment_count()) return regions->region_of(hint->segment);
      return kNoRegionId;
    };
    if (store && !restore_sessions([&](VehicleSession& v) {
          const std::uint32_t r = region_of_session(v);
          if (r == kNoRegionId) return true;  // no position yet: stays here
          if (!ownership->owns(r)) return false;
          v.set_region(r);
          return true;
        }))
      return 2;
    if (!claimed.empty() && !transport->add_regions(claimed, &why)) {
      spdlog::critical("cannot subscribe to region(s) [{}]: {}", fmt::join(claimed, ","), why);
      return 3;
    }
    spdlog::info("shard: serving region(s) [{}]", fmt::join(claimed, ","));
  }
  ready = true;

  // Heartbeat + failover decisions, every ha.heartbeat_interval_s.
  std::atomic<bool> ha_running{true}, status_all_now{false};
  std::thread ha_thread;
  if (failover) {
    spdlog::info("hot standby: {} (priority {}), heartbeat {} s, takeover after {} s; muted until then",
                 to_string(cfg.ha.role), cfg.ha.effective_priority(), cfg.ha.heartbeat_interval_s,
                 cfg.ha.takeover_after_s);
    ha_thread = std::thread([&] {
      const auto period = std::chrono::duration_cast<std::chrono::steady_clock::duration>(
          std::chrono::duration<double>(cfg.ha.heartbeat_interval_s));
      auto next = std::chrono::steady_clock::now();
      while (ha_running) {
        const auto now = std::chrono::steady_clock::now();
        const HaTransition t = failover->tick(now);
        if (t == HaTransition::kTakeOver) {
          const std::size_t n = gate->activate();
          transport->flush();  // fleet batches: the replayed answers wait in this thread's batches
          status_all_now = true;
          spdlog::warn("hot standby: now ACTIVE (takeover {}), {} answers replayed", failover->takeovers(),
                       n);
        } else if (t == HaTransition::kStandDown) {
          gate->deactivate();
          spdlog::warn("hot standby: a better-ranked server is active, muted");
        }
        const auto sessions = static_cast<std::uint32_t>(manager.summary().active_sessions);
        if (!transport->publish(failover->next_heartbeat(sessions))) metrics.count_write_failure();
        next += period;
        if (next < now) next = now + period;
        std::this_thread::sleep_until(next);
      }
    });
  }

  auto uptime = [&] { return std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count(); };
  OpsSources src;
  src.ready = [&] { return ready.load(); };
  src.metrics_text = [&] {
    MetricsSnapshot m = metrics.snapshot();
    const SessionManagerSummary sum = manager.summary();
    m.dropped_queue_full = sum.dropped_queue_full;
    m.dropped_bad_id = sum.dropped_bad_id;
    m.dropped_no_session = sum.dropped_no_session;
    if (ownership) {
      m.sharded = true;
      m.handovers_out = sum.handovers_out;
      m.handovers_in = sum.handovers_in;
      m.handover_failures = sum.handover_failures;
      m.forwarded = sum.forwarded;
      m.dropped_duplicate = sum.dropped_duplicate;
      m.resumed = sum.resumed;
      m.regions_served = ownership->owned();
    }
    if (cfg.transport.batch) {
      const ServerEndpoint::BatchStats b = transport->batch_stats();
      m.batch = true;
      m.attitude_batches = b.batches_in;
      m.attitude_batch_samples = b.batch_samples_in;
      m.estimate_batches = b.batches_out;
      m.estimate_batch_answers = b.batch_samples_out;
      m.batches_malformed = b.batches_malformed;
      m.batch_write_failures = b.batch_write_failures;
    }
    m.sessions_restored = sum.sessions_restored;
    m.estimates_released = sum.estimates_released;
    if (checkpointer) {
      const CheckpointStats cs = checkpointer->stats();
      m.checkpoints = cs.transactions;
      m.checkpoint_failures = cs.failures;
      m.checkpoint_sessions = cs.sessions_written;
      m.checkpoint_last_s = cs.last_write_s;
    }
    for (const SessionInfo& i : manager.sessions())
      if (i.status < m.sessions_by_status.size()) m.sessions_by_status[i.status]++;
    if (const auto p = read_proc()) {
      m.process_cpu_seconds = p->cpu_s;
      m.process_resident_bytes = p->rss_kb * 1024.0;
    }
    m.uptime_s = uptime();
    std::string text = format_prometheus(m);
    if (failover) {
      std::size_t live = 0;
      for (const HaPeer& p : failover->peers(std::chrono::steady_clock::now()))
        live += p.age_s <= cfg.ha.takeover_after_s ? 1 : 0;
      text += format_ha_prometheus(gate->active(), failover->takeovers(), failover->stand_downs(),
                                   gate->replayed(), live);
    }
    return text;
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
    i.ha_enabled = cfg.ha.enabled;
    i.ha_active = is_active();
    if (failover) {
      i.ha_role = std::string(to_string(cfg.ha.role));
      i.ha_priority = cfg.ha.effective_priority();
      i.ha_takeovers = failover->takeovers();
    }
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
      ha_running = false;
      if (ha_thread.joinable()) ha_thread.join();
      transport->stop();
      return 3;
    }
    spdlog::info("operator endpoint http://{}:{}/", cfg.http.address, http->port());
  }
  spdlog::info("terraloc-server up: dds {} domain {}{}, {} workers, inactivity timeout {} s, at most {} sessions{}",
               to_string(cfg.transport.vendor), cfg.transport.domain,
               cfg.transport.security.enabled() ? " secured (" + cfg.transport.security.identity_certificate + ")"
                                                : std::string(" unsecured"),
               cfg.sessions.workers, cfg.sessions.inactivity_timeout_s, manager.max_sessions(),
               cfg.sessions.max_sessions == 0 ? " (sized from memory)" : "");
  // systemd (Type=notify): ready once the map is loaded, DDS is up and the
  // operator endpoint listens; a no-op when not started by systemd.
  sd_notify(0, "READY=1\nSTATUS=tracking, 0 sessions");
  std::uint64_t watchdog_us = 0;
  const bool watchdog = sd_watchdog_enabled(0, &watchdog_us) > 0;
  double next_watchdog = 0.0;

  // Session status topic: every second, write the sessions whose status or
  // segment changed (and open = false for closed ones); all of them every 5 s.
  // Per session only what the change test compares is kept (a whole
  // SessionStatusMsg per session, twice while comparing, cost ~0.6 kB each).
  struct StatusSeen {
    std::uint8_t status = 0;
    std::uint32_t segment = 0;
    double estimate_rate_hz = 0.0;
    std::uint64_t rejected = 0, gaps_reinitialized = 0;
    std::uint64_t round = 0;  ///< last publish_status round that saw the session
    bool operator==(const StatusSeen& o) const {
      return status == o.status && segment == o.segment && estimate_rate_hz == o.estimate_rate_hz &&
             rejected == o.rejected && gaps_reinitialized == o.gaps_reinitialized;
    }
  };
  std::unordered_map<std::string, StatusSeen> last_status;
  std::uint64_t status_round = 0;
  auto publish_status = [&](bool all) {
    if (!is_active()) {  // muted: the active server publishes; all of ours after a takeover
      last_status.clear();
      return;
    }
    ++status_round;
    const std::string server_id = cfg.server_id.substr(0, kMaxServerIdLength);
    SessionStatusMsg m;
    for (const SessionInfo& i : manager.sessions()) {
      const StatusSeen seen{i.status, i.segment, i.estimate_rate_hz, i.counters.rejected_total(),
                            i.counters.gaps_reinitialized, status_round};
      auto [it, added] = last_status.try_emplace(i.vehicle_id, seen);
      const bool changed = added || !(it->second == seen);
      it->second = seen;
      if (!all && !changed) continue;
      m.vehicle_id = i.vehicle_id;
      m.server_id = server_id;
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
      m.rejected = seen.rejected;
      m.last_sample_t_s = i.last_sample_t_s;
      m.estimate_latency_s = i.last_latency_s;
      m.estimate_rate_hz = i.estimate_rate_hz;
      m.last_reject_reason = i.last_reject_reason;
      m.rejected_by_reason.assign(i.counters.rejected.begin(), i.counters.rejected.end());
      m.gaps_bridged = i.counters.gaps_bridged;
      m.gaps_reinitialized = i.counters.gaps_reinitialized;
      if (!transport->publish(m)) metrics.count_write_failure();
    }
    // Sessions gone since the last round: open = false (the counters are not repeated).
    for (auto it = last_status.begin(); it != last_status.end();) {
      if (it->second.round == status_round) {
        ++it;
        continue;
      }
      SessionStatusMsg closed;
      closed.vehicle_id = it->first;
      closed.server_id = server_id;
      closed.open = false;
      closed.status = it->second.status;
      closed.segment = it->second.segment;
      if (!transport->publish(closed)) metrics.count_write_failure();
      it = last_status.erase(it);
    }
  };
  // Sharded: heartbeat and takeover checks every 250 ms, every session's
  // status every second (a takeover resumes from it).
  const timespec tick = ownership ? timespec{0, 250000000} : timespec{1, 0};
  const double full_period = ownership ? 1.0 : 5.0;
  double next_log = cfg.status_interval_s > 0 ? cfg.status_interval_s : 1e300;
  double next_full = full_period, next_status = 1.0;
  std::uint64_t beat = 0;
  std::size_t churn_at_trim = 0, churn_last_tick = 0;
  double next_forced_trim = 0.0;
  if (ownership && !transport->publish(ownership->heartbeat(beat++))) metrics.count_write_failure();
  for (;;) {
    const int sig = sigtimedwait(&signals, nullptr, &tick);
    if (sig == SIGINT || sig == SIGTERM) {
      spdlog::info("signal {}: draining", sig);
      break;
    }
    const double t = uptime();
    if (status_all_now.exchange(false)) next_full = t;
    if (ownership) {
      const std::vector<std::uint32_t> adopted = ownership->take_over(std::chrono::steady_clock::now());
      if (!adopted.empty()) {
        if (transport->add_regions(adopted, &why))
          spdlog::warn("takeover: no live server serves region(s) [{}]; serving them now", fmt::join(adopted, ","));
        else
          spdlog::error("takeover of region(s) [{}] failed: {}", fmt::join(adopted, ","), why);
      }
      if (!transport->publish(ownership->heartbeat(beat++))) metrics.count_write_failure();
    }
    if (t < next_status) continue;
    next_status = t + 1.0;
    // After a burst of opens, ends and releases (>= 1000 since the last trim,
    // none in the last second; at most once a minute while they go on) the
    // freed blocks between live ones go back to the system: glibc keeps those
    // pages until trimmed (measured: docs/PERFORMANCE.md, "Memory per idle session").
    {
      const SessionManagerSummary sum = manager.summary();
      const std::size_t churn = sum.sessions_opened + sum.sessions_closed + sum.sessions_timed_out +
                                sum.opens_refused + sum.estimates_released;
      if (churn >= churn_at_trim + 1000 && (churn == churn_last_tick || t >= next_forced_trim)) {
        const auto t0 = std::chrono::steady_clock::now();
        malloc_trim(0);
        spdlog::info("returned freed memory to the system after {} session changes (malloc_trim, {:.1f} ms)",
                     churn - churn_at_trim,
                     std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
        churn_at_trim = churn;
        next_forced_trim = t + 60.0;
      }
      churn_last_tick = churn;
    }
    publish_status(t >= next_full);
    if (t >= next_full) next_full = t + full_period;
    if (t >= next_log) {
      spdlog::info("status: {}", manager.summary().BriefReport());
      next_log = t + cfg.status_interval_s;
    }
    if (watchdog && t >= next_watchdog) {
      // The main loop ticks at least once a second; systemd restarts the service when
      // it stops ticking for WatchdogSec.
      sd_notifyf(0, "WATCHDOG=1\nSTATUS=tracking, %zu sessions", manager.summary().active_sessions);
      next_watchdog = t + static_cast<double>(watchdog_us) * 0.5e-6;
    }
  }
  sd_notify(0, "STOPPING=1");
  accepting = false;
  ready = false;
  if (http) http->stop();
  manager.drain_and_stop();
  if (failover) {
    // Graceful stop: tell the group, so a standby takes over without waiting.
    ha_running = false;
    ha_thread.join();
    HeartbeatMsg last = failover->next_heartbeat(0);
    last.active = false;
    last.stopping = true;
    transport->publish(last);
    std::this_thread::sleep_for(std::chrono::milliseconds(200));  // let it reach the group
  }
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
  app.add_option("--domain", a.domain, "DDS domain id (default 0)")->check(CLI::Range(0, 232));
  app.add_option("--security-dir", a.security_dir,
                 "DDS Security: directory written by scripts/security-init (default: unsecured)");
  app.add_option("--identity", a.identity, "DDS Security: identity in --security-dir")->capture_default_str();
  app.add_option("--config", a.config, "Configuration file, YAML (.yaml/.yml) or JSON (keys: docs/SERVICE.md)");
  app.add_option("--workers", a.workers, "Tracker worker threads (default 2)")->check(CLI::Range(1, 256));
  app.add_option("--inactivity-timeout", a.inactivity_timeout_s,
                 "Close sessions silent this long [s] (0: never)")
      ->check(kFinite)
      ->check(CLI::Range(0.0, 1e9));
  app.add_option("--log-level", a.log_level, "trace|debug|info|warn|error|critical|off")
      ->capture_default_str()
      ->transform(CLI::IsMember({"trace", "debug", "info", "warn", "error", "critical", "off"}, CLI::ignore_case));
  app.add_option("--http-port", a.http_port, "Operator HTTP port on loopback (default 8642; 0: any free)")
      ->check(CLI::Range(0, 65535));
  app.add_option("--http-address", a.http_address, "Operator HTTP bind address (default 127.0.0.1)");
  app.add_flag("--no-http", a.no_http, "Disable the operator HTTP endpoint");
  app.add_flag("--batch", a.batch,
               "Also accept fleet batches (dds.batch: AttitudeBatch in, EstimateBatch out; docs/SERVICE.md)");
  app.add_option("--ha-role", a.ha_role,
                 "Join a hot-standby group as primary|standby (enables ha; other keys: docs/SERVICE.md)");
  app.add_option("--server-id", a.server_id, "Server id in the API, status and heartbeats (default <hostname>-<pid>)");
  app.add_option("--regions", a.regions, "Shard: split the map into this many regions (0: unsharded; docs/OPERATIONS.md)")
      ->check(CLI::Range(0, 64));
  app.add_option("--own", a.own, "Shard: regions this server serves from the start (e.g. --own 0 1)");
  app.add_option("--backup", a.backup, "Shard: regions this server adopts when no live server serves them");
  app.add_option("--state-db", a.state_db,
                 "State database (SQLite): sessions are checkpointed to it and resumed from it at start");
  app.add_option("--checkpoint-interval", a.checkpoint_interval_s,
                 "Seconds between checkpoints of changed sessions (default 1)")
      ->check(kFinite)
      ->check(CLI::Range(0.05, 3600.0));
  app.add_flag("--state-move-aside", a.state_move_aside,
               "If the state database is corrupt or not ours, rename it to <file>.bad-<time> and start fresh");
  app.add_flag("--print-config", a.print_config, "Print a configuration file with every default and exit");
  app.add_flag("--check-config", a.check_config,
               "Validate the configuration and load the map, print a summary and exit (0: ok, 2: error)");
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    const int rc = app.exit(e);  // prints the help, the version or the error
    return rc == 0 ? 0 : 2;      // a bad flag exits like a bad configuration
  }
  if (a.print_config) {
    std::puts(default_config_json().c_str());
    return 0;
  }
  spdlog::set_level(spdlog::level::from_str(a.log_level));
  spdlog::set_formatter(std::make_unique<OneLineFormatter>());  // no record spans lines
  try {
    return run(a, signals);
  } catch (const std::exception& e) {
    spdlog::critical("{}", e.what());
    return 1;
  }
}
