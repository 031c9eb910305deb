// ServerApp: the start order, the transport wiring, the main loop and the
// drain. The parts it composes (status publisher, peer status cache, trim
// policy, ops sources, state recovery) live in their own files.
#include "app/server_app.hpp"

#include <fmt/format.h>
#include <spdlog/spdlog.h>
#include <systemd/sd-daemon.h>

#include <cstdio>
#include <ctime>
#include <utility>
#include <vector>

#include "app/peer_status_cache.hpp"
#include "app/state_recovery.hpp"
#include "app/status_publisher.hpp"
#include "coord/etcd_client.hpp"
#include "coord/region_coordinator.hpp"
#include "wire/endpoints.hpp"
#include "ha/hot_standby.hpp"
#include "map/map_store.hpp"
#include "ops/ops_http.hpp"
#include "ops/ops_json.hpp"
#include "session/log_text.hpp"
#include "session/region_ownership.hpp"
#include "session/session_manager.hpp"
#include "state/checkpointer.hpp"
#include "state/state_store.hpp"

namespace terraloc::service {

using SteadyClock = std::chrono::steady_clock;

ServerApp::ServerApp(ServerConfig cfg) : cfg_(std::move(cfg)) {}

ServerApp::~ServerApp() {
  if (coordinator_) coordinator_->stop(false);
  ha_running_ = false;
  if (ha_thread_.joinable()) ha_thread_.join();
}

double ServerApp::uptime() const {
  return std::chrono::duration<double>(SteadyClock::now() - started_).count();
}

bool ServerApp::is_active() const { return !gate_ || gate_->active(); }

int ServerApp::load_map() {
  auto map = open_map(cfg_.map);
  if (!map) {
    spdlog::critical("cannot load the map: {}", map.error());  // the error names the file
    return kExitBadConfig;
  }
  map_.emplace(std::move(map).value());
  spdlog::info("map {}: {} segments, {:.1f} km", cfg_.map, map_->segment_count(),
               map_->total_length_m() / 1000.0);
  if (!cfg_.shard.sharded()) return kExitOk;
  auto r = MapRegions::split(*map_, cfg_.shard.regions);
  if (!r) {
    spdlog::critical("shard: {}", r.error());
    return kExitBadConfig;
  }
  regions_ = std::move(r).value();
  cfg_.transport.regions = cfg_.shard.regions;
  // The own regions' partitions are subscribed only after the claim (claim_regions).
  cfg_.transport.subscribe_regions.clear();
  std::size_t own_segments = 0;
  for (std::uint32_t x : cfg_.shard.own) own_segments += regions_->segments_in(x);
  spdlog::info("sharded: {} regions, own [{}] (segments {}), backup for [{}], registry {} (lease {} s)",
               cfg_.shard.regions, fmt::join(cfg_.shard.own, ","), own_segments,
               fmt::join(cfg_.shard.backup, ","), cfg_.shard.coordinator, cfg_.shard.lease_ttl_s);
  return kExitOk;
}

int ServerApp::check_config(const std::string& config_file) {
  if (const int rc = load_map(); rc != kExitOk) return rc;
  auto state = check_state_store(cfg_.state);
  if (!state) {
    spdlog::critical("{}", state.error());
    return kExitBadConfig;
  }
  std::printf("configuration ok: %s; map %s (%zu segments, %.1f km); dds %s domain %u; http %s; state %s\n",
              config_file.empty() ? "defaults" : config_file.c_str(), cfg_.map.c_str(), map_->segment_count(),
              map_->total_length_m() / 1000.0, std::string(to_string(cfg_.transport.vendor)).c_str(),
              static_cast<unsigned>(cfg_.transport.domain),
              cfg_.http.enabled ? (cfg_.http.address + ":" + std::to_string(cfg_.http.port)).c_str() : "off",
              state->c_str());
  return kExitOk;
}

int ServerApp::open_state() {
  // Opened before anything listens, so a bad file stops the start.
  auto st = open_state_store(cfg_.state);
  if (!st) {
    spdlog::critical("{}", st.error());
    return kExitBadConfig;
  }
  store_ = std::move(st).value();
  if (store_) checkpointer_ = std::make_unique<Checkpointer>(*store_);
  return kExitOk;
}

bool ServerApp::fenced(const EstimateMsg& e) {
  if (!ownership_) return false;
  // Sharded: an answer only for a region held, an event only while the lease is.
  const bool ok = e.kind == EstimateKind::kAnswer && e.region != kNoRegionId ? ownership_->owns(e.region)
                                                                                 : ownership_->serving();
  if (!ok) metrics_.count_fenced();
  return !ok;
}

bool ServerApp::write_estimate(const EstimateMsg& e) {
  if (fenced(e)) return false;
  if (transport_->publish(e)) {
    metrics_.count_published();
    return true;
  }
  publish_failures_++;
  metrics_.count_write_failure();
  return false;
}

void ServerApp::build_sessions() {
  // Hot standby: every estimate passes the gate, muted until this server is
  // the active one of its group (docs/RELIABILITY.md). Without ha: always open.
  if (cfg_.ha.enabled) {
    failover_ = std::make_unique<FailoverController>(cfg_.ha, cfg_.server_id, started_);
    gate_ = std::make_unique<EstimateGate>(
        cfg_.ha.replay_depth, [this](const EstimateMsg& e) { return write_estimate(e); },
        cfg_.ha.replay_margin,
        std::chrono::duration_cast<std::chrono::steady_clock::duration>(
            std::chrono::duration<double>(cfg_.ha.replay_window_s)));
  }
  manager_ = std::make_unique<SessionManager>(
      *map_, SensorCatalog::builtin(), cfg_.sessions,
      [this](const EstimateMsg& e) {
        if (gate_)
          gate_->submit(e);
        else
          write_estimate(e);
        if (e.kind != EstimateKind::kAnswer && e.kind != EstimateKind::kRefused)  // refusals: notice sink
          spdlog::info("vehicle {}: session {}", printable(e.vehicle_id),
                       e.kind == EstimateKind::kOpened   ? "opened"
                       : e.kind == EstimateKind::kClosed ? "closed"
                       : e.kind == EstimateKind::kTimedOut
                           ? "timed out"
                           : "handed over to region " + std::to_string(e.region));
      },
      &metrics_);
  manager_->set_notice_sink([](const std::string& line) { spdlog::warn("{}", line); });
  // Idle and ended sessions: the estimate writer frees its per-vehicle state
  // (Cyclone; Fast DDS frees nothing by an unregister, ServerEndpoint::release).
  // A muted standby has written nothing for them (asked again later).
  if (cfg_.transport.vendor == DdsVendor::kCyclone)
    manager_->set_release_sink(
        [this](const std::string& id) { return is_active() && transport_->release(id); });
  manager_->set_ack_sink([this](const CommandAck& ack) {
    if (!is_active() || (ownership_ && !ownership_->serving())) return;  // applied here too (same state), acknowledged by the active server
    CommandAck out = ack;
    if (out.error.size() > kMaxErrorLength) out.error.resize(kMaxErrorLength);
    if (!transport_->publish(out)) metrics_.count_write_failure();
    spdlog::info("command {} for {}: {}", ack.request_id, printable(ack.vehicle_id),
                 ack.ok ? std::string("ok") : printable(ack.error));
  });
  manager_->set_batch_done([this] { transport_->flush(); });
  status_ = std::make_unique<SessionStatusPublisher>(cfg_.server_id, [this](const SessionStatusMsg& m) {
    if (transport_->publish(m)) return true;
    metrics_.count_write_failure();
    return false;
  });
  if (!regions_) return;
  // Sharding: ownership from the region registry, hand-overs, forwarding, takeover hints.
  ownership_ = std::make_unique<RegionOwnership>(cfg_.server_id);
  peers_ = std::make_unique<PeerStatusCache>(cfg_.server_id);
  ShardContext ctx;
  ctx.regions = &*regions_;
  ctx.ownership = ownership_.get();
  ctx.server_id = cfg_.server_id;
  ctx.hold_s = cfg_.shard.hold_s;
  ctx.handover_sink = [this](const HandOverMsg& h) {
    if (!ownership_->serving()) return false;  // fenced: a stale state must not reach another server
    const bool ok = transport_->publish(h);
    if (!ok) metrics_.count_write_failure();
    return ok;
  };
  ctx.forward_sink = [this](std::uint32_t region, const SampleMsg& m) {
    if (!ownership_->serving()) return;  // fenced
    if (!transport_->publish_to(region, m)) metrics_.count_write_failure();
  };
  ctx.resume_hint = [this](const std::string& id) -> std::optional<ResumeHint> {
    auto r = peers_->resume_hint(id, *map_, SteadyClock::now());
    if (!r) return std::nullopt;
    spdlog::info("vehicle {}: resuming from {}'s last status (segment {}, s {:.1f} m)", printable(id),
                 printable(r->from_server), r->hint.hint.segment, r->reported_s_m);
    return r->hint;
  };
  manager_->enable_sharding(std::move(ctx));
}

bool ServerApp::restore_sessions(const std::function<bool(VehicleSession&)>& keep) {
  auto restored = restore_saved_sessions(
      *store_, *map_, cfg_.sessions.defaults.input, keep,
      [this](std::unique_ptr<VehicleSession> s) { return manager_->adopt(std::move(s)); });
  if (!restored) {
    spdlog::critical("{}", restored.error());
    return false;
  }
  manager_->set_checkpoint_sink([this](CheckpointBatch&& b) { checkpointer_->submit(std::move(b)); });
  return true;
}

void ServerApp::connect_transport() {
  transport_->set_sample_handler([this](std::vector<SampleMsg>& batch) {
    if (!accepting_) return;
    manager_->submit(batch);  // one hand-off per shard per DDS take
  });
  transport_->set_control_handler([this](std::vector<ControlMsg>& batch) {
    if (!accepting_) return;
    for (auto& m : batch) manager_->submit(std::move(m));
  });
  if (cfg_.transport.batch) {
    // A malformed fleet batch: counted (terraloc_batches_malformed_total), logged at
    // most once a second (the handler runs on the one receive thread).
    transport_->set_batch_error_handler(
        [last = SteadyClock::time_point{}, held = std::size_t{0}](const std::string& what) mutable {
          const auto now = SteadyClock::now();
          if (now - last < std::chrono::seconds(1)) {
            held++;
            return;
          }
          spdlog::error("fleet batch: {}{}", what,
                        held ? fmt::format(" ({} more since the last report)", held) : "");
          last = now;
          held = 0;
        });
  }
  transport_->set_command_handler([this](std::vector<CommandMsg>& batch) {
    if (!accepting_) return;
    for (auto& m : batch) manager_->submit(std::move(m));
  });
  if (failover_) {
    transport_->set_heartbeat_handler([this](std::vector<HeartbeatMsg>& batch) {
      const auto now = SteadyClock::now();
      for (const HeartbeatMsg& h : batch) failover_->on_heartbeat(h, now);
    });
    transport_->set_estimate_handler([this](std::vector<EstimateMsg>& batch) { gate_->delivered(batch); });
  }
  if (!ownership_) return;
  transport_->set_handover_handler([this](std::vector<HandOverMsg>& batch) {
    if (!accepting_) return;
    for (auto& m : batch) manager_->submit(std::move(m));
  });
  transport_->set_shard_heartbeat_handler([this](std::vector<ShardHeartbeatMsg>& batch) {
    const auto now = SteadyClock::now();
    std::lock_guard l(heard_mu_);
    for (const ShardHeartbeatMsg& m : batch) {
      if (m.server_id == cfg_.server_id) continue;
      auto [it, fresh] = heard_.try_emplace(m.server_id, PeerHeard{now, now});
      if (!fresh && now - it->second.last > std::chrono::seconds(2)) it->second.first = now;  // silent meanwhile
      it->second.last = now;
    }
  });
  transport_->set_status_handler(
      [this](std::vector<SessionStatusMsg>& batch) { peers_->on_status(batch, SteadyClock::now()); });
}

int ServerApp::claim_regions() {
  // The region registry: a lease, then this server's own regions (and free
  // backup ones) by compare-and-swap; an own region a backup holds is asked
  // back and handed over while serving (RegionCoordinator).
  auto etcd = EtcdClient::create(cfg_.shard.coordinator,
                                 std::chrono::milliseconds(static_cast<int>(cfg_.shard.request_timeout_s * 1000)));
  if (!etcd) {
    spdlog::critical("shard.coordinator: {}", etcd.error());
    return kExitBadConfig;
  }
  coordinator_ = std::make_unique<RegionCoordinator>(
      cfg_.shard, cfg_.server_id, *ownership_, std::move(etcd).value(),
      [this](const std::vector<std::uint32_t>& regions) {
        if (const Status st = transport_->add_regions(regions); !st)
          spdlog::error("cannot subscribe to region(s) [{}]: {}", fmt::join(regions, ","), st.error());
      });
  coordinator_->set_peer_check([this](const std::string& holder) {
    const auto now = SteadyClock::now();
    std::lock_guard l(heard_mu_);
    auto it = heard_.find(holder);
    return it != heard_.end() && now - it->second.last <= std::chrono::seconds(2) &&
           now - it->second.first >= std::chrono::seconds(1);
  });
  if (const Status st = coordinator_->claim(); !st) {
    spdlog::critical("shard: {} (start etcd, or check shard.coordinator / --coordinator)", st.error());
    return kExitNoService;
  }
  const std::vector<std::uint32_t> claimed = ownership_->owned();
  auto region_of_session = [this](const VehicleSession& v) {
    const TrackEstimate e = v.estimate();
    if (e.segment < map_->segment_count()) return regions_->region_of(e.segment);
    const auto& hint = v.open_message().hint;
    if (hint && hint->segment < map_->segment_count()) return regions_->region_of(hint->segment);
    return kNoRegionId;
  };
  // Saved sessions of the regions held now; the others are served elsewhere.
  if (store_ && !restore_sessions([&](VehicleSession& v) {
        const std::uint32_t r = region_of_session(v);
        if (r == kNoRegionId) return true;  // no position yet: stays here
        if (!ownership_->owns(r)) return false;
        v.set_region(r);
        return true;
      }))
    return kExitBadConfig;
  spdlog::info("shard: serving region(s) [{}] (registry {}{})", fmt::join(claimed, ","), cfg_.shard.coordinator,
               cfg_.shard.prefix);
  coordinator_->start();
  return kExitOk;
}

void ServerApp::start_hot_standby() {
  if (!failover_) return;
  // Heartbeat + failover decisions, every ha.heartbeat_interval_s.
  spdlog::info("hot standby: {} (priority {}), heartbeat {} s, takeover after {} s; muted until then",
               to_string(cfg_.ha.role), cfg_.ha.effective_priority(), cfg_.ha.heartbeat_interval_s,
               cfg_.ha.takeover_after_s);
  ha_thread_ = std::thread([this] {
    const auto period = std::chrono::duration_cast<SteadyClock::duration>(
        std::chrono::duration<double>(cfg_.ha.heartbeat_interval_s));
    auto next = SteadyClock::now();
    while (ha_running_) {
      const auto now = SteadyClock::now();
      const HaTransition t = failover_->tick(now);
      if (t == HaTransition::kTakeOver) {
        const std::size_t n = gate_->activate();
        transport_->flush();  // fleet batches: the replayed answers wait in this thread's batches
        status_all_now_ = true;
        spdlog::warn("hot standby: now ACTIVE (takeover {}), {} answers replayed", failover_->takeovers(), n);
      } else if (t == HaTransition::kStandDown) {
        gate_->deactivate();
        spdlog::warn("hot standby: a better-ranked server is active, muted");
      }
      const auto sessions = static_cast<std::uint32_t>(manager_->summary().active_sessions);
      if (!transport_->publish(failover_->next_heartbeat(sessions))) metrics_.count_write_failure();
      next += period;
      if (next < now) next = now + period;
      std::this_thread::sleep_until(next);
    }
  });
}

OpsInputs ServerApp::ops_inputs() {
  OpsInputs in;
  in.ready = [this] { return ready_.load() && (!ownership_ || ownership_->serving()); };
  in.counters = [this] { return metrics_.snapshot(); };
  in.summary = [this] { return manager_->summary(); };
  in.sessions = [this] { return manager_->sessions(); };
  in.session = [this](const std::string& id) { return manager_->session(id); };
  in.uptime_s = [this] { return uptime(); };
  if (ownership_) in.regions_served = [this] { return ownership_->owned(); };
  if (cfg_.transport.batch)
    in.batches = [this] {
      const ServerEndpoint::BatchStats b = transport_->batch_stats();
      return FleetBatchCounters{b.batches_in,        b.batch_samples_in,  b.batches_out,
                                b.batch_samples_out, b.batches_malformed, b.batch_write_failures};
    };
  if (checkpointer_) in.checkpoints = [this] { return checkpointer_->stats(); };
  if (cfg_.transport.route_answers && !cfg_.transport.security.enabled())
    in.routes = [this] {
      const wire::AnswerRouteStats r = transport_->route_stats();
      return AnswerRouteCounters{r.participants, r.routed, r.vehicles, r.swept};
    };
  if (failover_)
    in.ha = [this] {
      HaCounters h;
      h.active = gate_->active();
      h.takeovers = failover_->takeovers();
      h.stand_downs = failover_->stand_downs();
      h.replayed = gate_->replayed();
      for (const HaPeer& p : failover_->peers(SteadyClock::now()))
        h.live_peers += p.age_s <= cfg_.ha.takeover_after_s ? 1 : 0;
      return h;
    };
  return in;
}

int ServerApp::start_http() {
  if (!cfg_.http.enabled) return kExitOk;
  OpsIdentity id;
  id.server_id = cfg_.server_id;
  id.vendor = std::string(to_string(cfg_.transport.vendor));
  id.domain = cfg_.transport.domain;
  id.map = cfg_.map;
  id.map_segments = map_->segment_count();
  id.map_length_m = map_->total_length_m();
  id.ha_enabled = cfg_.ha.enabled;
  if (failover_) {
    id.ha_role = std::string(to_string(cfg_.ha.role));
    id.ha_priority = cfg_.ha.effective_priority();
  }
  id.state_db = cfg_.state.path;
  http_ = std::make_unique<OpsHttpServer>(cfg_.http,
                                          make_ops_sources(ops_inputs(), std::move(id), map_json(*map_)));
  if (const Status st = http_->start(); !st) {
    spdlog::critical("cannot start the HTTP endpoint: {}", st.error());
    ha_running_ = false;
    if (ha_thread_.joinable()) ha_thread_.join();
    transport_->stop();
    return kExitNoService;
  }
  spdlog::info("operator endpoint http://{}:{}/", cfg_.http.address, http_->port());
  return kExitOk;
}

int ServerApp::start() {
  if (const int rc = load_map(); rc != kExitOk) return rc;
  if (const int rc = open_state(); rc != kExitOk) return rc;
  // Owned here, destroyed in reverse order: transport last-created, first-stopped.
  transport_ = make_server_endpoint(cfg_.transport);
  started_ = SteadyClock::now();
  build_sessions();
  // Unsharded: restored before anything listens. Sharded: after the claim.
  if (store_ && !ownership_ && !restore_sessions([](VehicleSession&) { return true; })) return kExitBadConfig;
  connect_transport();
  if (const Status st = transport_->start(); !st) {
    spdlog::critical("cannot start DDS transport: {}", st.error());
    return kExitNoService;
  }
  if (ownership_)
    if (const int rc = claim_regions(); rc != kExitOk) return rc;
  ready_ = true;
  start_hot_standby();
  if (const int rc = start_http(); rc != kExitOk) return rc;
  spdlog::info(
      "terraloc-server up: dds {} domain {}{}, {} workers, inactivity timeout {} s, at most {} sessions{}",
      to_string(cfg_.transport.vendor), cfg_.transport.domain,
      cfg_.transport.security.enabled() ? " secured (" + cfg_.transport.security.identity_certificate + ")"
                                        : std::string(" unsecured"),
      cfg_.sessions.workers, cfg_.sessions.inactivity_timeout_s, manager_->max_sessions(),
      cfg_.sessions.max_sessions == 0 ? " (sized from memory)" : "");
  // systemd (Type=notify): ready once the map is loaded, DDS is up and the
  // operator endpoint listens; a no-op when not started by systemd.
  sd_notify(0, "READY=1\nSTATUS=tracking, 0 sessions");
  watchdog_ = sd_watchdog_enabled(0, &watchdog_us_) > 0;
  return kExitOk;
}

void ServerApp::publish_status(bool all) {
  if (!is_active() || (ownership_ && !ownership_->serving())) {  // muted or fenced: the active holder publishes
    status_->reset();
    return;
  }
  status_->publish(manager_->sessions(), all);  // the sink counts what was not written
}

void ServerApp::tick(double t) {
  // After a burst of opens, ends and releases the freed blocks between live
  // ones go back to the system (MemoryTrimPolicy).
  if (const auto changes = trim_.on_tick(MemoryTrimPolicy::changes_of(manager_->summary()), t))
    return_freed_memory(*changes);
  publish_status(t >= next_full_);
  if (t >= next_full_) next_full_ = t + full_period_;
  if (t >= next_log_) {
    spdlog::info("status: {}", manager_->summary().BriefReport());
    next_log_ = t + cfg_.status_interval_s;
  }
  if (watchdog_ && t >= next_watchdog_) {
    // The main loop ticks at least once a second; systemd restarts the service when
    // it stops ticking for WatchdogSec.
    sd_notifyf(0, "WATCHDOG=1\nSTATUS=tracking, %zu sessions", manager_->summary().active_sessions);
    next_watchdog_ = t + static_cast<double>(watchdog_us_) * 0.5e-6;
  }
}

int ServerApp::run(const sigset_t& signals) {
  // Session status topic: every second the sessions whose status or segment
  // changed (and open = false for closed ones); all of them every 5 s.
  // Sharded: heartbeat and takeover checks every 250 ms, every session's
  // status every second (a takeover resumes from it).
  const timespec tick_period = ownership_ ? timespec{0, 250000000} : timespec{1, 0};
  full_period_ = ownership_ ? 1.0 : 5.0;
  next_log_ = cfg_.status_interval_s > 0 ? cfg_.status_interval_s : 1e300;
  next_full_ = full_period_;
  next_status_ = 1.0;
  if (ownership_ && !transport_->publish(ownership_->heartbeat(beat_++, cfg_.shard.regions)))
    metrics_.count_write_failure();
  while (!stop_requested_) {
    const int sig = sigtimedwait(&signals, nullptr, &tick_period);
    if (sig == SIGINT || sig == SIGTERM) {
      spdlog::info("signal {}: draining", sig);
      break;
    }
    const double t = uptime();
    if (status_all_now_.exchange(false)) next_full_ = t;
    if (ownership_ && !transport_->publish(ownership_->heartbeat(beat_++, cfg_.shard.regions)))
      metrics_.count_write_failure();
    if (t < next_status_) continue;
    next_status_ = t + 1.0;
    tick(t);
  }
  shutdown();
  return kExitOk;
}

void ServerApp::shutdown() {
  sd_notify(0, "STOPPING=1");
  accepting_ = false;
  ready_ = false;
  if (http_) http_->stop();
  manager_->drain_and_stop();
  // Answers stop, then the region keys go: the backups take them on their next poll.
  if (coordinator_) coordinator_->stop(/*release=*/true);
  if (failover_) {
    // Graceful stop: tell the group, so a standby takes over without waiting.
    ha_running_ = false;
    ha_thread_.join();
    HeartbeatMsg last = failover_->next_heartbeat(0);
    last.active = false;
    last.stopping = true;
    transport_->publish(last);
    std::this_thread::sleep_for(std::chrono::milliseconds(200));  // let it reach the group
  }
  if (checkpointer_) {
    checkpointer_->stop();
    const CheckpointStats cs = checkpointer_->stats();
    spdlog::info("state database {}: {} checkpoints, {} failed{}{}; {} sessions saved", store_->path(),
                 cs.transactions, cs.failures, cs.failures ? ", last error: " : "", cs.last_error,
                 store_->row_count());
  }
  transport_->stop();
  spdlog::info("final: {}; publish failures {}", manager_->summary().BriefReport(), publish_failures_.load());
}

}  // namespace terraloc::service
