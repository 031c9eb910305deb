// Region ownership through etcd leases (docs/OPERATIONS.md, "Sharding").
//
// Every region r has two keys under shard.prefix:
//   PREFIX/regions/r/owner  the server id holding r, under that server's lease
//   PREFIX/regions/r/want   its configured owner asking r back, under its lease
// A server grants one lease (shard.lease_ttl_s) and keeps it alive every
// shard.poll_s. It serves a region only while it holds the owner key and
// its lease is surely alive: from each keep-alive's send time plus the TTL
// granted, minus a margin (the fence). When keep-alives fail it stops
// serving before the lease can expire; when the lease is gone it gives up
// every region and takes a new lease.
//  - own region, key free: create it (compare-and-swap: create revision 0);
//  - own region held by another (a backup took it while this server was
//    away): put the want key; the holder hands the owner key over in one
//    transaction (compare value and lease, put under the wanter's lease) and
//    then the sessions, vehicle by vehicle (SessionHandOver);
//  - backup region, key free: create it, at once if it was ever seen held
//    (its owner's lease expired), after shard.claim_wait_s otherwise.
// Knows nothing of DDS: what is decided reaches the server through
// RegionOwnership and the `listen` callback.
#pragma once

#include <atomic>
#include <chrono>
#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <set>
#include <string>
#include <thread>
#include <vector>

#include "coord/etcd_client.hpp"
#include "session/region_ownership.hpp"

namespace terraloc::service {

struct CoordinatorStats {
  std::uint64_t polls = 0, poll_failures = 0;
  std::uint64_t leases_granted = 0, leases_lost = 0;
  std::uint64_t acquired = 0;     ///< region keys created or handed to this server
  std::uint64_t handed_back = 0;  ///< region keys handed to their returning owner
  bool lease_held = false;
  std::string last_error;
};

class RegionCoordinator {
 public:
  using Clock = std::chrono::steady_clock;
  /// Regions whose partitions this server must listen to from now on (held
  /// or asked back); each region once. Called from the polling thread.
  using Listen = std::function<void(const std::vector<std::uint32_t>&)>;

  RegionCoordinator(ShardOptions o, std::string self, RegionOwnership& ownership,
                    std::unique_ptr<EtcdClient> etcd, Listen listen);
  ~RegionCoordinator();
  RegionCoordinator(const RegionCoordinator&) = delete;
  RegionCoordinator& operator=(const RegionCoordinator&) = delete;

  /// At start: a lease and a first round of claims, on the caller's thread.
  /// The error names the coordinator and why when it cannot be reached.
  Status claim();
  /// One round: keep-alive, read the registry, create, ask back or hand over
  /// keys, publish the view. Called by the thread; public for tests.
  void poll_once();
  /// Polls every shard.poll_s on its own thread until stop().
  void start();
  /// Stops polling. `release`: stop serving at once and revoke the lease, so
  /// the backups take the regions on their next poll instead of after the TTL.
  void stop(bool release);

  /// Asks an own region back from `holder` only once this returns true for it
  /// (the server has heard the holder long enough for DDS to have matched
  /// their hand-over endpoints: a hand-over written before is lost). Unset:
  /// at once. Set before claim().
  void set_peer_check(std::function<bool(const std::string& holder)> heard) { heard_ = std::move(heard); }

  CoordinatorStats stats() const;
  std::string owner_key(std::uint32_t region) const;
  std::string want_key(std::uint32_t region) const;

 private:
  struct Holder {
    std::string server;
    std::int64_t lease = 0;
  };
  bool keep_lease(Clock::time_point sent);
  // Logs once per outage, and a keep-alive failure once more (the fence it
  // starts matters to operators even after a failed read was logged).
  void fail(const std::string& what, bool keep_alive = false);
  void publish_view();

  ShardOptions o_;
  std::string self_;
  RegionOwnership& own_;
  std::unique_ptr<EtcdClient> etcd_;
  Listen listen_;
  std::function<bool(const std::string&)> heard_;

  // Polling thread only (or the caller of claim()/poll_once() before start()).
  std::int64_t lease_ = 0;
  Clock::time_point fence_{};
  Clock::time_point settle_until_{};  // after a lost lease: no asking back before
  std::set<std::uint32_t> held_, wanted_, listening_, ever_held_, waiting_, settling_, forfeited_;
  std::map<std::uint32_t, Holder> holders_;
  std::map<std::uint32_t, Clock::time_point> free_since_;
  bool failing_ = false;
  bool keep_alive_failing_ = false;
  bool twin_ = false;  // another process holds a key under this server id (logged once)

  mutable std::mutex stats_mu_;
  CoordinatorStats stats_;  // protected by stats_mu_

  std::atomic<bool> running_{false};
  std::thread thread_;
};

}  // namespace terraloc::service
