// Sharded servers: the last session status other servers published per
// vehicle, turned into a resume hint when one of those vehicles' samples
// arrive here (a takeover, or a hand-over into a server that died).
#pragma once

#include <chrono>
#include <cstdint>
#include <map>
#include <mutex>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "map/attitude_map.hpp"
#include "wire_names.hpp"
#include "session/session_manager.hpp"

namespace terraloc::service {

/// How a peer's status becomes a resume hint. Not configuration keys: the
/// values were set by the takeover and handover integration checks.
struct PeerStatusOptions {
  /// A closed session's last open status is kept this long: a session handed
  /// over into a server killed before it answered is lost with it, and its
  /// vehicle's samples then resume from here (without, it started an
  /// unknown-start search that once ended 353 m off in scale.takeover).
  std::chrono::steady_clock::duration closed_kept = std::chrono::seconds(30);
  /// Floor of the resumed along-road sigma [m]: the status is up to a second
  /// old (published every second when sharded) and the vehicle drove on; a
  /// resume wider than 8 m is split into a weighted bank (docs/SCIENCE.md,
  /// "Resuming from a peer's status").
  double min_sigma_s_m = 5.0;
  /// Speed sigma of a resume [m/s]: the status carries no speed variance, and
  /// the vehicle may have braked or sped up since.
  double sigma_v_mps = 3.0;
};

/// One resume: the hint for the tracker and where it came from (for the log).
struct PeerResume {
  ResumeHint hint;
  std::string from_server;    ///< the peer that published the status
  double reported_s_m = 0.0;  ///< the status's s before clamping to the segment
};

/// Thread-safe: statuses arrive on the transport's receive thread, hints are
/// asked from the session workers.
class PeerStatusCache {
 public:
  using Clock = std::chrono::steady_clock;

  explicit PeerStatusCache(std::string own_server_id, PeerStatusOptions options = {});

  /// A batch from the status topic at `now`. Our own statuses are ignored; an
  /// open status replaces the vehicle's; open = false from the server that
  /// published the vehicle's status moves it to the closed ones (kept
  /// closed_kept). Consumes the messages.
  void on_status(std::vector<SessionStatusMsg>& batch, Clock::time_point now);

  /// The hint for `vehicle_id`'s samples from its last peer status (open, or
  /// closed within closed_kept), on `map`: s clamped to the segment, sigma_s
  /// at least min_sigma_s_m, v at least 0, sigma_v sigma_v_mps. nullopt
  /// without a status, for a segment not on the map or no sample time yet.
  std::optional<PeerResume> resume_hint(const std::string& vehicle_id, const AttitudeMap& map,
                                        Clock::time_point now) const;

  std::size_t open_count() const;
  std::size_t closed_count() const;
  const PeerStatusOptions& options() const { return o_; }

 private:
  std::string own_id_;
  PeerStatusOptions o_;
  mutable std::mutex mu_;
  std::map<std::string, SessionStatusMsg> open_;  ///< last status other servers published per vehicle
  std::map<std::string, std::pair<SessionStatusMsg, Clock::time_point>> closed_;
};

}  // namespace terraloc::service
