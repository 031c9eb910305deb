// The sharded half of the session manager: resequencing after a hand-over,
// held samples of vehicles not (yet) here, implicit resumes after a takeover,
// and receiving a hand-over. Hand-over decisions are in process().
#include <algorithm>

#include "session/session_manager.hpp"

namespace terraloc::service {

void SessionManager::resequence(Shard& s, const SampleMsg& m) {
  auto sit = s.sessions.find(m.vehicle_id);
  if (sit == s.sessions.end()) return;
  auto rit = s.reseq.find(m.vehicle_id);
  if (rit == s.reseq.end()) {
    process(s, *sit->second, m);
    return;
  }
  Resequence& r = rit->second;
  if (m.seq < r.next) {
    std::lock_guard lock(s.stats_mu);
    s.stats.dropped_duplicate++;
    return;
  }
  if (m.seq > r.next) {
    if (r.waiting.empty()) r.stalled_since = Clock::now();
    r.waiting.emplace(m.seq, m);
    return;
  }
  const std::string id = m.vehicle_id;
  if (!process(s, *sit->second, m)) return;
  r.next = m.seq + 1;
  while (!r.waiting.empty() && r.waiting.begin()->first == r.next) {
    SampleMsg next = std::move(r.waiting.begin()->second);
    r.waiting.erase(r.waiting.begin());
    auto again = s.sessions.find(id);
    if (again == s.sessions.end() || !process(s, *again->second, next)) {
      // Handed on meanwhile: the rest follows it.
      if (auto mv = s.moved.find(id); mv != s.moved.end())
        for (auto& [seq, w] : r.waiting) forward(mv->second.to, w);
      return;
    }
    r.next = next.seq + 1;
  }
  if (r.waiting.empty() && Clock::now() >= r.until) s.reseq.erase(rit);
}

void SessionManager::flush_sharded(Shard& s, Clock::time_point now) {
  for (auto& [id, mv] : s.moved)
    if (mv.resend && now - mv.at >= kHandOverResend) {
      shard_->handover_sink(*mv.resend);
      mv.resend.reset();
    }
  // Gaps after a hand-over that did not fill in time: answer what is there, in order.
  std::vector<std::string> stalled;
  for (auto& [id, r] : s.reseq)
    if (!r.waiting.empty() && now - r.stalled_since >= shard_->resequence_wait) stalled.push_back(id);
    else if (r.waiting.empty() && now >= r.until) stalled.push_back(id);
  for (const std::string& id : stalled) {
    auto rit = s.reseq.find(id);
    std::map<std::uint64_t, SampleMsg> waiting;
    waiting.swap(rit->second.waiting);
    s.reseq.erase(rit);
    for (auto& [seq, w] : waiting) {
      auto sit = s.sessions.find(id);
      if (sit != s.sessions.end()) {
        process(s, *sit->second, w);
      } else if (auto mv = s.moved.find(id); mv != s.moved.end()) {
        forward(mv->second.to, w);
      }
    }
  }
  // Vehicles whose samples waited long enough for a hand-over that did not
  // come. In a region asked back they wait for their sessions however long
  // the hand-back takes (the hold starts once it is over), keeping the last
  // kMaxHeldAskedBack samples.
  const auto hold = std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(shard_->hold_s));
  std::vector<std::string> due;
  for (auto& [id, h] : s.held) {
    if (!h.samples.empty() && shard_->ownership->asked_back(h.samples.back().region)) {
      h.since = now;
      if (h.samples.size() > kMaxHeldAskedBack) {
        const std::size_t drop = h.samples.size() - kMaxHeldAskedBack;
        h.samples.erase(h.samples.begin(), h.samples.begin() + static_cast<std::ptrdiff_t>(drop));
        std::lock_guard lock(s.stats_mu);
        s.stats.dropped_no_session += drop;
      }
      continue;
    }
    if (now - h.since >= hold) due.push_back(id);
  }
  for (const std::string& id : due) open_held(s, id);
}

