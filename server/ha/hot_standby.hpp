// Hot standby without DDS: who of a group of servers (same map, same input
// streams, so the same sessions) publishes estimates, decided from
// heartbeats (FailoverController), and what a muted server keeps so that at
// takeover it re-sends the answers the dead server had not delivered
// (EstimateGate). The transport only carries the heartbeats.
#pragma once

#include <atomic>
#include <chrono>
#include <cstdint>
#include <deque>
#include <functional>
#include <map>
#include <mutex>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "core/status.hpp"
#include "wire_names.hpp"

namespace terraloc::service {

enum class HaRole { kPrimary, kStandby };
std::optional<HaRole> parse_ha_role(std::string_view s);  ///< "primary" | "standby"
std::string_view to_string(HaRole r);

/// The `ha` section of the server configuration.
struct HotStandbyOptions {
  bool enabled = false;               ///< off: a single server, always active, no heartbeat topic
  HaRole role = HaRole::kPrimary;     ///< sets the default priority (primary 0, standby 1)
  std::int32_t priority = -1;         ///< lower is preferred when nobody is active; -1: from role
  double heartbeat_interval_s = 0.1;  ///< period of this server's heartbeat
  double takeover_after_s = 0.5;      ///< silence of every active server before a standby takes over
  /// After start, listen at least this long before taking over: discovery of
  /// the other servers can take ~1 s (a standby started first must not win).
  double startup_grace_s = 2.0;
  std::size_t replay_depth = 1000;  ///< muted answers kept per vehicle for the replay at takeover
  /// Answers per vehicle re-sent at takeover from before the last one the
  /// standby saw delivered (in flight to a slower client when the primary
  /// died): 0 = no duplicates, possibly a few missing; n = up to n duplicates.
  std::size_t replay_margin = 0;
  /// Answers the standby saw delivered within this long before the takeover
  /// are re-sent too: the dead server may have sent them to the standby but
  /// not yet (or not completely) to a client. Clients drop the seqs they
  /// already have (VehicleClient::duplicates_dropped). 0: only undelivered ones.
  double replay_window_s = 1.0;

  std::int32_t effective_priority() const {
    return priority >= 0 ? priority : role == HaRole::kPrimary ? 0 : 1;
  }
  Status IsValid() const;
};

/// What tick() decided.
enum class HaTransition { kNone, kTakeOver, kStandDown };

/// One other server as seen through its heartbeats.
struct HaPeer {
  std::string server_id;
  std::int32_t priority = 0;
  bool active = false;
  std::uint32_t sessions = 0;
  double age_s = 0.0;  ///< since its last heartbeat
};

/// The failover rule (docs/RELIABILITY.md, "Hot standby"):
/// - every server starts muted and listens for max(startup_grace_s, takeover_after_s);
/// - a muted server takes over when no active peer was heard for
///   takeover_after_s and no live muted peer ranks better (lower
///   priority, then lower server id);
/// - an active server that hears a better-ranked active peer stands down;
/// - no preemption: a returning primary finds an active server and stays muted.
/// Thread-safe; time is passed in (unit tests drive it).
class FailoverController {
 public:
  using Clock = std::chrono::steady_clock;
  FailoverController(HotStandbyOptions o, std::string self_id, Clock::time_point start);

  void on_heartbeat(const HeartbeatMsg& m, Clock::time_point now);
  HaTransition tick(Clock::time_point now);
  /// This server's next heartbeat (seq increments per call).
  HeartbeatMsg next_heartbeat(std::uint32_t sessions);

  bool active() const;
  std::uint64_t takeovers() const;
  std::uint64_t stand_downs() const;
  std::vector<HaPeer> peers(Clock::time_point now) const;

 private:
  struct Seen {
    HeartbeatMsg last;
    Clock::time_point at;
  };
  bool ranks_better(const HeartbeatMsg& peer) const;

  HotStandbyOptions o_;
  std::string self_;
  Clock::time_point start_;
  mutable std::mutex mu_;
  std::map<std::string, Seen> peers_;
  bool active_ = false;
  std::uint64_t seq_ = 0, takeovers_ = 0, stand_downs_ = 0;
};

/// Between the session workers and the estimate writer. Active: every
/// estimate is written. Muted: answers are kept per vehicle (at most
/// replay_depth, oldest dropped) and forgotten `window` after the active
/// server's answer `margin` seqs later was seen on the topic; activate()
/// writes what is left, in seq order, before any live answer.
class EstimateGate {
 public:
  using Writer = std::function<bool(const EstimateMsg&)>;
  using Clock = std::function<std::chrono::steady_clock::time_point()>;
  /// `clock` (tests): steady_clock::now when empty.
  EstimateGate(std::size_t replay_depth, Writer write, std::size_t margin = 0,
               std::chrono::steady_clock::duration window = {}, Clock clock = {});

  /// From a session worker (per vehicle in order).
  void submit(const EstimateMsg& e);
  /// Estimates another server wrote (transport receive thread).
  void delivered(const std::vector<EstimateMsg>& batch);
  /// Replays the kept answers, then lets live ones through; returns how many were replayed.
  std::size_t activate();
  void deactivate();
  bool active() const { return active_.load(std::memory_order_acquire); }

  std::uint64_t replayed() const { return replayed_.load(std::memory_order_relaxed); }
  std::size_t kept() const;

 private:
  using TimePoint = std::chrono::steady_clock::time_point;
  struct Vehicle {
    std::deque<EstimateMsg> kept;
    std::optional<std::uint64_t> delivered_seq;  ///< highest answer seq seen from the active server
    std::deque<std::pair<std::uint64_t, TimePoint>> seen;  ///< delivered_seq steps within the window
    std::optional<std::uint64_t> forgettable;  ///< highest seq seen delivered longer than the window ago
  };
  void keep(Vehicle& v, const EstimateMsg& e, TimePoint now);
  void age(Vehicle& v, TimePoint now) const;

  bool superseded(const Vehicle& v, std::uint64_t seq) const {
    return v.forgettable && seq + margin_ <= *v.forgettable;
  }

  std::size_t depth_;
  Writer write_;
  std::size_t margin_;
  std::chrono::steady_clock::duration window_;
  Clock clock_;
  std::atomic<bool> active_{false};
  std::atomic<std::uint64_t> replayed_{0};
  mutable std::mutex mu_;
  std::map<std::string, Vehicle> vehicles_;
};

/// Prometheus lines: terraloc_ha_active, terraloc_ha_takeovers_total,
/// terraloc_ha_stand_downs_total, terraloc_ha_replayed_estimates_total, terraloc_ha_peers.
std::string format_ha_prometheus(bool active, std::uint64_t takeovers, std::uint64_t stand_downs,
                                 std::uint64_t replayed, std::size_t live_peers);

}  // namespace terraloc::service
