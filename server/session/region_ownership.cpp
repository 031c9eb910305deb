// Implementation of region ownership and takeover decisions.
#include "session/region_ownership.hpp"

#include <algorithm>
#include <cmath>

namespace terraloc::service {

Status ShardOptions::IsValid() const {
  auto fail = [](const std::string& m) { return Status(Error{m}); };
  if (regions == 0) return Status::Ok();
  if (regions > kMaxOwnedRegions) return fail("shard.regions must be in [0, 64]");
  if (own.empty() && backup.empty()) return fail("shard.own and shard.backup are both empty");
  for (const auto* list : {&own, &backup})
    for (std::uint32_t r : *list)
      if (r >= regions)
        return fail("shard region " + std::to_string(r) + " is not below shard.regions (" +
                    std::to_string(regions) + ")");
  for (std::uint32_t r : backup)
    if (std::find(own.begin(), own.end(), r) != own.end())
      return fail("shard region " + std::to_string(r) + " is both in own and backup");
  if (!(takeover_s > 0) || !std::isfinite(takeover_s)) return fail("shard.takeover_s must be finite and > 0");
  if (!(hold_s >= 0) || !std::isfinite(hold_s)) return fail("shard.hold_s must be finite and >= 0");
  if (!(claim_wait_s >= 0) || !(claim_wait_s <= 60))
    return fail("shard.claim_wait_s must be in [0, 60]");
  return Status::Ok();
}

RegionOwnership::RegionOwnership(ShardOptions o, std::string self, Clock::time_point start)
    : o_(std::move(o)),
      self_(std::move(self)),
      start_(start),
      owned_(o_.own.begin(), o_.own.end()),
      backup_(o_.backup.begin(), o_.backup.end()) {}

bool RegionOwnership::owns(std::uint32_t region) const {
  std::lock_guard l(mu_);
  return owned_.count(region) > 0;
}

std::vector<std::uint32_t> RegionOwnership::owned() const {
  std::lock_guard l(mu_);
  return {owned_.begin(), owned_.end()};
}

bool RegionOwnership::heard(const ShardHeartbeatMsg& hb, Clock::time_point now) {
  if (hb.server_id == self_) return false;
  std::lock_guard l(mu_);
  auto it = peers_.find(hb.server_id);
  const bool news = it == peers_.end() || it->second.owned != hb.owned ||
                    now - it->second.last > std::chrono::duration<double>(o_.takeover_s);
  peers_[hb.server_id] = Peer{hb.owned, now};
  ever_served_.insert(hb.owned.begin(), hb.owned.end());
  return news;
}

bool RegionOwnership::live_owner_locked(std::uint32_t region, Clock::time_point now) const {
  if (owned_.count(region)) return true;
  const auto limit = std::chrono::duration<double>(o_.takeover_s);
  for (const auto& [id, p] : peers_)
    if (now - p.last <= limit && std::find(p.owned.begin(), p.owned.end(), region) != p.owned.end())
      return true;
  return false;
}

bool RegionOwnership::has_live_owner(std::uint32_t region, Clock::time_point now) const {
  std::lock_guard l(mu_);
  return live_owner_locked(region, now);
}

std::vector<std::uint32_t> RegionOwnership::defer_served(Clock::time_point now) {
  std::lock_guard l(mu_);
  claimed_ = true;
  std::vector<std::uint32_t> deferred;
  const auto limit = std::chrono::duration<double>(o_.takeover_s);
  for (std::uint32_t r : o_.own) {
    bool served = false;
    for (const auto& [id, p] : peers_)
      served = served || (now - p.last <= limit && std::find(p.owned.begin(), p.owned.end(), r) != p.owned.end());
    if (!served) continue;
    owned_.erase(r);
    backup_.insert(r);
    deferred.push_back(r);
  }
  return deferred;
}

std::vector<std::uint32_t> RegionOwnership::contested(const ShardHeartbeatMsg& hb) const {
  std::vector<std::uint32_t> both;
  if (hb.server_id == self_) return both;
  std::lock_guard l(mu_);
  if (!claimed_) return both;  // still listening: defer_served() settles it
  for (std::uint32_t r : hb.owned)
    if (owned_.count(r)) both.push_back(r);
  return both;
}

std::vector<std::uint32_t> RegionOwnership::take_over(Clock::time_point now) {
  std::lock_guard l(mu_);
  std::vector<std::uint32_t> adopted;
  const bool grace_over = now - start_ >= std::chrono::duration<double>(3 * o_.takeover_s);
  for (std::uint32_t r : backup_) {
    if (owned_.count(r) || live_owner_locked(r, now)) continue;
    if (!ever_served_.count(r) && !grace_over) continue;
    owned_.insert(r);
    adopted.push_back(r);
  }
  return adopted;
}

ShardHeartbeatMsg RegionOwnership::heartbeat(std::uint64_t beat) const {
  std::lock_guard l(mu_);
  ShardHeartbeatMsg m;
  m.server_id = self_.substr(0, kMaxServerIdLength);
  m.regions = o_.regions;
  m.owned.assign(owned_.begin(), owned_.end());
  m.beat = beat;
  return m;
}

}  // namespace terraloc::service
