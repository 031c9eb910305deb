// Implementation of the sharded session manager.
#include "session/session_manager.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <functional>
#include <sstream>
#include <sys/resource.h>
#include <unistd.h>

#include "session/log_text.hpp"

namespace terraloc::service {
namespace {

void add(SessionCounters& into, const SessionCounters& c) {
  into.samples += c.samples;
  into.accepted += c.accepted;
  into.gated += c.gated;
  for (std::size_t i = 0; i < into.rejected.size(); ++i) into.rejected[i] += c.rejected[i];
  into.gaps_bridged += c.gaps_bridged;
  into.gaps_reinitialized += c.gaps_reinitialized;
}

/// Suffix of a rate-limited log line: how many like it were held back.
std::string suppressed(std::size_t held) {
  return held == 0 ? std::string() : "; " + std::to_string(held) + " similar lines suppressed since the last";
}

EstimateMsg event(const std::string& id, EstimateKind kind) {
  EstimateMsg e;
  e.vehicle_id = id;
  e.kind = kind;
  return e;
}

}  // namespace

void SessionManager::notice(const std::string& line) const {
  if (notice_sink_) notice_sink_(printable(line));
}

std::size_t default_max_sessions() {
  double bytes = static_cast<double>(sysconf(_SC_PHYS_PAGES)) * static_cast<double>(sysconf(_SC_PAGESIZE));
  if (std::ifstream cg("/sys/fs/cgroup/memory.max"); cg) {  // cgroup v2: a number or "max"
    double limit = 0;
    if (cg >> limit && limit > 0) bytes = std::min(bytes, limit);
  }
  if (rlimit as{}; getrlimit(RLIMIT_AS, &as) == 0 && as.rlim_cur != RLIM_INFINITY)
    bytes = std::min(bytes, static_cast<double>(as.rlim_cur));
  const double n = 0.5 * bytes / static_cast<double>(kSessionBudgetBytes);
  return static_cast<std::size_t>(std::clamp(std::isfinite(n) ? n : 0.0, 1000.0, 1e6));
}

Status SessionManagerOptions::IsValid() const {
  auto fail = [](const std::string& m) { return Status(Error{m}); };
  if (workers < 1 || workers > 256) return fail("workers must be in [1, 256]");
  if (queue_capacity < 1) return fail("queue_capacity must be >= 1");
  if (!(inactivity_timeout_s >= 0) || !std::isfinite(inactivity_timeout_s))
    return fail("inactivity_timeout_s must be finite and >= 0 (0: never)");
  if (max_sessions > 10'000'000) return fail("max_sessions must be in [0, 10000000] (0: sized from memory)");
  if (!(estimate_release_s >= 0) || !std::isfinite(estimate_release_s))
    return fail("estimate_release_s must be finite and >= 0 (0: never release)");
  if (!(checkpoint_interval_s > 0) || !std::isfinite(checkpoint_interval_s))
    return fail("checkpoint_interval_s must be finite and > 0");
  return defaults.IsValid();
}

std::string SessionManagerSummary::BriefReport() const {
  std::ostringstream os;
  os << "sessions opened " << sessions_opened << ", restored " << sessions_restored << ", closed "
     << sessions_closed << ", timed out "
     << sessions_timed_out << ", refused " << opens_refused << ", active " << active_sessions << "; answers "
     << answers << " (accepted " << samples.accepted << ", gated " << samples.gated << ", rejected "
     << samples.rejected_total() << "); dropped: bad id " << dropped_bad_id << ", no session "
     << dropped_no_session << ", queue full " << dropped_queue_full;
  if (estimates_released > 0) os << "; estimate instances released " << estimates_released;
  if (handovers_out + handovers_in + forwarded + resumed + handover_failures + dropped_duplicate + forfeited > 0)
    os << "; hand-overs out " << handovers_out << ", in " << handovers_in << ", failed " << handover_failures
       << (forfeited ? ", sessions forfeited " + std::to_string(forfeited) : std::string())
       << ", forwarded " << forwarded << ", duplicates dropped " << dropped_duplicate << ", resumed " << resumed;
  return os.str();
}

SessionManager::SessionManager(const AttitudeMap& map, const SensorCatalog& catalog,
                               SessionManagerOptions opts, EstimateSink sink, ServerMetrics* metrics)
    : map_(&map),
      catalog_(&catalog),
      o_(std::move(opts)),
      sink_(std::move(sink)),
      bad_id_log_(1, o_.defaults.input.log_interval_s),
      metrics_(metrics) {
  if (o_.max_sessions == 0) o_.max_sessions = default_max_sessions();
  const std::size_t n = o_.workers < 1 ? 1 : o_.workers;
  for (std::size_t i = 0; i < n; ++i)
    shards_.push_back(std::make_unique<Shard>(o_.queue_capacity, o_.defaults.input.log_interval_s));
  for (auto& s : shards_) s->worker = std::thread([this, sh = s.get()] { run_shard(*sh); });
}

SessionManager::~SessionManager() { drain_and_stop(); }

std::size_t SessionManager::active_total() const {
  std::size_t n = 0;
  for (const auto& s : shards_) {
    std::lock_guard lock(s->stats_mu);
    n += s->stats.active_sessions;
  }
  return n;
}

std::size_t SessionManager::shard_of(const std::string& vehicle_id) const {
  return std::hash<std::string>{}(vehicle_id) % shards_.size();
}

bool SessionManager::valid_id(const std::string& id) {
  const std::optional<std::string> problem = vehicle_id_problem(id);
  if (!problem) return true;
  dropped_bad_id_++;
  std::size_t held = 0;
  bool log = false;
  {
    std::lock_guard lock(bad_id_mu_);
    log = bad_id_log_.allow(0, Clock::now(), &held);
  }
  if (log)
    notice("dropped a message: " + *problem + (id.empty() ? std::string() : " ('" + id.substr(0, 40) + "')") +
           suppressed(held));
  return false;
}

bool SessionManager::enqueue(const std::string& id, Item item) {
  if (!valid_id(id)) return false;
  if (stopped_) return false;
  if (!shards_[shard_of(id)]->queue.push(std::move(item), o_.enqueue_timeout)) {
    dropped_queue_full_++;
    return false;
  }
  return true;
}

bool SessionManager::submit(SampleMsg m) {
  const std::string id = m.vehicle_id;
  m.received = Clock::now();
  return enqueue(id, Item(std::move(m)));
}

std::size_t SessionManager::submit(std::vector<SampleMsg>& batch) {
  if (stopped_) return 0;
  const auto now = Clock::now();
  std::vector<std::vector<Item>> per_shard(shards_.size());
  for (SampleMsg& m : batch) {
    if (!valid_id(m.vehicle_id)) continue;
    m.received = now;
    const std::size_t k = shard_of(m.vehicle_id);
    per_shard[k].emplace_back(std::move(m));
  }
  std::size_t queued = 0;
  for (std::size_t k = 0; k < shards_.size(); ++k) {
    if (per_shard[k].empty()) continue;
    const std::size_t n = shards_[k]->queue.push_all(per_shard[k], o_.enqueue_timeout);
    queued += n;
    dropped_queue_full_ += per_shard[k].size() - n;
  }
  batch.clear();
  return queued;
}

bool SessionManager::submit(ControlMsg m) {
  const std::string id = m.vehicle_id;
  return enqueue(id, Item(std::move(m)));
}

bool SessionManager::submit(CommandMsg m) {
  const std::string id = m.vehicle_id;
  if (const auto problem = vehicle_id_problem(id)) {
    if (metrics_ != nullptr) metrics_->count_command_refused(CommandRefusal::kBadVehicleId);
    if (ack_sink_) ack_sink_(CommandAck{m.request_id, id, false, *problem});
    return false;
  }
  return enqueue(id, Item(std::move(m)));
}

bool SessionManager::submit(HandOverMsg m) {
  const std::string id = m.vehicle_id;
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
  // Rebuilt in place (under the lock) rather than swapped with a new vector:
  // one SessionInfo per session instead of two (memory per idle session).
  const auto now = Clock::now();
  std::lock_guard lock(s.snap_mu);
  s.snap.clear();
  s.snap.reserve(s.sessions.size());
  for (const auto& [id, sess] : s.sessions) s.snap.push_back(sess->info(now));
}

void SessionManager::handle(Shard& s, CommandMsg& m) {
  CommandAck ack{m.request_id, m.vehicle_id, false, {}};
  auto it = s.sessions.find(m.vehicle_id);
  if (it == s.sessions.end() && shard_) return;  // another server's vehicle: its holder answers
  if (it == s.sessions.end()) {
    ack.error = "unknown vehicle '" + m.vehicle_id + "'";
  } else {
    switch (m.kind) {
      case CommandKind::kReset: {
        const Status r = it->second->reset_known(m.hint);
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
        const Status r = it->second->set_estimate_rate(m.rate_hz);
        ack.ok = r.ok();
        if (!r) ack.error = r.error();
        break;
      }
      default:
        ack.error = "unknown command kind";
    }
  }
  if (!ack.ok && metrics_ != nullptr)
    metrics_->count_command_refused(it == s.sessions.end() ? CommandRefusal::kUnknownVehicle
                                                           : CommandRefusal::kInvalidArgument);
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
    // Without the guard's particles: ≈ 28 kB per vehicle and interval would
    // dominate the state database's writes; a restart is approximate anyway
    // (the samples of the outage are gone) and redraws the guard.
    if (it != s.sessions.end()) b.changed.push_back(it->second->snapshot(/*with_guard=*/false));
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
  auto next_release = Clock::now();
  auto next_snapshot = Clock::now();
  auto last_refresh = Clock::now();
  Clock::duration refresh_cost{};
  const auto checkpoint_period = std::chrono::duration_cast<Clock::duration>(
      std::chrono::duration<double>(o_.checkpoint_interval_s));
  auto next_checkpoint = Clock::now() + checkpoint_period;
  bool control = false;  // a control not yet shown in the snapshot
  while (s.queue.pop_all(batch, std::chrono::milliseconds(control ? 5 : 100))) {
    for (Item& it : batch) {
      control = control || !std::holds_alternative<SampleMsg>(it);
      std::visit([&](auto& m) { handle(s, m); }, it);
    }
    if (batch_done_) batch_done_();
    const auto now = Clock::now();
    if (shard_) flush_sharded(s, now);
    if (now >= next_expiry) {
      expire_idle(s, now);
      next_expiry = now + std::chrono::milliseconds(100);
    }
    if (now >= next_release) {  // O(sessions): once a second
      release_idle(s, now);
      next_release = now + std::chrono::seconds(1);
    }
    // The snapshot shows a control (open, close, command) at once while
    // rebuilding it is cheap; it costs O(sessions), and rebuilt after every
    // control batch it made opening N sessions O(N^2) (100,000 opens took
    // minutes), so after a control it waits at least 4x the last rebuild's time
    // (and a control that had to wait is shown as soon as that time is up).
    if (now >= next_snapshot || (control && now - last_refresh >= 4 * refresh_cost)) {
      refresh_snapshot(s);
      last_refresh = Clock::now();
      refresh_cost = last_refresh - now;
      next_snapshot = last_refresh + std::chrono::milliseconds(250);
      control = false;  // else kept: shown by the next batch (or 5 ms wake-up) past the wait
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
  if (shard_) {
    if (auto mv = s.moved.find(m.vehicle_id); mv != s.moved.end()) {
      // Late samples follow the session, unless they came in the partition it
      // went to (a region handed back): its new holder reads them there too.
      // Each seq is forwarded once (last_seq moves on): two servers that both
      // believe the other holds the session cannot pass a sample back and forth.
      const bool late = m.seq > mv->second.last_seq;
      const bool forwarded = late && mv->second.forward && forward(mv->second.to, m);
      if (late) mv->second.last_seq = m.seq;
      std::lock_guard lock(s.stats_mu);
      (forwarded ? s.stats.forwarded : late ? s.stats.dropped_no_session : s.stats.dropped_duplicate)++;
      return;
    }
    if (!s.sessions.count(m.vehicle_id)) {
      if (!taken_here(m)) {
        // A region this server no longer serves (handed back; its partition is still read).
        std::lock_guard lock(s.stats_mu);
        s.stats.dropped_no_session++;
        return;
      }
      Held& h = s.held[m.vehicle_id];
      if (h.samples.empty()) h.since = Clock::now();
      h.samples.push_back(std::move(m));
      return;
    }
    resequence(s, m);
    return;
  }
  auto it = s.sessions.find(m.vehicle_id);
  if (it == s.sessions.end()) {
    if (!o_.open_on_first_sample) {
      std::lock_guard lock(s.stats_mu);
      s.stats.dropped_no_session++;
      return;
    }
    ControlMsg open = implicit_open(m, o_.defaults);
    handle(s, open, /*sample_follows=*/true);
    it = s.sessions.find(m.vehicle_id);
    if (it == s.sessions.end()) return;
    it->second->set_implicit(true);
  }
  process(s, *it->second, m);
}

bool SessionManager::process(Shard& s, VehicleSession& sess, const SampleMsg& m) {
  const RegionStanding standing = shard_ && sess.region() != kNoRegionId ? shard_->ownership->standing(sess.region())
                                                                          : RegionStanding::kServed;
  if (standing == RegionStanding::kForfeited) {
    // Its region was lost with the lease (this server stalled or lost etcd):
    // the region's new holder resumed the vehicle meanwhile, so this state is
    // stale — it is neither answered nor handed anywhere.
    const std::string id = sess.vehicle_id();
    notice("vehicle " + id + ": session dropped (region " + std::to_string(sess.region()) +
           " was lost with this server's lease; its new holder serves it)");
    release_now(s, id);
    s.reseq.erase(id);
    s.sessions.erase(id);  // `sess` is gone from here on
    std::lock_guard lock(s.stats_mu);
    s.stats.forfeited++;
    s.stats.dropped_no_session++;
    s.stats.active_sessions = s.sessions.size();
    return false;
  }
  if (standing == RegionStanding::kHeldElsewhere) {
    // Its region was handed back to its configured owner: the session goes
    // there before this sample, which follows it.
    const std::uint32_t to = sess.region();
    if (hand_over(s, sess, to, m.seq - 1, nullptr)) {
      forward(to, m);
      return false;
    }
  }
  const auto t0 = Clock::now();
  const SessionCounters before = sess.counters();
  const EstimateMsg answer = sess.on_sample(m, t0);
  if (answer.reason != 0) {
    const auto r = static_cast<RejectReason>(answer.reason - 1);
    std::size_t held = 0;
    if (sess.reject_log().allow(static_cast<std::size_t>(r), t0, &held))
      notice("vehicle " + m.vehicle_id + ": sample seq " + std::to_string(m.seq) + " rejected (" +
             std::string(to_string(r)) + ")" + suppressed(held));
  }
  if (sess.counters().gaps_reinitialized != before.gaps_reinitialized)
    notice("vehicle " + m.vehicle_id + ": gap in sample time beyond input.max_gap_s before t = " +
           std::to_string(m.t_s) + " s; session re-initialized (unknown start)");
  mark_dirty(s, m.vehicle_id);
  if (sess.should_publish(m.t_s)) {
    sess.set_estimate_released(false);  // the write registers the instance again
    sink_(answer);
  }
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
      if (after[r] != before.rejected[r]) metrics_->count_rejected(static_cast<RejectReason>(r));
    if (sess.counters().gaps_bridged != before.gaps_bridged) metrics_->count_gap(GapPolicy::kBridged);
    if (sess.counters().gaps_reinitialized != before.gaps_reinitialized)
      metrics_->count_gap(GapPolicy::kReinitialized);
  }
  {
    std::lock_guard lock(s.stats_mu);
    s.stats.answers++;
  }
  if (!shard_) return true;
  // Hand-over: a confident fix (tracking, one hypothesis) in a region another
  // live server serves moves the session there.
  // The answer already carries the status: only a tracking fix needs the estimate.
  if (answer.status != static_cast<std::uint8_t>(TrackStatus::kTracking)) return true;
  const TrackEstimate e = sess.estimate();
  if (e.status != TrackStatus::kTracking || e.hypotheses != 1) return true;
  const RegionId r = shard_->regions->region_of(e.segment);
  const auto now = Clock::now();
  if (r == kNoRegion || shard_->ownership->owns(r) || !shard_->ownership->has_live_owner(r, now) ||
      !shard_->ownership->serving())  // fenced: no authority to move it
    return true;
  return !hand_over(s, sess, r, m.seq, &answer);
}

bool SessionManager::forward(std::uint32_t to, const SampleMsg& m) {
  if (m.region == to) return false;  // came in that partition: its holder read it too
  shard_->forward_sink(to, m);
  return true;
}

bool SessionManager::taken_here(const SampleMsg& m) const {
  return m.region == kNoRegionId || shard_->ownership->accepts(m.region);
}

bool SessionManager::hand_over(Shard& s, VehicleSession& sess, std::uint32_t to, std::uint64_t last_seq,
                               const EstimateMsg* answer) {
  HandOverMsg h;
  h.vehicle_id = sess.vehicle_id();
  h.from_region = sess.region();
  h.to_region = to;
  h.from_server = shard_->server_id.substr(0, kMaxServerIdLength);
  h.last_seq = last_seq;
  h.state = sess.export_state();
  if (!fits_bounds(h) || !shard_->handover_sink(h)) {
    std::lock_guard lock(s.stats_mu);
    s.stats.handover_failures++;
    return false;
  }
  EstimateMsg ev = answer ? *answer : event(sess.vehicle_id(), EstimateKind::kHandedOver);
  ev.kind = EstimateKind::kHandedOver;
  ev.region = to;
  ev.source = kNoBatchSource;  // session events travel per vehicle
  sink_(ev);
  const std::string id = sess.vehicle_id();
  release_now(s, id);  // the new owner answers from here on
  s.moved[id] = Moved{to, last_seq, Clock::now(), std::move(h)};
  s.reseq.erase(id);
  s.sessions.erase(id);  // `sess` is gone from here on
  std::lock_guard lock(s.stats_mu);
  s.stats.handovers_out++;
  s.stats.active_sessions = s.sessions.size();
  return true;
}

void SessionManager::refuse_open(Shard& s, const ControlMsg& m, OpenRefusal r, const std::string& why) {
  EstimateMsg e = event(m.vehicle_id, EstimateKind::kRefused);
  e.reason = wire_code(r);
  sink_(e);
  if (auto it = s.sessions.find(m.vehicle_id); it != s.sessions.end())
    it->second->set_estimate_released(false);  // an open session's instance: released when idle
  else
    release_now(s, m.vehicle_id);  // no session will write for it
  if (metrics_ != nullptr) metrics_->count_open_refused(r);
  std::size_t held = 0;
  if (s.open_log.allow(static_cast<std::size_t>(r), Clock::now(), &held))
    notice("vehicle " + m.vehicle_id + ": open refused (" + std::string(to_string(r)) + "): " + why +
           suppressed(held));
  std::lock_guard lock(s.stats_mu);
  s.stats.opens_refused++;
}

void SessionManager::handle(Shard& s, ControlMsg& m, bool sample_follows) {
  if (shard_) {
    // Opens and closes go to every region's partition: only the owner of the
    // start region (with no hint: the lowest region) opens; everyone else
    // forgets the vehicle.
    const std::uint32_t home = m.hint ? shard_->regions->region_of(m.hint->segment) : 0;
    if (m.kind == ControlKind::kClose || !shard_->ownership->owns(home)) {
      s.moved.erase(m.vehicle_id);
      s.held.erase(m.vehicle_id);
      s.reseq.erase(m.vehicle_id);
      if (m.kind == ControlKind::kClose) {
        close_session(s, m.vehicle_id, EstimateKind::kClosed);
      } else if (s.sessions.erase(m.vehicle_id)) {
        release_now(s, m.vehicle_id);
        std::lock_guard lock(s.stats_mu);
        s.stats.sessions_closed++;
        s.stats.active_sessions = s.sessions.size();
      }
      return;
    }
    s.moved.erase(m.vehicle_id);
    s.held.erase(m.vehicle_id);
    s.reseq.erase(m.vehicle_id);
  }
  if (m.kind == ControlKind::kClose) {
    close_session(s, m.vehicle_id, EstimateKind::kClosed);
    return;
  }
  open_session(s, m, sample_follows);
}

void SessionManager::release_unanswered(Shard& s, VehicleSession& sess) {
  if (sess.counters().samples > 0 || !release_sink_ || o_.estimate_release_s <= 0) return;
  if (!release_sink_(sess.vehicle_id())) return;
  sess.set_estimate_released(true);
  std::lock_guard lock(s.stats_mu);
  s.stats.estimates_released++;
}

void SessionManager::open_session(Shard& s, const ControlMsg& m, bool sample_follows) {
  if (m.kind != ControlKind::kOpen) {
    refuse_open(s, m, OpenRefusal::kBadKind,
                "kind " + std::to_string(static_cast<int>(m.kind)) + " is neither 0 (open) nor 1 (close)");
    return;
  }
  // Re-open policy: the same parameters again (a retried open) keep the
  // running session; other parameters are refused while it is open, unless
  // the session was only opened implicitly by a sample.
  auto old = s.sessions.find(m.vehicle_id);
  if (old != s.sessions.end() && !old->second->implicit()) {
    if (same_session_parameters(old->second->open_message(), m)) {
      EstimateMsg again = event(m.vehicle_id, EstimateKind::kOpened);
      again.region = old->second->region();
      old->second->set_estimate_released(false);
      sink_(again);
      release_unanswered(s, *old->second);
      return;
    }
    refuse_open(s, m, OpenRefusal::kAlreadyOpen,
                "the vehicle has an open session with other parameters; close it first");
    return;
  }
  // A new vehicle is admitted under one lock over all shards, held until the
  // shard's count includes it: two shards cannot both take the last place.
  std::unique_lock<std::mutex> admit;
  if (old == s.sessions.end()) admit = std::unique_lock(admit_mu_);
  if (old == s.sessions.end() && active_total() >= o_.max_sessions) {
    refuse_open(s, m, OpenRefusal::kSessionLimit,
                "the server holds " + std::to_string(o_.max_sessions) + " sessions (sessions.max_sessions)");
    return;
  }
  OpenRefusal refusal = OpenRefusal::kTrackerOptions;
  auto sess = VehicleSession::open(*map_, *catalog_, o_.defaults, m, &refusal, /*lazy_tracker=*/true);
  if (!sess) {
    refuse_open(s, m, refusal, sess.error());
    return;
  }
  if (old != s.sessions.end()) {
    std::lock_guard lock(s.stats_mu);
    add(s.stats.samples, old->second->counters());
    s.stats.sessions_closed++;
  }
  if (shard_) (*sess)->set_region(region_for(m.hint));
  const std::uint32_t region = (*sess)->region();
  VehicleSession& session = *(s.sessions[m.vehicle_id] = std::move(sess).value());
  mark_dirty(s, m.vehicle_id);
  EstimateMsg opened = event(m.vehicle_id, EstimateKind::kOpened);
  opened.region = region;
  sink_(opened);
  if (!sample_follows) release_unanswered(s, session);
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
  release_now(s, id);  // after the close event: readers get it first
}

void SessionManager::release_now(Shard& s, const std::string& id) {
  if (!release_sink_ || o_.estimate_release_s <= 0 || !release_sink_(id)) return;
  std::lock_guard lock(s.stats_mu);
  s.stats.estimates_released++;
}

void SessionManager::release_idle(Shard& s, Clock::time_point now) {
  if (!release_sink_ || o_.estimate_release_s <= 0) return;
  const auto limit =
      std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(o_.estimate_release_s));
  std::size_t n = 0;
  for (auto& [id, sess] : s.sessions)
    if (!sess->estimate_released() && now - sess->last_activity() > limit && release_sink_(id)) {
      sess->set_estimate_released(true);
      ++n;
    }
  if (n == 0) return;
  if (batch_done_) batch_done_();  // batched writers send the unregisters now
  std::lock_guard lock(s.stats_mu);
  s.stats.estimates_released += n;
}

void SessionManager::expire_idle(Shard& s, Clock::time_point now) {
  if (o_.inactivity_timeout_s <= 0) return;
  const auto limit =
      std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(o_.inactivity_timeout_s));
  std::vector<std::string> idle;
  for (const auto& [id, sess] : s.sessions)
    if (now - sess->last_activity() > limit) idle.push_back(id);
  for (const auto& id : idle) close_session(s, id, EstimateKind::kTimedOut);
  for (auto it = s.moved.begin(); it != s.moved.end();)
    it = now - it->second.at > limit ? s.moved.erase(it) : std::next(it);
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
    total.handovers_out += x.handovers_out;
    total.handovers_in += x.handovers_in;
    total.handover_failures += x.handover_failures;
    total.forfeited += x.forfeited;
    total.forwarded += x.forwarded;
    total.dropped_duplicate += x.dropped_duplicate;
    total.resumed += x.resumed;
    total.estimates_released += x.estimates_released;
    add(total.samples, x.samples);
  }
  total.dropped_bad_id = dropped_bad_id_;
  total.dropped_queue_full = dropped_queue_full_;
  return total;
}

}  // namespace terraloc::service
