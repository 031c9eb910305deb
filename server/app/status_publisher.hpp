// The session-status topic's content: each round, the sessions whose status
// changed since the last round (or all of them), and open = false once for
// every session gone since.
#pragma once

#include <cstdint>
#include <functional>
#include <string>
#include <unordered_map>
#include <vector>

#include "wire_names.hpp"
#include "session/vehicle_session.hpp"

namespace terraloc::service {

class SessionStatusPublisher {
 public:
  /// Writes one status message; false: not written (the caller counts it).
  using Sink = std::function<bool(const SessionStatusMsg&)>;

  /// `server_id` goes into every message (cut to kMaxServerIdLength).
  SessionStatusPublisher(const std::string& server_id, Sink sink);

  /// One round over the manager's `sessions`: writes those new or changed
  /// (status, segment, estimate rate, rejections, gap re-initializations),
  /// every one if `all`, then open = false for each session absent since the
  /// last round (status and segment repeated, counters not). Returns the
  /// number of messages the sink refused.
  std::size_t publish(const std::vector<SessionInfo>& sessions, bool all);

  /// Forgets every session (a muted standby): the next round writes them all.
  void reset() { seen_.clear(); }

  /// Sessions remembered from the last round.
  std::size_t tracked() const { return seen_.size(); }

 private:
  // Per session only what the change test compares is kept (a whole
  // SessionStatusMsg per session, twice while comparing, cost ~0.6 kB each).
  struct Seen {
    std::uint8_t status = 0;
    std::uint32_t segment = 0;
    double estimate_rate_hz = 0.0;
    std::uint64_t rejected = 0, gaps_reinitialized = 0;
    std::uint64_t round = 0;  ///< last round that saw the session
    bool operator==(const Seen& o) const {
      return status == o.status && segment == o.segment && estimate_rate_hz == o.estimate_rate_hz &&
             rejected == o.rejected && gaps_reinitialized == o.gaps_reinitialized;
    }
  };

  std::string server_id_;
  Sink sink_;
  std::unordered_map<std::string, Seen> seen_;
  std::uint64_t round_ = 0;
};

}  // namespace terraloc::service
