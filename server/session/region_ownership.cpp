// Region ownership: options checks and the thread-safe view of the registry.
#include "session/region_ownership.hpp"

#include <algorithm>
#include <cmath>

namespace terraloc::service {

double ShardOptions::fence_margin_s() const { return std::max(0.5, 0.25 * lease_ttl_s); }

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
  if (coordinator.empty())
    return fail("sharded mode needs the region registry: shard.coordinator (--coordinator http://HOST:2379, etcd)");
  if (prefix.empty() || prefix.front() != '/' || prefix.back() == '/')
    return fail("shard.prefix must start with '/' and not end with it (e.g. /terraloc)");
  if (!(lease_ttl_s >= 2 && lease_ttl_s <= 60))
    return fail("shard.lease_ttl_s must be in [2, 60] (etcd grants at least 2 s)");
  if (!(poll_s >= 0.05) || !(poll_s <= lease_ttl_s / 4))
    return fail("shard.poll_s must be in [0.05, lease_ttl_s / 4]");
  if (!(request_timeout_s >= 0.1) || !(request_timeout_s <= lease_ttl_s - fence_margin_s()))
    return fail("shard.request_timeout_s must be in [0.1, lease_ttl_s - fence margin]");
  if (!(hold_s >= 0) || !std::isfinite(hold_s)) return fail("shard.hold_s must be finite and >= 0");
  if (!(claim_wait_s >= 0) || !(claim_wait_s <= 60))
    return fail("shard.claim_wait_s must be in [0, 60]");
  return Status::Ok();
}

RegionOwnership::RegionOwnership(std::string self) : self_(std::move(self)) {}

bool RegionOwnership::owns_locked(std::uint32_t region, Clock::time_point now) const {
  return now < v_.fence && v_.held.count(region) > 0;
}

bool RegionOwnership::owns(std::uint32_t region) const {
  const auto now = Clock::now();
  std::lock_guard l(mu_);
  return owns_locked(region, now);
}

std::vector<std::uint32_t> RegionOwnership::owned() const {
  const auto now = Clock::now();
  std::lock_guard l(mu_);
  if (now >= v_.fence) return {};
  return {v_.held.begin(), v_.held.end()};
}

bool RegionOwnership::has_live_owner(std::uint32_t region, Clock::time_point now) const {
  std::lock_guard l(mu_);
  if (owns_locked(region, now)) return true;
  auto it = v_.holders.find(region);
  return it != v_.holders.end() && it->second != self_;
}

bool RegionOwnership::accepts(std::uint32_t region) const {
  const auto now = Clock::now();
  std::lock_guard l(mu_);
  return owns_locked(region, now) || (now < v_.fence && v_.wanted.count(region) > 0);
}

bool RegionOwnership::asked_back(std::uint32_t region) const {
  std::lock_guard l(mu_);
  return v_.wanted.count(region) > 0;
}

bool RegionOwnership::forfeited(std::uint32_t region) const {
  std::lock_guard l(mu_);
  return v_.forfeited.count(region) > 0;
}

RegionStanding RegionOwnership::standing(std::uint32_t region) const {
  const auto now = Clock::now();
  std::lock_guard l(mu_);
  if (owns_locked(region, now)) return RegionStanding::kServed;
  if (v_.forfeited.count(region)) return RegionStanding::kForfeited;
  auto it = v_.holders.find(region);
  if (now < v_.fence && it != v_.holders.end() && it->second != self_) return RegionStanding::kHeldElsewhere;
  return RegionStanding::kUnsure;
}

bool RegionOwnership::serving() const {
  const auto now = Clock::now();
  std::lock_guard l(mu_);
  return now < v_.fence;
}

bool RegionOwnership::accept_handover(std::uint32_t region, const std::string& from_server) {
  const auto now = Clock::now();
  std::lock_guard l(mu_);
  if (owns_locked(region, now)) return true;
  if (now >= v_.fence || !v_.wanted.count(region)) return false;
  auto it = v_.holders.find(region);
  if (it == v_.holders.end() || it->second != from_server) return false;  // not the holder: not proof
  v_.wanted.erase(region);
  v_.held.insert(region);
  v_.forfeited.erase(region);
  v_.holders[region] = self_;
  handed_.insert(region);
  return true;
}

void RegionOwnership::update(View v) {
  std::lock_guard l(mu_);
  // A registry read from before a hand-back that was already seen arriving
  // keeps the region held; a read that shows it held or not asked back settles it.
  for (auto it = handed_.begin(); it != handed_.end();) {
    const std::uint32_t r = *it;
    if (v.wanted.count(r)) {
      v.wanted.erase(r);
      v.held.insert(r);
      v.forfeited.erase(r);
      v.holders[r] = self_;
      ++it;
    } else {
      it = handed_.erase(it);
    }
  }
  v_ = std::move(v);
}

RegionOwnership::View RegionOwnership::view() const {
  std::lock_guard l(mu_);
  return v_;
}

ShardHeartbeatMsg RegionOwnership::heartbeat(std::uint64_t beat, std::uint32_t regions) const {
  ShardHeartbeatMsg m;
  m.server_id = self_.substr(0, kMaxServerIdLength);
  m.regions = regions;
  m.owned = owned();
  m.beat = beat;
  return m;
}

}  // namespace terraloc::service
