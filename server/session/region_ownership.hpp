// Which regions of a sharded deployment this server serves, who serves the
// others (from their heartbeats), and when to adopt a silent peer's regions.
// Thread-safe; knows nothing of DDS.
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
  std::vector<std::uint32_t> own;     ///< regions served from the start
  std::vector<std::uint32_t> backup;  ///< regions adopted when no live server claims them
  double takeover_s = 3.0;            ///< a peer silent this long is presumed dead
  double hold_s = 0.5;                ///< an unknown vehicle's samples wait this long for a hand-over
  double claim_wait_s = 3.0;          ///< at start, listen this long for peers before claiming `own`

  bool sharded() const { return regions > 0; }
  Status IsValid() const;
};

class RegionOwnership {
 public:
  using Clock = std::chrono::steady_clock;

  RegionOwnership(ShardOptions o, std::string self, Clock::time_point start);

  bool owns(std::uint32_t region) const;
  std::vector<std::uint32_t> owned() const;
  /// Records a peer's heartbeat (its own are ignored). True if the peer is
  /// new, was silent past takeover_s, or serves other regions than before.
  bool heard(const ShardHeartbeatMsg& hb, Clock::time_point now);
  /// True if this server or a peer heard within takeover_s serves `region`.
  bool has_live_owner(std::uint32_t region, Clock::time_point now) const;
  /// Called once, after listening claim_wait_s at start: `own` regions a live
  /// peer already serves (it adopted them while this server was down) are not
  /// claimed — they become backup regions, adopted again if that peer falls
  /// silent. Returns them; owned() is what is left.
  std::vector<std::uint32_t> defer_served(Clock::time_point now);
  /// Regions both this server and the peer of `hb` serve (a peer heard only
  /// after the claim, or a split network): their vehicles are answered twice.
  std::vector<std::uint32_t> contested(const ShardHeartbeatMsg& hb) const;
  /// Backup regions nobody live serves — after their owner fell silent, or
  /// when no owner was ever heard within 3·takeover_s of start. Marks them
  /// owned and returns them (the caller subscribes to their partitions).
  std::vector<std::uint32_t> take_over(Clock::time_point now);
  ShardHeartbeatMsg heartbeat(std::uint64_t beat) const;
  const ShardOptions& options() const { return o_; }

 private:
  struct Peer {
    std::vector<std::uint32_t> owned;
    Clock::time_point last;
  };
  bool live_owner_locked(std::uint32_t region, Clock::time_point now) const;

  ShardOptions o_;
  std::string self_;
  Clock::time_point start_;
  mutable std::mutex mu_;
  std::set<std::uint32_t> owned_;            // protected by mu_
  std::set<std::uint32_t> backup_;           // protected by mu_: o_.backup plus deferred own regions
  bool claimed_ = false;                     // protected by mu_: defer_served() ran
  std::map<std::string, Peer> peers_;        // protected by mu_
  std::set<std::uint32_t> ever_served_;      // regions some peer was heard serving
};

}  // namespace terraloc::service
