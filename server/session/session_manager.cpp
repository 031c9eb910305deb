// Implementation of the sharded session manager.
#include "session/session_manager.hpp"

#include <algorithm>
#include <cmath>
#include <functional>
#include <sstream>

namespace terraloc::service {
namespace {

void add(SessionCounters& into, const SessionCounters& c) {
  into.samples += c.samples;
  into.accepted += c.accepted;
  into.gated += c.gated;
  for (std::size_t i = 0; i < into.rejected.size(); ++i) into.rejected[i] += c.rejected[i];
}

EstimateMsg event(const std::string& id, EstimateKind kind) {
  EstimateMsg e;
  e.vehicle_id = id;
  e.kind = kind;
  return e;
}

}  // namespace

bool SessionManagerOptions::IsValid(std::string* why) const {
  auto fail = [&](const char* m) {
    if (why) *why = m;
    return false;
  };
  if (workers < 1 || workers > 256) return fail("workers must be in [1, 256]");
  if (queue_capacity < 1) return fail("queue_capacity must be >= 1");
  if (!std::isfinite(inactivity_timeout_s)) return fail("inactivity_timeout_s must be finite");
  if (!(checkpoint_interval_s > 0) || !std::isfinite(checkpoint_interval_s))
    return fail("checkpoint_interval_s must be finite and > 0");
  return defaults.IsValid(why);
}

std::string SessionManagerSummary::BriefReport() const {
  std::ostringstream os;
  os << "sessions opened " << sessions_opened << ", restored " << sessions_restored << ", closed "
     << sessions_closed << ", timed out "
     << sessions_timed_out << ", refused " << opens_refused << ", active " << active_sessions << "; answers "
     << answers << " (accepted " << samples.accepted << ", gated " << samples.gated << ", rejected "
     << samples.rejected_total() << "); dropped: bad id " << dropped_bad_id << ", no session "
     << dropped_no_session << ", queue full " << dropped_queue_full;
  return os.str();
}

SessionManager::SessionManager(const AttitudeMap& map, const SensorCatalog& catalog,
                               SessionManagerOptions opts, EstimateSink sink, ServerMetrics* metrics)
    : map_(&map), catalog_(&catalog), o_(std::move(opts)), sink_(std::move(sink)), metrics_(metrics) {
  const std::size_t n = o_.workers < 1 ? 1 : o_.workers;
  for (std::size_t i = 0; i < n; ++i) shards_.push_back(std::make_unique<Shard>(o_.queue_capacity));
  for (auto& s : shards_) s->worker = std::thread([this, sh = s.get()] { run_shard(*sh); });
}

SessionManager::~SessionManager() { drain_and_stop(); }

std::size_t SessionManager::shard_of(const std::string& vehicle_id) const {
  return std::hash<std::string>{}(vehicle_id) % shards_.size();
}

bool SessionManager::enqueue(const std::string& id, Item item) {
  if (id.empty() || id.size() > kMaxVehicleIdLength) {
    dropped_bad_id_++;
    return false;
  }
  if (stopped_) return false;
  if (!shards_[shard_of(id)]->queue.push(std::move(item), o_.enqueue_timeout)) {
    dropped_queue_full_++;
    return false;
  }
  return true;
}

bool SessionManager::submit(SampleMsg m) {
  const std::string id = m.vehicle_id;
  return enqueue(id, Item(std::move(m)));
}

bool SessionManager::submit(ControlMsg m) {
  const std::string id = m.vehicle_id;
  return enqueue(id, Item(std::move(m)));
}

bool SessionManager::submit(CommandMsg m) {
  const std::string id = m.vehicle_id;
  if (id.empty() || id.size() > kMaxVehicleIdLength) {
    if (ack_sink_) ack_sink_(CommandAck{m.request_id, id, false, "vehicle id empty or too long"});
    return false;
  }
  return enqueue(id, Item(std::move(m)));
}

void SessionManager::set_checkpoint_sink(CheckpointSink sink) {
  checkpoint_sink_ = std::move(sink);
  checkpointing_.store(static_cast<bool>(checkpoint_sink_), std::memory_order_release);
}

bool SessionManager::adopt(std::unique_ptr<VehicleSession> session) {
  if (!session) return false;
  const std::string id = session->vehicle_id();
  return enqueue(id, Item(Adopted{std::move(session)}));
}

std::vector<SessionInfo> SessionManager::sessions() const {
  std::vector<SessionInfo> all;
  for (const auto& s : shards_) {
    std::lock_guard lock(s->snap_mu);
    all.insert(all.end(), s->snap.begin(), s->snap.end());
  }
  std::sort(all.begin(), all.end(),
            [](const SessionInfo& a, const SessionInfo& b) { return a.vehicle_id < b.vehicle_id; });
  return all;
}

std::optional<SessionInfo> SessionManager::session(const std::string& vehicle_id) const {
  if (vehicle_id.empty() || vehicle_id.size() > kMaxVehicleIdLength) return std::nullopt;
  const Shard& s = *shards_[shard_of(vehicle_id)];
  std::lock_guard lock(s.snap_mu);
  for (const SessionInfo& i : s.snap)
    if (i.vehicle_id == vehicle_id) return i;
  return std::nullopt;
}

void SessionManager::refresh_snapshot(Shard& s) {
  std::vector<SessionInfo> snap;
  snap.reserve(s.sessions.size());
  const auto now = Clock::now();
  for (const auto& [id, sess] : s.sessions) snap.push_back(sess->info(now));
  std::lock_guard lock(s.snap_mu);
  s.snap.swap(snap);
}

void SessionManager::handle(Shard& s, CommandMsg& m) {
  CommandAck ack{m.request_id, m.vehicle_id, false, {}};
  auto it = s.sessions.find(m.vehicle_id);
  if (it == s.sessions.end()) {
    ack.error = "unknown vehicle '" + m.vehicle_id + "'";
  } else {
    switch (m.kind) {
      case CommandKind::kReset: {
        auto r = it->second->reset_known(m.hint);
        ack.ok = r.ok();
        if (!r) ack.error = r.error();
        break;
      }
      case CommandKind::kReinitialize:
        it->second->reinitialize(m.seed);
        ack.ok = true;
        break;
      case CommandKind::kClose:
        close_session(s, m.vehicle_id, EstimateKind::kClosed);
        ack.ok = true;
        break;
      case CommandKind::kSetEstimateRate: {
        auto r = it->second->set_estimate_rate(m.rate_hz);
        ack.ok = r.ok();
        if (!r) ack.error = r.error();
        break;
      }
      default:
        ack.error = "unknown command kind";
    }
  }
  if (ack.ok && m.kind != CommandKind::kClose) mark_dirty(s, m.vehicle_id);
  refresh_snapshot(s);
  if (ack_sink_) ack_sink_(ack);
}

void SessionManager::handle(Shard& s, Adopted& m) {
  const std::string id = m.session->vehicle_id();
  s.sessions[id] = std::move(m.session);
  std::lock_guard lock(s.stats_mu);
  s.stats.sessions_restored++;
  s.stats.active_sessions = s.sessions.size();
}

void SessionManager::checkpoint(Shard& s) {
  if (s.dirty.empty() && s.ended.empty()) return;
  CheckpointBatch b;
  b.changed.reserve(s.dirty.size());
  for (const std::string& id : s.dirty) {
    auto it = s.sessions.find(id);
    if (it != s.sessions.end()) b.changed.push_back(it->second->snapshot());
  }
  b.ended.swap(s.ended);
  s.dirty.clear();
  checkpoint_sink_(std::move(b));
}

void SessionManager::drain_and_stop() {
  if (stopped_.exchange(true)) return;
  for (auto& s : shards_) s->queue.close();
  for (auto& s : shards_)
    if (s->worker.joinable()) s->worker.join();
}

void SessionManager::run_shard(Shard& s) {
  std::vector<Item> batch;
  auto next_expiry = Clock::now();
  auto next_snapshot = Clock::now();
  const auto checkpoint_period = std::chrono::duration_cast<Clock::duration>(
      std::chrono::duration<double>(o_.checkpoint_interval_s));
  auto next_checkpoint = Clock::now() + checkpoint_period;
  while (s.queue.pop_all(batch, std::chrono::milliseconds(100))) {
    bool control = false;
    for (Item& it : batch) {
      control = control || !std::holds_alternative<SampleMsg>(it);
      std::visit([&](auto& m) { handle(s, m); }, it);
    }
    const auto now = Clock::now();
    if (now >= next_expiry) {
      expire_idle(s, now);
      next_expiry = now + std::chrono::milliseconds(100);
    }
    if (control || now >= next_snapshot) {
      refresh_snapshot(s);
      next_snapshot = now + std::chrono::milliseconds(250);
    }
    if (now >= next_checkpoint && checkpointing_.load(std::memory_order_acquire)) {
      checkpoint(s);
      next_checkpoint = now + checkpoint_period;
    }
  }
  // Stopping: the sessions stay saved (a restart resumes them), with their latest state.
  if (checkpointing_.load(std::memory_order_acquire)) checkpoint(s);
  {
    std::lock_guard lock(s.snap_mu);
    s.snap.clear();
  }
  std::lock_guard lock(s.stats_mu);
  for (const auto& [id, sess] : s.sessions) add(s.stats.samples, sess->counters());
  s.stats.active_sessions = 0;
  s.sessions.clear();
}

void SessionManager::handle(Shard& s, SampleMsg& m) {
  auto it = s.sessions.find(m.vehicle_id);
  if (it == s.sessions.end()) {
    if (!o_.open_on_first_sample) {
      std::lock_guard lock(s.stats_mu);
      s.stats.dropped_no_session++;
      return;
    }
    ControlMsg open = implicit_open(m, o_.defaults);
    handle(s, open);
    it = s.sessions.find(m.vehicle_id);
    if (it == s.sessions.end()) return;
  }
  const auto t0 = Clock::now();
  VehicleSession& sess = *it->second;
  const auto rejected_before = sess.counters().rejected;
  const EstimateMsg answer = sess.on_sample(m, t0);
  mark_dirty(s, m.vehicle_id);
  if (sess.should_publish(m.t_s)) sink_(answer);
  const double latency = std::chrono::duration<double>(Clock::now() - t0).count();
  sess.set_last_latency(latency);
  if (metrics_ != nullptr) {
    metrics_->observe_latency(latency);
    if (answer.verdict == static_cast<std::uint8_t>(SampleVerdict::kAccepted))
      metrics_->count_sample(MetricVerdict::kAccepted);
    else if (answer.verdict == static_cast<std::uint8_t>(SampleVerdict::kGated))
      metrics_->count_sample(MetricVerdict::kGated);
    else
      metrics_->count_sample(MetricVerdict::kRejected);
    const auto& after = sess.counters().rejected;
    for (std::size_t r = 0; r < after.size(); ++r)
      if (after[r] != rejected_before[r]) metrics_->count_rejected(static_cast<RejectReason>(r));
  }
  std::lock_guard lock(s.stats_mu);
  s.stats.answers++;
}

void SessionManager::handle(Shard& s, ControlMsg& m) {
  if (m.kind == ControlKind::kClose) {
    close_session(s, m.vehicle_id, EstimateKind::kClosed);
    return;
  }
  auto sess = VehicleSession::open(*map_, *catalog_, o_.defaults, m);
  if (!sess) {
    sink_(event(m.vehicle_id, EstimateKind::kRefused));
    std::lock_guard lock(s.stats_mu);
    s.stats.opens_refused++;
    return;
  }
  // Re-opening an open vehicle restarts its session.
  auto old = s.sessions.find(m.vehicle_id);
  if (old != s.sessions.end()) {
    std::lock_guard lock(s.stats_mu);
    add(s.stats.samples, old->second->counters());
    s.stats.sessions_closed++;
  }
  s.sessions[m.vehicle_id] = std::move(sess).value();
  mark_dirty(s, m.vehicle_id);
  sink_(event(m.vehicle_id, EstimateKind::kOpened));
  std::lock_guard lock(s.stats_mu);
  s.stats.sessions_opened++;
  s.stats.active_sessions = s.sessions.size();
}

void SessionManager::close_session(Shard& s, const std::string& id, EstimateKind why) {
  auto it = s.sessions.find(id);
  if (it == s.sessions.end()) return;
  {
    std::lock_guard lock(s.stats_mu);
    add(s.stats.samples, it->second->counters());
    if (why == EstimateKind::kTimedOut)
      s.stats.sessions_timed_out++;
    else
      s.stats.sessions_closed++;
  }
  s.sessions.erase(it);
  if (checkpointing_.load(std::memory_order_relaxed)) {
    s.dirty.erase(id);
    s.ended.push_back(id);
  }
  {
    std::lock_guard lock(s.stats_mu);
    s.stats.active_sessions = s.sessions.size();
  }
  sink_(event(id, why));
}

void SessionManager::expire_idle(Shard& s, Clock::time_point now) {
  if (o_.inactivity_timeout_s <= 0) return;
  const auto limit =
      std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(o_.inactivity_timeout_s));
  std::vector<std::string> idle;
  for (const auto& [id, sess] : s.sessions)
    if (now - sess->last_activity() > limit) idle.push_back(id);
  for (const auto& id : idle) close_session(s, id, EstimateKind::kTimedOut);
}

SessionManagerSummary SessionManager::summary() const {
  SessionManagerSummary total;
  for (const auto& s : shards_) {
    std::lock_guard lock(s->stats_mu);
    const SessionManagerSummary& x = s->stats;
    total.sessions_opened += x.sessions_opened;
    total.sessions_closed += x.sessions_closed;
    total.sessions_timed_out += x.sessions_timed_out;
    total.opens_refused += x.opens_refused;
    total.sessions_restored += x.sessions_restored;
    total.active_sessions += x.active_sessions;
    total.answers += x.answers;
    total.dropped_no_session += x.dropped_no_session;
    add(total.samples, x.samples);
  }
  total.dropped_bad_id = dropped_bad_id_;
  total.dropped_queue_full = dropped_queue_full_;
  return total;
}

}  // namespace terraloc::service
