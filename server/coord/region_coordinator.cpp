// The polling loop of region ownership through etcd leases.
#include "coord/region_coordinator.hpp"

#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include <algorithm>
#include <cmath>

namespace terraloc::service {

namespace {

using Seconds = std::chrono::duration<double>;

std::string list(const std::set<std::uint32_t>& s) { return fmt::format("{}", fmt::join(s, ",")); }

}  // namespace

RegionCoordinator::RegionCoordinator(ShardOptions o, std::string self, RegionOwnership& ownership,
                                     std::unique_ptr<EtcdClient> etcd, Listen listen)
    : o_(std::move(o)), self_(std::move(self)), own_(ownership), etcd_(std::move(etcd)), listen_(std::move(listen)) {}

RegionCoordinator::~RegionCoordinator() { stop(false); }

std::string RegionCoordinator::owner_key(std::uint32_t region) const {
  return o_.prefix + "/regions/" + std::to_string(region) + "/owner";
}

std::string RegionCoordinator::want_key(std::uint32_t region) const {
  return o_.prefix + "/regions/" + std::to_string(region) + "/want";
}

CoordinatorStats RegionCoordinator::stats() const {
  std::lock_guard l(stats_mu_);
  return stats_;
}

void RegionCoordinator::fail(const std::string& what, bool keep_alive) {
  {
    std::lock_guard l(stats_mu_);
    stats_.poll_failures++;
    stats_.last_error = what;
  }
  if (!failing_ || (keep_alive && !keep_alive_failing_)) spdlog::error("coordinator: {}", what);
  failing_ = true;
  keep_alive_failing_ = keep_alive_failing_ || keep_alive;
}

bool RegionCoordinator::keep_lease(Clock::time_point sent) {
  const auto ttl = static_cast<std::int64_t>(std::ceil(o_.lease_ttl_s));
  const auto fence_after = [&](std::int64_t granted_s) {
    return sent + std::chrono::duration_cast<Clock::duration>(Seconds(static_cast<double>(granted_s) - o_.fence_margin_s()));
  };
  if (lease_ != 0) {
    auto k = etcd_->keep_alive(lease_);
    if (!k) {
      fail(k.error() + fmt::format("; serving until the fence ({:.1f} s after the last keep-alive)",
                                   static_cast<double>(ttl) - o_.fence_margin_s()),
           true);
      return false;
    }
    if (k->ttl_s > 0) {
      fence_ = fence_after(k->ttl_s);
      return true;
    }
    // Expired (this process stalled, or etcd was away longer than the TTL):
    // every key under it is gone, and so is every region held.
    spdlog::error("coordinator: lease {:x} expired; region(s) [{}] are no longer served here{}", lease_,
                  list(held_), held_.empty() ? "" : " (their backups take them)");
    {
      std::lock_guard l(stats_mu_);
      stats_.leases_lost++;
      stats_.lease_held = false;
    }
    lease_ = 0;
    // This process stalled (or lost etcd) for longer than the TTL: its DDS
    // traffic is a backlog and its peers may be re-matching it. A region
    // asked back now could have its hand-overs lost; it waits a while.
    settle_until_ = Clock::now() + std::chrono::duration_cast<Clock::duration>(Seconds(std::max(2.0, o_.lease_ttl_s)));
    forfeited_.insert(held_.begin(), held_.end());
    held_.clear();
    wanted_.clear();
    fence_ = {};
    publish_view();
  }
  auto g = etcd_->grant(ttl);
  if (!g) {
    fail(g.error());
    return false;
  }
  lease_ = g->id;
  fence_ = fence_after(g->ttl_s);
  std::lock_guard l(stats_mu_);
  stats_.leases_granted++;
  stats_.lease_held = true;
  return true;
}

void RegionCoordinator::publish_view() {
  RegionOwnership::View v;
  v.held = held_;
  v.wanted = wanted_;
  for (const auto& [r, h] : holders_) v.holders[r] = h.server;
  for (std::uint32_t r : held_) v.holders[r] = self_;
  v.fence = fence_;
  for (std::uint32_t r : forfeited_)
    if (!held_.count(r)) v.forfeited.insert(r);
  own_.update(std::move(v));
}

void RegionCoordinator::poll_once() {
  const auto sent = Clock::now();
  {
    std::lock_guard l(stats_mu_);
    stats_.polls++;
  }
  if (!keep_lease(sent)) {
    publish_view();  // the fence stays where the last keep-alive put it
    return;
  }
  auto kvs = etcd_->range_prefix(o_.prefix + "/regions/");
  if (!kvs) {
    fail(kvs.error());
    publish_view();
    return;
  }
  if (failing_) spdlog::info("coordinator: {} reachable again", etcd_->url());
  failing_ = false;
  keep_alive_failing_ = false;
  // The registry as read.
  std::map<std::uint32_t, Holder> owners, wants;
  for (const EtcdKv& kv : *kvs) {
    const std::string rest = kv.key.substr(o_.prefix.size() + std::string("/regions/").size());
    const auto slash = rest.find('/');
    if (slash == std::string::npos) continue;
    std::uint32_t r = 0;
    try {
      r = static_cast<std::uint32_t>(std::stoul(rest.substr(0, slash)));
    } catch (const std::exception&) {
      continue;
    }
    if (r >= o_.regions) continue;
    const std::string what = rest.substr(slash + 1);
    if (what == "owner") owners[r] = Holder{kv.value, kv.lease};
    else if (what == "want") wants[r] = Holder{kv.value, kv.lease};
  }
  const std::set<std::uint32_t> before = held_;
  std::set<std::uint32_t> held, wanted;
  auto mine = [&](const std::map<std::uint32_t, Holder>& m, std::uint32_t r) {
    auto it = m.find(r);
    return it != m.end() && it->second.server == self_ && it->second.lease == lease_;
  };
  auto report = [&](const Result<bool>& r) {
    if (!r) fail(r.error());
    return r && *r;
  };
  for (std::uint32_t r : o_.own) {
    if (mine(owners, r)) {
      held.insert(r);
      if (mine(wants, r)) (void)report(etcd_->delete_if_held(want_key(r), self_, lease_));
    } else if (!owners.count(r)) {
      if (report(etcd_->create_if_absent(owner_key(r), self_, lease_))) held.insert(r);
    } else {
      const std::string& holder = owners[r].server;
      if (holder == self_ && !twin_) {
        spdlog::error("coordinator: region {} is held under another lease by a server with this id ({}): two "
                      "processes run with one server id; this one waits until the other's lease expires",
                      r, self_);
        twin_ = true;
      }
      if (!mine(wants, r) && Clock::now() < settle_until_) {
        if (!settling_.count(r))
          spdlog::info("coordinator: region {} is held by {}; asking it back in {:.1f} s (after the lease was lost)", r,
                       holder, Seconds(settle_until_ - Clock::now()).count());
        settling_.insert(r);
        continue;
      }
      settling_.erase(r);
      if (!mine(wants, r) && heard_ && !heard_(holder)) {
        if (!waiting_.count(r)) spdlog::info("coordinator: region {} is held by {}; asking it back once {} is heard", r, holder, holder);
        waiting_.insert(r);
        continue;
      }
      waiting_.erase(r);
      if (!mine(wants, r) && !report(etcd_->create_if_absent(want_key(r), self_, lease_))) continue;
      if (!wanted_.count(r))
        spdlog::info("coordinator: region {} is held by {}; asked it back", r, owners[r].server);
      wanted.insert(r);
    }
  }
  for (std::uint32_t r : o_.backup) {
    auto ow = owners.find(r);
    if (mine(owners, r)) {
      auto w = wants.find(r);
      if (w != wants.end() && w->second.server != self_ && w->second.lease != 0 &&
          report(etcd_->swap_if_held(owner_key(r), self_, lease_, w->second.server, w->second.lease))) {
        spdlog::warn("coordinator: region {} handed back to {} (its configured owner)", r, w->second.server);
        owners[r] = w->second;
        std::lock_guard l(stats_mu_);
        stats_.handed_back++;
        continue;
      }
      held.insert(r);
    } else if (ow == owners.end()) {
      const auto now = Clock::now();
      auto [it, fresh] = free_since_.emplace(r, now);
      const bool seen_held = ever_held_.count(r) > 0;
      if (!seen_held && Seconds(now - it->second).count() < o_.claim_wait_s) continue;
      if (report(etcd_->create_if_absent(owner_key(r), self_, lease_))) {
        spdlog::warn("coordinator: region {} {}; serving it now", r,
                     seen_held ? "was left by its holder (lease expired or revoked)" : "has no holder");
        held.insert(r);
      }
    }
  }
  for (const auto& [r, h] : owners) {
    ever_held_.insert(r);
    if (h.server != self_) free_since_.erase(r);
  }
  for (std::uint32_t r : held) free_since_.erase(r);
  holders_.clear();
  for (const auto& [r, h] : owners)
    if (!held.count(r)) holders_[r] = h;
  for (std::uint32_t r : held) holders_.erase(r);
  held_ = std::move(held);
  wanted_ = std::move(wanted);
  for (std::uint32_t r : held_) forfeited_.erase(r);
  {
    std::lock_guard l(stats_mu_);
    for (std::uint32_t r : held_) stats_.acquired += before.count(r) ? 0 : 1;
  }
  publish_view();
  std::vector<std::uint32_t> fresh;
  for (const auto* s : {&held_, &wanted_})
    for (std::uint32_t r : *s)
      if (listening_.insert(r).second) fresh.push_back(r);
  std::sort(fresh.begin(), fresh.end());
  if (!fresh.empty() && listen_) listen_(fresh);
  if (held_ != before) spdlog::info("coordinator: serving region(s) [{}]", list(held_));
}

Status RegionCoordinator::claim() {
  poll_once();
  if (lease_ == 0) {
    std::lock_guard l(stats_mu_);
    return Error{"the region registry is unreachable: " + stats_.last_error};
  }
  return Status::Ok();
}

void RegionCoordinator::start() {
  if (running_.exchange(true)) return;
  thread_ = std::thread([this] {
    const auto period = std::chrono::duration_cast<Clock::duration>(Seconds(o_.poll_s));
    auto next = Clock::now() + period;
    while (running_) {
      std::this_thread::sleep_until(next);
      if (!running_) break;
      poll_once();
      next += period;
      if (const auto now = Clock::now(); next < now) next = now + period;
    }
  });
}

void RegionCoordinator::stop(bool release) {
  running_ = false;
  if (thread_.joinable()) thread_.join();
  if (!release || lease_ == 0) return;
  held_.clear();
  wanted_.clear();
  fence_ = {};
  publish_view();  // answers stop before the keys go
  if (const Status st = etcd_->revoke(lease_); !st)
    spdlog::warn("coordinator: could not revoke lease {:x} ({}); its regions are free after {} s", lease_,
                 st.error(), o_.lease_ttl_s);
  else
    spdlog::info("coordinator: lease {:x} revoked; region keys released", lease_);
  lease_ = 0;
  std::lock_guard l(stats_mu_);
  stats_.lease_held = false;
}

}  // namespace terraloc::service
