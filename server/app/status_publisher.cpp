// Session-status diff: what changed since the last round, and the sessions gone.
#include "app/status_publisher.hpp"

#include <utility>

namespace terraloc::service {

SessionStatusPublisher::SessionStatusPublisher(const std::string& server_id, Sink sink)
    : server_id_(server_id.substr(0, kMaxServerIdLength)), sink_(std::move(sink)) {}

std::size_t SessionStatusPublisher::publish(const std::vector<SessionInfo>& sessions, bool all) {
  ++round_;
  std::size_t refused = 0;
  SessionStatusMsg m;
  for (const SessionInfo& i : sessions) {
    const Seen seen{
        i.status, i.segment, i.estimate_rate_hz, i.counters.rejected_total(), i.counters.gaps_reinitialized,
        round_};
    auto [it, added] = seen_.try_emplace(i.vehicle_id, seen);
    const bool changed = added || !(it->second == seen);
    it->second = seen;
    if (!all && !changed) continue;
    m.vehicle_id = i.vehicle_id;
    m.server_id = server_id_;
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
    if (!sink_(m)) refused++;
  }
  // Sessions gone since the last round: open = false (the counters are not repeated).
  for (auto it = seen_.begin(); it != seen_.end();) {
    if (it->second.round == round_) {
      ++it;
      continue;
    }
    SessionStatusMsg closed;
    closed.vehicle_id = it->first;
    closed.server_id = server_id_;
    closed.open = false;
    closed.status = it->second.status;
    closed.segment = it->second.segment;
    if (!sink_(closed)) refused++;
    it = seen_.erase(it);
  }
  return refused;
}

}  // namespace terraloc::service
