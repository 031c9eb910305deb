// Which regions of a sharded deployment this server serves, which it is
// claiming back, and who holds the others: the session manager's view of the
// region registry (etcd, kept by RegionCoordinator). A held region counts as
// served only until the fence: the moment the lease it is held under could
// have expired. Thread-safe; knows nothing of DDS or etcd.
#pragma once

#include <chrono>
#include <cstdint>
#include <map>
#include <mutex>
#include <set>
#include <string>
#include <vector>

#include "core/status.hpp"
#include "wire_names.hpp"

namespace terraloc::service {

/// The `shard:` section of the server configuration.
struct ShardOptions {
  std::uint32_t regions = 0;          ///< K of the map split; 0: unsharded (every other field ignored)
  std::vector<std::uint32_t> own;     ///< regions this server is the configured owner of
  std::vector<std::uint32_t> backup;  ///< regions it takes when their key in the registry is free
  std::string coordinator;            ///< etcd client URL (http://HOST:PORT); required when sharded
  std::string prefix = "/terraloc";   ///< key prefix in etcd (one per deployment)
  double lease_ttl_s = 3.0;           ///< the lease every held region key is under
  double poll_s = 0.25;               ///< keep-alive and registry read period
  double request_timeout_s = 1.0;     ///< one etcd call at most this long
  double hold_s = 0.5;                ///< an unknown vehicle's samples wait this long for a hand-over
  double claim_wait_s = 3.0;          ///< a backup region never seen held is taken after it stayed free this long

  bool sharded() const { return regions > 0; }
  /// How long before its lease can expire a server stops serving (fencing margin).
  double fence_margin_s() const;
  Status IsValid() const;
};

/// What a session of a region may do now (RegionOwnership::standing()).
enum class RegionStanding {
  kServed,         ///< held here, before the fence: answer
  kForfeited,      ///< lost with an expired lease: the session is stale, drop it
  kHeldElsewhere,  ///< another server holds it and this one serves: hand the session over
  kUnsure,         ///< fenced, or nobody holds it: keep the session (answers are fenced at the write)
};

class RegionOwnership {
 public:
  using Clock = std::chrono::steady_clock;

  /// What the coordinator last established.
  struct View {
    std::set<std::uint32_t> held;                 ///< region keys this server holds under its lease
    std::set<std::uint32_t> wanted;               ///< own regions another server holds, asked back
    std::map<std::uint32_t, std::string> holders; ///< every held region key: the server holding it
    Clock::time_point fence{};                    ///< held regions count as served until then
    std::set<std::uint32_t> forfeited;            ///< held under a lease that expired, not held since
  };

  explicit RegionOwnership(std::string self);

  /// Held and before the fence.
  bool owns(std::uint32_t region) const;
  /// The regions owns() is true for, ascending.
  std::vector<std::uint32_t> owned() const;
  /// True if this server owns `region` or the registry names another holder of it.
  bool has_live_owner(std::uint32_t region, Clock::time_point now) const;
  /// A hand-over into `region` is taken here: owned, or asked back (its holder
  /// hands the key and then the sessions over; they may arrive first).
  bool accepts(std::uint32_t region) const;
  /// A hand-over from `from_server` into `region`: true if taken here. From
  /// the holder of a region asked back it proves the key was handed over, so
  /// the region counts as owned from now on (the next registry read agrees).
  bool accept_handover(std::uint32_t region, const std::string& from_server);
  /// `region` is being asked back: its unknown vehicles' samples wait for
  /// their hand-overs (no hold timeout) until it is owned.
  bool asked_back(std::uint32_t region) const;
  /// Lost with an expired lease and not held since: sessions of it here are
  /// stale (its new holder resumed them) and are dropped.
  bool forfeited(std::uint32_t region) const;
  /// The four cases above for a session of `region`, under one lock (per sample).
  RegionStanding standing(std::uint32_t region) const;
  /// Before the fence (the lease is surely held); false before the first claim.
  bool serving() const;

  void update(View v);
  View view() const;
  ShardHeartbeatMsg heartbeat(std::uint64_t beat, std::uint32_t regions) const;
  const std::string& self() const { return self_; }

 private:
  bool owns_locked(std::uint32_t region, Clock::time_point now) const;

  std::string self_;
  mutable std::mutex mu_;
  View v_;                          // protected by mu_
  std::set<std::uint32_t> handed_;  // protected by mu_: asked back, hand-over seen, not yet read as held
};

}  // namespace terraloc::service
