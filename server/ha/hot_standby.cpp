// Failover rule, estimate gate and the HA metrics lines (see hot_standby.hpp).
#include "ha/hot_standby.hpp"

#include <algorithm>
#include <sstream>
#include <tuple>

namespace terraloc::service {

std::optional<HaRole> parse_ha_role(std::string_view s) {
  if (s == "primary") return HaRole::kPrimary;
  if (s == "standby") return HaRole::kStandby;
  return std::nullopt;
}

std::string_view to_string(HaRole r) { return r == HaRole::kPrimary ? "primary" : "standby"; }

Status HotStandbyOptions::IsValid() const {
  auto fail = [](const std::string& m) { return Status(Error{m}); };
  if (!(heartbeat_interval_s >= 0.01 && heartbeat_interval_s <= 10.0))
    return fail("heartbeat_interval_s must be in [0.01, 10]");
  if (!(takeover_after_s >= 2.0 * heartbeat_interval_s && takeover_after_s <= 60.0))
    return fail("takeover_after_s must be in [2 x heartbeat_interval_s, 60]");
  if (priority < -1) return fail("priority must be >= 0 (or -1: from role)");
  if (!(startup_grace_s >= 0.0 && startup_grace_s <= 60.0)) return fail("startup_grace_s must be in [0, 60]");
  if (replay_depth > 100000) return fail("replay_depth must be <= 100000");
  if (replay_margin > replay_depth) return fail("replay_margin must be <= replay_depth");
  if (!(replay_window_s >= 0.0 && replay_window_s <= 10.0)) return fail("replay_window_s must be in [0, 10]");
  return Status::Ok();
}

// ---------------------------------------------------------------- controller

FailoverController::FailoverController(HotStandbyOptions o, std::string self_id, Clock::time_point start)
    : o_(o), self_(std::move(self_id)), start_(start) {}

void FailoverController::on_heartbeat(const HeartbeatMsg& m, Clock::time_point now) {
  if (m.server_id == self_) return;
  std::lock_guard l(mu_);
  if (m.stopping) {  // a graceful stop: it is gone now
    peers_.erase(m.server_id);
    return;
  }
  Seen& s = peers_[m.server_id];
  s.last = m;
  s.at = now;
}

bool FailoverController::ranks_better(const HeartbeatMsg& p) const {
  return std::tie(p.priority, p.server_id) < std::make_tuple(o_.effective_priority(), std::cref(self_));
}

HaTransition FailoverController::tick(Clock::time_point now) {
  const auto window = std::chrono::duration<double>(o_.takeover_after_s);
  std::lock_guard l(mu_);
  bool live_active = false, better_active = false, better_standby = false;
  for (auto it = peers_.begin(); it != peers_.end();) {
    if (now - it->second.at > 10 * window) {  // long gone: forget
      it = peers_.erase(it);
      continue;
    }
    const HeartbeatMsg& p = it->second.last;
    if (now - it->second.at <= window) {
      live_active = live_active || p.active;
      better_active = better_active || (p.active && ranks_better(p));
      better_standby = better_standby || (!p.active && ranks_better(p));
    }
    ++it;
  }
  if (active_) {
    if (!better_active) return HaTransition::kNone;
    active_ = false;
    stand_downs_++;
    return HaTransition::kStandDown;
  }
  const auto grace = std::chrono::duration<double>(std::max(o_.startup_grace_s, o_.takeover_after_s));
  if (now - start_ < grace || live_active || better_standby) return HaTransition::kNone;
  active_ = true;
  takeovers_++;
  return HaTransition::kTakeOver;
}

HeartbeatMsg FailoverController::next_heartbeat(std::uint32_t sessions) {
  std::lock_guard l(mu_);
  return HeartbeatMsg{
      self_.substr(0, kMaxServerIdLength), o_.effective_priority(), active_, ++seq_, sessions, false};
}

bool FailoverController::active() const {
  std::lock_guard l(mu_);
  return active_;
}
std::uint64_t FailoverController::takeovers() const {
  std::lock_guard l(mu_);
  return takeovers_;
}
std::uint64_t FailoverController::stand_downs() const {
  std::lock_guard l(mu_);
  return stand_downs_;
}

std::vector<HaPeer> FailoverController::peers(Clock::time_point now) const {
  std::lock_guard l(mu_);
  std::vector<HaPeer> out;
  for (const auto& [id, s] : peers_)
    out.push_back({id, s.last.priority, s.last.active, s.last.sessions,
                   std::chrono::duration<double>(now - s.at).count()});
  return out;
}

// ---------------------------------------------------------------- gate

EstimateGate::EstimateGate(std::size_t replay_depth, Writer write, std::size_t margin,
                           std::chrono::steady_clock::duration window, Clock clock)
    : depth_(replay_depth),
      write_(std::move(write)),
      margin_(margin),
      window_(window),
      clock_(clock ? std::move(clock) : Clock([] { return std::chrono::steady_clock::now(); })) {}

void EstimateGate::age(Vehicle& v, TimePoint now) const {
  while (!v.seen.empty() && now - v.seen.front().second >= window_) {
    v.forgettable = v.seen.front().first;
    v.seen.pop_front();
  }
}

void EstimateGate::keep(Vehicle& v, const EstimateMsg& e, TimePoint now) {
  switch (e.kind) {
    case EstimateKind::kAnswer:
      age(v, now);
      if (superseded(v, e.seq)) return;  // the active server was faster, long enough ago
      if (depth_ == 0) return;
      if (v.kept.size() >= depth_) v.kept.pop_front();
      v.kept.push_back(e);
      return;
    case EstimateKind::kOpened:  // a new session restarts seq at 0
      v = Vehicle{};
      return;
    default:
      return;
  }
}

void EstimateGate::submit(const EstimateMsg& e) {
  if (active()) {
    write_(e);
    return;
  }
  {
    std::lock_guard l(mu_);
    if (!active()) {
      if (e.kind == EstimateKind::kClosed || e.kind == EstimateKind::kTimedOut)
        vehicles_.erase(e.vehicle_id);
      else
        keep(vehicles_[e.vehicle_id], e, clock_());
      return;
    }
  }
  write_(e);  // activated meanwhile: the replay is done, write live
}

void EstimateGate::delivered(const std::vector<EstimateMsg>& batch) {
  const TimePoint now = clock_();
  std::lock_guard l(mu_);
  for (const EstimateMsg& e : batch) {
    if (e.kind == EstimateKind::kClosed || e.kind == EstimateKind::kTimedOut) {
      vehicles_.erase(e.vehicle_id);
      continue;
    }
    Vehicle& v = vehicles_[e.vehicle_id];
    if (e.kind == EstimateKind::kOpened) {
      v.delivered_seq.reset();
      v.seen.clear();
      v.forgettable.reset();
      continue;
    }
    if (e.kind != EstimateKind::kAnswer) continue;
    if (!v.delivered_seq || e.seq > *v.delivered_seq) {
      v.delivered_seq = e.seq;
      v.seen.emplace_back(e.seq, now);
    }
    age(v, now);
    while (!v.kept.empty() && superseded(v, v.kept.front().seq)) v.kept.pop_front();
  }
}

std::size_t EstimateGate::activate() {
  const TimePoint now = clock_();
  std::lock_guard l(mu_);
  std::size_t n = 0;
  for (auto& [id, v] : vehicles_) {
    age(v, now);
    for (const EstimateMsg& e : v.kept)
      if (!superseded(v, e.seq)) {
        write_(e);
        n++;
      }
    v.kept.clear();
  }
  replayed_.fetch_add(n, std::memory_order_relaxed);
  active_.store(true, std::memory_order_release);
  return n;
}

void EstimateGate::deactivate() {
  std::lock_guard l(mu_);
  active_.store(false, std::memory_order_release);
}

std::size_t EstimateGate::kept() const {
  std::lock_guard l(mu_);
  std::size_t n = 0;
  for (const auto& [id, v] : vehicles_) n += v.kept.size();
  return n;
}

std::string format_ha_prometheus(bool active, std::uint64_t takeovers, std::uint64_t stand_downs,
                                 std::uint64_t replayed, std::size_t live_peers) {
  std::ostringstream os;
  os << "# HELP terraloc_ha_active 1 when this server publishes estimates (hot-standby group).\n"
     << "# TYPE terraloc_ha_active gauge\nterraloc_ha_active " << (active ? 1 : 0) << '\n'
     << "# HELP terraloc_ha_takeovers_total Times this server became the active one.\n"
     << "# TYPE terraloc_ha_takeovers_total counter\nterraloc_ha_takeovers_total " << takeovers << '\n'
     << "# HELP terraloc_ha_stand_downs_total Times this server muted itself for a better-ranked active "
        "one.\n"
     << "# TYPE terraloc_ha_stand_downs_total counter\nterraloc_ha_stand_downs_total " << stand_downs << '\n'
     << "# HELP terraloc_ha_replayed_estimates_total Answers re-sent at takeover (not delivered by the old "
        "active server).\n"
     << "# TYPE terraloc_ha_replayed_estimates_total counter\nterraloc_ha_replayed_estimates_total "
     << replayed << '\n'
     << "# HELP terraloc_ha_peers Other servers of the group heard within takeover_after_s.\n"
     << "# TYPE terraloc_ha_peers gauge\nterraloc_ha_peers " << live_peers << '\n';
  return os.str();
}

}  // namespace terraloc::service
