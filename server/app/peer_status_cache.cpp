// Peer session statuses, and the resume hints made from them.
#include "app/peer_status_cache.hpp"

#include <algorithm>
#include <cmath>

namespace terraloc::service {

PeerStatusCache::PeerStatusCache(std::string own_server_id, PeerStatusOptions options)
    : own_id_(std::move(own_server_id)), o_(options) {}

void PeerStatusCache::on_status(std::vector<SessionStatusMsg>& batch, Clock::time_point now) {
  std::lock_guard l(mu_);
  std::erase_if(closed_, [&](const auto& c) { return now - c.second.second > o_.closed_kept; });
  for (auto& m : batch) {
    if (m.server_id == own_id_) continue;
    auto it = open_.find(m.vehicle_id);
    if (m.open) {
      closed_.erase(m.vehicle_id);
      open_[m.vehicle_id] = std::move(m);
    } else if (it != open_.end() && it->second.server_id == m.server_id) {
      closed_[m.vehicle_id] = {std::move(it->second), now};
      open_.erase(it);
    }
  }
}

std::optional<PeerResume> PeerStatusCache::resume_hint(const std::string& id, const AttitudeMap& map,
                                                       Clock::time_point now) const {
  std::lock_guard l(mu_);
  const SessionStatusMsg* found = nullptr;
  if (auto it = open_.find(id); it != open_.end())
    found = &it->second;
  else if (auto c = closed_.find(id); c != closed_.end() && now - c->second.second <= o_.closed_kept)
    found = &c->second.first;
  if (found == nullptr || found->segment >= map.segment_count() || !std::isfinite(found->last_sample_t_s))
    return std::nullopt;
  const SessionStatusMsg& st = *found;
  PeerResume r;
  r.hint.hint.segment = st.segment;
  r.hint.hint.s_m = std::clamp(st.s_m, 0.0, map.segment(st.segment).length_m);
  r.hint.hint.sigma_s_m = std::max(st.sigma_s_m, o_.min_sigma_s_m);
  r.hint.hint.v_mps = std::max(st.v_mps, 0.0);
  r.hint.hint.sigma_v_mps = o_.sigma_v_mps;
  r.hint.t_s = st.last_sample_t_s;
  r.from_server = st.server_id;
  r.reported_s_m = st.s_m;
  return r;
}

std::size_t PeerStatusCache::open_count() const {
  std::lock_guard l(mu_);
  return open_.size();
}

std::size_t PeerStatusCache::closed_count() const {
  std::lock_guard l(mu_);
  return closed_.size();
}

}  // namespace terraloc::service