void SessionManager::open_held(Shard& s, const std::string& id) {
  auto hit = s.held.find(id);
  if (hit == s.held.end()) return;
  std::vector<SampleMsg> samples = std::move(hit->second.samples);
  s.held.erase(hit);
  // Samples of a region no longer served here (lost or handed back meanwhile): its holder answers.
  const auto not_here = [&](const SampleMsg& m) { return !taken_here(m); };
  if (const auto n = std::count_if(samples.begin(), samples.end(), not_here); n > 0) {
    samples.erase(std::remove_if(samples.begin(), samples.end(), not_here), samples.end());
    std::lock_guard lock(s.stats_mu);
    s.stats.dropped_no_session += static_cast<std::size_t>(n);
  }
  if (samples.empty()) return;
  std::sort(samples.begin(), samples.end(), [](const SampleMsg& a, const SampleMsg& b) { return a.seq < b.seq; });
  if (!s.sessions.count(id)) {
    if (!o_.open_on_first_sample) {
      std::lock_guard lock(s.stats_mu);
      s.stats.dropped_no_session += samples.size();
      return;
    }
    ControlMsg open = implicit_open(samples.front(), o_.defaults);
    if (shard_->resume_hint) {
      if (auto r = shard_->resume_hint(id); r && r->t_s < samples.front().t_s) {
        // The samples between the hint and now are lost: widen σ_s by 30 % of
        // the distance driven meanwhile at the hinted speed.
        open.hint = r->hint;
        open.hint->sigma_s_m += 0.3 * r->hint.v_mps * (samples.front().t_s - r->t_s);
        open.t0_s = r->t_s;
      }
    }
    open_session(s, open, /*sample_follows=*/true);
    if (!s.sessions.count(id)) {  // refused
      std::lock_guard lock(s.stats_mu);
      s.stats.dropped_no_session += samples.size();
      return;
    }
    std::lock_guard lock(s.stats_mu);
    s.stats.resumed++;
  }
  for (const SampleMsg& m : samples) {
    auto sit = s.sessions.find(id);
    if (sit == s.sessions.end()) {
      SampleMsg copy = m;
      handle(s, copy);  // moved on: forwarded
      continue;
    }
    resequence(s, m);
  }
}

std::uint32_t SessionManager::region_for(const std::optional<PositionHint>& hint) const {
  const std::vector<std::uint32_t> owned = shard_->ownership->owned();
  if (hint) {
    const RegionId r = shard_->regions->region_of(hint->segment);
    if (shard_->ownership->owns(r)) return r;
  }
  return owned.empty() ? kNoRegionId : owned.front();
}

void SessionManager::handle(Shard& s, HandOverMsg& m) {
  if (!shard_) return;
  if (!shard_->ownership->accept_handover(m.to_region, m.from_server)) {
    // For another server. If this one reads the partition the vehicle leaves
    // (it holds that region or is asking it back), the vehicle's samples held
    // or still arriving here are its new holder's: the sender forwards them.
    if (m.from_server != shard_->server_id && shard_->ownership->accepts(m.from_region) &&
        !s.sessions.count(m.vehicle_id) && !s.moved.count(m.vehicle_id)) {
      if (auto h = s.held.find(m.vehicle_id); h != s.held.end()) {
        std::lock_guard lock(s.stats_mu);
        s.stats.dropped_no_session += h->second.samples.size();
        s.held.erase(h);
      }
      Moved gone{m.to_region, m.last_seq, Clock::now(), std::nullopt};
      gone.forward = false;
      s.moved[m.vehicle_id] = std::move(gone);
    }
    return;
  }
  // Already tracked here from later samples — the copy of a hand-over taken
  // already, or a session resumed after a takeover while the sender was
  // stalled — or handed on from here since: the state handed over is older.
  const auto have = s.sessions.find(m.vehicle_id);
  const auto last = have != s.sessions.end() ? have->second->last_seq() : std::nullopt;
  const auto gone = s.moved.find(m.vehicle_id);
  if ((last && *last >= m.last_seq) || (gone != s.moved.end() && gone->second.last_seq >= m.last_seq)) {
    std::lock_guard lock(s.stats_mu);
    s.stats.dropped_duplicate++;
    return;
  }
  auto sess = VehicleSession::import_state(*map_, *catalog_, o_.defaults, m.vehicle_id, m.state);
  if (!sess) {
    std::lock_guard lock(s.stats_mu);
    s.stats.handover_failures++;
    return;  // its held samples open a fresh session after hold_s
  }
  (*sess)->set_region(m.to_region);
  s.sessions[m.vehicle_id] = std::move(sess).value();
  s.moved.erase(m.vehicle_id);
  Resequence r;
  r.next = m.last_seq + 1;
  r.until = Clock::now() + std::chrono::seconds(2);
  r.stalled_since = Clock::now();
  s.reseq[m.vehicle_id] = std::move(r);
  {
    std::lock_guard lock(s.stats_mu);
    s.stats.handovers_in++;
    s.stats.active_sessions = s.sessions.size();
  }
  auto hit = s.held.find(m.vehicle_id);
  if (hit == s.held.end()) return;
  std::vector<SampleMsg> samples = std::move(hit->second.samples);
  s.held.erase(hit);
  for (const SampleMsg& x : samples) {
    if (!s.sessions.count(m.vehicle_id)) {
      SampleMsg copy = x;
      handle(s, copy);
      continue;
    }
    resequence(s, x);
  }
}

}  // namespace terraloc::service
